#include "vcm/drivers/device_frames.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

namespace vcm::drivers::frames {
namespace {

constexpr uint32_t kMask24 = 0xFFFFFF;
constexpr double kImuScale = 1e4;      // 1e-4 per bit
constexpr long kImuFullScale = 32767;  // -32768 is never sent

void check_counter(uint8_t c) {
  if (c > 15) throw std::invalid_argument("frames::encode: counter must be in [0, 15]");
}

constexpr double kAccelScale = 1e3;  // 1e-3 m/s^2 per bit

int16_t imu_raw(double v, const char* field, double scale = kImuScale) {
  if (!std::isfinite(v)) {
    throw std::invalid_argument(std::string("frames::encode: ") + field + " must be finite");
  }
  const double scaled = v * scale;
  if (scaled >= static_cast<double>(kImuFullScale)) return kImuFullScale;
  if (scaled <= -static_cast<double>(kImuFullScale)) return -kImuFullScale;
  return static_cast<int16_t>(std::lround(scaled));
}

void put24(std::array<uint8_t, 8>& d, size_t at, uint32_t v) {
  d[at] = static_cast<uint8_t>(v & 0xff);
  d[at + 1] = static_cast<uint8_t>((v >> 8) & 0xff);
  d[at + 2] = static_cast<uint8_t>((v >> 16) & 0xff);
}

uint32_t get24(const std::array<uint8_t, 8>& d, size_t at) {
  return static_cast<uint32_t>(d[at]) | (static_cast<uint32_t>(d[at + 1]) << 8) |
         (static_cast<uint32_t>(d[at + 2]) << 16);
}

void put16(std::array<uint8_t, 8>& d, size_t at, int16_t v) {
  const auto u = static_cast<uint16_t>(v);
  d[at] = static_cast<uint8_t>(u & 0xff);
  d[at + 1] = static_cast<uint8_t>(u >> 8);
}

int16_t get16(const std::array<uint8_t, 8>& d, size_t at) {
  return static_cast<int16_t>(static_cast<uint16_t>(d[at] | (d[at + 1] << 8)));
}

constexpr double kTempScale = 10.0;  // 0.1 deg C per bit
constexpr int16_t kTempNotAvailable = -32768;

int16_t temp_raw(double c) {
  if (std::isnan(c)) return kTempNotAvailable;
  const double scaled = c * kTempScale;
  if (scaled >= 32767.0) return 32767;
  if (scaled <= -32767.0) return -32767;
  return static_cast<int16_t>(std::lround(scaled));
}

double temp_value(int16_t raw) {
  return raw == kTempNotAvailable ? std::numeric_limits<double>::quiet_NaN() : raw / kTempScale;
}

dbw::CanFrame sealed(uint32_t id, const std::array<uint8_t, 8>& d) {
  dbw::CanFrame f;
  f.id = id;
  f.dlc = 8;
  f.data = d;
  f.data[7] = dbw::checksum(id, f.data);
  return f;
}

DeviceDecoded refuse(dbw::DecodeStatus s, std::string why) {
  DeviceDecoded d;
  d.status = s;
  d.reason = std::move(why);
  return d;
}

}  // namespace

EncoderCounts encoder_counts(int64_t left, int64_t right, uint8_t counter) {
  EncoderCounts m;
  m.left = static_cast<uint32_t>(static_cast<uint64_t>(left) & kMask24);
  m.right = static_cast<uint32_t>(static_cast<uint64_t>(right) & kMask24);
  m.counter = counter;
  return m;
}

dbw::CanFrame encode(const EncoderCounts& m) {
  check_counter(m.counter);
  if (m.left > kMask24 || m.right > kMask24) {
    throw std::invalid_argument("frames::encode: encoder counts must fit in 24 bits");
  }
  std::array<uint8_t, 8> d{};
  put24(d, 0, m.left);
  put24(d, 3, m.right);
  d[6] = m.counter;
  return sealed(kEncodersId, d);
}

dbw::CanFrame encode(const ImuSample& m) {
  check_counter(m.counter);
  std::array<uint8_t, 8> d{};
  put16(d, 0, imu_raw(m.yaw_rate, "yaw_rate"));
  put16(d, 2, imu_raw(m.roll, "roll"));
  put16(d, 4, imu_raw(m.pitch, "pitch"));
  d[6] = m.counter;
  return sealed(kImuId, d);
}

dbw::CanFrame encode(const ImuAccel& m) {
  check_counter(m.counter);
  std::array<uint8_t, 8> d{};
  put16(d, 0, imu_raw(m.x, "accel x", kAccelScale));
  put16(d, 2, imu_raw(m.y, "accel y", kAccelScale));
  put16(d, 4, imu_raw(m.z, "accel z", kAccelScale));
  d[6] = m.counter;
  return sealed(kImuAccelId, d);
}

dbw::CanFrame encode(const ImuRates& m) {
  check_counter(m.counter);
  std::array<uint8_t, 8> d{};
  put16(d, 0, imu_raw(m.roll_rate, "roll_rate"));
  put16(d, 2, imu_raw(m.pitch_rate, "pitch_rate"));
  d[6] = m.counter;
  return sealed(kImuRatesId, d);
}

dbw::CanFrame encode(const HealthPowertrain& m) {
  check_counter(m.counter);
  std::array<uint8_t, 8> d{};
  put16(d, 0, temp_raw(m.coolant_c));
  put16(d, 2, temp_raw(m.trans_oil_c));
  put16(d, 4, temp_raw(m.electronics_c));
  d[6] = m.counter;
  return sealed(kHealthPowertrainId, d);
}

dbw::CanFrame encode(const HealthBrakes& m) {
  check_counter(m.counter);
  std::array<uint8_t, 8> d{};
  put16(d, 0, temp_raw(m.brake_l_c));
  put16(d, 2, temp_raw(m.brake_r_c));
  put16(d, 4, temp_raw(m.ambient_c));
  d[6] = m.counter;
  return sealed(kHealthBrakesId, d);
}

bool is_device_id(uint32_t id) {
  return id == kEncodersId || id == kImuId || id == kImuAccelId || id == kImuRatesId ||
         id == kHealthPowertrainId || id == kHealthBrakesId;
}

DeviceDecoded decode_device(const dbw::CanFrame& f) {
  if (!is_device_id(f.id)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "id 0x%03x is not a device frame", f.id);
    return refuse(dbw::DecodeStatus::kForeignId, buf);
  }
  if (f.dlc != 8) {
    return refuse(dbw::DecodeStatus::kBadLength,
                  "length " + std::to_string(f.dlc) + " where 8 data bytes are expected");
  }
  if (dbw::checksum(f.id, f.data) != f.data[7]) {
    return refuse(dbw::DecodeStatus::kBadChecksum, "CRC-8 does not match");
  }
  const std::array<uint8_t, 8>& d = f.data;
  if (d[6] > 15) {
    return refuse(dbw::DecodeStatus::kOutOfRange, "unused bits 4-7 of byte 6 are not zero");
  }
  DeviceDecoded out;
  if (f.id == kEncodersId) {
    EncoderCounts m;
    m.left = get24(d, 0);
    m.right = get24(d, 3);
    m.counter = d[6];
    out.message = m;
    return out;
  }
  if (f.id == kHealthPowertrainId) {
    HealthPowertrain m;
    m.coolant_c = temp_value(get16(d, 0));
    m.trans_oil_c = temp_value(get16(d, 2));
    m.electronics_c = temp_value(get16(d, 4));
    m.counter = d[6];
    out.message = m;
    return out;
  }
  if (f.id == kHealthBrakesId) {
    HealthBrakes m;
    m.brake_l_c = temp_value(get16(d, 0));
    m.brake_r_c = temp_value(get16(d, 2));
    m.ambient_c = temp_value(get16(d, 4));
    m.counter = d[6];
    out.message = m;
    return out;
  }
  const int16_t yaw = get16(d, 0), roll = get16(d, 2), pitch = get16(d, 4);
  if (yaw < -kImuFullScale || roll < -kImuFullScale || pitch < -kImuFullScale) {
    return refuse(dbw::DecodeStatus::kOutOfRange, "IMU value -32768 (outside +-32767)");
  }
  if (f.id == kImuAccelId) {
    ImuAccel m;
    m.x = yaw / kAccelScale;
    m.y = roll / kAccelScale;
    m.z = pitch / kAccelScale;
    m.counter = d[6];
    out.message = m;
    return out;
  }
  if (f.id == kImuRatesId) {
    if (pitch != 0) {
      return refuse(dbw::DecodeStatus::kOutOfRange, "IMU rates: bytes 4-5 are not zero");
    }
    ImuRates m;
    m.roll_rate = yaw / kImuScale;
    m.pitch_rate = roll / kImuScale;
    m.counter = d[6];
    out.message = m;
    return out;
  }
  ImuSample m;
  m.yaw_rate = yaw / kImuScale;
  m.roll = roll / kImuScale;
  m.pitch = pitch / kImuScale;
  m.counter = d[6];
  out.message = m;
  return out;
}

int64_t CountUnwrapper::update(uint32_t raw24) {
  raw24 &= kMask24;
  if (!started_) {
    started_ = true;
    total_ = raw24;
  } else {
    int64_t step = static_cast<int64_t>((raw24 - last_) & kMask24);
    if (step >= (int64_t{1} << 23)) step -= int64_t{1} << 24;
    total_ += step;
  }
  last_ = raw24;
  return total_;
}

}  // namespace vcm::drivers::frames
