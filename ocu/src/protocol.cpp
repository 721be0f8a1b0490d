#include "vcm/ocu/protocol.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>

#include <nlohmann/json.hpp>

namespace vcm::ocu::protocol {
namespace {

using json = nlohmann::json;
using ojson = nlohmann::ordered_json;

ojson stamp(double unix_s) {
  if (!std::isfinite(unix_s) || unix_s < 0.0) unix_s = 0.0;
  const double sec = std::floor(unix_s);
  return {{"sec", static_cast<uint64_t>(sec)},
          {"nsec", static_cast<uint32_t>(std::min(999999999.0, (unix_s - sec) * 1e9))}};
}

// NaN and infinities are not JSON: null.
ojson num(double v) {
  return std::isfinite(v) ? ojson(v) : ojson(nullptr);
}

const char* kTimeSchema =
    R"({"type":"object","properties":{"sec":{"type":"integer"},"nsec":{"type":"integer"}}})";

std::string object_schema(const std::string& props) {
  return R"({"type":"object","properties":{)" + props + "}}";
}

std::string state_schema() {
  const std::string n = R"({"type":"number"})", s = R"({"type":"string"})",
                    b = R"({"type":"boolean"})";
  std::string p;
  auto add = [&](const char* k, const std::string& t) {
    if (!p.empty()) p += ",";
    p += std::string("\"") + k + "\":" + t;
  };
  add("t", n);
  add("stamp_ms", n);
  add("mode", R"({"type":"string","enum":["MANUAL","TELEOP","AUTO","HOLD","ESTOP"]})");
  add("reason", s);
  add("dbw_state", s);
  for (const char* k :
       {"x", "y", "yaw", "speed_mps", "yaw_rate", "slip_l", "slip_r", "speed_limit_mps",
        "gnss_age_s", "throttle", "brake_l", "brake_r", "teleop_age_s"}) {
    add(k, n);
  }
  add("gear", s);
  add("est_valid", b);
  add("gnss_fix", s);
  add("behavior", s);
  add("mission_state", s);
  add("estop_latched", b);
  add("operator", R"({"type":"integer"})");
  add("link", object_schema(R"("rtt_ms":{"type":"number"},"heard_age_s":{"type":"number"},)"
                            R"("distance_m":{"type":"number"},"simulated":{"type":"boolean"},)"
                            R"("data":{"type":"boolean"},"video":{"type":"boolean"},)"
                            R"("loss":{"type":"number"},"latency_ms":{"type":"number"})"));
  std::string temps;
  for (size_t i = 0; i < kHealthSensorCount; ++i) {
    temps += std::string(i ? "," : "") + "\"" + to_string(static_cast<HealthSensor>(i)) +
             R"(":{"type":["number","null"]})";
  }
  add("health",
      object_schema(R"("state":{"type":"string","enum":["ok","derating","stale","stop"]},)"
                    R"("reason":{"type":"string"},"speed_factor":{"type":"number"},)"
                    R"("throttle_ceiling":{"type":"number"},"temps_c":)" +
                    object_schema(temps)));
  add("event", s);
  add("seq", R"({"type":"integer"})");
  return object_schema(p);
}

std::string grid_schema() {
  return object_schema(
      std::string(R"("timestamp":)") + kTimeSchema +
      R"(,"frame_id":{"type":"string"},"pose":{"type":"object"},"column_count":{"type":"integer"},)"
      R"("cell_size":{"type":"object","properties":{"x":{"type":"number"},"y":{"type":"number"}}},)"
      R"("row_stride":{"type":"integer"},"cell_stride":{"type":"integer"},)"
      R"("fields":{"type":"array"},"data":{"type":"string","contentEncoding":"base64"})");
}

std::string image_schema() {
  return object_schema(std::string(R"("timestamp":)") + kTimeSchema +
                       R"(,"frame_id":{"type":"string"},)"
                       R"("data":{"type":"string","contentEncoding":"base64"},)"
                       R"("format":{"type":"string"})");
}

std::string paths_schema() {
  const std::string pts = R"({"type":"array","items":{"type":"array","items":{"type":"number"}}})";
  return object_schema(std::string(R"("timestamp":)") + kTimeSchema + R"(,"planned":)" + pts +
                       R"(,"mission":)" + pts + R"(,"trail":)" + pts);
}

std::string payload_schema() {
  return object_schema(
      std::string(R"("timestamp":)") + kTimeSchema +
      R"(,"pan_tilt":{"type":"boolean"},"pan_deg":{"type":"number"},"tilt_deg":{"type":"number"},)"
      R"("cmd_pan_deg":{"type":"number"},"cmd_tilt_deg":{"type":"number"},)"
      R"("cmd_rate_dps":{"type":"number"},"moving":{"type":"boolean"},)"
      R"("loads":{"type":"array","items":{"type":"object","properties":{)"
      R"("name":{"type":"string"},"on":{"type":"boolean"},"current_a":{"type":"number"},)"
      R"("limit_a":{"type":"number"},"fault":{"type":"boolean"},)"
      R"("fault_current_a":{"type":"number"}}}})");
}

std::string log_schema() {
  return object_schema(std::string(R"("timestamp":)") + kTimeSchema +
                       R"(,"level":{"type":"integer"},"message":{"type":"string"},)"
                       R"("name":{"type":"string"},"file":{"type":"string"},)"
                       R"("line":{"type":"integer"})");
}

bool uint32_field(const json& o, const char* key, uint32_t* out, std::string* error,
                  const std::string& where) {
  const auto it = o.find(key);
  if (it == o.end() || !it->is_number_unsigned() || it->get<uint64_t>() > 0xffffffffULL) {
    *error = where + ": '" + key + "' must be an unsigned 32-bit integer";
    return false;
  }
  *out = static_cast<uint32_t>(it->get<uint64_t>());
  return true;
}

bool string_field(const json& o, const char* key, std::string* out, std::string* error,
                  const std::string& where) {
  const auto it = o.find(key);
  if (it == o.end() || !it->is_string()) {
    *error = where + ": '" + key + "' must be a string";
    return false;
  }
  *out = it->get<std::string>();
  return true;
}

// The deepest nesting of arrays and objects in JSON text (strings skipped): a message nested
// deeper than anybody's is refused before it is parsed (printing it back would recurse once per
// level).
int nesting(const std::string& text) {
  int depth = 0, deepest = 0;
  bool in_string = false, escaped = false;
  for (char c : text) {
    if (in_string) {
      if (escaped)
        escaped = false;
      else if (c == '\\')
        escaped = true;
      else if (c == '"')
        in_string = false;
      continue;
    }
    if (c == '"') {
      in_string = true;
    } else if (c == '[' || c == '{') {
      deepest = std::max(deepest, ++depth);
    } else if (c == ']' || c == '}') {
      --depth;
    }
  }
  return deepest;
}

bool parse_json(const std::string& text, json* out, std::string* error) {
  if (nesting(text) > kMaxNesting) {
    *error = "JSON nested deeper than " + std::to_string(kMaxNesting) + " levels";
    return false;
  }
  *out = json::parse(text, nullptr, false);
  if (out->is_discarded()) {
    *error = "malformed JSON";
    return false;
  }
  return true;
}

}  // namespace

const char* topic(Channel c) {
  switch (c) {
    case Channel::kState:
      return "/vcm/state";
    case Channel::kMap:
      return "/vcm/map";
    case Channel::kCamera:
      return "/vcm/camera";
    case Channel::kPath:
      return "/vcm/path";
    case Channel::kLog:
      return "/vcm/log";
    case Channel::kPayload:
      return "/vcm/payload";
  }
  return "?";
}

std::string server_info(uint32_t client_id, const std::string& session_id) {
  ojson j;
  j["op"] = "serverInfo";
  j["name"] = "vcm drive";
  j["capabilities"] = {"clientPublish"};
  j["supportedEncodings"] = {"json"};
  j["metadata"] = {{"client_id", std::to_string(client_id)}};
  j["sessionId"] = session_id;
  return j.dump();
}

std::string advertise() {
  ojson ch = ojson::array();
  auto add = [&](Channel c, const char* schema_name, const std::string& schema) {
    ch.push_back({{"id", static_cast<uint32_t>(c)},
                  {"topic", topic(c)},
                  {"encoding", "json"},
                  {"schemaName", schema_name},
                  {"schema", schema},
                  {"schemaEncoding", "jsonschema"}});
  };
  add(Channel::kState, "vcm.State", state_schema());
  add(Channel::kMap, "foxglove.Grid", grid_schema());
  add(Channel::kCamera, "foxglove.CompressedImage", image_schema());
  add(Channel::kPath, "vcm.Paths", paths_schema());
  add(Channel::kLog, "foxglove.Log", log_schema());
  add(Channel::kPayload, "vcm.Payload", payload_schema());
  ojson j;
  j["op"] = "advertise";
  j["channels"] = ch;
  return j.dump();
}

std::string status(Level level, const std::string& message) {
  ojson j;
  j["op"] = "status";
  j["level"] = static_cast<int>(level);
  j["message"] = message;
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

void message_header(uint32_t subscription, uint64_t timestamp_ns, uint8_t out[13]) {
  out[0] = 0x01;
  for (int i = 0; i < 4; ++i) out[1 + i] = static_cast<uint8_t>(subscription >> (8 * i));
  for (int i = 0; i < 8; ++i) out[5 + i] = static_cast<uint8_t>(timestamp_ns >> (8 * i));
}

std::string encode_state(const StateSnapshot& s, const OperatorLink& link, double unix_offset_s,
                         uint64_t seq) {
  ojson j;
  j["t"] = num(s.t);
  j["stamp_ms"] = num(1e3 * (s.t + unix_offset_s));
  j["mode"] = s.mode;
  j["reason"] = s.reason;
  j["dbw_state"] = s.dbw_state;
  j["x"] = num(s.x);
  j["y"] = num(s.y);
  j["yaw"] = num(s.yaw);
  j["speed_mps"] = num(s.speed_mps);
  j["yaw_rate"] = num(s.yaw_rate);
  j["slip_l"] = num(s.slip_l);
  j["slip_r"] = num(s.slip_r);
  j["est_valid"] = s.est_valid;
  j["speed_limit_mps"] = num(s.speed_limit_mps);
  j["gnss_fix"] = s.gnss_fix;
  j["gnss_age_s"] = num(s.gnss_age_s);
  j["throttle"] = num(s.command.throttle);
  j["brake_l"] = num(s.command.brake_l);
  j["brake_r"] = num(s.command.brake_r);
  j["gear"] = to_string(s.command.gear);
  j["behavior"] = s.behavior;
  j["mission_state"] = s.mission_state;
  j["estop_latched"] = s.estop_latched;
  j["operator"] = link.operator_client;
  j["teleop_age_s"] = num(s.teleop_age_s);
  const LinkState& l = link.state;
  j["link"] = {{"rtt_ms", num(l.rtt_ms)},  {"heard_age_s", num(l.heard_age_s)},
               {"simulated", l.simulated}, {"distance_m", num(l.distance_m)},
               {"data", l.data},           {"video", l.video},
               {"loss", num(l.loss)},      {"latency_ms", num(l.latency_ms)}};
  ojson temps = ojson::object();
  for (size_t i = 0; i < kHealthSensorCount; ++i) {
    const double c = s.temps_c[i];
    temps[to_string(static_cast<HealthSensor>(i))] = std::isfinite(c) ? ojson(c) : ojson(nullptr);
  }
  j["health"] = {{"state", s.health},
                 {"reason", s.health_reason},
                 {"speed_factor", num(s.speed_factor)},
                 {"throttle_ceiling", num(s.throttle_ceiling)},
                 {"temps_c", temps}};
  j["event"] = s.event;
  j["seq"] = seq;
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string encode_grid(const GridMap& map, double t, double unix_offset_s, double min_cell_m) {
  const double res = map.resolution();
  const int k = std::max(1, static_cast<int>(std::ceil(min_cell_m / res - 1e-9)));
  const int w = (map.width() + k - 1) / k, h = (map.height() + k - 1) / k;
  std::vector<uint8_t> cells(static_cast<size_t>(w) * static_cast<size_t>(h), 255);
  // Max-pooled: a block is occupied if any of its cells is, free if all known ones are free,
  // unknown if none is known.
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      int best = -1;
      for (int rr = r * k; rr < std::min(map.height(), (r + 1) * k); ++rr) {
        for (int cc = c * k; cc < std::min(map.width(), (c + 1) * k); ++cc) {
          best = std::max(best, static_cast<int>(map.at(cc, rr)));
        }
      }
      cells[static_cast<size_t>(r) * static_cast<size_t>(w) + static_cast<size_t>(c)] =
          best < 0 ? 255 : static_cast<uint8_t>(std::min(best, 100));
    }
  }
  ojson j;
  j["timestamp"] = stamp(t + unix_offset_s);
  j["frame_id"] = "map";
  const Vec2 o = map.origin();
  j["pose"] = {{"position", {{"x", o.x()}, {"y", o.y()}, {"z", 0.0}}},
               {"orientation", {{"x", 0.0}, {"y", 0.0}, {"z", 0.0}, {"w", 1.0}}}};
  j["column_count"] = w;
  j["cell_size"] = {{"x", res * k}, {"y", res * k}};
  j["row_stride"] = w;
  j["cell_stride"] = 1;
  j["fields"] = ojson::array({{{"name", "occupancy"}, {"offset", 0}, {"type", 1}}});
  j["data"] = base64(cells.data(), cells.size());
  return j.dump();
}

std::string encode_camera(const CompressedImage& img, double unix_offset_s) {
  ojson j;
  j["timestamp"] = stamp(img.t + unix_offset_s);
  j["frame_id"] = "camera_left";
  j["data"] = base64(img.data.data(), img.data.size());
  j["format"] = img.format;
  return j.dump();
}

std::string encode_paths(const PathsSnapshot& p, const std::vector<Vec2>& trail,
                         double unix_offset_s) {
  auto pts = [](const std::vector<Vec2>& v) {
    ojson a = ojson::array();
    for (const Vec2& q : v) {
      if (q.allFinite())
        a.push_back({std::round(q.x() * 100.0) / 100.0, std::round(q.y() * 100.0) / 100.0});
    }
    return a;
  };
  ojson j;
  j["timestamp"] = stamp(p.t + unix_offset_s);
  j["planned"] = pts(p.planned);
  j["mission"] = pts(p.mission);
  j["trail"] = pts(trail);
  return j.dump();
}

std::string encode_payload(const PayloadSnapshot& p, double unix_offset_s) {
  constexpr double kDeg = 180.0 / M_PI;
  auto r = [](double v, double scale) {
    return std::isfinite(v) ? std::round(v * scale) / scale : 0.0;
  };
  ojson j;
  j["timestamp"] = stamp(p.t + unix_offset_s);
  j["pan_tilt"] = p.pan_tilt;
  j["pan_deg"] = r(p.pan * kDeg, 100.0);
  j["tilt_deg"] = r(p.tilt * kDeg, 100.0);
  j["cmd_pan_deg"] = r(p.cmd_pan * kDeg, 100.0);
  j["cmd_tilt_deg"] = r(p.cmd_tilt * kDeg, 100.0);
  j["cmd_rate_dps"] = r(p.cmd_rate * kDeg, 100.0);
  j["moving"] = p.moving;
  ojson loads = ojson::array();
  for (const PayloadLoad& l : p.loads) {
    loads.push_back({{"name", l.name},
                     {"on", l.on},
                     {"current_a", r(l.current_a, 100.0)},
                     {"limit_a", r(l.limit_a, 100.0)},
                     {"fault", l.fault},
                     {"fault_current_a", r(l.fault_current_a, 100.0)}});
  }
  j["loads"] = loads;
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string encode_log(int level, const std::string& message, double t, double unix_offset_s) {
  ojson j;
  j["timestamp"] = stamp(t + unix_offset_s);
  j["level"] = std::clamp(level, 1, 5);
  j["message"] = message;
  j["name"] = "vcm";
  j["file"] = "";
  j["line"] = 0;
  return j.dump(-1, ' ', false, json::error_handler_t::replace);
}

std::string base64(const uint8_t* data, size_t n) {
  static const char* kAlphabet = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((n + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < n; i += 3) {
    const uint32_t v = (uint32_t{data[i]} << 16) | (uint32_t{data[i + 1]} << 8) | data[i + 2];
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += kAlphabet[(v >> 6) & 63];
    out += kAlphabet[v & 63];
  }
  if (i < n) {
    uint32_t v = uint32_t{data[i]} << 16;
    if (i + 1 < n) v |= uint32_t{data[i + 1]} << 8;
    out += kAlphabet[(v >> 18) & 63];
    out += kAlphabet[(v >> 12) & 63];
    out += i + 1 < n ? kAlphabet[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

bool parse_client_op(const std::string& text, ClientOp* out, std::string* error) {
  *out = ClientOp{};
  json j;
  if (!parse_json(text, &j, error)) return false;
  if (!j.is_object()) {
    *error = "a text message must be a JSON object";
    return false;
  }
  std::string op;
  if (!string_field(j, "op", &op, error, "message")) return false;
  if (op == "subscribe") {
    const auto it = j.find("subscriptions");
    if (it == j.end() || !it->is_array()) {
      *error = "subscribe: 'subscriptions' must be an array";
      return false;
    }
    for (const json& s : *it) {
      if (!s.is_object()) {
        *error = "subscribe: each subscription must be an object";
        return false;
      }
      Subscription sub;
      if (!uint32_field(s, "id", &sub.id, error, "subscribe") ||
          !uint32_field(s, "channelId", &sub.channel, error, "subscribe")) {
        return false;
      }
      out->subscriptions.push_back(sub);
    }
    out->kind = ClientOp::Kind::kSubscribe;
    return true;
  }
  if (op == "unsubscribe" || op == "unadvertise") {
    const char* key = op == "unsubscribe" ? "subscriptionIds" : "channelIds";
    const auto it = j.find(key);
    if (it == j.end() || !it->is_array()) {
      *error = op + ": '" + key + "' must be an array";
      return false;
    }
    for (const json& v : *it) {
      if (!v.is_number_unsigned() || v.get<uint64_t>() > 0xffffffffULL) {
        *error = op + ": '" + key + "' must hold unsigned 32-bit integers";
        return false;
      }
      out->ids.push_back(static_cast<uint32_t>(v.get<uint64_t>()));
    }
    out->kind = op == "unsubscribe" ? ClientOp::Kind::kUnsubscribe : ClientOp::Kind::kUnadvertise;
    return true;
  }
  if (op == "advertise") {
    const auto it = j.find("channels");
    if (it == j.end() || !it->is_array()) {
      *error = "advertise: 'channels' must be an array";
      return false;
    }
    for (const json& c : *it) {
      if (!c.is_object()) {
        *error = "advertise: each channel must be an object";
        return false;
      }
      ClientChannel ch;
      if (!uint32_field(c, "id", &ch.id, error, "advertise") ||
          !string_field(c, "topic", &ch.topic, error, "advertise") ||
          !string_field(c, "encoding", &ch.encoding, error, "advertise")) {
        return false;
      }
      out->channels.push_back(std::move(ch));
    }
    out->kind = ClientOp::Kind::kAdvertise;
    return true;
  }
  for (const char* known : {"getParameters", "setParameters", "subscribeParameterUpdates",
                            "unsubscribeParameterUpdates", "subscribeConnectionGraph",
                            "unsubscribeConnectionGraph", "fetchAsset"}) {
    if (op == known) {
      *error = "op '" + op + "' is not served here (capabilities: clientPublish)";
      out->kind = ClientOp::Kind::kIgnored;
      return false;
    }
  }
  *error = "unknown op '" + op + "'";
  return false;
}

bool parse_client_message(const uint8_t* data, size_t n, uint32_t* channel, std::string* payload,
                          std::string* error) {
  if (n < 5) {
    *error = "binary message shorter than its 5-byte header";
    return false;
  }
  if (data[0] != 0x01) {
    *error = "binary op " + std::to_string(data[0]) + " is not client message data (1)";
    return false;
  }
  *channel = uint32_t{data[1]} | (uint32_t{data[2]} << 8) | (uint32_t{data[3]} << 16) |
             (uint32_t{data[4]} << 24);
  payload->assign(reinterpret_cast<const char*>(data + 5), n - 5);
  return true;
}

bool parse_teleop(const std::string& text, double* drive, double* turn, std::string* error) {
  json j;
  if (!parse_json(text, &j, error)) {
    *error = "/vcm/teleop: " + *error;
    return false;
  }
  if (!j.is_object()) {
    *error = "/vcm/teleop: expected {\"drive\": -1..1, \"turn\": -1..1}";
    return false;
  }
  for (auto it = j.begin(); it != j.end(); ++it) {
    if (it.key() != "drive" && it.key() != "turn") {
      *error = "/vcm/teleop: unknown field '" + it.key() + "' (expected drive, turn)";
      return false;
    }
  }
  double v[2];
  const char* keys[2] = {"drive", "turn"};
  for (int i = 0; i < 2; ++i) {
    const auto it = j.find(keys[i]);
    if (it == j.end() || !it->is_number()) {
      *error = std::string("/vcm/teleop: '") + keys[i] + "' must be a number in [-1, 1]";
      return false;
    }
    v[i] = it->get<double>();
    if (!(std::isfinite(v[i]) && v[i] >= -1.0 && v[i] <= 1.0)) {
      *error = std::string("/vcm/teleop: '") + keys[i] + "' = " + it->dump() +
               " is out of range [-1, 1]";
      return false;
    }
  }
  *drive = v[0];
  *turn = v[1];
  return true;
}

bool parse_command(const std::string& text, Command* out, std::string* error) {
  *out = Command{};
  json j;
  if (!parse_json(text, &j, error)) {
    *error = "/vcm/command: " + *error;
    return false;
  }
  if (!j.is_object() || j.size() != 1) {
    *error =
        "/vcm/command: expected one of {\"mode\": ...}, {\"estop\": true}, {\"clear_estop\": "
        "true}, {\"release\": true}, {\"mission\": {...}}";
    return false;
  }
  const std::string key = j.begin().key();
  const json& v = j.begin().value();
  if (key == "mode") {
    if (!v.is_string()) {
      *error = "/vcm/command: 'mode' must be a string: MANUAL, TELEOP, AUTO or HOLD";
      return false;
    }
    const std::string m = v.get<std::string>();
    if (m != "MANUAL" && m != "TELEOP" && m != "AUTO" && m != "HOLD") {
      *error = "/vcm/command: mode '" + m +
               "' is not one of MANUAL, TELEOP, AUTO, HOLD (ESTOP: {\"estop\": true})";
      return false;
    }
    out->kind = "mode";
    out->mode = m;
    return true;
  }
  if (key == "estop" || key == "clear_estop" || key == "release") {
    if (!v.is_boolean() || !v.get<bool>()) {
      *error = "/vcm/command: '" + key + "' must be true";
      return false;
    }
    out->kind = key;
    return true;
  }
  if (key == "mission") {
    if (!v.is_object()) {
      *error = "/vcm/command: 'mission' must be an object of the scenario's mission keys";
      return false;
    }
    out->kind = key;
    out->mission_json = v.dump();
    if (out->mission_json.size() > kMaxMissionBytes) {
      *error = "/vcm/command: mission of " + std::to_string(out->mission_json.size()) +
               " bytes (at most " + std::to_string(kMaxMissionBytes) + ")";
      out->mission_json.clear();
      return false;
    }
    return true;
  }
  *error = "/vcm/command: unknown command '" + key +
           "' (expected mode, estop, clear_estop, release, mission)";
  return false;
}

bool parse_payload_command(const std::string& text, PayloadCommand* out, std::string* error) {
  *out = PayloadCommand{};
  constexpr const char* kWhere = "/vcm/payload_command: ";
  constexpr const char* kExpected =
      "expected {\"pan_deg\": .., \"tilt_deg\": .., \"rate_dps\": ..}, {\"load\": \"name\", "
      "\"on\": true|false} or {\"reset_fault\": \"name\"}";
  json j;
  if (!parse_json(text, &j, error)) {
    *error = kWhere + *error;
    return false;
  }
  if (!j.is_object()) {
    *error = std::string(kWhere) + kExpected;
    return false;
  }
  auto number = [&](const char* key, double* v) {
    const auto it = j.find(key);
    if (it == j.end() || !it->is_number() || !std::isfinite(it->get<double>())) {
      *error = std::string(kWhere) + "'" + key + "' must be a finite number";
      return false;
    }
    *v = it->get<double>();
    return true;
  };
  auto name = [&](const char* key) {
    const auto it = j.find(key);
    if (!it->is_string() || it->get<std::string>().empty() || it->get<std::string>().size() > 64) {
      *error = std::string(kWhere) + "'" + key + "' must be a load's name (a string)";
      return false;
    }
    out->load = it->get<std::string>();
    return true;
  };
  if (j.contains("pan_deg") || j.contains("tilt_deg") || j.contains("rate_dps")) {
    if (j.size() != 3) {
      *error = std::string(kWhere) + "a pan-tilt command has exactly pan_deg, tilt_deg, rate_dps";
      return false;
    }
    double pan = 0, tilt = 0, rate = 0;
    if (!number("pan_deg", &pan) || !number("tilt_deg", &tilt) || !number("rate_dps", &rate)) {
      return false;
    }
    out->kind = "pan_tilt";
    out->pan_rad = pan * M_PI / 180.0;
    out->tilt_rad = tilt * M_PI / 180.0;
    out->rate_rad_s = rate * M_PI / 180.0;
    return true;
  }
  if (j.contains("load")) {
    if (j.size() != 2 || !j.contains("on")) {
      *error = std::string(kWhere) + "a load command has exactly load and on";
      return false;
    }
    if (!name("load")) return false;
    if (!j["on"].is_boolean()) {
      *error = std::string(kWhere) + "'on' must be true or false";
      return false;
    }
    out->kind = "load";
    out->on = j["on"].get<bool>();
    return true;
  }
  if (j.contains("reset_fault")) {
    if (j.size() != 1) {
      *error = std::string(kWhere) + "a reset has reset_fault alone";
      return false;
    }
    if (!name("reset_fault")) return false;
    out->kind = "reset_fault";
    return true;
  }
  *error = std::string(kWhere) + kExpected;
  return false;
}

}  // namespace vcm::ocu::protocol
