#include "vcm/app/factories.hpp"

#include <cstdlib>
#include <filesystem>

namespace vcm::app {
namespace {

class TruthOracle final : public estimation::Estimator {
 public:
  explicit TruthOracle(const sim::Simulator& sim) : sim_(sim) {}
  std::string name() const override { return "truth"; }
  void add(const EncoderReading&) override {}
  void add(const GnssFix&) override {}
  void add(const ImuReading&) override {}
  void update(double) override { state_ = truth_state(sim_.truth()); }
  VehicleState estimate() const override { return state_; }
  estimation::EstimatorStatus status() const override {
    return state_.valid ? estimation::EstimatorStatus::kOk
                        : estimation::EstimatorStatus::kUninitialised;
  }
  void reset() override { state_ = VehicleState{}; }

 private:
  const sim::Simulator& sim_;
  VehicleState state_;
};

}  // namespace

std::unique_ptr<estimation::Estimator> make_truth_oracle(const sim::Simulator& sim) {
  return std::make_unique<TruthOracle>(sim);
}

VehicleDescription describe(const sim::VehicleParams& v, const std::string& name,
                            const sim::GnssParams& gnss) {
  VehicleDescription d;
  // The simulated receiver's class (not its error values): correlated errors when its model has
  // the multipath term (`errors: honest`), white and truly reported otherwise.
  d.gnss_errors_correlated = gnss.multipath_sigma_m > 0.0;
  d.name = name;
  d.track_gauge_m = v.track_gauge_m;
  d.length_m = v.length_m;
  d.width_m = v.width_m;
  d.sprocket_radius_m = v.sprocket_radius_m;
  return d;
}

VehicleState truth_state(const sim::PlantState& p) {
  VehicleState s;
  s.t = p.t;
  s.pose = p.pose;
  s.vx = p.vx;
  s.vy = p.vy;
  s.wz = p.wz;
  s.roll = p.roll;
  s.pitch = p.pitch;
  s.v_l = p.v_l;
  s.v_r = p.v_r;
  s.slip_l = p.slip_l;
  s.slip_r = p.slip_r;
  s.slip_s = p.slip_s;
  s.valid = true;
  return s;
}

std::string scripts_dir() {
  if (const char* env = std::getenv("VCM_SCRIPTS_DIR"); env && *env) return env;
  if (std::filesystem::exists(VCM_SCRIPTS_DIR)) return VCM_SCRIPTS_DIR;
  return VCM_INSTALLED_SCRIPTS_DIR;
}

}  // namespace vcm::app
