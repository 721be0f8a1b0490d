// The payloads' CAN frames, in the drive-by-wire codec's style (classic CAN, 11-bit identifiers
// 0x080-0x08F, little-endian fields, a 4-bit rolling counter in byte 6 and the CRC-8 of
// dbw::checksum in byte 7); layout in docs/DRIVERS.md and config/dbw/vcm_dbw.dbc.
//
//   0x080 pan-tilt command (module -> vehicle): bytes 0-1 pan, 2-3 tilt, int16, 1e-4 rad per bit
//         (pan positive to the left, tilt positive up); 4-5 slew rate u16, 1e-4 rad/s per bit
//         (1..31416)
//   0x081 pan-tilt report (vehicle -> module, 20 Hz): bytes 0-1 pan, 2-3 tilt as 0x080, where the
//         head is; byte 4 bit 0 fitted, bit 1 moving, bit 2 the last command was refused; byte 5
//         bits 0-3 the counter of the last pan-tilt command taken, bit 4 set once one was taken
//   0x082 load command (module -> vehicle): byte 0 channel (0..7); byte 1 action (0 off, 1 on,
//         2 reset the fault); bytes 2-5 zero
//   0x083 load report (vehicle -> module, 10 Hz per channel): byte 0 channel (bits 0-3) and the
//         number of channels (bits 4-7, 1..8); byte 1 bit 0 on, bit 1 over-current fault
//         latched, bit 2 set once a command for the channel was taken, bits 4-7 that command's
//         counter; bytes 2-3 current, 4-5 the current that tripped it (0 without a fault), u16,
//         0.01 A per bit (saturated at 655.35 A)
//   0x084 load name (vehicle -> module, each part once a second): byte 0 channel (bits 0-3) and
//         part (bits 4-7, 0..4); bytes 1-4 four characters of the name from 4 x part (NUL-padded);
//         byte 5 the trip level, 0.5 A per bit
//
// decode_payload() never throws: a foreign identifier, a length other than 8, a CRC that fails,
// bits that must be zero and values out of range are refused with a status and a reason. encode
// throws std::invalid_argument on a counter above 15 or a field out of range (a caller's bug).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <variant>

#include "vcm/drivers/dbw_codec.hpp"

namespace vcm::drivers::payload_frames {

enum FrameId : uint32_t {
  kPanTiltCommandId = 0x080,
  kPanTiltReportId = 0x081,
  kLoadCommandId = 0x082,
  kLoadReportId = 0x083,
  kLoadNameId = 0x084,
};

constexpr int kMaxChannels = 8;
constexpr int kNameParts = 5;
constexpr int kNameChars = 4 * kNameParts;  ///< a name's longest

struct PanTiltCommand {
  double pan_rad = 0.0, tilt_rad = 0.0;  ///< [-3.2767, 3.2767] rad
  double rate_rad_s = 0.5;               ///< [1e-4, 3.1416] rad/s
  uint8_t counter = 0;
};

struct PanTiltReport {
  double pan_rad = 0.0, tilt_rad = 0.0;
  bool fitted = false;
  bool moving = false;
  bool refused = false;  ///< the last pan-tilt command was refused (out of the travel)
  uint8_t counter = 0;
  bool acked = false;  ///< a pan-tilt command was taken since the start
  uint8_t ack = 0;     ///< the counter of the last one taken (applied or refused), 0..15
};

enum class LoadAction : uint8_t { kOff = 0, kOn = 1, kResetFault = 2 };

struct LoadCommand {
  uint8_t channel = 0;  ///< 0..7
  LoadAction action = LoadAction::kOff;
  uint8_t counter = 0;
};

struct LoadReport {
  uint8_t channel = 0;   ///< 0..7
  uint8_t channels = 1;  ///< how many the vehicle has, 1..8
  bool on = false;
  bool fault = false;
  double current_a = 0.0;        ///< [A], 0.01 A resolution, >= 0
  double fault_current_a = 0.0;  ///< [A]
  bool acked = false;            ///< a load command for this channel was taken since the start
  uint8_t ack = 0;               ///< the counter of the last one taken, 0..15
  uint8_t counter = 0;
};

struct LoadName {
  uint8_t channel = 0;
  uint8_t part = 0;             ///< 0..4
  std::array<char, 4> chars{};  ///< NUL-padded
  double limit_a = 0.0;         ///< [A], 0.5 A resolution, [0, 127.5]
  uint8_t counter = 0;
};

using PayloadMessage =
    std::variant<PanTiltCommand, PanTiltReport, LoadCommand, LoadReport, LoadName>;

struct PayloadDecoded {
  dbw::DecodeStatus status = dbw::DecodeStatus::kOk;
  std::string reason;  ///< empty when kOk
  PayloadMessage message;
};

/// Throws std::invalid_argument on a counter above 15 or a value out of its field's range.
dbw::CanFrame encode(const PayloadMessage& m);
PayloadDecoded decode_payload(const dbw::CanFrame& f);

/// True for 0x080-0x08F (the identifiers kept for payloads).
bool is_payload_id(uint32_t id);

}  // namespace vcm::drivers::payload_frames
