#include "vcm/app/identify.hpp"

#include <cmath>
#include <cstdio>
#include <sstream>
#include <stdexcept>

#include "vcm/sim/plant.hpp"
#include "vcm/sim/world.hpp"

namespace vcm::app {
namespace {

struct Bench {
  sim::World world;
  sim::TrackedVehiclePlant plant;
  Bench(const IdentifyOptions& o)
      : world(make_world(o.soil)), plant(sim::vehicle_preset(o.vehicle), world) {}
  static sim::WorldSpec make_world(const std::string& soil) {
    sim::WorldSpec w;
    w.size_m = {20000.0, 200.0};
    w.default_soil = soil;
    return w;
  }
};

// Drives at a constant throttle until the speed settles; returns the steady speed [m/s].
double steady_speed(Bench& b, double throttle, const IdentifyOptions& o) {
  b.plant.reset({10.0, 100.0, 0.0}, Gear::kForward);
  b.plant.command({throttle, 0.0, 0.0, Gear::kForward});
  const int per_s = static_cast<int>(std::lround(1.0 / o.physics_dt_s));
  double prev = 0.0;
  for (int s = 0; s < static_cast<int>(o.max_settle_s); ++s) {
    for (int i = 0; i < per_s; ++i) b.plant.step(o.physics_dt_s);
    const double v = b.plant.state().vx;
    if (s >= 5 && std::abs(v - prev) < 1e-4) return v;  // less than 0.1 mm/s^2 of acceleration
    prev = v;
  }
  return b.plant.state().vx;
}

// Mean deceleration [m/s^2] over 0.4 s to 0.9 s after a brake application at speed v0 (the
// first 0.4 s, the actuator's lag and play, is left out; the window ends before the hardest
// braking stops the vehicle).
double deceleration(Bench& b, double brake, double throttle_v0, const IdentifyOptions& o) {
  b.plant.reset({10.0, 100.0, 0.0}, Gear::kForward);
  b.plant.command({throttle_v0, 0.0, 0.0, Gear::kForward});
  const int per_s = static_cast<int>(std::lround(1.0 / o.physics_dt_s));
  for (int i = 0; i < 60 * per_s; ++i) b.plant.step(o.physics_dt_s);
  b.plant.command({0.0, brake, brake, Gear::kForward});
  for (int i = 0; i < (per_s * 2) / 5; ++i) b.plant.step(o.physics_dt_s);
  const double v1 = b.plant.state().vx;
  for (int i = 0; i < per_s / 2; ++i) b.plant.step(o.physics_dt_s);
  if (b.plant.state().vx < 0.5) {
    throw std::runtime_error(
        "identify: the vehicle stopped inside the measuring window; raise "
        "brake_test_speed_mps");
  }
  return (v1 - b.plant.state().vx) / 0.5;
}

// Keeps the points whose x rises by more than `eps` over the previous kept one, starting at
// (0, y_dead) and ending at (1, 1).
CalibrationTable monotone_table(const std::vector<double>& x, const std::vector<double>& y,
                                double y_dead, double eps = 2e-3) {
  std::vector<double> tx = {0.0}, ty = {y_dead};
  for (size_t i = 0; i < x.size(); ++i) {
    if (x[i] > tx.back() + eps && x[i] < 1.0 - eps && y[i] > ty.back()) {
      tx.push_back(x[i]);
      ty.push_back(y[i]);
    }
  }
  tx.push_back(1.0);
  ty.push_back(1.0);
  return CalibrationTable(tx, ty);
}

std::string list(const std::vector<double>& v, const char* fmt) {
  std::ostringstream os;
  os << "[";
  char buf[32];
  for (size_t i = 0; i < v.size(); ++i) {
    std::snprintf(buf, sizeof buf, fmt, v[i]);
    os << (i ? ", " : "") << buf;
  }
  os << "]";
  return os.str();
}

}  // namespace

void IdentifyOptions::validate() const {
  auto fail = [](const char* f, const char* what) {
    throw std::invalid_argument(std::string("IdentifyOptions.") + f + ": " + what);
  };
  (void)sim::vehicle_preset(vehicle);
  (void)sim::soil_by_name(soil);
  if (throttle_steps < 4) fail("throttle_steps", "must be >= 4");
  if (brake_steps < 4) fail("brake_steps", "must be >= 4");
  if (!(brake_test_speed_mps > 0.5)) fail("brake_test_speed_mps", "must be > 0.5 m/s");
  if (!(max_settle_s >= 10.0)) fail("max_settle_s", "must be >= 10 s");
  if (!(physics_dt_s > 0.0 && physics_dt_s <= 0.01)) fail("physics_dt_s", "must be in (0, 0.01]");
}

IdentifyResult identify_calibration(const IdentifyOptions& o) {
  o.validate();
  Bench b(o);
  IdentifyResult r;
  // Throttle sweep: steady speed against throttle.
  for (int i = 0; i <= o.throttle_steps; ++i) {
    const double th = static_cast<double>(i) / o.throttle_steps;
    r.throttle_cmd.push_back(th);
    r.steady_speed_mps.push_back(steady_speed(b, th, o));
  }
  const double v_top = r.steady_speed_mps.back();
  if (!(v_top > 0.5))
    throw std::runtime_error("identify: the vehicle does not move at full throttle");
  std::vector<double> xs;
  double dead = 0.0;
  for (size_t i = 0; i < r.throttle_cmd.size(); ++i) {
    xs.push_back(r.steady_speed_mps[i] / v_top);
    if (r.steady_speed_mps[i] < 0.05) dead = r.throttle_cmd[i];
  }
  r.throttle = monotone_table(xs, r.throttle_cmd, dead);

  // Brake sweep from the test speed: the throttle that holds it, from the sweep.
  const double th_v0 = r.throttle(o.brake_test_speed_mps / v_top);
  for (int i = 0; i <= o.brake_steps; ++i) {
    const double br = static_cast<double>(i) / o.brake_steps;
    r.brake_cmd.push_back(br);
    r.decel_mps2.push_back(deceleration(b, br, th_v0, o));
  }
  const double a0 = r.decel_mps2.front(), a1 = r.decel_mps2.back();
  if (!(a1 > a0 + 0.05))
    throw std::runtime_error("identify: the brakes do not decelerate the vehicle");
  std::vector<double> bx;
  double bdead = 0.0;
  for (size_t i = 0; i < r.brake_cmd.size(); ++i) {
    bx.push_back((r.decel_mps2[i] - a0) / (a1 - a0));
    if (bx.back() < 0.01) bdead = r.brake_cmd[i];
  }
  r.brake = monotone_table(bx, r.brake_cmd, bdead);
  return r;
}

std::string calibration_yaml(const IdentifyResult& r, const IdentifyOptions& o) {
  std::ostringstream os;
  os << "# Calibration tables of " << o.vehicle << " on flat " << o.soil << ", written by\n"
     << "#   vcm identify --vehicle " << o.vehicle << " --soil " << o.soil << "\n"
     << "# from identification manoeuvres on the simulator. Regenerate rather than edit.\n"
     << "# throttle: demand (fraction of the top steady speed, " << r.steady_speed_mps.back()
     << " m/s) -> throttle command.\n"
     << "# brake: demand (fraction of the largest deceleration above coasting) -> brake command.\n"
     << "generated_by: vcm identify\n"
     << "vehicle: " << o.vehicle << "\n"
     << "soil: " << o.soil << "\n"
     << "throttle:\n  x: " << list(r.throttle.x(), "%.4f")
     << "\n  y: " << list(r.throttle.y(), "%.4f") << "\n"
     << "brake:\n  x: " << list(r.brake.x(), "%.4f") << "\n  y: " << list(r.brake.y(), "%.4f")
     << "\n"
     << "identification:\n"
     << "  throttle_cmd: " << list(r.throttle_cmd, "%.4f") << "\n"
     << "  steady_speed_mps: " << list(r.steady_speed_mps, "%.4f") << "\n"
     << "  brake_cmd: " << list(r.brake_cmd, "%.4f") << "\n"
     << "  decel_mps2: " << list(r.decel_mps2, "%.4f") << "\n";
  return os.str();
}

}  // namespace vcm::app
