#include "vcm/app/identify.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <iterator>
#include <limits>
#include <sstream>
#include <stdexcept>

#include <Eigen/Dense>

#include "vcm/core/validate.hpp"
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
  const check::Fields f("IdentifyOptions");
  (void)sim::vehicle_preset(vehicle);
  (void)sim::soil_by_name(soil);
  f.require(throttle_steps >= 4, "throttle_steps", "must be >= 4");
  f.require(brake_steps >= 4, "brake_steps", "must be >= 4");
  f.require(brake_test_speed_mps > 0.5, "brake_test_speed_mps", "must be > 0.5 m/s");
  f.require(max_settle_s >= 10.0, "max_settle_s", "must be >= 10 s");
  f.require(physics_dt_s > 0.0 && physics_dt_s <= 0.01, "physics_dt_s", "must be in (0, 0.01]");
  f.require(std::isfinite(speed_noise_mps) && speed_noise_mps >= 0.0, "speed_noise_mps",
            "must be >= 0 m/s");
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
  r.track_model = identify_track_model(r, o);
  return r;
}

namespace {

// Right-hand sides of the track model of TrackModelFit.
void track_model_rates(const TrackModelFit& m, double v, double d, double u, double bl, double br,
                       double* dv, double* dd) {
  const double sg = std::tanh(v / m.v_eps);
  *dv = m.k_u * u - m.c1 * v - (m.c0 + m.k_b * 0.5 * (bl + br)) * sg;
  *dd = m.k_d * (bl - br) * sg - m.c_d * d;
}

}  // namespace

TrackModelFit identify_track_model(const IdentifyResult& tab, const IdentifyOptions& o) {
  o.validate();
  TrackModelFit m;
  // A wide flat test ground: the sequence turns.
  sim::WorldSpec ws;
  ws.size_m = {6000.0, 6000.0};
  ws.default_soil = o.soil;
  const sim::World world(ws);
  sim::TrackedVehiclePlant plant(sim::vehicle_preset(o.vehicle), world);
  plant.reset({3000.0, 3000.0, 0.0}, Gear::kForward);
  // Deterministic sequence (xorshift64): 4 s holds of drive, coast, mean brake, differential
  // brake while driving, in proportions that keep the vehicle moving most of the time.
  uint64_t rng = 0x9E3779B97F4A7C15ull;
  auto uniform = [&rng]() {
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return static_cast<double>(rng >> 11) * (1.0 / 9007199254740992.0);
  };
  const int per_sample = static_cast<int>(std::lround(m.sample_s / o.physics_dt_s));
  const int samples_per_hold = static_cast<int>(std::lround(4.0 / m.sample_s));
  const int holds = 90;
  std::vector<double> vl, vr, du, dbl, dbr;
  for (int h = 0; h < holds; ++h) {
    double u = 0.0, bl = 0.0, br = 0.0;
    const double p = uniform();
    if (p < 0.35) {
      u = 0.15 + 0.8 * uniform();  // drive
    } else if (p < 0.45) {
      u = 0.0;  // coast
    } else if (p < 0.6) {
      bl = br = 0.6 * uniform();  // mean brake
    } else {
      u = 0.2 + 0.6 * uniform();  // drive and turn
      (uniform() < 0.5 ? bl : br) = 0.1 + 0.6 * uniform();
    }
    plant.command({tab.throttle(u), tab.brake(bl), tab.brake(br), Gear::kForward});
    for (int k = 0; k < samples_per_hold; ++k) {
      const sim::PlantState& s = plant.state();
      vl.push_back(s.v_l);
      vr.push_back(s.v_r);
      du.push_back(u);
      dbl.push_back(bl);
      dbr.push_back(br);
      for (int i = 0; i < per_sample; ++i) plant.step(o.physics_dt_s);
    }
  }
  const size_t n = vl.size();
  m.duration_s = n * m.sample_s;
  // Least squares on central differences (rows where the command did not change across the
  // difference, so that a step does not smear into the derivative).
  std::vector<Eigen::Vector4d> xm;
  std::vector<Eigen::Vector2d> xd;
  std::vector<double> ym, yd;
  for (size_t k = 1; k + 1 < n; ++k) {
    if (du[k - 1] != du[k + 1] || dbl[k - 1] != dbl[k + 1] || dbr[k - 1] != dbr[k + 1]) continue;
    const double v = 0.5 * (vl[k] + vr[k]), d = vr[k] - vl[k];
    const double av =
        (0.5 * (vl[k + 1] + vr[k + 1]) - 0.5 * (vl[k - 1] + vr[k - 1])) / (2.0 * m.sample_s);
    const double ad = ((vr[k + 1] - vl[k + 1]) - (vr[k - 1] - vl[k - 1])) / (2.0 * m.sample_s);
    const double sg = std::tanh(v / m.v_eps);
    xm.emplace_back(du[k], -v, -sg, -0.5 * (dbl[k] + dbr[k]) * sg);
    ym.push_back(av);
    xd.emplace_back((dbl[k] - dbr[k]) * sg, -d);
    yd.push_back(ad);
  }
  if (xm.size() < 100) throw std::runtime_error("identify: too few samples for the track model");
  Eigen::MatrixXd am(xm.size(), 4), ad(xd.size(), 2);
  Eigen::VectorXd bm(xm.size()), bd(xd.size());
  for (size_t i = 0; i < xm.size(); ++i) {
    am.row(i) = xm[i].transpose();
    bm(i) = ym[i];
    ad.row(i) = xd[i].transpose();
    bd(i) = yd[i];
  }
  const Eigen::Vector4d pm = am.colPivHouseholderQr().solve(bm);
  const Eigen::Vector2d pd = ad.colPivHouseholderQr().solve(bd);
  m.k_u = pm(0);
  m.c1 = pm(1);
  m.c0 = pm(2);
  m.k_b = pm(3);
  m.k_d = pd(0);
  m.c_d = pd(1);
  if (!(m.k_u > 0.0 && m.k_b > 0.0 && m.k_d > 0.0 && m.c1 > 0.0 && m.c_d > 0.0)) {
    throw std::runtime_error("identify: track model fit is degenerate (non-positive gain or drag)");
  }
  m.rms_mean_mps2 = std::sqrt((am * pm - bm).squaredNorm() / xm.size());
  m.rms_diff_mps2 = std::sqrt((ad * pd - bd).squaredNorm() / xd.size());
  // Validation: 1 s open-loop predictions (Euler at the sample step) from every 10th sample.
  const int horizon = static_cast<int>(std::lround(1.0 / m.sample_s));
  double se = 0.0;
  long cnt = 0;
  for (size_t k0 = 0; k0 + horizon < n; k0 += 10) {
    double v = 0.5 * (vl[k0] + vr[k0]), d = vr[k0] - vl[k0];
    for (int j = 0; j < horizon; ++j) {
      double dv, dd;
      const size_t k = k0 + j;
      track_model_rates(m, v, d, du[k], dbl[k], dbr[k], &dv, &dd);
      v += m.sample_s * dv;
      d += m.sample_s * dd;
    }
    const size_t k = k0 + horizon;
    const double el = (v - 0.5 * d) - vl[k], er = (v + 0.5 * d) - vr[k];
    se += el * el + er * er;
    cnt += 2;
  }
  m.rms_pred_1s_mps = std::sqrt(se / std::max<long>(cnt, 1));
  return m;
}

namespace {
// sign(x) (1 - (1 - exp(-|x|)) / |x|), continuous at 0 (slope 1/2).
double janosi_hanamoto(double x) {
  const double a = std::abs(x);
  const double f = a < 1e-6 ? 0.5 * a : 1.0 + std::expm1(-a) / a;
  return std::copysign(f, x);
}
}  // namespace

double ThrustSlipFit::traction(double slip) const {
  return mu * janosi_hanamoto(slip * contact_length_m / shear_modulus_m);
}

ThrustSlipFit fit_thrust_slip(const std::vector<double>& vg, const std::vector<double>& vl,
                              const std::vector<double>& vr, const std::vector<double>& acc,
                              double contact_length_m, double min_speed_mps) {
  if (vl.size() != vg.size() || vr.size() != vg.size() || acc.size() != vg.size()) {
    throw std::invalid_argument("fit_thrust_slip: the four series must have the same size");
  }
  if (!(contact_length_m > 0.0)) throw std::invalid_argument("fit_thrust_slip: L must be > 0");
  constexpr double kG = 9.81;
  std::vector<double> slip, y;
  for (size_t k = 0; k < vg.size(); ++k) {
    const double v = 0.5 * (vl[k] + vr[k]);
    if (!(std::abs(vg[k]) >= min_speed_mps) || !std::isfinite(v) || !std::isfinite(acc[k])) {
      continue;
    }
    const double i = (v - vg[k]) / std::max(std::abs(v), std::abs(vg[k]));
    if (std::abs(i) > 0.95) continue;
    slip.push_back(i);
    y.push_back(acc[k] / kG);
  }
  ThrustSlipFit f;
  f.contact_length_m = contact_length_m;
  f.samples = static_cast<long>(slip.size());
  if (slip.size() < 50) throw std::runtime_error("fit_thrust_slip: fewer than 50 usable samples");
  f.slip_min = *std::min_element(slip.begin(), slip.end());
  f.slip_max = *std::max_element(slip.begin(), slip.end());
  if (f.slip_max - f.slip_min < 0.005) {
    throw std::runtime_error("fit_thrust_slip: the slips span less than 0.005: no excitation");
  }
  // For a given K the model is linear in (mu, f_r).
  auto solve = [&](double k, double* mu, double* fr) {
    double s11 = 0, s12 = 0, s22 = 0, b1 = 0, b2 = 0;
    for (size_t j = 0; j < slip.size(); ++j) {
      const double h = janosi_hanamoto(slip[j] * contact_length_m / k);
      s11 += h * h;
      s12 -= h;
      s22 += 1.0;
      b1 += h * y[j];
      b2 -= y[j];
    }
    const double det = s11 * s22 - s12 * s12;
    if (!(std::abs(det) > 1e-12 * s11 * s22)) return std::numeric_limits<double>::infinity();
    *mu = (s22 * b1 - s12 * b2) / det;
    *fr = (s11 * b2 - s12 * b1) / det;
    double r2 = 0.0;
    for (size_t j = 0; j < slip.size(); ++j) {
      const double e = *mu * janosi_hanamoto(slip[j] * contact_length_m / k) - *fr - y[j];
      r2 += e * e;
    }
    return r2;
  };
  double best = std::numeric_limits<double>::infinity(), best_lk = 0.0;
  const double lo = std::log(1e-3), hi = std::log(0.5);
  constexpr int kGrid = 60;
  for (int g = 0; g <= kGrid; ++g) {
    const double lk = lo + (hi - lo) * g / kGrid;
    double mu = 0, fr = 0;
    const double r2 = solve(std::exp(lk), &mu, &fr);
    if (r2 < best) {
      best = r2;
      best_lk = lk;
    }
  }
  if (!std::isfinite(best)) throw std::runtime_error("fit_thrust_slip: degenerate at every K");
  // Golden-section refinement in log K around the best grid point.
  double a = std::max(lo, best_lk - (hi - lo) / kGrid),
         b = std::min(hi, best_lk + (hi - lo) / kGrid);
  const double phi = 0.5 * (std::sqrt(5.0) - 1.0);
  double mu = 0, fr = 0;
  for (int it = 0; it < 40; ++it) {
    const double c = b - phi * (b - a), d = a + phi * (b - a);
    if (solve(std::exp(c), &mu, &fr) < solve(std::exp(d), &mu, &fr)) {
      b = d;
    } else {
      a = c;
    }
  }
  f.shear_modulus_m = std::exp(0.5 * (a + b));
  const double r2 = solve(f.shear_modulus_m, &mu, &fr);
  f.mu = mu;
  f.rolling_coeff = fr;
  f.rms_mps2 = kG * std::sqrt(r2 / static_cast<double>(slip.size()));
  return f;
}

ThrustSlipFit identify_thrust_slip(const IdentifyOptions& o) {
  o.validate();
  Bench b(o);
  const sim::VehicleParams& vp = sim::vehicle_preset(o.vehicle);
  b.plant.reset({10.0, 100.0, 0.0}, Gear::kForward);
  // (throttle, brake of both tracks, seconds): accelerations from low speed at several
  // throttles (the high slips), coasting, and brake applications (the negative ones).
  struct Hold {
    double throttle, brake, s;
  };
  const Hold seq[] = {{1.0, 0.0, 12.0}, {0.0, 0.0, 3.0}, {0.0, 0.4, 2.0},  {0.5, 0.0, 6.0},
                      {0.0, 0.8, 1.2},  {1.0, 0.0, 8.0}, {0.3, 0.0, 5.0},  {0.0, 0.25, 2.5},
                      {0.8, 0.0, 6.0},  {0.0, 1.0, 1.0}, {0.0, 0.0, 2.0},  {1.0, 0.0, 8.0},
                      {0.0, 0.6, 1.5},  {0.7, 0.0, 6.0}, {0.0, 0.15, 4.0}, {1.0, 0.0, 4.0}};
  constexpr double kSample = 0.05;
  const int per_sample = static_cast<int>(std::lround(kSample / o.physics_dt_s));
  std::vector<double> vg, vl, vr, cmd;
  for (size_t h = 0; h < std::size(seq); ++h) {
    b.plant.command({seq[h].throttle, seq[h].brake, seq[h].brake, Gear::kForward});
    const int n = static_cast<int>(std::lround(seq[h].s / kSample));
    for (int k = 0; k < n; ++k) {
      const sim::PlantState& s = b.plant.state();
      vg.push_back(s.vx);
      vl.push_back(s.v_l);
      vr.push_back(s.v_r);
      cmd.push_back(static_cast<double>(h));
      for (int i = 0; i < per_sample; ++i) b.plant.step(o.physics_dt_s);
    }
  }
  // The measurements: the speeds with their noise (xorshift64 and Box-Muller: deterministic).
  uint64_t rng = 0x2545F4914F6CDD1Dull;
  auto uniform = [&rng]() {
    rng ^= rng << 13;
    rng ^= rng >> 7;
    rng ^= rng << 17;
    return (static_cast<double>(rng >> 11) + 0.5) * (1.0 / 9007199254740992.0);
  };
  auto noise = [&]() {
    const double u1 = uniform(), u2 = uniform();
    return o.speed_noise_mps * std::sqrt(-2.0 * std::log(u1)) *
           std::cos(2.0 * 3.14159265358979323846 * u2);
  };
  for (size_t k = 0; k < vg.size(); ++k) {
    vg[k] += noise();
    vl[k] += noise();
    vr[k] += noise();
  }
  // The acceleration by central differences over one sample, within a hold.
  constexpr int kHalf = 1;
  std::vector<double> g, l, r, a;
  for (size_t k = kHalf; k + kHalf < vg.size(); ++k) {
    if (cmd[k - kHalf] != cmd[k + kHalf]) continue;
    g.push_back(vg[k]);
    l.push_back(vl[k]);
    r.push_back(vr[k]);
    a.push_back((vg[k + kHalf] - vg[k - kHalf]) / (2.0 * kHalf * kSample));
  }
  return fit_thrust_slip(g, l, r, a, vp.contact_length_m);
}

std::string thrust_slip_yaml(const ThrustSlipFit& f, const IdentifyOptions& o) {
  char buf[640];
  std::snprintf(buf, sizeof buf,
                "# Thrust-slip curve of %s on flat %s, written by\n"
                "#   vcm identify --thrust-slip --vehicle %s --soil %s\n"
                "# from an excitation manoeuvre on the simulator (docs/MPC.md): in straight\n"
                "# driving dV/dt / g = mu JH(i L / K) - f_r.\n"
                "thrust_slip:\n"
                "  vehicle: %s\n"
                "  soil: %s\n"
                "  speed_noise_mps: %.4g\n"
                "  mu: %.6g\n"
                "  shear_modulus_m: %.6g\n"
                "  rolling_coeff: %.6g\n"
                "  contact_length_m: %.6g\n"
                "  slip_range: [%.4f, %.4f]\n"
                "  samples: %ld\n"
                "  rms_mps2: %.4g\n",
                o.vehicle.c_str(), o.soil.c_str(), o.vehicle.c_str(), o.soil.c_str(),
                o.vehicle.c_str(), o.soil.c_str(), o.speed_noise_mps, f.mu, f.shear_modulus_m,
                f.rolling_coeff, f.contact_length_m, f.slip_min, f.slip_max, f.samples, f.rms_mps2);
  return buf;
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
  const TrackModelFit& m = r.track_model;
  char buf[64];
  auto num = [&buf](double v) {
    std::snprintf(buf, sizeof buf, "%.5g", v);
    return std::string(buf);
  };
  os << "# track_model: the MPC's track-speed model, least squares on " << num(m.duration_s)
     << " s of throttle and\n"
     << "# brake steps sampled at " << num(m.sample_s)
     << " s; u, b_l, b_r are demands (inputs of the tables above),\n"
     << "# V = (V_L + V_R)/2, D = V_R - V_L [m/s], sigma = tanh(V / v_eps):\n"
     << "#   dV/dt = k_u u - c1 V - (c0 + k_b (b_l + b_r)/2) sigma\n"
     << "#   dD/dt = k_d (b_l - b_r) sigma - c_d D\n"
     << "track_model:\n"
     << "  k_u: " << num(m.k_u) << "\n"
     << "  c1: " << num(m.c1) << "\n"
     << "  c0: " << num(m.c0) << "\n"
     << "  k_b: " << num(m.k_b) << "\n"
     << "  k_d: " << num(m.k_d) << "\n"
     << "  c_d: " << num(m.c_d) << "\n"
     << "  v_eps: " << num(m.v_eps) << "\n"
     << "  fit:\n"
     << "    rms_mean_mps2: " << num(m.rms_mean_mps2) << "\n"
     << "    rms_diff_mps2: " << num(m.rms_diff_mps2) << "\n"
     << "    rms_pred_1s_mps: " << num(m.rms_pred_1s_mps) << "\n";
  return os.str();
}

}  // namespace vcm::app
