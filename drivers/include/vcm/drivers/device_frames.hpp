// The vehicle's other devices on its CAN bus, in the drive-by-wire codec's style (classic CAN,
// 11-bit identifiers, little-endian fields, a 4-bit rolling counter in byte 6 and the CRC-8 of
// dbw::checksum in byte 7); layout in docs/DRIVERS.md and config/dbw/vcm_dbw.dbc.
//
//   0x070 encoders (50 Hz): bytes 0-2 left, 3-5 right cumulative sprocket counts, the low 24 bits
//         (two's complement wrap; CountUnwrapper restores the cumulative count)
//   0x071 IMU (100 Hz): bytes 0-1 yaw rate, 2-3 roll, 4-5 pitch, int16, 1e-4 rad/s or rad per bit
//         (range +-3.2767; a value beyond it is sent saturated, as the sensor's own range;
//         -32768 is never sent and is refused)
//   0x072 IMU specific force (100 Hz, 6-axis units): bytes 0-1 x, 2-3 y, 4-5 z, int16,
//         1e-3 m/s^2 per bit (range +-32.767, saturated likewise)
//   0x073 IMU body rates (100 Hz, 6-axis units): bytes 0-1 x (roll rate), 2-3 y (pitch rate),
//         int16, 1e-4 rad/s per bit; bytes 4-5 zero
//   A 6-axis sample is sent as 0x072, 0x073, then 0x071, the three with the same counter: the
//   receiver joins them by it.
//   0x074 health, powertrain (1 Hz): bytes 0-1 engine coolant, 2-3 transmission oil, 4-5
//         electronics box, int16, 0.1 deg C per bit (range +-3276.7, saturated); -32768: not
//         available
//   0x075 health, brakes (1 Hz): bytes 0-1 left brake, 2-3 right brake, 4-5 ambient air, likewise
//
// The frames carry no time: the receiver stamps them at arrival (minus a known latency), as a
// CAN driver does. decode_device() never throws; it refuses a frame whose byte 6 has a bit set
// above the counter. encode throws std::invalid_argument on a counter above 15, a non-finite
// value or an encoder count above 24 bits.
#pragma once

#include <cstdint>
#include <string>
#include <variant>

#include "vcm/drivers/dbw_codec.hpp"

namespace vcm::drivers::frames {

enum FrameId : uint32_t {
  kEncodersId = 0x070,
  kImuId = 0x071,
  kImuAccelId = 0x072,
  kImuRatesId = 0x073,
  kHealthPowertrainId = 0x074,
  kHealthBrakesId = 0x075,
};

struct EncoderCounts {
  uint32_t left = 0;   ///< low 24 bits of the cumulative count
  uint32_t right = 0;  ///< likewise
  uint8_t counter = 0;
};

struct ImuSample {
  double yaw_rate = 0.0;  ///< [rad/s], z up
  double roll = 0.0;      ///< [rad], positive left side up
  double pitch = 0.0;     ///< [rad], positive nose down
  uint8_t counter = 0;
};

struct ImuAccel {
  double x = 0.0, y = 0.0, z = 0.0;  ///< specific force, body frame [m/s^2]
  uint8_t counter = 0;               ///< the counter of the ImuSample it belongs to
};

struct ImuRates {
  double roll_rate = 0.0;   ///< x gyro [rad/s]
  double pitch_rate = 0.0;  ///< y gyro [rad/s]
  uint8_t counter = 0;
};

/// Temperatures [deg C]; NaN: not available.
struct HealthPowertrain {
  double coolant_c = 0.0, trans_oil_c = 0.0, electronics_c = 0.0;
  uint8_t counter = 0;
};

struct HealthBrakes {
  double brake_l_c = 0.0, brake_r_c = 0.0, ambient_c = 0.0;
  uint8_t counter = 0;
};

using DeviceMessage =
    std::variant<EncoderCounts, ImuSample, ImuAccel, ImuRates, HealthPowertrain, HealthBrakes>;

struct DeviceDecoded {
  dbw::DecodeStatus status = dbw::DecodeStatus::kOk;
  std::string reason;  ///< empty when kOk
  DeviceMessage message;
};

/// `left` and `right` are cumulative counts; their low 24 bits are sent.
EncoderCounts encoder_counts(int64_t left, int64_t right, uint8_t counter);
dbw::CanFrame encode(const EncoderCounts& m);
dbw::CanFrame encode(const ImuSample& m);
dbw::CanFrame encode(const ImuAccel& m);
dbw::CanFrame encode(const ImuRates& m);
/// An infinite temperature is sent saturated; NaN as "not available".
dbw::CanFrame encode(const HealthPowertrain& m);
dbw::CanFrame encode(const HealthBrakes& m);
/// kForeignId for any other identifier (a drive-by-wire frame included: decode it with dbw).
DeviceDecoded decode_device(const dbw::CanFrame& f);

/// True for the identifiers of this file.
bool is_device_id(uint32_t id);

/// 24-bit wrapping counts back to a cumulative count: the first value is taken as it is, each
/// next one adds the signed 24-bit difference (so a step of more than 2^23 counts between two
/// frames, about 2 km of track at 4096 counts per revolution, cannot be told from a wrap).
class CountUnwrapper {
 public:
  int64_t update(uint32_t raw24);
  bool started() const { return started_; }

 private:
  bool started_ = false;
  uint32_t last_ = 0;
  int64_t total_ = 0;
};

}  // namespace vcm::drivers::frames
