#include "vcm/drivers/sensor_stream.hpp"

#include <algorithm>
#include <array>
#include <cstring>
#include <limits>
#include <stdexcept>

namespace vcm::drivers::stream {
namespace {

constexpr uint8_t kMagic[4] = {'V', 'C', 'M', 'S'};
constexpr size_t kScanFixed = 8 + 8 + 4 + 3 * 8 + 4;                // then 12 bytes per return
constexpr size_t kStereoFixed = 8 + 8 + 3 * 4 + 4 * 8 + 8 + 3 * 8;  // then left and right
constexpr size_t kImageFixed = 8 + 8 + 4 + 4;  // then format and data, length-prefixed

// Slicing-by-8 tables: kCrc[0] is the byte-wise table, kCrc[k] advances it by k more zero bytes.
const std::array<std::array<uint32_t, 256>, 8> kCrc = [] {
  std::array<std::array<uint32_t, 256>, 8> t{};
  for (uint32_t i = 0; i < 256; ++i) {
    uint32_t c = i;
    for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
    t[0][i] = c;
  }
  for (uint32_t i = 0; i < 256; ++i) {
    for (size_t k = 1; k < 8; ++k) t[k][i] = (t[k - 1][i] >> 8) ^ t[0][t[k - 1][i] & 0xFFu];
  }
  return t;
}();

// Little-endian writes, one byte at a time.
class Writer {
 public:
  explicit Writer(std::vector<uint8_t>* out) : out_(out) {}
  void u8(uint8_t v) { out_->push_back(v); }
  void u16(uint16_t v) { uint_n(v, 2); }
  void u32(uint32_t v) { uint_n(v, 4); }
  void u64(uint64_t v) { uint_n(v, 8); }
  void f32(float v) {
    uint32_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    u32(bits);
  }
  void f64(double v) {
    uint64_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    u64(bits);
  }
  void bytes(const uint8_t* p, size_t n) { out_->insert(out_->end(), p, p + n); }

 private:
  void uint_n(uint64_t v, int n) {
    for (int i = 0; i < n; ++i) out_->push_back(static_cast<uint8_t>(v >> (8 * i)));
  }
  std::vector<uint8_t>* out_;
};

// Bounds-checked little-endian reads; ok() turns false on a read past the end.
class Reader {
 public:
  Reader(const uint8_t* p, size_t n) : p_(p), n_(n) {}
  uint16_t u16() { return static_cast<uint16_t>(uint_n(2)); }
  uint32_t u32() { return static_cast<uint32_t>(uint_n(4)); }
  uint64_t u64() { return uint_n(8); }
  float f32() {
    const uint32_t bits = u32();
    float v = 0.0f;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  double f64() {
    const uint64_t bits = u64();
    double v = 0.0;
    std::memcpy(&v, &bits, sizeof v);
    return v;
  }
  /// n bytes, or nullptr (and !ok()) when fewer remain.
  const uint8_t* take(size_t n) {
    if (!ok_ || n > n_ - at_) {
      ok_ = false;
      return nullptr;
    }
    const uint8_t* p = p_ + at_;
    at_ += n;
    return p;
  }
  size_t remaining() const { return n_ - at_; }
  bool ok() const { return ok_; }

 private:
  uint64_t uint_n(int n) {
    const uint8_t* p = take(static_cast<size_t>(n));
    if (!p) return 0;
    uint64_t v = 0;
    for (int i = n - 1; i >= 0; --i) v = (v << 8) | p[i];
    return v;
  }
  const uint8_t* p_;
  size_t n_;
  size_t at_ = 0;
  bool ok_ = true;
};

uint32_t dimension(int v, const char* what) {
  if (v < 0) throw std::invalid_argument(std::string("encode_record: negative ") + what);
  return static_cast<uint32_t>(v);
}

RecordType type_of(const Record& r) {
  if (std::holds_alternative<LaserScan>(r)) return RecordType::kLaserScan;
  if (std::holds_alternative<StereoFrame>(r)) return RecordType::kStereoFrame;
  return RecordType::kCompressedImage;
}

// The payload's size, checking the message's sizes agree (throws otherwise).
size_t payload_size(const Record& r) {
  if (const auto* s = std::get_if<LaserScan>(&r)) {
    if (s->returns.size() > (std::numeric_limits<uint32_t>::max() - kScanFixed) / 12) {
      throw std::invalid_argument("encode_record: too many laser returns");
    }
    return kScanFixed + 12 * s->returns.size();
  }
  if (const auto* s = std::get_if<StereoFrame>(&r)) {
    const uint64_t n = static_cast<uint64_t>(dimension(s->width, "width")) *
                       dimension(s->height, "height") * dimension(s->channels, "channels");
    if (s->left.size() != n || s->right.size() != n) {
      throw std::invalid_argument(
          "encode_record: a stereo image's size is not width x height x channels (" +
          std::to_string(n) + " bytes; left " + std::to_string(s->left.size()) + ", right " +
          std::to_string(s->right.size()) + ")");
    }
    if (n > (std::numeric_limits<uint32_t>::max() - kStereoFixed) / 2) {
      throw std::invalid_argument("encode_record: stereo pair too large for a record");
    }
    return kStereoFixed + 2 * static_cast<size_t>(n);
  }
  const auto& c = std::get<CompressedImage>(r);
  dimension(c.width, "width");
  dimension(c.height, "height");
  if (c.format.size() > std::numeric_limits<uint16_t>::max()) {
    throw std::invalid_argument("encode_record: image format name longer than 65535 bytes");
  }
  const uint64_t n = kImageFixed + 2 + c.format.size() + 4 + uint64_t{c.data.size()};
  if (n > std::numeric_limits<uint32_t>::max()) {
    throw std::invalid_argument("encode_record: image too large for a record");
  }
  return static_cast<size_t>(n);
}

void write_payload(const Record& r, Writer& w) {
  if (const auto* s = std::get_if<LaserScan>(&r)) {
    w.f64(s->t);
    w.u64(s->seq);
    w.f32(s->max_range_m);
    w.f64(s->mount_x_m);
    w.f64(s->mount_y_m);
    w.f64(s->mount_z_m);
    w.u32(static_cast<uint32_t>(s->returns.size()));
    for (const LaserReturn& x : s->returns) {
      w.f32(x.range_m);
      w.f32(x.azimuth);
      w.f32(x.elevation);
    }
    return;
  }
  if (const auto* s = std::get_if<StereoFrame>(&r)) {
    w.f64(s->t);
    w.u64(s->seq);
    w.u32(static_cast<uint32_t>(s->width));
    w.u32(static_cast<uint32_t>(s->height));
    w.u32(static_cast<uint32_t>(s->channels));
    w.f64(s->intrinsics.fx);
    w.f64(s->intrinsics.fy);
    w.f64(s->intrinsics.cx);
    w.f64(s->intrinsics.cy);
    w.f64(s->baseline_m);
    w.f64(s->mount_x_m);
    w.f64(s->mount_y_m);
    w.f64(s->mount_z_m);
    w.bytes(s->left.data(), s->left.size());
    w.bytes(s->right.data(), s->right.size());
    return;
  }
  const auto& c = std::get<CompressedImage>(r);
  w.f64(c.t);
  w.u64(c.seq);
  w.u32(static_cast<uint32_t>(c.width));
  w.u32(static_cast<uint32_t>(c.height));
  w.u16(static_cast<uint16_t>(c.format.size()));
  w.bytes(reinterpret_cast<const uint8_t*>(c.format.data()), c.format.size());
  w.u32(static_cast<uint32_t>(c.data.size()));
  w.bytes(c.data.data(), c.data.size());
}

// A width, height or channel count back to int; false beyond INT_MAX.
bool to_int(uint32_t v, int* out) {
  if (v > static_cast<uint32_t>(std::numeric_limits<int>::max())) return false;
  *out = static_cast<int>(v);
  return true;
}

// The payload back to a message; false (with *why) when its sizes disagree.
bool parse(RecordType type, const uint8_t* p, size_t n, Record* out, std::string* why) {
  Reader rd(p, n);
  auto fail = [why](const std::string& w) {
    *why = w;
    return false;
  };
  switch (type) {
    case RecordType::kLaserScan: {
      LaserScan s;
      s.t = rd.f64();
      s.seq = rd.u64();
      s.max_range_m = rd.f32();
      s.mount_x_m = rd.f64();
      s.mount_y_m = rd.f64();
      s.mount_z_m = rd.f64();
      const uint32_t count = rd.u32();
      if (!rd.ok() || rd.remaining() != 12 * uint64_t{count}) {
        return fail("laser scan: " + std::to_string(count) + " returns in a payload of " +
                    std::to_string(n) + " bytes");
      }
      s.returns.resize(count);
      for (LaserReturn& x : s.returns) {
        x.range_m = rd.f32();
        x.azimuth = rd.f32();
        x.elevation = rd.f32();
      }
      *out = std::move(s);
      return true;
    }
    case RecordType::kStereoFrame: {
      StereoFrame s;
      s.t = rd.f64();
      s.seq = rd.u64();
      const uint32_t w = rd.u32(), h = rd.u32(), c = rd.u32();
      s.intrinsics.fx = rd.f64();
      s.intrinsics.fy = rd.f64();
      s.intrinsics.cx = rd.f64();
      s.intrinsics.cy = rd.f64();
      s.baseline_m = rd.f64();
      s.mount_x_m = rd.f64();
      s.mount_y_m = rd.f64();
      s.mount_z_m = rd.f64();
      // Each image has half of what is left; w x h x c must be that, computed without overflow.
      const size_t image = rd.remaining() / 2;
      bool sizes = rd.ok() && rd.remaining() % 2 == 0;
      if (sizes && (w == 0 || h == 0 || c == 0)) {
        sizes = image == 0;
      } else if (sizes) {
        sizes = h <= image / w && c <= image / (size_t{w} * h) && size_t{w} * h * c == image;
      }
      if (!sizes || !to_int(w, &s.width) || !to_int(h, &s.height) || !to_int(c, &s.channels)) {
        return fail("stereo pair: " + std::to_string(w) + " x " + std::to_string(h) + " x " +
                    std::to_string(c) + " in a payload of " + std::to_string(n) + " bytes");
      }
      const uint8_t* left = rd.take(image);
      const uint8_t* right = rd.take(image);
      s.left.assign(left, left + image);
      s.right.assign(right, right + image);
      *out = std::move(s);
      return true;
    }
    case RecordType::kCompressedImage: {
      CompressedImage c;
      c.t = rd.f64();
      c.seq = rd.u64();
      const uint32_t w = rd.u32(), h = rd.u32();
      const uint16_t flen = rd.u16();
      const uint8_t* f = rd.take(flen);
      const uint32_t dlen = rd.u32();
      const uint8_t* d = rd.take(dlen);
      if (!rd.ok() || rd.remaining() != 0 || !to_int(w, &c.width) || !to_int(h, &c.height)) {
        return fail("compressed image: format and data lengths disagree with a payload of " +
                    std::to_string(n) + " bytes");
      }
      c.format.assign(reinterpret_cast<const char*>(f), flen);
      c.data.assign(d, d + dlen);
      *out = std::move(c);
      return true;
    }
  }
  return fail("unknown type");
}

uint32_t get32(const uint8_t* p) {
  return static_cast<uint32_t>(p[0]) | (static_cast<uint32_t>(p[1]) << 8) |
         (static_cast<uint32_t>(p[2]) << 16) | (static_cast<uint32_t>(p[3]) << 24);
}

}  // namespace

uint32_t crc32(const uint8_t* data, size_t n) {
  uint32_t c = 0xFFFFFFFFu;
  size_t i = 0;
  for (; i + 8 <= n; i += 8) {
    const uint32_t lo =
        c ^
        (static_cast<uint32_t>(data[i]) | (static_cast<uint32_t>(data[i + 1]) << 8) |
         (static_cast<uint32_t>(data[i + 2]) << 16) | (static_cast<uint32_t>(data[i + 3]) << 24));
    c = kCrc[7][lo & 0xFFu] ^ kCrc[6][(lo >> 8) & 0xFFu] ^ kCrc[5][(lo >> 16) & 0xFFu] ^
        kCrc[4][lo >> 24] ^ kCrc[3][data[i + 4]] ^ kCrc[2][data[i + 5]] ^ kCrc[1][data[i + 6]] ^
        kCrc[0][data[i + 7]];
  }
  for (; i < n; ++i) c = kCrc[0][(c ^ data[i]) & 0xFFu] ^ (c >> 8);
  return c ^ 0xFFFFFFFFu;
}

void encode_record(const Record& r, std::vector<uint8_t>* out) {
  const size_t n = payload_size(r);  // throws before anything is appended
  out->reserve(out->size() + kHeaderSize + n + kTrailerSize);
  Writer w(out);
  w.bytes(kMagic, sizeof kMagic);
  w.u8(static_cast<uint8_t>(type_of(r)));
  w.u8(0);
  w.u8(0);
  w.u8(0);
  w.u32(static_cast<uint32_t>(n));
  const size_t start = out->size();
  write_payload(r, w);
  w.u32(crc32(out->data() + start, n));
}

StreamDeframer::StreamDeframer(size_t max_payload) : max_payload_(max_payload) {}

void StreamDeframer::push(std::string_view bytes, std::vector<Record>* out) {
  const auto* in = reinterpret_cast<const uint8_t*>(bytes.data());
  size_t at = 0;
  const size_t n = bytes.size();
  // Drops buffered bytes until the buffer starts with (a beginning of) the magic.
  auto resync = [this]() {
    size_t i = 0;
    for (; i < buf_.size(); ++i) {
      const size_t k = std::min(sizeof kMagic, buf_.size() - i);
      if (std::memcmp(buf_.data() + i, kMagic, k) == 0) break;
    }
    counts_.skipped_bytes += i;
    buf_.erase(buf_.begin(), buf_.begin() + static_cast<std::ptrdiff_t>(i));
  };
  auto reject = [this](size_t* counter, std::string why) {
    ++*counter;
    counts_.last_reject = std::move(why);
  };
  while (at < n) {
    if (skip_ > 0) {  // a too-long record: its bytes go as they come
      const size_t k = std::min(skip_, n - at);
      skip_ -= k;
      at += k;
      continue;
    }
    if (buf_.empty()) {  // looking for a magic in the input itself
      size_t i = at;
      for (; i < n; ++i) {
        const size_t k = std::min(sizeof kMagic, n - i);
        if (in[i] == kMagic[0] && std::memcmp(in + i, kMagic, k) == 0) break;
      }
      counts_.skipped_bytes += i - at;
      at = i;
      if (at == n) break;
    }
    if (buf_.size() < kHeaderSize) {
      const size_t k = std::min(kHeaderSize - buf_.size(), n - at);
      buf_.insert(buf_.end(), in + at, in + at + k);
      at += k;
      resync();  // a magic cut by the chunk may turn out not to be one
      if (buf_.size() < kHeaderSize) continue;
      const uint8_t type = buf_[4];
      if (type < 1 || type > 3 || buf_[5] || buf_[6] || buf_[7]) {
        reject(&counts_.bad_header,
               "record type " + std::to_string(type) +
                   (buf_[5] || buf_[6] || buf_[7] ? " with non-zero padding" : " unknown"));
        buf_.erase(buf_.begin(), buf_.begin() + sizeof kMagic);
        resync();
        continue;
      }
      const uint32_t length = get32(buf_.data() + 8);
      if (length > max_payload_) {
        reject(&counts_.too_long, "record of " + std::to_string(length) +
                                      " payload bytes, above the limit of " +
                                      std::to_string(max_payload_));
        buf_.clear();
        skip_ = size_t{length} + kTrailerSize;
        continue;
      }
    }
    const size_t total = kHeaderSize + get32(buf_.data() + 8) + kTrailerSize;
    const size_t k = std::min(total - buf_.size(), n - at);
    buf_.insert(buf_.end(), in + at, in + at + k);
    at += k;
    if (buf_.size() < total) break;
    const size_t length = total - kHeaderSize - kTrailerSize;
    const uint8_t* payload = buf_.data() + kHeaderSize;
    if (crc32(payload, length) != get32(payload + length)) {
      reject(&counts_.bad_crc, "CRC-32 of a " + std::to_string(length) + "-byte payload");
    } else {
      Record r;
      std::string why;
      if (parse(static_cast<RecordType>(buf_[4]), payload, length, &r, &why)) {
        ++counts_.records;
        out->push_back(std::move(r));
      } else {
        reject(&counts_.malformed, why);
      }
    }
    buf_.clear();
  }
}

}  // namespace vcm::drivers::stream
