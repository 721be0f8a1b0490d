// The big sensors' stream: laser scans, stereo pairs and compressed video frames over a byte
// stream (TCP), each message one record:
//
//   magic "VCMS" | type u8 (1 scan, 2 stereo pair, 3 compressed image) | 3 zero bytes |
//   payload length u32 | payload | CRC-32 (IEEE, of the payload) u32
//
// little-endian; payload layouts in docs/DRIVERS.md. Times in the records are the device's clock
// (the receiver maps them onto its own). One codec for both ends: encode_record() on the sender,
// StreamDeframer on the receiver. The deframer takes any chunking; a record with a bad magic,
// type, length or CRC is dropped and counted with its reason, and the deframer resynchronises on
// the next magic; a record longer than max_payload is refused without being buffered. Nothing
// throws on bad input; encode_record throws std::invalid_argument on a message whose sizes do not
// agree (an image of another size than width x height x channels).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <string_view>
#include <variant>
#include <vector>

#include "vcm/core/sensor_messages.hpp"

namespace vcm::drivers::stream {

enum class RecordType : uint8_t { kLaserScan = 1, kStereoFrame = 2, kCompressedImage = 3 };

using Record = std::variant<LaserScan, StereoFrame, CompressedImage>;

constexpr size_t kHeaderSize = 12;  ///< magic, type, padding, length
constexpr size_t kTrailerSize = 4;  ///< CRC-32

/// CRC-32 (IEEE 802.3, reflected, polynomial 0xEDB88320, init and final XOR 0xFFFFFFFF).
uint32_t crc32(const uint8_t* data, size_t n);

/// Appends the record's bytes to *out.
void encode_record(const Record& r, std::vector<uint8_t>* out);

struct DeframerCounts {
  size_t records = 0;  ///< decoded and delivered
  size_t bad_crc = 0;
  size_t bad_header = 0;     ///< a magic with an unknown type or non-zero padding
  size_t too_long = 0;       ///< length above max_payload: skipped
  size_t malformed = 0;      ///< CRC holds but the payload does not parse (sizes disagree)
  size_t skipped_bytes = 0;  ///< bytes discarded while looking for a magic
  std::string last_reject;   ///< the last rejection's reason
};

class StreamDeframer {
 public:
  explicit StreamDeframer(size_t max_payload = 16u << 20);
  /// Appends the records the chunk completes.
  void push(std::string_view bytes, std::vector<Record>* out);
  const DeframerCounts& counts() const { return counts_; }
  /// Bytes held for a record in progress.
  size_t buffered() const { return buf_.size(); }

 private:
  size_t max_payload_;
  std::vector<uint8_t> buf_;
  size_t skip_ = 0;  ///< payload bytes of a too-long record still to discard
  DeframerCounts counts_;
};

}  // namespace vcm::drivers::stream
