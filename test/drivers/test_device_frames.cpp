// The device frames (encoders, IMU): round trips, saturation, corruption and foreign ids
// refused, the 24-bit count unwrapper.
#include "vcm/drivers/device_frames.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

namespace vcm::drivers::frames {
namespace {

using dbw::CanFrame;
using dbw::DecodeStatus;

TEST(DeviceFrames, EncoderCountsRoundTrip) {
  std::mt19937_64 rng(5);
  for (int i = 0; i < 2000; ++i) {
    const auto left = static_cast<int64_t>(rng() % (1ull << 40)) - (int64_t{1} << 39);
    const auto right = static_cast<int64_t>(rng() % (1ull << 40)) - (int64_t{1} << 39);
    const auto counter = static_cast<uint8_t>(rng() % 16);
    const EncoderCounts m = encoder_counts(left, right, counter);
    EXPECT_EQ(m.left, static_cast<uint32_t>(left & 0xFFFFFF));
    const CanFrame f = encode(m);
    EXPECT_EQ(f.id, kEncodersId);
    EXPECT_EQ(f.dlc, 8);
    const DeviceDecoded d = decode_device(f);
    ASSERT_EQ(d.status, DecodeStatus::kOk) << d.reason;
    EXPECT_TRUE(d.reason.empty());
    const EncoderCounts& b = std::get<EncoderCounts>(d.message);
    EXPECT_EQ(b.left, m.left);
    EXPECT_EQ(b.right, m.right);
    EXPECT_EQ(b.counter, counter);
  }
}

TEST(DeviceFrames, ImuSamplesRoundTripAtTheirResolution) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-3.2767, 3.2767);
  for (int i = 0; i < 2000; ++i) {
    ImuSample m;
    m.yaw_rate = u(rng);
    m.roll = u(rng);
    m.pitch = u(rng);
    m.counter = static_cast<uint8_t>(rng() % 16);
    const CanFrame f = encode(m);
    EXPECT_EQ(f.id, kImuId);
    const DeviceDecoded d = decode_device(f);
    ASSERT_EQ(d.status, DecodeStatus::kOk) << d.reason;
    const ImuSample& b = std::get<ImuSample>(d.message);
    EXPECT_NEAR(b.yaw_rate, m.yaw_rate, 0.5e-4 + 1e-12);
    EXPECT_NEAR(b.roll, m.roll, 0.5e-4 + 1e-12);
    EXPECT_NEAR(b.pitch, m.pitch, 0.5e-4 + 1e-12);
    EXPECT_EQ(b.counter, m.counter);
  }
  // Exact on the grid, signs included.
  const ImuSample back =
      std::get<ImuSample>(decode_device(encode(ImuSample{-0.0123, 0.5, -1.25, 2})).message);
  EXPECT_DOUBLE_EQ(back.yaw_rate, -0.0123);
  EXPECT_DOUBLE_EQ(back.roll, 0.5);
  EXPECT_DOUBLE_EQ(back.pitch, -1.25);
}

TEST(DeviceFrames, ImuValuesBeyondTheRangeAreSentSaturated) {
  const CanFrame f = encode(ImuSample{10.0, -4.0, 3.27675, 0});
  EXPECT_EQ(f.data[0], 0xFF);  // 32767 = 0x7FFF
  EXPECT_EQ(f.data[1], 0x7F);
  EXPECT_EQ(f.data[2], 0x01);  // -32767 = 0x8001
  EXPECT_EQ(f.data[3], 0x80);
  const ImuSample b = std::get<ImuSample>(decode_device(f).message);
  EXPECT_DOUBLE_EQ(b.yaw_rate, 3.2767);
  EXPECT_DOUBLE_EQ(b.roll, -3.2767);
  EXPECT_DOUBLE_EQ(b.pitch, 3.2767);
  const ImuSample inf =
      std::get<ImuSample>(decode_device(encode(ImuSample{1e300, -1e300, 0, 0})).message);
  EXPECT_DOUBLE_EQ(inf.yaw_rate, 3.2767);
  EXPECT_DOUBLE_EQ(inf.roll, -3.2767);
}

TEST(DeviceFrames, SixAxisFramesRoundTripAtTheirResolution) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> f(-30.0, 30.0), w(-3.0, 3.0);
  for (int i = 0; i < 1000; ++i) {
    const ImuAccel a{f(rng), f(rng), f(rng), static_cast<uint8_t>(i % 16)};
    const DeviceDecoded da = decode_device(encode(a));
    ASSERT_EQ(da.status, DecodeStatus::kOk) << da.reason;
    const ImuAccel& ba = std::get<ImuAccel>(da.message);
    EXPECT_NEAR(ba.x, a.x, 0.5e-3 + 1e-12);
    EXPECT_NEAR(ba.y, a.y, 0.5e-3 + 1e-12);
    EXPECT_NEAR(ba.z, a.z, 0.5e-3 + 1e-12);
    EXPECT_EQ(ba.counter, a.counter);
    const ImuRates r{w(rng), w(rng), static_cast<uint8_t>(i % 16)};
    const DeviceDecoded dr = decode_device(encode(r));
    ASSERT_EQ(dr.status, DecodeStatus::kOk) << dr.reason;
    const ImuRates& br = std::get<ImuRates>(dr.message);
    EXPECT_NEAR(br.roll_rate, r.roll_rate, 0.5e-4 + 1e-12);
    EXPECT_NEAR(br.pitch_rate, r.pitch_rate, 0.5e-4 + 1e-12);
    EXPECT_EQ(br.counter, r.counter);
  }
  // Saturated beyond the range, as the sensor's own; NaN refused by encode.
  const ImuAccel sat =
      std::get<ImuAccel>(decode_device(encode(ImuAccel{99.0, -99.0, 9.81, 0})).message);
  EXPECT_DOUBLE_EQ(sat.x, 32.767);
  EXPECT_DOUBLE_EQ(sat.y, -32.767);
  EXPECT_THROW(encode(ImuAccel{std::nan(""), 0, 0, 0}), std::invalid_argument);
  EXPECT_THROW(encode(ImuRates{0, 0, 16}), std::invalid_argument);
  // The rates frame's unused bytes must be zero.
  CanFrame bad = encode(ImuRates{0.1, 0.2, 3});
  bad.data[4] = 1;
  bad.data[7] = dbw::checksum(bad.id, bad.data);
  EXPECT_EQ(decode_device(bad).status, DecodeStatus::kOutOfRange);
  for (const CanFrame& good :
       {encode(ImuAccel{1.0, -2.0, 9.8, 4}), encode(ImuRates{0.1, -0.2, 4})}) {
    for (int bit = 0; bit < 64; ++bit) {
      CanFrame fl = good;
      fl.data[static_cast<size_t>(bit / 8)] ^= static_cast<uint8_t>(1u << (bit % 8));
      EXPECT_NE(decode_device(fl).status, DecodeStatus::kOk) << "bit " << bit;
    }
  }
}

TEST(DeviceFrames, EncodeRefusesNonFiniteValuesBadCountersAndWideCounts) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_THROW(encode(ImuSample{nan, 0, 0, 0}), std::invalid_argument);
  EXPECT_THROW(encode(ImuSample{0, inf, 0, 0}), std::invalid_argument);
  EXPECT_THROW(encode(ImuSample{0, 0, -inf, 0}), std::invalid_argument);
  EXPECT_THROW(encode(ImuSample{0, 0, 0, 16}), std::invalid_argument);
  EXPECT_THROW(encode(encoder_counts(1, 2, 16)), std::invalid_argument);
  EXPECT_THROW(encode(EncoderCounts{0x1000000, 0, 0}), std::invalid_argument);
  EXPECT_NO_THROW(encode(EncoderCounts{0xFFFFFF, 0xFFFFFF, 15}));
}

TEST(DeviceFrames, EverySingleBitFlipIsRefused) {
  for (const CanFrame& good :
       {encode(encoder_counts(123456, -987654, 9)), encode(ImuSample{0.1, -0.2, 0.3, 4})}) {
    for (int bit = 0; bit < 64; ++bit) {
      CanFrame f = good;
      f.data[static_cast<size_t>(bit / 8)] ^= static_cast<uint8_t>(1u << (bit % 8));
      EXPECT_NE(decode_device(f).status, DecodeStatus::kOk) << "bit " << bit;
    }
    // The identifier is covered by the CRC too: 0x070 and 0x071 differ in one bit.
    CanFrame other = good;
    other.id ^= 1u;
    EXPECT_EQ(decode_device(other).status, DecodeStatus::kBadChecksum);
  }
}

TEST(DeviceFrames, ForeignIdsShortFramesAndUnusedBitsAreRefusedWithAReason) {
  const CanFrame good = encode(encoder_counts(1, 2, 3));
  for (uint32_t id : {0x060u, 0x061u, 0x062u, 0x063u, 0x000u, 0x06Fu, 0x076u, 0x170u, 0x7FFu}) {
    CanFrame f = good;
    f.id = id;
    f.data[7] = dbw::checksum(id, f.data);
    const DeviceDecoded d = decode_device(f);
    EXPECT_EQ(d.status, DecodeStatus::kForeignId) << std::hex << id;
    EXPECT_FALSE(d.reason.empty());
    EXPECT_FALSE(is_device_id(id));
  }
  // A drive-by-wire frame as it is on the bus.
  const DeviceDecoded dbw_frame = decode_device(dbw::encode(dbw::Enable{1}));
  EXPECT_EQ(dbw_frame.status, DecodeStatus::kForeignId);
  EXPECT_NE(dbw_frame.reason.find("0x060"), std::string::npos);
  EXPECT_TRUE(is_device_id(kEncodersId));
  EXPECT_TRUE(is_device_id(kImuId));
  // And the other way: the dbw decoder refuses the device frames.
  EXPECT_EQ(dbw::decode(good).status, DecodeStatus::kForeignId);

  CanFrame shortf = good;
  shortf.dlc = 7;
  EXPECT_EQ(decode_device(shortf).status, DecodeStatus::kBadLength);
  // Byte 6's high nibble set with a valid CRC (a sender's bug).
  for (const CanFrame& g : {good, encode(ImuSample{0.1, 0.2, 0.3, 5})}) {
    CanFrame hi = g;
    hi.data[6] |= 0x40;
    hi.data[7] = dbw::checksum(hi.id, hi.data);
    const DeviceDecoded d = decode_device(hi);
    EXPECT_EQ(d.status, DecodeStatus::kOutOfRange);
    EXPECT_NE(d.reason.find("byte 6"), std::string::npos) << d.reason;
  }
  // -32768 is never sent.
  CanFrame low = encode(ImuSample{0, 0, 0, 5});
  low.data[3] = 0x80;
  low.data[7] = dbw::checksum(low.id, low.data);
  EXPECT_EQ(decode_device(low).status, DecodeStatus::kOutOfRange);
}

// A cumulative count through 24-bit frames and back.
int64_t through_frame(int64_t cumulative) {
  const CanFrame f = encode(encoder_counts(cumulative, 0, 0));
  return std::get<EncoderCounts>(decode_device(f).message).left;
}

TEST(DeviceFrames, UnwrapperFollowsCountsAcrossWrapsForwardAndBackward) {
  CountUnwrapper u;
  EXPECT_FALSE(u.started());
  int64_t truth = (int64_t{1} << 24) - 5000;  // just below the first wrap
  const int64_t first = u.update(static_cast<uint32_t>(through_frame(truth)));
  EXPECT_TRUE(u.started());
  EXPECT_EQ(first, truth);  // the first value is taken as it is
  std::mt19937 rng(13);
  // Forward across three wraps, then reverse driving back across all of them and below zero.
  for (int i = 0; i < 4000; ++i) {
    truth += static_cast<int64_t>(rng() % 20000);
    ASSERT_EQ(u.update(static_cast<uint32_t>(through_frame(truth))), truth) << i;
  }
  EXPECT_GT(truth, int64_t{3} << 24);
  for (int i = 0; i < 8000; ++i) {
    truth -= static_cast<int64_t>(rng() % 20000);
    ASSERT_EQ(u.update(static_cast<uint32_t>(through_frame(truth))), truth) << i;
  }
  EXPECT_LT(truth, -(int64_t{1} << 24));
  // The largest step a wrap can be told from, both ways.
  truth += (int64_t{1} << 23) - 1;
  EXPECT_EQ(u.update(static_cast<uint32_t>(through_frame(truth))), truth);
  truth -= int64_t{1} << 23;
  EXPECT_EQ(u.update(static_cast<uint32_t>(through_frame(truth))), truth);
}

TEST(DeviceFrames, UnwrapperFromALargeNegativeStartKeepsTheDifferences) {
  CountUnwrapper u;
  int64_t truth = -123456789012;
  const int64_t first = u.update(static_cast<uint32_t>(through_frame(truth)));
  EXPECT_EQ(first, truth & 0xFFFFFF);  // only the low 24 bits are known at the start
  const int64_t offset = truth - first;
  EXPECT_EQ(offset % (int64_t{1} << 24), 0);
  std::mt19937 rng(17);
  for (int i = 0; i < 5000; ++i) {
    truth += static_cast<int64_t>(rng() % 30001) - 15000;
    ASSERT_EQ(u.update(static_cast<uint32_t>(through_frame(truth))) + offset, truth) << i;
  }
  // Raw values above 24 bits: only their low 24 bits count.
  CountUnwrapper v;
  EXPECT_EQ(v.update(0xFF000010u), 0x10);
  EXPECT_EQ(v.update(0x00000020u), 0x20);
}

}  // namespace
}  // namespace vcm::drivers::frames
