// The payload frames: round trips at their resolution, every corruption and bad field refused
// with a reason, encode's refusals.
#include "vcm/drivers/payload_frames.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace vcm::drivers::payload_frames {
namespace {

using dbw::CanFrame;
using dbw::DecodeStatus;

CanFrame resealed(CanFrame f) {
  f.data[7] = dbw::checksum(f.id, f.data);
  return f;
}

TEST(PayloadFrames, RoundTripsAtTheirResolution) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> ang(-3.2767, 3.2767), rate(1e-4, 3.1416),
      amps(0.0, 655.35);
  for (int k = 0; k < 1000; ++k) {
    const auto c = static_cast<uint8_t>(k % 16);
    const PanTiltCommand a{ang(rng), ang(rng), rate(rng), c};
    const PayloadDecoded da = decode_payload(encode(a));
    ASSERT_EQ(da.status, DecodeStatus::kOk) << da.reason;
    const auto& ba = std::get<PanTiltCommand>(da.message);
    EXPECT_NEAR(ba.pan_rad, a.pan_rad, 0.5e-4 + 1e-12);
    EXPECT_NEAR(ba.tilt_rad, a.tilt_rad, 0.5e-4 + 1e-12);
    EXPECT_NEAR(ba.rate_rad_s, a.rate_rad_s, 0.5e-4 + 1e-12);
    EXPECT_EQ(ba.counter, c);
    PanTiltReport r{ang(rng), ang(rng), k % 2 == 0, k % 3 == 0, k % 5 == 0, c};
    r.acked = k % 7 != 0;
    r.ack = static_cast<uint8_t>((k * 3) % 16);
    const auto br = std::get<PanTiltReport>(decode_payload(encode(r)).message);
    EXPECT_NEAR(br.pan_rad, r.pan_rad, 0.5e-4 + 1e-12);
    EXPECT_EQ(br.acked, r.acked);
    EXPECT_EQ(br.ack, r.ack);
    EXPECT_EQ(br.fitted, r.fitted);
    EXPECT_EQ(br.moving, r.moving);
    EXPECT_EQ(br.refused, r.refused);
    LoadReport l;
    l.channels = static_cast<uint8_t>(1 + k % 8);
    l.channel = static_cast<uint8_t>(k % l.channels);
    l.on = k % 2;
    l.fault = k % 3 == 0;
    l.current_a = amps(rng);
    l.fault_current_a = amps(rng);
    l.acked = k % 4 != 0;
    l.ack = static_cast<uint8_t>((k * 5) % 16);
    l.counter = c;
    const PayloadDecoded dl = decode_payload(encode(l));
    ASSERT_EQ(dl.status, DecodeStatus::kOk) << dl.reason;
    const auto& bl = std::get<LoadReport>(dl.message);
    EXPECT_EQ(bl.channel, l.channel);
    EXPECT_EQ(bl.channels, l.channels);
    EXPECT_EQ(bl.on, l.on);
    EXPECT_EQ(bl.fault, l.fault);
    EXPECT_EQ(bl.acked, l.acked);
    EXPECT_EQ(bl.ack, l.ack);
    EXPECT_NEAR(bl.current_a, l.current_a, 0.005 + 1e-9);
    EXPECT_NEAR(bl.fault_current_a, l.fault_current_a, 0.005 + 1e-9);
    const LoadCommand m{static_cast<uint8_t>(k % 8), static_cast<LoadAction>(k % 3), c};
    const auto bm = std::get<LoadCommand>(decode_payload(encode(m)).message);
    EXPECT_EQ(bm.channel, m.channel);
    EXPECT_EQ(bm.action, m.action);
  }
  LoadName n;
  n.channel = 7;
  n.part = 4;
  n.chars = {'m', 'a', '_', '\0'};
  n.limit_a = 12.5;
  n.counter = 9;
  const auto bn = std::get<LoadName>(decode_payload(encode(n)).message);
  EXPECT_EQ(bn.channel, 7);
  EXPECT_EQ(bn.part, 4);
  EXPECT_EQ(bn.chars, n.chars);
  EXPECT_DOUBLE_EQ(bn.limit_a, 12.5);
  // Currents beyond the sense's range are sent saturated.
  LoadReport big;
  big.current_a = 1000.0;
  EXPECT_DOUBLE_EQ(std::get<LoadReport>(decode_payload(encode(big)).message).current_a, 655.35);
}

TEST(PayloadFrames, EveryBitFlipAndAnotherIdentifierAreRefused) {
  LoadName n;
  n.chars = {'l', 'i', 'g', 'h'};
  n.limit_a = 5.0;
  LoadReport l;
  l.channels = 2;
  l.current_a = 2.0;
  for (const CanFrame& good : {encode(PanTiltCommand{0.5, -0.2, 0.5, 3}),
                               encode(PanTiltReport{0.1, 0.2, true, false, false, 4}),
                               encode(LoadCommand{1, LoadAction::kOn, 5}), encode(l), encode(n)}) {
    ASSERT_EQ(decode_payload(good).status, DecodeStatus::kOk);
    for (int bit = 0; bit < 64; ++bit) {
      CanFrame f = good;
      f.data[static_cast<size_t>(bit / 8)] ^= static_cast<uint8_t>(1u << (bit % 8));
      EXPECT_NE(decode_payload(f).status, DecodeStatus::kOk) << "id " << good.id << " bit " << bit;
    }
    CanFrame other = good;
    other.id ^= 1u;  // another payload identifier: the CRC covers the id
    EXPECT_NE(decode_payload(other).status, DecodeStatus::kOk);
    CanFrame shortf = good;
    shortf.dlc = 7;
    const PayloadDecoded d = decode_payload(shortf);
    EXPECT_EQ(d.status, DecodeStatus::kBadLength);
    EXPECT_EQ(d.reason, "length 7 where 8 data bytes are expected");
  }
}

TEST(PayloadFrames, ForeignIdsAndBadFieldsAreRefusedWithAReason) {
  auto reason = [](const CanFrame& f) {
    const PayloadDecoded d = decode_payload(f);
    EXPECT_NE(d.status, DecodeStatus::kOk);
    return d.reason;
  };
  CanFrame f = encode(LoadCommand{1, LoadAction::kOn, 5});
  f.id = 0x062;
  EXPECT_EQ(decode_payload(resealed(f)).status, DecodeStatus::kForeignId);
  EXPECT_EQ(reason(resealed(f)), "id 0x062 is not a payload frame");
  f.id = 0x085;  // kept for payloads, not defined
  EXPECT_EQ(decode_payload(resealed(f)).status, DecodeStatus::kForeignId);
  EXPECT_TRUE(is_payload_id(0x085));
  EXPECT_TRUE(is_payload_id(0x080));
  EXPECT_TRUE(is_payload_id(0x08F));
  EXPECT_FALSE(is_payload_id(0x07F));
  EXPECT_FALSE(is_payload_id(0x090));
  CanFrame c = encode(LoadCommand{1, LoadAction::kOn, 5});
  c.data[1] = 3;
  EXPECT_EQ(reason(resealed(c)), "load command: action 3 (0 off, 1 on, 2 reset)");
  c = encode(LoadCommand{1, LoadAction::kOn, 5});
  c.data[0] = 8;
  EXPECT_EQ(reason(resealed(c)), "load command: channel 8 outside [0, 7]");
  c = encode(LoadCommand{1, LoadAction::kOn, 5});
  c.data[4] = 1;
  EXPECT_EQ(reason(resealed(c)), "load command: bytes 2-5 are not zero");
  c.data[4] = 0;
  c.data[6] = 0x15;
  EXPECT_EQ(reason(resealed(c)), "unused bits 4-7 of byte 6 are not zero");
  CanFrame p = encode(PanTiltCommand{0.0, 0.0, 0.5, 1});
  p.data[4] = p.data[5] = 0;
  EXPECT_EQ(reason(resealed(p)), "pan-tilt command: rate 0 outside [1, 31416]");
  p = encode(PanTiltCommand{0.0, 0.0, 0.5, 1});
  p.data[0] = 0x00;
  p.data[1] = 0x80;  // -32768
  EXPECT_EQ(reason(resealed(p)), "pan-tilt command: angle -32768");
  CanFrame r = encode(PanTiltReport{0.0, 0.0, true, false, false, 1});
  r.data[4] |= 0x08;
  EXPECT_EQ(reason(resealed(r)), "pan-tilt report: unused bits set");
  r = encode(PanTiltReport{0.0, 0.0, true, false, false, 1});
  r.data[5] = 0x20;  // above the acknowledgement's bits
  EXPECT_EQ(reason(resealed(r)), "pan-tilt report: unused bits set");
  LoadReport lr;
  lr.channels = 2;
  lr.channel = 1;
  CanFrame l = encode(lr);
  l.data[0] = 0x22;  // channel 2 of 2
  EXPECT_EQ(reason(resealed(l)), "load report: channel 2 of 2 (1..8 channels)");
  l.data[0] = 0x21;
  l.data[1] = 0x08;
  EXPECT_EQ(reason(resealed(l)), "load report: unused bits of byte 1 set");
  LoadName n;
  n.chars = {'a', 'b', 'c', 'd'};
  CanFrame nm = encode(n);
  nm.data[2] = 'B';
  EXPECT_EQ(reason(resealed(nm)), "load name: character 66 not in [a-z0-9_]");
  nm = encode(n);
  nm.data[0] = 0x50;  // part 5
  EXPECT_EQ(reason(resealed(nm)), "load name: channel 0 part 5 (channels 0..7, parts 0..4)");
}

TEST(PayloadFrames, RandomFramesNeverThrowAndPassOnlyWithTheirCrc) {
  std::mt19937_64 rng(11);
  long ok = 0;
  for (int k = 0; k < 200000; ++k) {
    CanFrame f;
    f.id = 0x080 + static_cast<uint32_t>(rng() % 16);
    f.dlc = static_cast<uint8_t>(rng() % 10 == 0 ? rng() % 9 : 8);
    for (auto& b : f.data) b = static_cast<uint8_t>(rng());
    if (k % 2 == 0) f.data[7] = dbw::checksum(f.id, f.data);  // half with a good CRC
    PayloadDecoded d;
    ASSERT_NO_THROW(d = decode_payload(f));
    if (d.status == DecodeStatus::kOk) {
      ++ok;
      EXPECT_EQ(f.dlc, 8);
      EXPECT_EQ(f.data[7], dbw::checksum(f.id, f.data));
      EXPECT_LE(f.id, 0x084u);
      // What decodes encodes back to the same bytes (nothing of it is lost or invented).
      EXPECT_EQ(encode(d.message).data, f.data) << "id " << f.id;
    } else {
      EXPECT_FALSE(d.reason.empty());
    }
  }
  EXPECT_GT(ok, 100);  // some random frames are valid ones
}

TEST(PayloadFrames, EncodeRefusesValuesOutOfTheirFields) {
  EXPECT_THROW(encode(PanTiltCommand{NAN, 0.0, 0.5, 0}), std::invalid_argument);
  EXPECT_THROW(encode(PanTiltCommand{3.3, 0.0, 0.5, 0}), std::invalid_argument);
  EXPECT_THROW(encode(PanTiltCommand{0.0, 0.0, 0.0, 0}), std::invalid_argument);
  EXPECT_THROW(encode(PanTiltCommand{0.0, 0.0, 3.2, 0}), std::invalid_argument);
  EXPECT_THROW(encode(PanTiltCommand{0.0, 0.0, 0.5, 16}), std::invalid_argument);
  EXPECT_THROW(encode(LoadCommand{8, LoadAction::kOn, 0}), std::invalid_argument);
  EXPECT_THROW(encode(LoadCommand{0, static_cast<LoadAction>(3), 0}), std::invalid_argument);
  LoadReport l;
  l.channels = 2;
  l.channel = 2;
  EXPECT_THROW(encode(l), std::invalid_argument);
  l.channel = 0;
  l.current_a = -1.0;
  EXPECT_THROW(encode(l), std::invalid_argument);
  l.current_a = 1.0;
  l.ack = 16;
  EXPECT_THROW(encode(l), std::invalid_argument);
  PanTiltReport r;
  r.ack = 16;
  EXPECT_THROW(encode(r), std::invalid_argument);
  LoadName n;
  n.limit_a = 128.0;
  EXPECT_THROW(encode(n), std::invalid_argument);
  n.limit_a = 1.0;
  n.part = 5;
  EXPECT_THROW(encode(n), std::invalid_argument);
}

}  // namespace
}  // namespace vcm::drivers::payload_frames
