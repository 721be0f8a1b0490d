// Calibration files (config/calibration/*.yaml): the throttle and brake tables as the
// controllers load them, the MPC's track model, and a bare table at the top level. Checks: only
// vcm::ConfigError on a bad file; an accepted table is strictly monotone in x and y and its
// inverse gives back every knot; an accepted track model is valid.
#include <cmath>
#include <exception>
#include <optional>

#include "fuzz_common.hpp"
#include "vcm/control/rule_controller.hpp"
#include "vcm/core/calibration_table.hpp"
#include "vcm/core/error.hpp"
#include "vcm/mpc/ocp.hpp"

namespace {

using vcm::fuzz::require;

void check_table(const vcm::CalibrationTable& t) {
  const auto& x = t.x();
  const auto& y = t.y();
  require(x.size() == y.size() && x.size() >= 2, "a table has two knots or more");
  const double span = x.back() - x.front();
  for (size_t i = 0; i < x.size(); ++i) {
    require(std::isfinite(x[i]) && std::isfinite(y[i]), "finite knots");
    if (i > 0) {
      require(x[i] > x[i - 1], "x strictly increases");
      require(t.increasing() ? y[i] > y[i - 1] : y[i] < y[i - 1], "y strictly monotone");
    }
    require(t(x[i]) == y[i], "the table passes through its knots");
    require(std::abs(t.inverse(y[i]) - x[i]) <= 1e-9 * span, "the inverse gives back a knot");
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  const std::string path = vcm::fuzz::write_scratch("calibration/tracked_15t.yaml", data, size);
  try {
    std::optional<vcm::CalibrationTable> throttle, brake;
    vcm::control::load_calibration_tables(path, &throttle, &brake);
    if (throttle) check_table(*throttle);
    if (brake) check_table(*brake);
  } catch (const vcm::ConfigError&) {
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  try {
    vcm::fuzz::require_valid(vcm::mpc::load_track_model(path), "track model");
  } catch (const vcm::ConfigError&) {
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  try {
    check_table(vcm::CalibrationTable::load(path));
  } catch (const vcm::ConfigError&) {
  } catch (const std::exception& e) {
    vcm::fuzz::unexpected(e);
  }
  return 0;
}
