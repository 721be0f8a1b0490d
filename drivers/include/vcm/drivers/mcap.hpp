// MCAP files (mcap.dev's specification, format version 0): a writer and a reader of our own (no
// C++ MCAP library is packaged for Debian). The writer puts the messages in chunks (not
// compressed: compression "") with a message index per channel after each chunk, and ends the file
// with the summary section (schemas, channels, chunk indexes, metadata indexes, statistics), the
// summary offsets and the footer, so that readers can seek. Every CRC is written. Times are
// nanoseconds on the recording's clock.
//
// The reader reads the files this writer writes (and any unchunked or uncompressed-chunk MCAP):
// it reads the data section in order and checks the records' framing and the CRCs; on a bad or
// truncated file it throws ConfigError naming the file and the byte offset.
#pragma once

#include <cstdint>
#include <cstdio>
#include <map>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace vcm::drivers::mcap {

/// CRC-32 (IEEE 802.3, zlib's), as MCAP uses it; `crc` continues an earlier value.
uint32_t crc32(const void* data, size_t size, uint32_t crc = 0);
/// The CRC-32 of A followed by B from the CRCs of A and of B and the size of B [bytes].
uint32_t crc32_combine(uint32_t crc_a, uint32_t crc_b, uint64_t size_b);

struct WriterOptions {
  std::string profile;                  ///< the Header's profile ("" : none)
  std::string library = "vcm";          ///< the Header's library
  uint64_t chunk_size_bytes = 1 << 20;  ///< a chunk is closed once its records exceed this
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

/// Writes one MCAP file. Not thread-safe. Throws std::runtime_error naming the file on an I/O
/// error, std::invalid_argument on an unknown channel or schema id.
class Writer {
 public:
  /// Creates (truncates) path and writes the magic and the Header.
  Writer(const std::string& path, WriterOptions options = {});
  /// Closes the file if close() was not called (errors then are swallowed: call close()).
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  /// A Schema record (encoding "jsonschema" for JSON messages); its id (1, 2, ...).
  uint16_t add_schema(const std::string& name, const std::string& encoding,
                      const std::string& data);
  /// A Channel record on schema_id (0: no schema); its id (0, 1, ...).
  uint16_t add_channel(const std::string& topic, const std::string& message_encoding,
                       uint16_t schema_id, const std::map<std::string, std::string>& metadata = {});
  /// A Message record on the channel, in the current chunk.
  void write(uint16_t channel_id, uint64_t log_time_ns, uint64_t publish_time_ns,
             std::string_view data);
  /// A Metadata record (in the data section, indexed in the summary).
  void add_metadata(const std::string& name, const std::map<std::string, std::string>& metadata);
  /// Flushes the last chunk, writes DataEnd, the summary, the summary offsets and the footer.
  void close();

  const std::string& path() const { return path_; }
  uint64_t message_count() const { return message_count_; }
  /// Bytes written to the file so far (the whole file after close()).
  uint64_t bytes_written() const { return offset_; }

 private:
  struct ChunkIndex {
    uint64_t start_time, end_time, offset, length, message_index_length, uncompressed_size;
    std::map<uint16_t, uint64_t> message_index_offsets;
  };
  struct Channel {
    std::string topic, encoding;
    uint16_t schema_id;
    std::map<std::string, std::string> metadata;
  };
  struct Schema {
    std::string name, encoding, data;
  };
  void put(const std::string& bytes);
  /// Bytes whose CRC-32 the caller has.
  void put(const char* data, size_t size, uint32_t crc);
  void flush_chunk();

  std::string path_;
  WriterOptions opt_;
  std::FILE* f_ = nullptr;
  uint64_t offset_ = 0;
  uint32_t data_crc_ = 0;
  std::vector<Schema> schemas_;
  std::vector<Channel> channels_;
  std::vector<uint32_t> sequence_;  ///< per channel
  std::map<uint16_t, uint64_t> channel_counts_;
  std::vector<ChunkIndex> chunk_indexes_;
  std::vector<std::pair<uint64_t, uint64_t>> metadata_at_;  ///< offset, length
  std::vector<std::string> metadata_names_;
  // The open chunk.
  std::string chunk_;
  uint64_t chunk_start_ = 0, chunk_end_ = 0;
  std::vector<std::vector<std::pair<uint64_t, uint64_t>>> chunk_index_;  ///< per channel
  uint64_t chunk_messages_ = 0;
  uint64_t message_count_ = 0, start_time_ = 0, end_time_ = 0;
  bool closed_ = false;
};

struct SchemaInfo {
  uint16_t id = 0;
  std::string name, encoding, data;
};
struct ChannelInfo {
  uint16_t id = 0;
  uint16_t schema_id = 0;
  std::string topic, message_encoding;
  std::map<std::string, std::string> metadata;
};
struct Message {
  uint16_t channel_id = 0;
  uint32_t sequence = 0;
  uint64_t log_time = 0;
  uint64_t publish_time = 0;
  std::string data;
};

/// A whole MCAP file read into memory: its schemas, channels, metadata and messages in file
/// order. Throws ConfigError ("FILE: offset N: what") on a bad magic, a truncated record, a CRC
/// that does not hold, a compressed chunk, a message on an unknown channel, a file without its
/// footer.
struct File {
  std::string path;
  std::string profile, library;
  std::map<uint16_t, SchemaInfo> schemas;
  std::map<uint16_t, ChannelInfo> channels;
  std::vector<std::pair<std::string, std::map<std::string, std::string>>> metadata;
  std::vector<Message> messages;
  /// The channel with this topic; nullptr when there is none.
  const ChannelInfo* channel(const std::string& topic) const;
};
File read_file(const std::string& path);

}  // namespace vcm::drivers::mcap
