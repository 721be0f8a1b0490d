#include "vcm/drivers/mcap.hpp"

#include <algorithm>
#include <array>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <iterator>
#include <stdexcept>
#include <utility>

#include "vcm/core/error.hpp"

namespace vcm::drivers::mcap {
namespace {

constexpr char kMagic[8] = {'\x89', 'M', 'C', 'A', 'P', '0', '\r', '\n'};

enum Op : uint8_t {
  kHeader = 0x01,
  kFooter = 0x02,
  kSchema = 0x03,
  kChannel = 0x04,
  kMessage = 0x05,
  kChunk = 0x06,
  kMessageIndex = 0x07,
  kChunkIndex = 0x08,
  kAttachment = 0x09,
  kAttachmentIndex = 0x0A,
  kStatistics = 0x0B,
  kMetadata = 0x0C,
  kMetadataIndex = 0x0D,
  kSummaryOffset = 0x0E,
  kDataEnd = 0x0F,
};

// Slicing-by-8: table k maps a byte to its CRC contribution k bytes further on.
std::array<std::array<uint32_t, 256>, 8> make_tables() {
  std::array<std::array<uint32_t, 256>, 8> t{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? 0xEDB88320u ^ (c >> 1) : c >> 1;
    t[0][i] = c;
  }
  for (uint32_t i = 0; i < 256; ++i) {
    for (int k = 1; k < 8; ++k) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xFFu];
  }
  return t;
}

// Little-endian encoders into a byte string.
void u8(std::string* s, uint8_t v) {
  s->push_back(static_cast<char>(v));
}
template <class T>
void little_endian(std::string* s, T v) {
  char b[sizeof(T)];
  for (size_t i = 0; i < sizeof(T); ++i) b[i] = static_cast<char>((v >> (8 * i)) & 0xFF);
  s->append(b, sizeof(T));
}
void u16(std::string* s, uint16_t v) {
  little_endian(s, v);
}
void u32(std::string* s, uint32_t v) {
  little_endian(s, v);
}
void u64(std::string* s, uint64_t v) {
  little_endian(s, v);
}
void str(std::string* s, const std::string& v) {
  u32(s, static_cast<uint32_t>(v.size()));
  s->append(v);
}
void string_map(std::string* s, const std::map<std::string, std::string>& m) {
  std::string body;
  for (const auto& [k, v] : m) {
    str(&body, k);
    str(&body, v);
  }
  u32(s, static_cast<uint32_t>(body.size()));
  s->append(body);
}
std::string record(uint8_t op, const std::string& content) {
  std::string r;
  r.reserve(content.size() + 9);
  u8(&r, op);
  u64(&r, content.size());
  r.append(content);
  return r;
}

}  // namespace

uint32_t crc32(const void* data, size_t size, uint32_t crc) {
  static const std::array<std::array<uint32_t, 256>, 8> t = make_tables();
  const auto* p = static_cast<const uint8_t*>(data);
  uint32_t c = ~crc;
  for (; size >= 8; size -= 8, p += 8) {
    const uint32_t lo =
        c ^ (uint32_t{p[0]} | uint32_t{p[1]} << 8 | uint32_t{p[2]} << 16 | uint32_t{p[3]} << 24);
    c = t[7][lo & 0xFFu] ^ t[6][(lo >> 8) & 0xFFu] ^ t[5][(lo >> 16) & 0xFFu] ^ t[4][lo >> 24] ^
        t[3][p[4]] ^ t[2][p[5]] ^ t[1][p[6]] ^ t[0][p[7]];
  }
  for (; size > 0; --size, ++p) c = t[0][(c ^ *p) & 0xFFu] ^ (c >> 8);
  return ~c;
}

namespace {

// Multiplication modulo the CRC polynomial in the reflected bit order (bit 31 is x^0).
uint32_t mult_mod_p(uint32_t a, uint32_t b) {
  uint32_t m = uint32_t{1} << 31;
  uint32_t p = 0;
  for (;;) {
    if (a & m) {
      p ^= b;
      if ((a & (m - 1)) == 0) break;
    }
    m >>= 1;
    b = (b & 1u) ? (b >> 1) ^ 0xEDB88320u : b >> 1;
  }
  return p;
}

// x^(8 n) modulo the polynomial: the operator that moves a CRC past n zero bytes.
uint32_t x8n_mod_p(uint64_t n) {
  static const std::array<uint32_t, 64> x2k = [] {
    std::array<uint32_t, 64> t{};
    t[0] = uint32_t{1} << 30;  // x^1
    for (size_t k = 1; k < t.size(); ++k) t[k] = mult_mod_p(t[k - 1], t[k - 1]);
    return t;
  }();
  uint32_t p = uint32_t{1} << 31;  // x^0
  for (size_t k = 3; n != 0; n >>= 1, ++k) {
    if (n & 1u) p = mult_mod_p(x2k[k & 63], p);
  }
  return p;
}

}  // namespace

uint32_t crc32_combine(uint32_t crc_a, uint32_t crc_b, uint64_t size_b) {
  return mult_mod_p(x8n_mod_p(size_b), crc_a) ^ crc_b;
}

void WriterOptions::validate() const {
  if (chunk_size_bytes < 1024 || chunk_size_bytes > (uint64_t{1} << 30)) {
    throw std::invalid_argument("mcap::WriterOptions.chunk_size_bytes: must be in [1 KiB, 1 GiB]");
  }
}

Writer::Writer(const std::string& path, WriterOptions options) : path_(path), opt_(options) {
  opt_.validate();
  f_ = std::fopen(path.c_str(), "wb");
  if (!f_) throw std::runtime_error(path + ": cannot create: " + std::strerror(errno));
  put(std::string(kMagic, sizeof kMagic));
  std::string h;
  str(&h, opt_.profile);
  str(&h, opt_.library);
  put(record(kHeader, h));
}

Writer::~Writer() {
  if (!closed_) {
    try {
      close();
    } catch (...) {
      // Reported only through close().
    }
  }
  if (f_) std::fclose(f_);
}

void Writer::put(const std::string& bytes) {
  put(bytes.data(), bytes.size(), crc32(bytes.data(), bytes.size()));
}

void Writer::put(const char* data, size_t size, uint32_t crc) {
  if (std::fwrite(data, 1, size, f_) != size) {
    throw std::runtime_error(path_ + ": write error: " + std::strerror(errno));
  }
  data_crc_ = crc32_combine(data_crc_, crc, size);
  offset_ += size;
}

uint16_t Writer::add_schema(const std::string& name, const std::string& encoding,
                            const std::string& data) {
  if (schemas_.size() >= 65535) throw std::invalid_argument("mcap::Writer: too many schemas");
  schemas_.push_back({name, encoding, data});
  const auto id = static_cast<uint16_t>(schemas_.size());
  std::string c;
  u16(&c, id);
  str(&c, name);
  str(&c, encoding);
  str(&c, data);
  // Schemas and channels go into the chunk, so that a reader of one chunk finds them.
  chunk_.append(record(kSchema, c));
  return id;
}

uint16_t Writer::add_channel(const std::string& topic, const std::string& message_encoding,
                             uint16_t schema_id, const std::map<std::string, std::string>& md) {
  if (schema_id > schemas_.size()) {
    throw std::invalid_argument("mcap::Writer: channel " + topic + ": unknown schema id " +
                                std::to_string(schema_id));
  }
  if (channels_.size() >= 65535) throw std::invalid_argument("mcap::Writer: too many channels");
  const auto id = static_cast<uint16_t>(channels_.size());
  channels_.push_back({topic, message_encoding, schema_id, md});
  sequence_.push_back(0);
  channel_counts_[id] = 0;
  std::string c;
  u16(&c, id);
  u16(&c, schema_id);
  str(&c, topic);
  str(&c, message_encoding);
  string_map(&c, md);
  chunk_.append(record(kChannel, c));
  return id;
}

void Writer::write(uint16_t channel_id, uint64_t log_time_ns, uint64_t publish_time_ns,
                   std::string_view data) {
  if (channel_id >= channels_.size()) {
    throw std::invalid_argument("mcap::Writer: unknown channel id " + std::to_string(channel_id));
  }
  if (closed_) throw std::logic_error("mcap::Writer: write after close");
  if (message_count_ == 0) {
    start_time_ = log_time_ns;
    end_time_ = log_time_ns;
  }
  start_time_ = std::min(start_time_, log_time_ns);
  end_time_ = std::max(end_time_, log_time_ns);
  if (chunk_messages_ == 0) {
    chunk_start_ = log_time_ns;
    chunk_end_ = log_time_ns;
    if (chunk_.capacity() < opt_.chunk_size_bytes + 4096)
      chunk_.reserve(opt_.chunk_size_bytes + 4096);
  }
  chunk_start_ = std::min(chunk_start_, log_time_ns);
  chunk_end_ = std::max(chunk_end_, log_time_ns);
  if (chunk_index_.size() < channels_.size()) chunk_index_.resize(channels_.size());
  chunk_index_[channel_id].emplace_back(log_time_ns, chunk_.size());
  ++chunk_messages_;
  u8(&chunk_, kMessage);
  u64(&chunk_, 22 + data.size());
  u16(&chunk_, channel_id);
  u32(&chunk_, sequence_[channel_id]++);
  u64(&chunk_, log_time_ns);
  u64(&chunk_, publish_time_ns);
  chunk_.append(data);
  ++message_count_;
  ++channel_counts_[channel_id];
  if (chunk_.size() >= opt_.chunk_size_bytes) flush_chunk();
}

void Writer::flush_chunk() {
  if (chunk_.empty()) return;
  ChunkIndex ci{};
  ci.start_time = chunk_messages_ == 0 ? 0 : chunk_start_;
  ci.end_time = chunk_messages_ == 0 ? 0 : chunk_end_;
  ci.offset = offset_;
  ci.uncompressed_size = chunk_.size();
  // The record: its head (opcode, length, the fields before the records), the records, then
  // the message indexes. The records' CRC is the chunk's and a part of the data section's.
  const uint32_t chunk_crc = crc32(chunk_.data(), chunk_.size());
  std::string head;
  u8(&head, kChunk);
  u64(&head, 8 + 8 + 8 + 4 + 4 + 8 + chunk_.size());
  u64(&head, ci.start_time);
  u64(&head, ci.end_time);
  u64(&head, chunk_.size());
  u32(&head, chunk_crc);
  str(&head, "");  // no compression
  u64(&head, chunk_.size());
  put(head);
  put(chunk_.data(), chunk_.size(), chunk_crc);
  ci.length = head.size() + chunk_.size();
  const uint64_t indexes_start = offset_;
  for (size_t ch = 0; ch < chunk_index_.size(); ++ch) {
    const auto& entries = chunk_index_[ch];
    if (entries.empty()) continue;
    std::string m;
    u16(&m, static_cast<uint16_t>(ch));
    u32(&m, static_cast<uint32_t>(entries.size() * 16));
    for (const auto& [t, off] : entries) {
      u64(&m, t);
      u64(&m, off);
    }
    ci.message_index_offsets[static_cast<uint16_t>(ch)] = offset_;
    put(record(kMessageIndex, m));
  }
  ci.message_index_length = offset_ - indexes_start;
  chunk_indexes_.push_back(std::move(ci));
  chunk_.clear();
  for (auto& entries : chunk_index_) entries.clear();
  chunk_messages_ = 0;
}

void Writer::add_metadata(const std::string& name, const std::map<std::string, std::string>& md) {
  flush_chunk();  // the metadata record sits between chunks
  std::string c;
  str(&c, name);
  string_map(&c, md);
  const std::string r = record(kMetadata, c);
  metadata_at_.emplace_back(offset_, r.size());
  metadata_names_.push_back(name);
  put(r);
}

void Writer::close() {
  if (closed_) return;
  closed_ = true;
  flush_chunk();
  std::string de;
  u32(&de, data_crc_);
  put(record(kDataEnd, de));

  // The summary section, one group per record kind, and their offsets.
  const uint64_t summary_start = offset_;
  uint32_t summary_crc = 0;
  auto put_summary = [&](const std::string& r) {
    summary_crc = crc32(r.data(), r.size(), summary_crc);
    put(r);
  };
  struct Group {
    uint8_t op;
    uint64_t start, length;
  };
  std::vector<Group> groups;
  auto group = [&](uint8_t op, const std::vector<std::string>& recs) {
    if (recs.empty()) return;
    const uint64_t start = offset_;
    for (const auto& r : recs) put_summary(r);
    groups.push_back({op, start, offset_ - start});
  };
  std::vector<std::string> recs;
  for (size_t i = 0; i < schemas_.size(); ++i) {
    std::string c;
    u16(&c, static_cast<uint16_t>(i + 1));
    str(&c, schemas_[i].name);
    str(&c, schemas_[i].encoding);
    str(&c, schemas_[i].data);
    recs.push_back(record(kSchema, c));
  }
  group(kSchema, recs);
  recs.clear();
  for (size_t i = 0; i < channels_.size(); ++i) {
    std::string c;
    u16(&c, static_cast<uint16_t>(i));
    u16(&c, channels_[i].schema_id);
    str(&c, channels_[i].topic);
    str(&c, channels_[i].encoding);
    string_map(&c, channels_[i].metadata);
    recs.push_back(record(kChannel, c));
  }
  group(kChannel, recs);
  recs.clear();
  for (const ChunkIndex& ci : chunk_indexes_) {
    std::string c;
    u64(&c, ci.start_time);
    u64(&c, ci.end_time);
    u64(&c, ci.offset);
    u64(&c, ci.length);
    u32(&c, static_cast<uint32_t>(ci.message_index_offsets.size() * 10));
    for (const auto& [ch, off] : ci.message_index_offsets) {
      u16(&c, ch);
      u64(&c, off);
    }
    u64(&c, ci.message_index_length);
    str(&c, "");
    u64(&c, ci.uncompressed_size);  // compressed size: the same, uncompressed
    u64(&c, ci.uncompressed_size);
    recs.push_back(record(kChunkIndex, c));
  }
  group(kChunkIndex, recs);
  recs.clear();
  for (size_t i = 0; i < metadata_at_.size(); ++i) {
    std::string c;
    u64(&c, metadata_at_[i].first);
    u64(&c, metadata_at_[i].second);
    str(&c, metadata_names_[i]);
    recs.push_back(record(kMetadataIndex, c));
  }
  group(kMetadataIndex, recs);
  recs.clear();
  {
    std::string c;
    u64(&c, message_count_);
    u16(&c, static_cast<uint16_t>(schemas_.size()));
    u32(&c, static_cast<uint32_t>(channels_.size()));
    u32(&c, 0);  // attachments
    u32(&c, static_cast<uint32_t>(metadata_at_.size()));
    u32(&c, static_cast<uint32_t>(chunk_indexes_.size()));
    u64(&c, start_time_);
    u64(&c, end_time_);
    u32(&c, static_cast<uint32_t>(channel_counts_.size() * 10));
    for (const auto& [ch, n] : channel_counts_) {
      u16(&c, ch);
      u64(&c, n);
    }
    recs.push_back(record(kStatistics, c));
  }
  group(kStatistics, recs);
  const uint64_t summary_offset_start = offset_;
  for (const Group& g : groups) {
    std::string c;
    u8(&c, g.op);
    u64(&c, g.start);
    u64(&c, g.length);
    put_summary(record(kSummaryOffset, c));
  }
  // The footer: its CRC covers the summary, the offsets and the footer up to the CRC itself.
  std::string foot;
  u8(&foot, kFooter);
  u64(&foot, 20);
  u64(&foot, summary_start);
  u64(&foot, summary_offset_start);
  summary_crc = crc32(foot.data(), foot.size(), summary_crc);
  u32(&foot, summary_crc);
  put(foot);
  put(std::string(kMagic, sizeof kMagic));
  const bool flushed = std::fflush(f_) == 0;
  const bool ok = std::fclose(f_) == 0;
  f_ = nullptr;
  if (!flushed || !ok) throw std::runtime_error(path_ + ": write error: " + std::strerror(errno));
}

// --- Reader ---------------------------------------------------------------------------------

namespace {

// A bounded cursor over bytes; every read past the end throws with the file and the offset.
class Cursor {
 public:
  Cursor(const std::string& file, const char* data, size_t size, uint64_t base)
      : file_(file), p_(data), n_(size), base_(base) {}
  [[noreturn]] void fail(const std::string& what) const {
    throw ConfigError(file_ + ": offset " + std::to_string(base_ + i_) + ": " + what);
  }
  void need(size_t k, const char* what) const {
    if (n_ - i_ < k) fail(std::string("truncated ") + what);
  }
  uint64_t uint(int bytes, const char* what) {
    need(static_cast<size_t>(bytes), what);
    uint64_t v = 0;
    for (int k = 0; k < bytes; ++k) v |= uint64_t{static_cast<uint8_t>(p_[i_ + k])} << (8 * k);
    i_ += static_cast<size_t>(bytes);
    return v;
  }
  std::string bytes(uint64_t k, const char* what) {
    if (k > n_ - i_) fail(std::string("truncated ") + what);
    std::string s(p_ + i_, static_cast<size_t>(k));
    i_ += static_cast<size_t>(k);
    return s;
  }
  std::string string(const char* what) { return bytes(uint(4, what), what); }
  std::map<std::string, std::string> string_map(const char* what) {
    const uint64_t len = uint(4, what);
    if (len > n_ - i_) fail(std::string("truncated ") + what);
    Cursor sub(file_, p_ + i_, static_cast<size_t>(len), base_ + i_);
    i_ += static_cast<size_t>(len);
    std::map<std::string, std::string> m;
    while (!sub.done()) {
      std::string k = sub.string(what);
      m[k] = sub.string(what);
    }
    return m;
  }
  bool done() const { return i_ == n_; }
  size_t pos() const { return i_; }
  uint64_t offset() const { return base_ + i_; }
  const char* here() const { return p_ + i_; }
  size_t left() const { return n_ - i_; }
  void skip(size_t k) { i_ += k; }

 private:
  const std::string& file_;
  const char* p_;
  size_t n_;
  uint64_t base_;
  size_t i_ = 0;
};

const char* op_name(uint8_t op) {
  switch (op) {
    case kHeader:
      return "Header";
    case kSchema:
      return "Schema";
    case kChannel:
      return "Channel";
    case kMessage:
      return "Message";
    case kChunk:
      return "Chunk";
    case kMetadata:
      return "Metadata";
    default:
      return "record";
  }
}

// Reads the records of the data section (or of a chunk) into f; returns at DataEnd or the end.
bool read_records(File* f, Cursor* c, bool in_chunk, uint32_t* data_crc_expected,
                  uint64_t* data_end_at) {
  while (!c->done()) {
    const uint64_t at = c->offset();
    const auto op = static_cast<uint8_t>(c->uint(1, "record opcode"));
    const uint64_t len = c->uint(8, "record length");
    if (len > c->left()) {
      c->fail(std::string("truncated ") + op_name(op) + " record (opcode " + std::to_string(op) +
              " at offset " + std::to_string(at) + ": " + std::to_string(len) + " bytes, " +
              std::to_string(c->left()) + " left)");
    }
    Cursor r(f->path, c->here(), static_cast<size_t>(len), c->offset());
    c->skip(static_cast<size_t>(len));
    switch (op) {
      case kHeader:
        if (in_chunk) r.fail("Header inside a chunk");
        f->profile = r.string("Header.profile");
        f->library = r.string("Header.library");
        break;
      case kSchema: {
        SchemaInfo s;
        s.id = static_cast<uint16_t>(r.uint(2, "Schema.id"));
        s.name = r.string("Schema.name");
        s.encoding = r.string("Schema.encoding");
        s.data = r.string("Schema.data");
        if (s.id == 0) r.fail("Schema id 0");
        f->schemas[s.id] = std::move(s);
        break;
      }
      case kChannel: {
        ChannelInfo ch;
        ch.id = static_cast<uint16_t>(r.uint(2, "Channel.id"));
        ch.schema_id = static_cast<uint16_t>(r.uint(2, "Channel.schema_id"));
        ch.topic = r.string("Channel.topic");
        ch.message_encoding = r.string("Channel.message_encoding");
        ch.metadata = r.string_map("Channel.metadata");
        if (ch.schema_id != 0 && !f->schemas.count(ch.schema_id)) {
          r.fail("channel " + ch.topic + " on unknown schema " + std::to_string(ch.schema_id));
        }
        f->channels[ch.id] = std::move(ch);
        break;
      }
      case kMessage: {
        Message m;
        m.channel_id = static_cast<uint16_t>(r.uint(2, "Message.channel_id"));
        m.sequence = static_cast<uint32_t>(r.uint(4, "Message.sequence"));
        m.log_time = r.uint(8, "Message.log_time");
        m.publish_time = r.uint(8, "Message.publish_time");
        m.data = r.bytes(r.left(), "Message.data");
        if (!f->channels.count(m.channel_id)) {
          throw ConfigError(f->path + ": offset " + std::to_string(at) +
                            ": message on unknown channel " + std::to_string(m.channel_id));
        }
        f->messages.push_back(std::move(m));
        break;
      }
      case kChunk: {
        if (in_chunk) r.fail("chunk inside a chunk");
        r.uint(8, "Chunk.message_start_time");
        r.uint(8, "Chunk.message_end_time");
        const uint64_t size = r.uint(8, "Chunk.uncompressed_size");
        const auto crc = static_cast<uint32_t>(r.uint(4, "Chunk.uncompressed_crc"));
        const std::string compression = r.string("Chunk.compression");
        if (!compression.empty()) {
          r.fail("chunk compressed with " + compression + " (only uncompressed chunks are read)");
        }
        const uint64_t rec_len = r.uint(8, "Chunk.records length");
        const uint64_t rec_at = r.offset();
        if (rec_len != size || rec_len > r.left()) r.fail("chunk records length does not hold");
        if (crc != 0 && crc32(r.here(), static_cast<size_t>(rec_len)) != crc) {
          r.fail("chunk CRC does not hold");
        }
        Cursor inner(f->path, r.here(), static_cast<size_t>(rec_len), rec_at);
        read_records(f, &inner, true, nullptr, nullptr);
        break;
      }
      case kMetadata: {
        std::string name = r.string("Metadata.name");
        f->metadata.emplace_back(std::move(name), r.string_map("Metadata.metadata"));
        break;
      }
      case kDataEnd:
        if (in_chunk) r.fail("DataEnd inside a chunk");
        *data_crc_expected = static_cast<uint32_t>(r.uint(4, "DataEnd.data_section_crc"));
        *data_end_at = at;
        return true;
      case kFooter:
        r.fail("Footer before DataEnd");
      default:
        // Message indexes, attachments and the like: skipped (their framing was checked).
        break;
    }
  }
  return false;
}

}  // namespace

const ChannelInfo* File::channel(const std::string& topic) const {
  for (const auto& [id, ch] : channels) {
    if (ch.topic == topic) return &ch;
  }
  return nullptr;
}

File read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open");
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  File f;
  f.path = path;
  if (bytes.size() < sizeof kMagic || std::memcmp(bytes.data(), kMagic, sizeof kMagic) != 0) {
    throw ConfigError(path + ": offset 0: not an MCAP file (bad magic)");
  }
  Cursor c(f.path, bytes.data() + sizeof kMagic, bytes.size() - sizeof kMagic, sizeof kMagic);
  uint32_t data_crc = 0;
  uint64_t data_end_at = 0;
  if (!read_records(&f, &c, false, &data_crc, &data_end_at)) {
    throw ConfigError(path + ": offset " + std::to_string(bytes.size()) +
                      ": truncated: no DataEnd record (the recording did not end)");
  }
  if (data_crc != 0 && crc32(bytes.data(), static_cast<size_t>(data_end_at)) != data_crc) {
    throw ConfigError(path + ": offset " + std::to_string(data_end_at) +
                      ": data section CRC does not hold");
  }
  // The footer and the closing magic.
  constexpr size_t kFooterLen = 1 + 8 + 20;
  if (bytes.size() < data_end_at + kFooterLen + sizeof kMagic ||
      std::memcmp(bytes.data() + bytes.size() - sizeof kMagic, kMagic, sizeof kMagic) != 0) {
    throw ConfigError(path + ": offset " + std::to_string(bytes.size()) +
                      ": truncated: no footer and closing magic");
  }
  const size_t foot_at = bytes.size() - sizeof kMagic - kFooterLen;
  Cursor fc(f.path, bytes.data() + foot_at, kFooterLen, foot_at);
  if (fc.uint(1, "Footer") != kFooter || fc.uint(8, "Footer length") != 20) {
    fc.fail("no Footer record before the closing magic");
  }
  const uint64_t summary_start = fc.uint(8, "Footer.summary_start");
  fc.uint(8, "Footer.summary_offset_start");
  const auto summary_crc = static_cast<uint32_t>(fc.uint(4, "Footer.summary_crc"));
  if (summary_start != 0 && summary_crc != 0) {
    if (summary_start > foot_at) fc.fail("summary_start past the footer");
    const uint32_t crc =
        crc32(bytes.data() + summary_start, foot_at + kFooterLen - 4 - summary_start);
    if (crc != summary_crc) fc.fail("summary CRC does not hold");
  }
  return f;
}

}  // namespace vcm::drivers::mcap
