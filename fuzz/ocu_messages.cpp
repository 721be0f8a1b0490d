// What the operator station's clients send: text ops (Foxglove subscribe, advertise, ...),
// binary message frames, /vcm/teleop and /vcm/command payloads, and an operator's mission. The
// input goes to every parser. Checks: nothing throws but the mission parser's vcm::ConfigError;
// every refusal names what was wrong; a refused teleop or frame leaves the outputs unchanged; an
// accepted teleop is finite and within [-1, 1]; an accepted command is one of the known kinds.
#include <cmath>
#include <exception>
#include <string>

#include "fuzz_common.hpp"
#include "vcm/app/mission_file.hpp"
#include "vcm/core/error.hpp"
#include "vcm/ocu/protocol.hpp"

namespace {

namespace p = vcm::ocu::protocol;
using vcm::fuzz::require;

void check_mission(const std::string& json) {
  try {
    vcm::fuzz::require_valid(vcm::app::parse_operator_mission(json), "operator mission");
  } catch (const vcm::ConfigError&) {
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string text(reinterpret_cast<const char*>(data), size);
  try {
    std::string err;
    p::ClientOp op;
    if (p::parse_client_op(text, &op, &err)) {
      require(op.kind != p::ClientOp::Kind::kIgnored, "an accepted op is served");
    } else {
      require(!err.empty(), "a refused op says why");
    }

    uint32_t channel = 77;
    std::string payload = "unchanged";
    err.clear();
    if (p::parse_client_message(data, size, &channel, &payload, &err)) {
      require(size >= 5 && payload.size() == size - 5, "the payload follows the 5-byte header");
    } else {
      require(!err.empty() && channel == 77 && payload == "unchanged",
              "a refused frame says why and changes nothing");
    }

    double drive = 9.0, turn = 9.0;
    err.clear();
    if (p::parse_teleop(text, &drive, &turn, &err)) {
      require(std::isfinite(drive) && std::isfinite(turn) && std::abs(drive) <= 1.0 &&
                  std::abs(turn) <= 1.0,
              "an accepted teleop is within [-1, 1]");
    } else {
      require(!err.empty() && drive == 9.0 && turn == 9.0,
              "a refused teleop says why and changes nothing");
    }

    p::Command c;
    err.clear();
    if (p::parse_command(text, &c, &err)) {
      require(c.kind == "mode" || c.kind == "estop" || c.kind == "clear_estop" ||
                  c.kind == "release" || c.kind == "mission",
              "an accepted command is of a known kind");
      if (c.kind == "mode") {
        require(c.mode == "MANUAL" || c.mode == "TELEOP" || c.mode == "AUTO" || c.mode == "HOLD",
                "an accepted mode is one of the four");
      }
      if (c.kind == "mission") {
        require(c.mission_json.size() <= p::kMaxMissionBytes, "a mission within its size");
        check_mission(c.mission_json);
      }
    } else {
      require(!err.empty(), "a refused command says why");
    }
    check_mission(text);
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
