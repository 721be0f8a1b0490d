// The Foxglove WebSocket protocol (v1) as the server speaks it, and the checks of what clients
// send: pure functions, no sockets (the server, the tests and the fuzz targets share them).
// Layouts: docs/OCU.md; the protocol: github.com/foxglove/ws-protocol (docs/spec.md).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "vcm/core/grid_map.hpp"
#include "vcm/core/sensor_messages.hpp"
#include "vcm/ocu/messages.hpp"

namespace vcm::ocu::protocol {

constexpr const char* kSubprotocol = "foxglove.websocket.v1";
/// Client messages nested deeper than this are refused.
constexpr int kMaxNesting = 8;
/// A mission's JSON text longer than this is refused [bytes].
constexpr size_t kMaxMissionBytes = 64 * 1024;

/// The server's channels, in advertise order (ids 1..6).
enum class Channel : uint32_t {
  kState = 1,
  kMap = 2,
  kCamera = 3,
  kPath = 4,
  kLog = 5,
  kPayload = 6
};
constexpr uint32_t kChannelCount = 6;
const char* topic(Channel c);

/// serverInfo for one connection (its id in metadata.client_id).
std::string server_info(uint32_t client_id, const std::string& session_id);
/// advertise of every server channel, with their JSON schemas.
std::string advertise();
/// {"op":"status", ...}.
std::string status(Level level, const std::string& message);

/// A binary message-data frame's 13-byte header: op 0x01, subscription id, timestamp [ns].
void message_header(uint32_t subscription, uint64_t timestamp_ns, uint8_t out[13]);

/// Payloads (JSON text). `unix_offset_s` turns the module's clock into Unix time.
std::string encode_state(const StateSnapshot& s, const OperatorLink& link, double unix_offset_s,
                         uint64_t seq);
/// foxglove.Grid of the map max-pooled to cells of at least min_cell_m (0 free .. 100, 255
/// unknown).
std::string encode_grid(const GridMap& map, double t, double unix_offset_s, double min_cell_m);
std::string encode_camera(const CompressedImage& img, double unix_offset_s);
std::string encode_paths(const PathsSnapshot& p, const std::vector<Vec2>& trail,
                         double unix_offset_s);
/// vcm.Payload: the head's angles and commands in degrees, each load.
std::string encode_payload(const PayloadSnapshot& p, double unix_offset_s);
/// foxglove.Log; level 1 debug .. 5 fatal.
std::string encode_log(int level, const std::string& message, double t, double unix_offset_s);

/// Base64 (RFC 4648, padded).
std::string base64(const uint8_t* data, size_t n);

// ---- what clients send -------------------------------------------------------------------

struct Subscription {
  uint32_t id = 0;
  uint32_t channel = 0;
};
struct ClientChannel {
  uint32_t id = 0;
  std::string topic;
  std::string encoding;
};

/// A client's text message, checked for form.
struct ClientOp {
  enum class Kind { kSubscribe, kUnsubscribe, kAdvertise, kUnadvertise, kIgnored };
  Kind kind = Kind::kIgnored;
  std::vector<Subscription> subscriptions;  ///< kSubscribe
  std::vector<uint32_t> ids;                ///< kUnsubscribe (subscription ids), kUnadvertise
  std::vector<ClientChannel> channels;      ///< kAdvertise
};

/// Parses a client's text message. Returns false with *error naming what was wrong (not JSON, no
/// op, an unknown op, a missing or mistyped field); known ops we do not serve (parameters,
/// services) are kIgnored with *error saying so.
bool parse_client_op(const std::string& text, ClientOp* out, std::string* error);

/// A client's binary message-data frame: op 0x01, channel id, payload. Returns false with
/// *error when it is not one.
bool parse_client_message(const uint8_t* data, size_t n, uint32_t* channel, std::string* payload,
                          std::string* error);

/// /vcm/teleop: {"drive": -1..1, "turn": -1..1}, both required, finite, in range.
bool parse_teleop(const std::string& json, double* drive, double* turn, std::string* error);

/// /vcm/command. kind: "mode" (mode set), "estop", "clear_estop", "release", "mission"
/// (mission_json set: the object's text).
struct Command {
  std::string kind;
  std::string mode;
  std::string mission_json;
};
bool parse_command(const std::string& json, Command* out, std::string* error);

/// /vcm/payload_command: {"pan_deg": .., "tilt_deg": .., "rate_dps": ..} (all three finite
/// numbers; the head's limits are checked by the payloads), {"load": "name", "on": bool},
/// {"reset_fault": "name"}. kind: "pan_tilt", "load", "reset_fault"; angles converted to rad.
struct PayloadCommand {
  std::string kind;
  double pan_rad = 0.0, tilt_rad = 0.0, rate_rad_s = 0.0;
  std::string load;
  bool on = false;
};
bool parse_payload_command(const std::string& json, PayloadCommand* out, std::string* error);

}  // namespace vcm::ocu::protocol
