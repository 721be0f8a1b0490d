// The sensor stream: records round trip bit-exactly through any chunking; corrupt, unknown,
// too-long and malformed records are dropped, counted, and the next one is decoded.
#include "vcm/drivers/sensor_stream.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <random>

namespace vcm::drivers::stream {
namespace {

uint32_t bits(float v) {
  uint32_t b = 0;
  std::memcpy(&b, &v, sizeof b);
  return b;
}
uint64_t bits(double v) {
  uint64_t b = 0;
  std::memcpy(&b, &v, sizeof b);
  return b;
}

LaserScan make_scan(uint64_t seq, size_t n, uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> u(-3.2f, 3.2f);
  LaserScan s;
  s.t = 1234.5678901 + static_cast<double>(seq) * 0.1;
  s.seq = seq;
  s.max_range_m = 120.5f;
  s.mount_x_m = 0.35;
  s.mount_y_m = -0.01;
  s.mount_z_m = 2.41;
  s.returns.resize(n);
  for (LaserReturn& r : s.returns) r = {u(rng) * 30.0f, u(rng), u(rng) * 0.1f};
  if (n > 2) {
    s.returns[0].range_m = std::numeric_limits<float>::quiet_NaN();  // a dropout
    s.returns[1].range_m = -0.0f;
  }
  return s;
}

StereoFrame make_stereo(int w, int h, int c, uint32_t seed) {
  std::mt19937 rng(seed);
  StereoFrame s;
  s.t = 99.25;
  s.seq = 0xFFFFFFFFFFFFFFF0ull;
  s.width = w;
  s.height = h;
  s.channels = c;
  s.intrinsics = {812.3, 811.9, 319.6, 241.2};
  s.baseline_m = 0.3;
  s.mount_x_m = 1.2;
  s.mount_y_m = 0.15;
  s.mount_z_m = 2.0;
  const size_t n = static_cast<size_t>(w) * h * c;
  s.left.resize(n);
  s.right.resize(n);
  for (auto& b : s.left) b = static_cast<uint8_t>(rng());
  for (auto& b : s.right) b = static_cast<uint8_t>(rng());
  return s;
}

CompressedImage make_image(uint64_t seq) {
  CompressedImage c;
  c.t = -0.5;
  c.seq = seq;
  c.format = "jpeg";
  c.width = 1280;
  c.height = 720;
  c.data = {0xFF, 0xD8, 0xFF, 0xE0, 0x00, 0x10, 'V', 'C', 'M', 'S', 0xFF, 0xD9};
  return c;
}

void expect_same(const Record& a, const Record& b) {
  ASSERT_EQ(a.index(), b.index());
  if (const auto* x = std::get_if<LaserScan>(&a)) {
    const auto& y = std::get<LaserScan>(b);
    EXPECT_EQ(bits(x->t), bits(y.t));
    EXPECT_EQ(x->seq, y.seq);
    EXPECT_EQ(bits(x->max_range_m), bits(y.max_range_m));
    EXPECT_EQ(bits(x->mount_x_m), bits(y.mount_x_m));
    EXPECT_EQ(bits(x->mount_y_m), bits(y.mount_y_m));
    EXPECT_EQ(bits(x->mount_z_m), bits(y.mount_z_m));
    ASSERT_EQ(x->returns.size(), y.returns.size());
    for (size_t i = 0; i < x->returns.size(); ++i) {
      ASSERT_EQ(bits(x->returns[i].range_m), bits(y.returns[i].range_m)) << i;
      ASSERT_EQ(bits(x->returns[i].azimuth), bits(y.returns[i].azimuth)) << i;
      ASSERT_EQ(bits(x->returns[i].elevation), bits(y.returns[i].elevation)) << i;
    }
  } else if (const auto* s = std::get_if<StereoFrame>(&a)) {
    const auto& y = std::get<StereoFrame>(b);
    EXPECT_EQ(bits(s->t), bits(y.t));
    EXPECT_EQ(s->seq, y.seq);
    EXPECT_EQ(s->width, y.width);
    EXPECT_EQ(s->height, y.height);
    EXPECT_EQ(s->channels, y.channels);
    EXPECT_EQ(bits(s->intrinsics.fx), bits(y.intrinsics.fx));
    EXPECT_EQ(bits(s->intrinsics.fy), bits(y.intrinsics.fy));
    EXPECT_EQ(bits(s->intrinsics.cx), bits(y.intrinsics.cx));
    EXPECT_EQ(bits(s->intrinsics.cy), bits(y.intrinsics.cy));
    EXPECT_EQ(bits(s->baseline_m), bits(y.baseline_m));
    EXPECT_EQ(bits(s->mount_x_m), bits(y.mount_x_m));
    EXPECT_EQ(bits(s->mount_y_m), bits(y.mount_y_m));
    EXPECT_EQ(bits(s->mount_z_m), bits(y.mount_z_m));
    EXPECT_EQ(s->left, y.left);
    EXPECT_EQ(s->right, y.right);
  } else {
    const auto& x = std::get<CompressedImage>(a);
    const auto& y = std::get<CompressedImage>(b);
    EXPECT_EQ(bits(x.t), bits(y.t));
    EXPECT_EQ(x.seq, y.seq);
    EXPECT_EQ(x.format, y.format);
    EXPECT_EQ(x.width, y.width);
    EXPECT_EQ(x.height, y.height);
    EXPECT_EQ(x.data, y.data);
  }
}

std::vector<uint8_t> encoded(const Record& r) {
  std::vector<uint8_t> out;
  encode_record(r, &out);
  return out;
}

std::string_view view(const std::vector<uint8_t>& b, size_t at = 0, size_t n = std::string::npos) {
  return std::string_view(reinterpret_cast<const char*>(b.data()), b.size()).substr(at, n);
}

std::vector<Record> samples() {
  return {make_scan(7, 300, 1), make_stereo(32, 24, 3, 2), make_image(9), make_scan(8, 0, 3),
          make_stereo(16, 8, 1, 4)};
}

TEST(SensorStream, Crc32IsTheIeeeCheckValue) {
  const char* s = "123456789";
  EXPECT_EQ(crc32(reinterpret_cast<const uint8_t*>(s), 9), 0xCBF43926u);
  EXPECT_EQ(crc32(nullptr, 0), 0u);
  // Every length and alignment against a bitwise CRC (the 8-byte steps and the tail).
  std::mt19937 rng(29);
  std::vector<uint8_t> b(100);
  for (auto& x : b) x = static_cast<uint8_t>(rng());
  for (size_t at = 0; at < 8; ++at) {
    for (size_t n = 0; at + n <= b.size(); ++n) {
      uint32_t c = 0xFFFFFFFFu;
      for (size_t i = at; i < at + n; ++i) {
        c ^= b[i];
        for (int k = 0; k < 8; ++k) c = (c & 1u) ? (c >> 1) ^ 0xEDB88320u : c >> 1;
      }
      ASSERT_EQ(crc32(b.data() + at, n), c ^ 0xFFFFFFFFu) << at << " " << n;
    }
  }
}

TEST(SensorStream, TheRecordLayout) {
  const std::vector<uint8_t> b = encoded(make_scan(1, 2, 5));
  ASSERT_EQ(b.size(), kHeaderSize + 48 + 2 * 12 + kTrailerSize);
  EXPECT_EQ(std::string(b.begin(), b.begin() + 4), "VCMS");
  EXPECT_EQ(b[4], 1);
  EXPECT_EQ(b[5] | b[6] | b[7], 0);
  EXPECT_EQ(b[8] | b[9] << 8 | b[10] << 16 | b[11] << 24, 48 + 24);
  // The seq, little-endian after the time.
  EXPECT_EQ(b[kHeaderSize + 8], 1);
  const uint32_t crc = crc32(b.data() + kHeaderSize, 72);
  EXPECT_EQ(b[b.size() - 4], crc & 0xFF);
  EXPECT_EQ(b[b.size() - 1], crc >> 24);
  EXPECT_EQ(encoded(make_stereo(4, 2, 3, 1)).size(), kHeaderSize + 92 + 2 * 24 + kTrailerSize);
  EXPECT_EQ(encoded(make_image(1)).size(), kHeaderSize + 24 + 2 + 4 + 4 + 12 + kTrailerSize);
  // encode appends.
  std::vector<uint8_t> two = b;
  encode_record(make_scan(1, 2, 5), &two);
  EXPECT_EQ(two.size(), 2 * b.size());
}

TEST(SensorStream, EachTypeRoundTripsBitExactly) {
  for (const Record& r : samples()) {
    StreamDeframer d;
    std::vector<Record> out;
    d.push(view(encoded(r)), &out);
    ASSERT_EQ(out.size(), 1u);
    expect_same(r, out[0]);
    EXPECT_EQ(d.buffered(), 0u);
    EXPECT_EQ(d.counts().records, 1u);
  }
}

TEST(SensorStream, AnEmptyScanRoundTrips) {
  StreamDeframer d;
  std::vector<Record> out;
  d.push(view(encoded(make_scan(3, 0, 1))), &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_TRUE(std::get<LaserScan>(out[0]).returns.empty());
  EXPECT_EQ(std::get<LaserScan>(out[0]).seq, 3u);
}

TEST(SensorStream, ByteByByteAndRandomChunking) {
  std::vector<uint8_t> all;
  const std::vector<Record> in = samples();
  for (const Record& r : in) encode_record(r, &all);
  {
    StreamDeframer d;
    std::vector<Record> out;
    for (size_t i = 0; i < all.size(); ++i) d.push(view(all, i, 1), &out);
    ASSERT_EQ(out.size(), in.size());
    for (size_t i = 0; i < in.size(); ++i) expect_same(in[i], out[i]);
    EXPECT_EQ(d.counts().skipped_bytes, 0u);
  }
  std::mt19937 rng(21);
  for (int trial = 0; trial < 20; ++trial) {
    StreamDeframer d;
    std::vector<Record> out;
    for (size_t at = 0; at < all.size();) {
      const size_t k = std::min<size_t>(all.size() - at, rng() % 700);
      d.push(view(all, at, k), &out);  // empty chunks included
      at += k;
    }
    ASSERT_EQ(out.size(), in.size());
    for (size_t i = 0; i < in.size(); ++i) expect_same(in[i], out[i]);
    EXPECT_EQ(d.buffered(), 0u);
  }
}

TEST(SensorStream, GarbageBetweenRecordsIsSkippedAndCounted) {
  std::vector<uint8_t> all = {'x', 'V', 'C', 'M', 'V', 'V', 'C', 0};  // false starts
  encode_record(make_image(1), &all);
  const std::vector<uint8_t> junk = {'V', 'C', 'M', 'S', 9};  // a magic with a bad type
  all.insert(all.end(), junk.begin(), junk.end());
  for (int i = 0; i < 100; ++i) all.push_back(static_cast<uint8_t>(i * 37));
  encode_record(make_scan(2, 10, 1), &all);
  all.push_back('V');
  encode_record(make_image(3), &all);
  for (const size_t chunk : {size_t{1}, size_t{3}, size_t{1000}}) {
    StreamDeframer d;
    std::vector<Record> out;
    for (size_t at = 0; at < all.size(); at += chunk) d.push(view(all, at, chunk), &out);
    ASSERT_EQ(out.size(), 3u) << chunk;
    EXPECT_EQ(std::get<CompressedImage>(out[0]).seq, 1u);
    EXPECT_EQ(std::get<LaserScan>(out[1]).seq, 2u);
    EXPECT_EQ(std::get<CompressedImage>(out[2]).seq, 3u);
    EXPECT_EQ(d.counts().bad_header, 1u);
    // 8 before, the bad type's byte and 100 bytes of noise then the three padding bytes read
    // with it (the four bytes of its magic are not), and one 'V'.
    EXPECT_GE(d.counts().skipped_bytes, 8u + 101u + 1u);
    EXPECT_EQ(d.counts().bad_crc + d.counts().too_long + d.counts().malformed, 0u);
  }
}

TEST(SensorStream, AFlippedPayloadByteIsABadCrcAndTheNextRecordIsDecoded) {
  std::vector<uint8_t> all = encoded(make_scan(1, 50, 1));
  const size_t first = all.size();
  encode_record(make_scan(2, 50, 2), &all);
  all[kHeaderSize + 100] ^= 0x10;
  StreamDeframer d;
  std::vector<Record> out;
  d.push(view(all, 0, first - 1), &out);
  d.push(view(all, first - 1), &out);
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(std::get<LaserScan>(out[0]).seq, 2u);
  EXPECT_EQ(d.counts().bad_crc, 1u);
  EXPECT_NE(d.counts().last_reject.find("CRC"), std::string::npos);
  // A flipped CRC byte likewise.
  std::vector<uint8_t> b = encoded(make_image(4));
  b.back() ^= 1;
  d.push(view(b), &out);
  EXPECT_EQ(d.counts().bad_crc, 2u);
  EXPECT_EQ(out.size(), 1u);
}

TEST(SensorStream, ABadTypeOrPaddingIsABadHeader) {
  for (const size_t at : {size_t{4}, size_t{5}, size_t{7}}) {
    std::vector<uint8_t> all = encoded(make_image(1));
    all[at] = at == 4 ? 4 : 1;
    encode_record(make_image(2), &all);
    StreamDeframer d;
    std::vector<Record> out;
    d.push(view(all), &out);
    ASSERT_EQ(out.size(), 1u) << at;
    EXPECT_EQ(std::get<CompressedImage>(out[0]).seq, 2u);
    // The dropped record's payload is searched again: its data holds "VCMS" then 0xFF, a
    // second bad header.
    EXPECT_EQ(d.counts().bad_header, 2u);
    EXPECT_FALSE(d.counts().last_reject.empty());
  }
}

TEST(SensorStream, ATooLongRecordIsSkippedWithoutBeingBuffered) {
  const size_t limit = 4096;
  std::vector<uint8_t> all = encoded(make_scan(1, 1000, 1));  // 12 048-byte payload
  encode_record(make_scan(2, 10, 2), &all);
  StreamDeframer d(limit);
  std::vector<Record> out;
  size_t most = 0;
  for (size_t at = 0; at < all.size(); at += 100) {
    d.push(view(all, at, 100), &out);
    most = std::max(most, d.buffered());
  }
  ASSERT_EQ(out.size(), 1u);
  EXPECT_EQ(std::get<LaserScan>(out[0]).seq, 2u);
  EXPECT_EQ(d.counts().too_long, 1u);
  EXPECT_LE(most, kHeaderSize + limit + kTrailerSize);
  EXPECT_LE(most, kHeaderSize + 48 + 120 + kTrailerSize);  // only the short record's bytes
  EXPECT_NE(d.counts().last_reject.find("4096"), std::string::npos);
  // The largest record allowed goes through.
  StreamDeframer exact(48 + 12 * 1000);
  exact.push(view(all), &out);
  EXPECT_EQ(exact.counts().records, 2u);
}

// A record whose payload is re-sealed with a good CRC after its sizes were changed.
std::vector<uint8_t> resealed(std::vector<uint8_t> b, size_t at, uint8_t value) {
  b[kHeaderSize + at] = value;
  const size_t n = b.size() - kHeaderSize - kTrailerSize;
  const uint32_t c = crc32(b.data() + kHeaderSize, n);
  for (int i = 0; i < 4; ++i)
    b[kHeaderSize + n + static_cast<size_t>(i)] = static_cast<uint8_t>(c >> (8 * i));
  return b;
}

TEST(SensorStream, APayloadWhoseSizesDisagreeIsMalformed) {
  const std::vector<std::vector<uint8_t>> bad = {
      resealed(encoded(make_scan(1, 20, 1)), 44, 21),     // 21 returns announced, 20 sent
      resealed(encoded(make_stereo(8, 4, 1, 1)), 16, 9),  // width 9
      resealed(encoded(make_stereo(8, 4, 1, 1)), 24, 0),  // channels 0 with pixels
      resealed(encoded(make_image(1)), 24, 200),          // format length
      resealed(encoded(make_image(1)), 24 + 2 + 4, 13),   // data length
  };
  for (size_t i = 0; i < bad.size(); ++i) {
    std::vector<uint8_t> all = bad[i];
    encode_record(make_image(5), &all);
    StreamDeframer d;
    std::vector<Record> out;
    d.push(view(all), &out);
    ASSERT_EQ(out.size(), 1u) << i;
    EXPECT_EQ(std::get<CompressedImage>(out[0]).seq, 5u);
    EXPECT_EQ(d.counts().malformed, 1u) << i;
    EXPECT_EQ(d.counts().bad_crc, 0u) << i;
  }
  // A payload too short for its fixed fields.
  std::vector<uint8_t> tiny = {'V', 'C', 'M', 'S', 2, 0, 0, 0, 3, 0, 0, 0, 1, 2, 3};
  const uint32_t c = crc32(tiny.data() + kHeaderSize, 3);
  for (int i = 0; i < 4; ++i) tiny.push_back(static_cast<uint8_t>(c >> (8 * i)));
  StreamDeframer d;
  std::vector<Record> out;
  d.push(view(tiny), &out);
  EXPECT_TRUE(out.empty());
  EXPECT_EQ(d.counts().malformed, 1u);
}

TEST(SensorStream, RandomBytesNeverThrowAndStayBounded) {
  std::mt19937 rng(23);
  StreamDeframer d(1024);
  std::vector<Record> out;
  std::vector<uint8_t> noise(200000);
  for (auto& b : noise) b = static_cast<uint8_t>(rng() % 4 == 0 ? "VCMS"[rng() % 4] : rng());
  for (size_t at = 0; at < noise.size(); at += 333) {
    EXPECT_NO_THROW(d.push(view(noise, at, 333), &out));
    ASSERT_LE(d.buffered(), kHeaderSize + 1024 + kTrailerSize);
  }
}

TEST(SensorStream, EncodeThrowsOnInconsistentImageSizes) {
  StereoFrame s = make_stereo(8, 4, 3, 1);
  std::vector<uint8_t> out;
  s.right.pop_back();
  EXPECT_THROW(encode_record(s, &out), std::invalid_argument);
  s = make_stereo(8, 4, 3, 1);
  s.channels = 1;
  EXPECT_THROW(encode_record(s, &out), std::invalid_argument);
  s = make_stereo(8, 4, 1, 1);
  s.width = -8;
  s.height = -4;
  EXPECT_THROW(encode_record(s, &out), std::invalid_argument);
  CompressedImage c = make_image(1);
  c.width = -1;
  EXPECT_THROW(encode_record(c, &out), std::invalid_argument);
  c = make_image(1);
  c.format.assign(70000, 'x');
  EXPECT_THROW(encode_record(c, &out), std::invalid_argument);
  EXPECT_TRUE(out.empty());  // nothing appended by a refused message
}

}  // namespace
}  // namespace vcm::drivers::stream
