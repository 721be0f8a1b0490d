// The drive-by-wire unit's message set as CAN frames (DESIGN.md section 6): one codec for both
// ends (the vehicle control module and the unit), byte layout in docs/DRIVERS.md and as a DBC
// file in config/dbw/vcm_dbw.dbc. Classic CAN: 11-bit identifiers, 8 data bytes, little-endian
// fields; every frame ends with a rolling counter (4 bits) and a CRC-8 (SAE J1850: polynomial
// 0x1D, initial 0xFF, final XOR 0xFF) over the identifier's two bytes and data bytes 0..6.
//
// Over UDP the frames travel in Linux `struct can_frame` layout (16 bytes: can_id u32 in host
// order, can_dlc u8, three padding bytes, data[8]); to_datagram / from_datagram convert.
//
// decode() never throws: a frame that is not ours, is short, fails its CRC or carries a value out
// of range is refused with a status and a reason, and nothing of it is used. encode() throws
// std::invalid_argument on a value out of range (a caller's bug).
#pragma once

#include <array>
#include <cstdint>
#include <string>
#include <variant>

#include "vcm/core/types.hpp"

namespace vcm::drivers::dbw {

/// The identifiers (11-bit).
enum FrameId : uint32_t {
  kEnableId = 0x060,   ///< module -> unit: enable (accepted only with zero throttle, no fault)
  kDisableId = 0x061,  ///< module -> unit: disable (release the actuators)
  kCommandId = 0x062,  ///< module -> unit: throttle, brakes, gear
  kReportId = 0x063,   ///< unit -> module, 50 Hz: state, applied commands, engaged gear
};

/// A classic CAN frame.
struct CanFrame {
  uint32_t id = 0;  ///< 11-bit identifier
  uint8_t dlc = 8;
  std::array<uint8_t, 8> data{};
};

/// Why the unit faulted (the report's fault code).
enum class FaultCode : uint8_t {
  kNone = 0,
  kCommandTimeout = 1,  ///< no valid command for 100 ms while enabled (the watchdog)
  kActuator = 2,        ///< an actuator did not follow
  kInternal = 3,
};
const char* to_string(FaultCode f);

struct Enable {
  uint8_t counter = 0;  ///< 0..15
};
struct Disable {
  uint8_t counter = 0;
};
/// Throttle and brakes in [0, 1] (resolution 1e-4), the gear asked for.
struct Command {
  double throttle = 0.0;
  double brake_l = 1.0;
  double brake_r = 1.0;
  Gear gear = Gear::kNeutral;
  uint8_t counter = 0;
};
/// What the unit applies (resolution 1/200), its state and its own counter.
struct Report {
  bool enabled = false;
  bool override_active = false;  ///< the driver's pedal or lever took over
  FaultCode fault = FaultCode::kNone;
  double throttle = 0.0;
  double brake_l = 1.0;
  double brake_r = 1.0;
  Gear gear = Gear::kNeutral;  ///< engaged
  uint8_t counter = 0;
};

using Message = std::variant<Enable, Disable, Command, Report>;

enum class DecodeStatus { kOk, kForeignId, kBadLength, kBadChecksum, kOutOfRange };
const char* to_string(DecodeStatus s);

struct Decoded {
  DecodeStatus status = DecodeStatus::kOk;
  std::string reason;  ///< what was wrong (empty when kOk)
  Message message;     ///< meaningful only when kOk
};

/// CRC-8/SAE-J1850 over id (two bytes, big-endian) and data[0..6].
uint8_t checksum(uint32_t id, const std::array<uint8_t, 8>& data);

/// Throws std::invalid_argument on a counter > 15 or a value outside [0, 1] / not finite.
CanFrame encode(const Message& m);
Decoded decode(const CanFrame& f);

/// True when `now` follows `last` by 1 to 7 steps of the 4-bit counter: a frame that did not
/// advance (a replay, a stale or reordered frame) is refused; up to 6 frames may be lost between.
bool counter_advanced(uint8_t last, uint8_t now);

/// Linux `struct can_frame` layout for UDP (16 bytes).
constexpr size_t kDatagramSize = 16;
std::array<uint8_t, kDatagramSize> to_datagram(const CanFrame& f);
/// False (and *out unchanged) unless the datagram has exactly 16 bytes, a standard 11-bit id (no
/// extended, remote or error flag) and a length of at most 8.
bool from_datagram(const uint8_t* bytes, size_t n, CanFrame* out);

}  // namespace vcm::drivers::dbw
