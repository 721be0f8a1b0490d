// The sensor stream's records (laser scans, stereo pairs, compressed video frames over TCP).
// Checks: any chunking of the bytes gives the same records and counts; the deframer never holds
// more than one record of the largest size; a delivered record encodes without complaint and
// that encoding deframes to one record that encodes to the same bytes. Nothing may throw.
#include <exception>
#include <string_view>
#include <vector>

#include "fuzz_common.hpp"
#include "vcm/drivers/sensor_stream.hpp"

namespace {

using namespace vcm::drivers::stream;
using vcm::fuzz::require;

constexpr size_t kMaxPayload = 1 << 16;

bool same_counts(const DeframerCounts& a, const DeframerCounts& b) {
  return a.records == b.records && a.bad_crc == b.bad_crc && a.bad_header == b.bad_header &&
         a.too_long == b.too_long && a.malformed == b.malformed &&
         a.skipped_bytes == b.skipped_bytes;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  try {
    const std::string_view bytes(reinterpret_cast<const char*>(data), size);
    StreamDeframer whole(kMaxPayload), chunked(kMaxPayload);
    std::vector<Record> a, b;
    whole.push(bytes, &a);
    for (size_t at = 0; at < size;) {
      const size_t n = std::min<size_t>(size - at, 1 + data[at] % 29);
      chunked.push(bytes.substr(at, n), &b);
      require(chunked.buffered() <= kHeaderSize + kMaxPayload + kTrailerSize,
              "the deframer holds at most one record");
      at += n;
    }
    require(a.size() == b.size() && same_counts(whole.counts(), chunked.counts()) &&
                whole.buffered() == chunked.buffered(),
            "deframing does not depend on the chunking");
    require(whole.counts().records == a.size(), "counts.records is the number delivered");
    for (size_t i = 0; i < a.size(); ++i) {
      std::vector<uint8_t> enc, enc_b, again;
      encode_record(a[i], &enc);
      encode_record(b[i], &enc_b);
      require(enc == enc_b, "chunked records are the same");
      StreamDeframer d(kMaxPayload);
      std::vector<Record> back;
      d.push(std::string_view(reinterpret_cast<const char*>(enc.data()), enc.size()), &back);
      require(back.size() == 1 && d.counts().skipped_bytes == 0 && d.buffered() == 0,
              "an encoded record deframes to one record");
      encode_record(back[0], &again);
      require(again == enc, "encode(decode(encode(r))) == encode(r)");
    }
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
