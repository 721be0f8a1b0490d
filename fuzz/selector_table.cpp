// The controller selector's table (config/controllers/auto.yaml). Checks: only vcm::ConfigError
// on a bad file; an accepted table is valid, builds a selector over its candidates, and the
// selector's commands over a short drive with changing conditions are valid commands.
#include <exception>
#include <map>
#include <memory>
#include <string>

#include "fuzz_common.hpp"
#include "vcm/app/controller_selector.hpp"
#include "vcm/core/error.hpp"

namespace {

// A candidate that sends a fixed command of its own.
class Fixed final : public vcm::control::Controller {
 public:
  explicit Fixed(double throttle) : throttle_(throttle) {}
  std::string name() const override { return "fixed"; }
  void reset() override {}

 private:
  vcm::control::ControlOutput do_update(const vcm::control::ControlInput&) override {
    vcm::control::ControlOutput o;
    o.command = {throttle_, 0.1, 0.2, vcm::Gear::kForward};
    return o;
  }
  double throttle_;
};

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = vcm::fuzz::write_scratch("controllers/auto.yaml", data, size);
  vcm::app::SelectorTable table;
  try {
    table = vcm::app::load_selector_table(path);
  } catch (const vcm::ConfigError&) {
    return 0;
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  vcm::fuzz::require_valid(table, "selector table");
  vcm::app::SwitchingController::Candidates cand;
  double th = 0.1;
  for (const std::string& c : table.controllers()) cand[c] = std::make_unique<Fixed>(th += 0.1);
  try {
    vcm::app::SwitchingController sel(table, std::move(cand));
    vcm::Path path_line;
    path_line.points = {vcm::Vec2(0, 0), vcm::Vec2(20, 0), vcm::Vec2(20, 20)};
    vcm::PathProgress pr;
    vcm::control::ControlInput in;
    in.dt = 0.05;
    in.state.valid = true;
    in.engaged_gear = vcm::Gear::kForward;
    in.setpoints.speed_mps = 3.0;
    in.path = &path_line;
    in.progress = &pr;
    in.behavior = vcm::Behavior::kWaypoints;
    for (int k = 0; k < 200; ++k) {
      in.t = in.state.t = 0.05 * k;
      // Every variable sweeps across a wide range.
      const double u = static_cast<double>(k % 40) / 40.0;
      in.state.vx = 6.0 * u;
      in.state.slip_l = u - 0.2;
      in.state.slip_r = 0.5 * u;
      in.state.position_sigma_m = k < 100 ? 2.0 * u : 0.05;
      in.setpoints.heading = 3.0 * u - 1.5;
      pr.cross_track_m = 4.0 * u - 2.0;
      in.behavior = k % 50 < 10 ? vcm::Behavior::kTeleguide : vcm::Behavior::kWaypoints;
      const vcm::control::ControlOutput out = sel.update(in);
      vcm::fuzz::require(out.command.valid(), "the selector's command is valid");
    }
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
