// The drive-by-wire codec: round trips, every corruption refused, counters, datagrams.
#include "vcm/drivers/dbw_codec.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <vector>

namespace vcm::drivers::dbw {
namespace {

// An independent, table-driven CRC-8/SAE-J1850 (poly 0x1D, init 0xFF, xorout 0xFF).
uint8_t reference_crc(const std::vector<uint8_t>& bytes) {
  static const std::array<uint8_t, 256> table = [] {
    std::array<uint8_t, 256> t{};
    for (int i = 0; i < 256; ++i) {
      uint8_t c = static_cast<uint8_t>(i);
      for (int k = 0; k < 8; ++k) c = static_cast<uint8_t>((c << 1) ^ ((c & 0x80) ? 0x1D : 0));
      t[static_cast<size_t>(i)] = c;
    }
    return t;
  }();
  uint8_t crc = 0xFF;
  for (uint8_t b : bytes) crc = table[crc ^ b];
  return static_cast<uint8_t>(crc ^ 0xFF);
}

TEST(DbwCodec, ChecksumIsCrc8SaeJ1850OverIdAndSevenBytes) {
  // The catalogue's check value of CRC-8/SAE-J1850.
  ASSERT_EQ(reference_crc({'1', '2', '3', '4', '5', '6', '7', '8', '9'}), 0x4B);
  std::mt19937 rng(11);
  for (int i = 0; i < 500; ++i) {
    const uint32_t id = rng() & 0x7FF;
    std::array<uint8_t, 8> d{};
    for (auto& x : d) x = static_cast<uint8_t>(rng());
    const std::vector<uint8_t> fed = {static_cast<uint8_t>(id >> 8),
                                      static_cast<uint8_t>(id),
                                      d[0],
                                      d[1],
                                      d[2],
                                      d[3],
                                      d[4],
                                      d[5],
                                      d[6]};
    ASSERT_EQ(checksum(id, d), reference_crc(fed));
    auto e = d;
    e[7] ^= 0x5A;
    EXPECT_EQ(checksum(id, e), checksum(id, d)) << "byte 7 (the checksum) is not covered";
  }
}

TEST(DbwCodec, CommandsRoundTripAtTheirResolution) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  for (int i = 0; i < 2000; ++i) {
    Command c;
    c.throttle = u(rng);
    c.brake_l = u(rng);
    c.brake_r = u(rng);
    c.gear = static_cast<Gear>(static_cast<int>(rng() % 3) - 1);
    c.counter = static_cast<uint8_t>(rng() % 16);
    const CanFrame f = encode(c);
    EXPECT_EQ(f.id, kCommandId);
    const Decoded d = decode(f);
    ASSERT_EQ(d.status, DecodeStatus::kOk) << d.reason;
    const Command& back = std::get<Command>(d.message);
    EXPECT_NEAR(back.throttle, c.throttle, 0.5e-4);
    EXPECT_NEAR(back.brake_l, c.brake_l, 0.5e-4);
    EXPECT_NEAR(back.brake_r, c.brake_r, 0.5e-4);
    EXPECT_EQ(back.gear, c.gear);
    EXPECT_EQ(back.counter, c.counter);
  }
  // The ends exactly.
  Command c{1.0, 0.0, 1.0, Gear::kReverse, 15};
  const Command back = std::get<Command>(decode(encode(c)).message);
  EXPECT_EQ(back.throttle, 1.0);
  EXPECT_EQ(back.brake_l, 0.0);
  EXPECT_EQ(back.brake_r, 1.0);
}

TEST(DbwCodec, ReportsEnableAndDisableRoundTrip) {
  Report r;
  r.enabled = true;
  r.override_active = true;
  r.fault = FaultCode::kCommandTimeout;
  r.throttle = 0.0;
  r.brake_l = 1.0;
  r.brake_r = 0.5;
  r.gear = Gear::kForward;
  r.counter = 9;
  const Decoded d = decode(encode(r));
  ASSERT_EQ(d.status, DecodeStatus::kOk) << d.reason;
  const Report& b = std::get<Report>(d.message);
  EXPECT_TRUE(b.enabled);
  EXPECT_TRUE(b.override_active);
  EXPECT_EQ(b.fault, FaultCode::kCommandTimeout);
  EXPECT_EQ(b.brake_r, 0.5);
  EXPECT_EQ(b.gear, Gear::kForward);
  EXPECT_EQ(b.counter, 9);
  EXPECT_EQ(std::get<Enable>(decode(encode(Enable{4})).message).counter, 4);
  EXPECT_EQ(std::get<Disable>(decode(encode(Disable{11})).message).counter, 11);
  EXPECT_TRUE(std::holds_alternative<Disable>(decode(encode(Disable{0})).message));
}

TEST(DbwCodec, EveryOneAndTwoBitCorruptionIsRefused) {
  // CRC-8 with polynomial 0x1D detects every error of up to 3 bits in a message this short.
  const CanFrame good = encode(Command{0.3, 0.1, 0.7, Gear::kForward, 5});
  int refused = 0, total = 0;
  for (int a = 0; a < 64; ++a) {
    for (int b = a; b < 64; ++b) {
      CanFrame f = good;
      f.data[static_cast<size_t>(a / 8)] ^= static_cast<uint8_t>(1u << (a % 8));
      if (b != a) f.data[static_cast<size_t>(b / 8)] ^= static_cast<uint8_t>(1u << (b % 8));
      ++total;
      refused += decode(f).status != DecodeStatus::kOk;
    }
  }
  EXPECT_EQ(refused, total);
}

TEST(DbwCodec, ForeignShortAndOutOfRangeFramesAreRefusedWithAReason) {
  CanFrame f = encode(Command{0.3, 0.1, 0.7, Gear::kForward, 5});
  CanFrame foreign = f;
  foreign.id = 0x100;
  Decoded d = decode(foreign);
  EXPECT_EQ(d.status, DecodeStatus::kForeignId);
  EXPECT_NE(d.reason.find("0x100"), std::string::npos);
  CanFrame shortf = f;
  shortf.dlc = 6;
  EXPECT_EQ(decode(shortf).status, DecodeStatus::kBadLength);
  // A throttle above 100 % with a valid CRC (a sender's bug): out of range.
  CanFrame big = f;
  big.data[0] = 0xff;
  big.data[1] = 0xff;
  big.data[7] = checksum(big.id, big.data);
  d = decode(big);
  EXPECT_EQ(d.status, DecodeStatus::kOutOfRange);
  // Gear code 3.
  CanFrame gear = f;
  gear.data[6] = static_cast<uint8_t>(0x30 | 5);
  gear.data[7] = checksum(gear.id, gear.data);
  EXPECT_EQ(decode(gear).status, DecodeStatus::kOutOfRange);
}

TEST(DbwCodec, EncodeRefusesValuesOutOfRange) {
  EXPECT_THROW(encode(Command{1.2, 0.0, 0.0, Gear::kForward, 0}), std::invalid_argument);
  EXPECT_THROW(encode(Command{0.0, -0.1, 0.0, Gear::kForward, 0}), std::invalid_argument);
  EXPECT_THROW(encode(Command{0.0, 0.0, std::nan(""), Gear::kForward, 0}), std::invalid_argument);
  EXPECT_THROW(encode(Enable{16}), std::invalid_argument);
}

TEST(DbwCodec, CountersMustAdvanceByOneToSeven) {
  EXPECT_TRUE(counter_advanced(3, 4));
  EXPECT_TRUE(counter_advanced(15, 0));   // wraps
  EXPECT_TRUE(counter_advanced(3, 10));   // six frames lost
  EXPECT_FALSE(counter_advanced(3, 3));   // a replay
  EXPECT_FALSE(counter_advanced(3, 2));   // stale
  EXPECT_FALSE(counter_advanced(3, 11));  // eight ahead: taken for stale
}

TEST(DbwCodec, DatagramsInCanFrameLayout) {
  const CanFrame f = encode(Command{0.25, 0.5, 0.75, Gear::kReverse, 7});
  const auto b = to_datagram(f);
  EXPECT_EQ(b[0], 0x62);  // can_id little-endian
  EXPECT_EQ(b[1], 0x00);
  EXPECT_EQ(b[4], 8);  // can_dlc
  CanFrame back;
  ASSERT_TRUE(from_datagram(b.data(), b.size(), &back));
  EXPECT_EQ(back.id, f.id);
  EXPECT_EQ(back.data, f.data);
  EXPECT_EQ(decode(back).status, DecodeStatus::kOk);
  // Truncated, long, extended-id and long-dlc datagrams are refused and change nothing.
  CanFrame untouched = back;
  EXPECT_FALSE(from_datagram(b.data(), 15, &back));
  EXPECT_FALSE(from_datagram(b.data(), 17, &back));
  auto ext = b;
  ext[3] = 0x80;  // CAN_EFF_FLAG
  EXPECT_FALSE(from_datagram(ext.data(), ext.size(), &back));
  auto dlc = b;
  dlc[4] = 9;
  EXPECT_FALSE(from_datagram(dlc.data(), dlc.size(), &back));
  EXPECT_EQ(back.data, untouched.data);
  EXPECT_FALSE(from_datagram(nullptr, 16, &back));
}

}  // namespace
}  // namespace vcm::drivers::dbw

#include <fstream>
#include <map>
#include <regex>

#include "vcm/drivers/device_frames.hpp"
#include "vcm/drivers/payload_frames.hpp"

namespace vcm::drivers::dbw {
namespace {

struct DbcSignal {
  int start = 0, length = 0;
  double scale = 1.0;
  bool is_signed = false;
};

// Reads the BO_/SG_ lines of config/dbw/vcm_dbw.dbc (little-endian signals only).
std::map<uint32_t, std::map<std::string, DbcSignal>> read_dbc(const std::string& path) {
  std::ifstream in(path);
  std::map<uint32_t, std::map<std::string, DbcSignal>> out;
  const std::regex bo(R"(^BO_ (\d+) \w+: 8 \w+)");
  const std::regex sg(R"(^ SG_ (\w+) : (\d+)\|(\d+)@1([+-]) \(([0-9.]+),0\))");
  std::string line;
  uint32_t id = 0;
  std::smatch m;
  while (std::getline(in, line)) {
    if (std::regex_search(line, m, bo)) {
      id = static_cast<uint32_t>(std::stoul(m[1]));
      out[id];
    } else if (std::regex_search(line, m, sg)) {
      out[id][m[1]] = {std::stoi(m[2]), std::stoi(m[3]), std::stod(m[5]), m[4] == "-"};
    }
  }
  return out;
}

uint64_t raw(const CanFrame& f, const DbcSignal& s) {
  uint64_t word = 0;
  for (int i = 7; i >= 0; --i) word = (word << 8) | f.data[static_cast<size_t>(i)];
  return (word >> s.start) & ((1ull << s.length) - 1);
}

// The signal's physical value: raw, sign-extended when signed, times the scale.
double value(const CanFrame& f, const DbcSignal& s) {
  const uint64_t r = raw(f, s);
  if (s.is_signed && (r >> (s.length - 1)) & 1u) {
    return (static_cast<double>(r) - static_cast<double>(1ull << s.length)) * s.scale;
  }
  return static_cast<double>(r) * s.scale;
}

TEST(DbwCodec, TheDbcFileDescribesTheCodecsLayout) {
  const auto dbc = read_dbc(std::string(VCM_SOURCE_DIR) + "/config/dbw/vcm_dbw.dbc");
  ASSERT_EQ(dbc.size(), 15u);
  const auto& cmd = dbc.at(kCommandId);
  const CanFrame c = encode(Command{0.25, 0.5, 0.9876, Gear::kReverse, 13});
  EXPECT_NEAR(raw(c, cmd.at("Throttle")) * cmd.at("Throttle").scale, 0.25, 1e-9);
  EXPECT_NEAR(raw(c, cmd.at("BrakeL")) * cmd.at("BrakeL").scale, 0.5, 1e-9);
  EXPECT_NEAR(raw(c, cmd.at("BrakeR")) * cmd.at("BrakeR").scale, 0.9876, 1e-9);
  EXPECT_EQ(raw(c, cmd.at("Counter")), 13u);
  EXPECT_EQ(raw(c, cmd.at("Gear")), 2u);
  EXPECT_EQ(raw(c, cmd.at("Crc")), c.data[7]);
  const auto& rep = dbc.at(kReportId);
  Report r;
  r.enabled = true;
  r.fault = FaultCode::kActuator;
  r.throttle = 0.5;
  r.brake_l = 0.25;
  r.brake_r = 1.0;
  r.gear = Gear::kForward;
  r.counter = 6;
  const CanFrame f = encode(r);
  EXPECT_EQ(raw(f, rep.at("Enabled")), 1u);
  EXPECT_EQ(raw(f, rep.at("Override")), 0u);
  EXPECT_EQ(raw(f, rep.at("Gear")), 1u);
  EXPECT_EQ(raw(f, rep.at("Fault")), 2u);
  EXPECT_NEAR(raw(f, rep.at("Throttle")) * rep.at("Throttle").scale, 0.5, 1e-9);
  EXPECT_NEAR(raw(f, rep.at("BrakeL")) * rep.at("BrakeL").scale, 0.25, 1e-9);
  EXPECT_NEAR(raw(f, rep.at("BrakeR")) * rep.at("BrakeR").scale, 1.0, 1e-9);
  EXPECT_EQ(raw(f, rep.at("Counter")), 6u);
  const CanFrame e = encode(Enable{3});
  EXPECT_EQ(raw(e, dbc.at(kEnableId).at("Magic")), 225u);
  EXPECT_EQ(raw(e, dbc.at(kEnableId).at("Counter")), 3u);
  EXPECT_EQ(raw(encode(Disable{1}), dbc.at(kDisableId).at("Magic")), 209u);
  for (const auto& [id, signals] : dbc) {
    if (id != frames::kEncodersId && id != frames::kImuId && id != frames::kImuAccelId &&
        id != frames::kImuRatesId && id != frames::kHealthPowertrainId &&
        id != frames::kHealthBrakesId && id != payload_frames::kPanTiltCommandId &&
        id != payload_frames::kPanTiltReportId) {
      for (const auto& [name, s] : signals) EXPECT_FALSE(s.is_signed) << name;
    }
  }
}

TEST(DbwCodec, TheDbcFileDescribesTheDeviceFrames) {
  const auto dbc = read_dbc(std::string(VCM_SOURCE_DIR) + "/config/dbw/vcm_dbw.dbc");
  const auto& enc = dbc.at(frames::kEncodersId);
  ASSERT_EQ(enc.size(), 4u);
  const CanFrame e = frames::encode(frames::encoder_counts(0xABCDEF, -2, 11));
  EXPECT_EQ(raw(e, enc.at("Left")), 0xABCDEFu);
  EXPECT_EQ(raw(e, enc.at("Right")), 0xFFFFFEu);
  EXPECT_FALSE(enc.at("Left").is_signed);
  EXPECT_EQ(raw(e, enc.at("Counter")), 11u);
  EXPECT_EQ(raw(e, enc.at("Crc")), e.data[7]);
  const auto& imu = dbc.at(frames::kImuId);
  ASSERT_EQ(imu.size(), 5u);
  const CanFrame i = frames::encode(frames::ImuSample{-0.1234, 0.5, -3.2767, 14});
  EXPECT_TRUE(imu.at("YawRate").is_signed);
  EXPECT_NEAR(value(i, imu.at("YawRate")), -0.1234, 1e-9);
  EXPECT_NEAR(value(i, imu.at("Roll")), 0.5, 1e-9);
  EXPECT_NEAR(value(i, imu.at("Pitch")), -3.2767, 1e-9);
  EXPECT_EQ(raw(i, imu.at("Counter")), 14u);
  EXPECT_EQ(raw(i, imu.at("Crc")), i.data[7]);
  // Every signal of both frames, for random values: the DBC's reading is the decoder's.
  std::mt19937 rng(19);
  std::uniform_real_distribution<double> u(-3.2767, 3.2767);
  for (int k = 0; k < 200; ++k) {
    const auto c = static_cast<uint8_t>(rng() % 16);
    const auto left = static_cast<uint32_t>(rng() & 0xFFFFFF);
    const auto right = static_cast<uint32_t>(rng() & 0xFFFFFF);
    const CanFrame ef = frames::encode(frames::EncoderCounts{left, right, c});
    const auto em = std::get<frames::EncoderCounts>(frames::decode_device(ef).message);
    EXPECT_EQ(raw(ef, enc.at("Left")), em.left);
    EXPECT_EQ(raw(ef, enc.at("Right")), em.right);
    EXPECT_EQ(raw(ef, enc.at("Counter")), em.counter);
    const CanFrame imf = frames::encode(frames::ImuSample{u(rng), u(rng), u(rng), c});
    const auto im = std::get<frames::ImuSample>(frames::decode_device(imf).message);
    EXPECT_NEAR(value(imf, imu.at("YawRate")), im.yaw_rate, 1e-12);
    EXPECT_NEAR(value(imf, imu.at("Roll")), im.roll, 1e-12);
    EXPECT_NEAR(value(imf, imu.at("Pitch")), im.pitch, 1e-12);
    EXPECT_EQ(raw(imf, imu.at("Counter")), im.counter);
    // Bits 52-55 are no signal's: zero.
    EXPECT_EQ(imf.data[6] >> 4, 0);
    EXPECT_EQ(ef.data[6] >> 4, 0);
  }
  // The 6-axis frames likewise.
  const auto& acc = dbc.at(frames::kImuAccelId);
  const auto& rates = dbc.at(frames::kImuRatesId);
  ASSERT_EQ(acc.size(), 5u);
  ASSERT_EQ(rates.size(), 4u);
  std::uniform_real_distribution<double> fa(-32.767, 32.767);
  for (int k = 0; k < 200; ++k) {
    const auto c = static_cast<uint8_t>(rng() % 16);
    const CanFrame af = frames::encode(frames::ImuAccel{fa(rng), fa(rng), fa(rng), c});
    const auto am = std::get<frames::ImuAccel>(frames::decode_device(af).message);
    EXPECT_TRUE(acc.at("AccelX").is_signed);
    EXPECT_NEAR(value(af, acc.at("AccelX")), am.x, 1e-9);
    EXPECT_NEAR(value(af, acc.at("AccelY")), am.y, 1e-9);
    EXPECT_NEAR(value(af, acc.at("AccelZ")), am.z, 1e-9);
    EXPECT_EQ(raw(af, acc.at("Counter")), am.counter);
    EXPECT_EQ(raw(af, acc.at("Crc")), af.data[7]);
    const CanFrame rf = frames::encode(frames::ImuRates{u(rng), u(rng), c});
    const auto rm = std::get<frames::ImuRates>(frames::decode_device(rf).message);
    EXPECT_NEAR(value(rf, rates.at("RollRate")), rm.roll_rate, 1e-12);
    EXPECT_NEAR(value(rf, rates.at("PitchRate")), rm.pitch_rate, 1e-12);
    EXPECT_EQ(raw(rf, rates.at("Counter")), rm.counter);
    EXPECT_EQ(raw(rf, rates.at("Crc")), rf.data[7]);
  }
}

TEST(DbwCodec, TheHealthFramesRoundTripAndTheDbcReadsThem) {
  const auto dbc = read_dbc(std::string(VCM_SOURCE_DIR) + "/config/dbw/vcm_dbw.dbc");
  const auto& pt = dbc.at(frames::kHealthPowertrainId);
  const auto& br = dbc.at(frames::kHealthBrakesId);
  ASSERT_EQ(pt.size(), 5u);
  ASSERT_EQ(br.size(), 5u);
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> temp(-40.0, 600.0);
  for (int k = 0; k < 200; ++k) {
    const auto c = static_cast<uint8_t>(rng() % 16);
    const CanFrame pf =
        frames::encode(frames::HealthPowertrain{temp(rng), temp(rng), temp(rng), c});
    const frames::DeviceDecoded pd = frames::decode_device(pf);
    ASSERT_EQ(pd.status, DecodeStatus::kOk) << pd.reason;
    const auto pm = std::get<frames::HealthPowertrain>(pd.message);
    EXPECT_NEAR(value(pf, pt.at("Coolant")), pm.coolant_c, 1e-9);
    EXPECT_NEAR(value(pf, pt.at("TransOil")), pm.trans_oil_c, 1e-9);
    EXPECT_NEAR(value(pf, pt.at("Electronics")), pm.electronics_c, 1e-9);
    EXPECT_EQ(raw(pf, pt.at("Counter")), pm.counter);
    EXPECT_EQ(raw(pf, pt.at("Crc")), pf.data[7]);
    const CanFrame bf = frames::encode(frames::HealthBrakes{temp(rng), temp(rng), temp(rng), c});
    const auto bm = std::get<frames::HealthBrakes>(frames::decode_device(bf).message);
    EXPECT_NEAR(value(bf, br.at("BrakeL")), bm.brake_l_c, 1e-9);
    EXPECT_NEAR(value(bf, br.at("BrakeR")), bm.brake_r_c, 1e-9);
    EXPECT_NEAR(value(bf, br.at("Ambient")), bm.ambient_c, 1e-9);
  }
  // 0.1 deg C resolution; NaN travels as "not available"; beyond the range, saturated.
  const auto m = std::get<frames::HealthPowertrain>(
      frames::decode_device(frames::encode(frames::HealthPowertrain{
                                101.26, std::numeric_limits<double>::quiet_NaN(), 1e9, 3}))
          .message);
  EXPECT_NEAR(m.coolant_c, 101.3, 1e-9);
  EXPECT_TRUE(std::isnan(m.trans_oil_c));
  EXPECT_NEAR(m.electronics_c, 3276.7, 1e-9);
  EXPECT_THROW(frames::encode(frames::HealthBrakes{1.0, 2.0, 3.0, 16}), std::invalid_argument);
  // A corrupted frame is refused.
  CanFrame bad = frames::encode(frames::HealthBrakes{1.0, 2.0, 3.0, 1});
  bad.data[0] ^= 0x01;
  EXPECT_EQ(frames::decode_device(bad).status, DecodeStatus::kBadChecksum);
}

TEST(DbwCodec, TheDbcFileDescribesThePayloadFrames) {
  namespace pf = payload_frames;
  const auto dbc = read_dbc(std::string(VCM_SOURCE_DIR) + "/config/dbw/vcm_dbw.dbc");
  const auto& ptc = dbc.at(pf::kPanTiltCommandId);
  const auto& ptr = dbc.at(pf::kPanTiltReportId);
  const auto& lc = dbc.at(pf::kLoadCommandId);
  const auto& lr = dbc.at(pf::kLoadReportId);
  const auto& ln = dbc.at(pf::kLoadNameId);
  ASSERT_EQ(ptc.size(), 5u);
  ASSERT_EQ(ptr.size(), 9u);
  ASSERT_EQ(lc.size(), 4u);
  ASSERT_EQ(lr.size(), 10u);
  ASSERT_EQ(ln.size(), 9u);
  // Every signal of every payload frame, for random values: the DBC's reading is the decoder's.
  std::mt19937 rng(23);
  std::uniform_real_distribution<double> ang(-3.2767, 3.2767), rate(1e-4, 3.1416),
      amps(0.0, 655.35), lim(0.0, 127.5);
  auto bit = [&] { return (rng() & 1u) != 0; };
  for (int k = 0; k < 300; ++k) {
    const auto c = static_cast<uint8_t>(rng() % 16);
    const CanFrame a = pf::encode(pf::PanTiltCommand{ang(rng), ang(rng), rate(rng), c});
    const auto am = std::get<pf::PanTiltCommand>(pf::decode_payload(a).message);
    EXPECT_NEAR(value(a, ptc.at("Pan")), am.pan_rad, 1e-12);
    EXPECT_NEAR(value(a, ptc.at("Tilt")), am.tilt_rad, 1e-12);
    EXPECT_NEAR(value(a, ptc.at("Rate")), am.rate_rad_s, 1e-12);
    EXPECT_EQ(raw(a, ptc.at("Counter")), am.counter);
    EXPECT_EQ(raw(a, ptc.at("Crc")), a.data[7]);
    pf::PanTiltReport r{ang(rng), ang(rng), bit(), bit(), bit(), c};
    r.acked = bit();
    r.ack = static_cast<uint8_t>(rng() % 16);
    const CanFrame b = pf::encode(r);
    const auto bm = std::get<pf::PanTiltReport>(pf::decode_payload(b).message);
    EXPECT_NEAR(value(b, ptr.at("Pan")), bm.pan_rad, 1e-12);
    EXPECT_NEAR(value(b, ptr.at("Tilt")), bm.tilt_rad, 1e-12);
    EXPECT_EQ(raw(b, ptr.at("Fitted")), bm.fitted ? 1u : 0u);
    EXPECT_EQ(raw(b, ptr.at("Moving")), bm.moving ? 1u : 0u);
    EXPECT_EQ(raw(b, ptr.at("Refused")), bm.refused ? 1u : 0u);
    EXPECT_EQ(raw(b, ptr.at("AckValid")), bm.acked ? 1u : 0u);
    EXPECT_EQ(raw(b, ptr.at("Ack")), bm.ack);
    EXPECT_EQ(raw(b, ptr.at("Counter")), bm.counter);
    const pf::LoadCommand lcm{static_cast<uint8_t>(rng() % 8),
                              static_cast<pf::LoadAction>(rng() % 3), c};
    const CanFrame d = pf::encode(lcm);
    const auto dm = std::get<pf::LoadCommand>(pf::decode_payload(d).message);
    EXPECT_EQ(raw(d, lc.at("Channel")), dm.channel);
    EXPECT_EQ(raw(d, lc.at("Action")), static_cast<uint64_t>(dm.action));
    EXPECT_EQ(raw(d, lc.at("Counter")), dm.counter);
    pf::LoadReport lrm;
    lrm.channels = static_cast<uint8_t>(1 + rng() % 8);
    lrm.channel = static_cast<uint8_t>(rng() % lrm.channels);
    lrm.on = bit();
    lrm.fault = bit();
    lrm.current_a = amps(rng);
    lrm.fault_current_a = amps(rng);
    lrm.acked = bit();
    lrm.ack = static_cast<uint8_t>(rng() % 16);
    lrm.counter = c;
    const CanFrame e = pf::encode(lrm);
    const auto em = std::get<pf::LoadReport>(pf::decode_payload(e).message);
    EXPECT_EQ(raw(e, lr.at("Channel")), em.channel);
    EXPECT_EQ(raw(e, lr.at("Channels")), em.channels);
    EXPECT_EQ(raw(e, lr.at("On")), em.on ? 1u : 0u);
    EXPECT_EQ(raw(e, lr.at("Fault")), em.fault ? 1u : 0u);
    EXPECT_EQ(raw(e, lr.at("AckValid")), em.acked ? 1u : 0u);
    EXPECT_EQ(raw(e, lr.at("Ack")), em.ack);
    EXPECT_NEAR(value(e, lr.at("Current")), em.current_a, 1e-9);
    EXPECT_NEAR(value(e, lr.at("FaultCurrent")), em.fault_current_a, 1e-9);
    EXPECT_EQ(raw(e, lr.at("Counter")), em.counter);
    pf::LoadName lnm;
    lnm.channel = static_cast<uint8_t>(rng() % 8);
    lnm.part = static_cast<uint8_t>(rng() % 5);
    for (char& ch : lnm.chars) ch = static_cast<char>("abz09_"[rng() % 6]);
    lnm.limit_a = lim(rng);
    lnm.counter = c;
    const CanFrame g = pf::encode(lnm);
    const auto gm = std::get<pf::LoadName>(pf::decode_payload(g).message);
    EXPECT_EQ(raw(g, ln.at("Channel")), gm.channel);
    EXPECT_EQ(raw(g, ln.at("Part")), gm.part);
    for (int i = 0; i < 4; ++i) {
      EXPECT_EQ(raw(g, ln.at("Char" + std::to_string(i))),
                static_cast<uint8_t>(gm.chars[static_cast<size_t>(i)]));
    }
    EXPECT_NEAR(value(g, ln.at("Limit")), gm.limit_a, 1e-12);
    EXPECT_EQ(raw(g, ln.at("Crc")), g.data[7]);
  }
}

}  // namespace
}  // namespace vcm::drivers::dbw
