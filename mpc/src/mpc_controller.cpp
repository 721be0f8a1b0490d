#include "vcm/mpc/mpc_controller.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>

#include <pthread.h>
#include <sched.h>

#include <condition_variable>
#include <mutex>
#include <system_error>
#include <thread>

#include "vcm/core/error.hpp"
#include "vcm/core/units.hpp"
#include "vcm/core/yaml_config.hpp"

namespace vcm::mpc {

using control::ControlInput;
using control::ControlOutput;
using control::ControlStatus;

// The reference path with its cumulative lengths, and the progress along it.
struct MpcController::PathCache {
  const Path* path = nullptr;
  uint64_t revision = 0;  ///< ControlInput::path_revision the cache was built for
  bool bound = false;
  size_t size = 0;
  std::vector<double> cum;
  double s = 0.0;  ///< arc length of the current reference [m]
  bool have_s = false;
  double cross_track = 0.0, heading_error = 0.0;  ///< of the current pose [m], [rad]
  bool past_end = false;                          ///< the pose is beyond the last point

  // Rebuilds when the path changed: another revision (a new plan), or another object.
  void bind(const Path& p, uint64_t rev) {
    // The size too: a caller that edits a path in place without a new revision must not make
    // the cache read past its end.
    if (bound && path == &p && revision == rev && size == p.points.size()) return;
    path = &p;
    revision = rev;
    bound = true;
    size = p.points.size();
    cum.assign(size, 0.0);
    for (size_t i = 1; i < size; ++i) cum[i] = cum[i - 1] + (p.points[i] - p.points[i - 1]).norm();
    have_s = false;
    corners.clear();
    corner_turn.clear();
    for (size_t i = 1; i + 1 < size; ++i) {
      const Vec2 a = p.points[i] - p.points[i - 1], b = p.points[i + 1] - p.points[i];
      if (a.norm() < 1e-6 || b.norm() < 1e-6) continue;
      const double turn = std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b));
      if (std::abs(turn) >= corner_min_turn) {
        corners.push_back(i);
        corner_turn.push_back(turn);
      }
    }
  }
  double corner_min_turn = 0.5;     ///< [rad]
  std::vector<size_t> corners;      ///< vertices where the path turns by corner_min_turn or more
  std::vector<double> corner_turn;  ///< their signed turns [rad], CCW positive
  double length() const { return cum.empty() ? 0.0 : cum.back(); }
  // Closest point to q on the segments overlapping [s_lo, s_hi]: arc length, point, tangent.
  double project(const Eigen::Vector2d& q, double s_lo, double s_hi, Eigen::Vector2d* pt,
                 double* heading) const {
    const std::vector<Vec2>& P = path->points;
    double best = std::numeric_limits<double>::infinity(), best_s = s_lo;
    size_t best_i = size, prev_i = size;  // size: none
    for (size_t i = 0; i + 1 < size; ++i) {
      if (cum[i + 1] < s_lo || cum[i] > s_hi) continue;
      const Eigen::Vector2d a = P[i], d = P[i + 1] - P[i];
      const double len2 = d.squaredNorm();
      if (len2 < 1e-12) continue;
      const double len = std::sqrt(len2);
      const double lo = std::clamp((s_lo - cum[i]) / len, 0.0, 1.0);
      const double hi = std::clamp((s_hi - cum[i]) / len, 0.0, 1.0);
      const double t = std::clamp((q - a).dot(d) / len2, lo, hi);
      const Eigen::Vector2d c = a + t * d;
      const double dist = (q - c).squaredNorm();
      // A tie with the segment just before (their shared vertex, nearest to both) goes to the
      // later one: past a vertex the next segment is the reference.
      const bool next_at_vertex = best_i == prev_i && best_i != size && dist <= best + 1e-9;
      prev_i = i;
      if (dist < best || next_at_vertex) {
        best = dist;
        best_i = i;
        best_s = cum[i] + t * len;
        *pt = c;
        *heading = std::atan2(d.y(), d.x());
      }
    }
    if (!std::isfinite(best)) {  // degenerate: hold the nearest vertex
      *pt = P.back();
      *heading = 0.0;
      return best_s;
    }
    return best_s;
  }
};

// One solve at a time on a thread of its own, started by the first launch (so it inherits the
// control thread's scheduling, then steps one priority below a real-time one). The job's
// parameters and guess are copied in, the result swapped out: no allocation once the sizes
// have settled.
class MpcController::Ahead {
 public:
  struct Job {
    double t = 0.0;           ///< the control step it is for [s]
    uint64_t generation = 0;  ///< the controller's restarts when it was launched
    int dir = 1;
    const Path* path = nullptr;    ///< ControlInput::path (compared, never read)
    const GridMap* map = nullptr;  ///< ControlInput::map (compared, never read)
    uint64_t revision = 0;         ///< ControlInput::path_revision
    OcpParameters params;
    WarmStart guess;
    double budget_s = 0.0;
    int max_iterations = -1;
    SolveResult result;
  };

  explicit Ahead(MpcSolver* solver) : solver_(solver) {}
  ~Ahead() {
    {
      std::lock_guard<std::mutex> lk(m_);
      quit_ = true;
    }
    cv_.notify_all();
    if (thread_.joinable()) thread_.join();
  }

  /// A job is in flight or done and not yet taken.
  bool pending() const { return pending_; }

  /// Waits for the job in flight (its own time budget bounds the wait) and hands it over; the
  /// caller reads it until the next launch().
  Job& take() {
    std::unique_lock<std::mutex> lk(m_);
    cv_.wait(lk, [&] { return !busy_; });
    pending_ = false;
    return job_;
  }

  /// Fills the job (launch's caller) and starts it: waits for a job still in flight first.
  Job& prepare() {
    take();
    return job_;
  }
  /// False when the thread cannot be started (the caller then solves in the step).
  bool start() {
    if (!thread_.joinable()) {
      try {
        thread_ = std::thread([this] { run(); });
      } catch (const std::system_error&) {
        return false;
      }
    }
    {
      std::lock_guard<std::mutex> lk(m_);
      busy_ = true;
      pending_ = true;
    }
    cv_.notify_all();
    return true;
  }

 private:
  void run() {
    // Below the control thread, so that its step preempts a solve on the same core (at the
    // lowest real-time priority: a normal thread).
    int policy = 0;
    sched_param sp{};
    if (pthread_getschedparam(pthread_self(), &policy, &sp) == 0 &&
        (policy == SCHED_FIFO || policy == SCHED_RR)) {
      if (sp.sched_priority > sched_get_priority_min(policy)) {
        --sp.sched_priority;
        pthread_setschedparam(pthread_self(), policy, &sp);
      } else {
        sp.sched_priority = 0;
        pthread_setschedparam(pthread_self(), SCHED_OTHER, &sp);
      }
    }
    std::unique_lock<std::mutex> lk(m_);
    for (;;) {
      cv_.wait(lk, [&] { return busy_ || quit_; });
      if (quit_) return;
      lk.unlock();
      job_.result = solver_->solve(job_.params, &job_.guess, job_.budget_s, job_.max_iterations);
      lk.lock();
      busy_ = false;
      cv_.notify_all();
    }
  }

  MpcSolver* solver_;
  std::thread thread_;
  std::mutex m_;
  std::condition_variable cv_;
  bool busy_ = false;  ///< the thread is solving job_ (guarded by m_)
  bool quit_ = false;
  bool pending_ = false;  ///< control thread only
  Job job_;
};

void MpcControllerOptions::validate() const {
  auto fail = [](const char* f, const char* w) {
    throw std::invalid_argument(std::string("MpcControllerOptions.") + f + ": " + w);
  };
  if (backend != "ipopt" && backend != "nlopt") fail("backend", "must be ipopt or nlopt");
  ocp.validate();
  solver.validate();
  track_model.validate();
  if (!(std::isfinite(budget_fraction) && budget_fraction > 0.0 && budget_fraction <= 20.0)) {
    fail("budget_fraction", "must be in (0, 20] (above 1 only for tests)");
  }
  if (max_failures < 1) fail("max_failures", "must be >= 1");
  if (step_max_iterations < 0 || step_max_iterations > solver.max_iterations) {
    fail("step_max_iterations", "must be in [0, max_iterations] (0: off)");
  }
  if (!(std::isfinite(usable_violation) && usable_violation >= 0.0 && usable_violation <= 0.1)) {
    fail("usable_violation", "must be in [0, 0.1] (0: off)");
  }
  if (!(std::isfinite(very_small_speed_mps) && very_small_speed_mps >= 0.0)) {
    fail("very_small_speed_mps", "must be >= 0");
  }
  if (!(std::isfinite(max_state_age_s) && max_state_age_s > 0.0)) {
    fail("max_state_age_s", "must be > 0");
  }
  if (!(std::isfinite(min_clearance_m) && min_clearance_m >= 0.0 &&
        min_clearance_m <= ocp.clearance_m)) {
    fail("min_clearance_m", "must be in [0, ocp.clearance_m]");
  }
  if (!(slip_min < slip_max && slip_min >= -1.0 && slip_max < 0.95)) {
    fail("slip_min/slip_max", "must satisfy -1 <= slip_min < slip_max < 0.95");
  }
  if (!(std::isfinite(disturbance_tau_s) && disturbance_tau_s >= 0.0)) {
    fail("disturbance_tau_s", "must be >= 0 (0: no observer)");
  }
  adapt.validate();
  turn_slip.validate();
  if (!(std::isfinite(dead_reckoning_sigma_m) && dead_reckoning_sigma_m > 0.0)) {
    fail("dead_reckoning_sigma_m", "must be > 0 [m]");
  }
  if (!(dead_reckoning_min_scale >= 0.0 && dead_reckoning_min_scale <= 1.0)) {
    fail("dead_reckoning_min_scale", "must be in [0, 1]");
  }
  if (!(std::isfinite(disturbance_max_mps2) && disturbance_max_mps2 >= 0.0)) {
    fail("disturbance_max_mps2", "must be >= 0");
  }
  if (!(std::isfinite(corner_min_turn_rad) && corner_min_turn_rad > 0.0 &&
        corner_min_turn_rad <= kPi)) {
    fail("corner_min_turn_rad", "must be in (0, pi]");
  }
  if (!(std::isfinite(max_model_slip) && max_model_slip > 0.0 && max_model_slip <= slip_max)) {
    fail("max_model_slip", "must be in (0, slip_max]");
  }
  if (!(std::isfinite(max_cross_track_m) && max_cross_track_m > 0.0)) {
    fail("max_cross_track_m", "must be > 0");
  }
  if (!(std::isfinite(max_heading_error_rad) && max_heading_error_rad > 0.0 &&
        max_heading_error_rad <= kPi)) {
    fail("max_heading_error_rad", "must be in (0, pi]");
  }
  if (!(std::isfinite(stall_speed_mps) && stall_speed_mps > 0.0)) {
    fail("stall_speed_mps", "must be > 0");
  }
  if (!(std::isfinite(stall_time_s) && stall_time_s > 0.0)) fail("stall_time_s", "must be > 0");
  if (!(std::isfinite(stall_handover_s) && stall_handover_s > 0.0)) {
    fail("stall_handover_s", "must be > 0");
  }
  auto positive = [](double v) { return std::isfinite(v) && v > 0.0; };
  if (!positive(contact_length_m)) fail("contact_length_m", "must be > 0 [m]");
  if (!positive(ground_shear_modulus_m)) fail("ground_shear_modulus_m", "must be > 0 [m]");
  if (!positive(turn_resistance_ratio)) fail("turn_resistance_ratio", "must be > 0");
  if (!(positive(traction_use_max) && traction_use_max <= 1.0)) {
    fail("traction_use_max", "must be in (0, 1]");
  }
  if (!(std::isfinite(pivot_rate_radps) && pivot_rate_radps >= 0.0)) {
    fail("pivot_rate_radps", "must be >= 0 [rad/s]");
  }
  if (!positive(min_turn_radius_m)) fail("min_turn_radius_m", "must be > 0 [m]");
  if (!(std::isfinite(ground_slip_tau_s) && ground_slip_tau_s >= 0.0)) {
    fail("ground_slip_tau_s", "must be >= 0 [s]");
  }
  if (!(std::isfinite(ground_min_speed_mps) && ground_min_speed_mps >= 0.0)) {
    fail("ground_min_speed_mps", "must be >= 0 [m/s]");
  }
  if (!(std::isfinite(ground_max_yaw_rate_radps) && ground_max_yaw_rate_radps >= 0.0)) {
    fail("ground_max_yaw_rate_radps", "must be >= 0 [rad/s]");
  }
  if (!(std::isfinite(turn_decel_mps2) && turn_decel_mps2 >= 0.0)) {
    fail("turn_decel_mps2", "must be >= 0 [m/s^2]");
  }
  if (!(std::isfinite(speed_floor_window_s) && speed_floor_window_s > 0.0)) {
    fail("speed_floor_window_s", "must be > 0 [s]");
  }
  if (!(std::isfinite(turn_max_model_slip) && turn_max_model_slip >= max_model_slip &&
        turn_max_model_slip <= 1.0)) {
    fail("turn_max_model_slip", "must be in [max_model_slip, 1]");
  }
  rule.validate();
}

MpcController::MpcController(MpcControllerOptions options)
    : Controller(control::InputLimits{(options.validate(), options).max_state_age_s,
                                      10.0 * options.ocp.max_speed_mps}),
      opt_(std::move(options)) {
  ocp_ = std::make_unique<Ocp>(opt_.ocp, opt_.track_model);
  solver_ = make_solver(opt_.backend, *ocp_, opt_.solver);
  if (opt_.solve_ahead) ahead_ = std::make_unique<Ahead>(solver_.get());
  control::RuleControllerOptions ro = opt_.rule;
  if (!ro.throttle_table) ro.throttle_table = opt_.throttle_table;
  if (!ro.brake_table) ro.brake_table = opt_.brake_table;
  rule_ = std::make_unique<control::RuleController>(ro);
  path_ = std::make_unique<PathCache>();
  path_->corner_min_turn = opt_.corner_min_turn_rad;
  params_.resize(ocp_->horizon());
  if (opt_.adapt_track_model) {
    const TrackModel& m = opt_.track_model;
    fit_ = std::make_unique<TrackModelAdapter>(opt_.adapt, m.k_d, m.c_d, m.v_eps);
  }
  if (opt_.turn_slip_model) turn_fit_ = std::make_unique<TurnSlipFit>(opt_.turn_slip);
}

MpcController::~MpcController() = default;

void MpcController::reset() {
  restart();
  solver_->reset();
  dist_ = 0.0;
  if (fit_) fit_->reset();
  if (turn_fit_) turn_fit_->reset();
  stall_until_ = -1.0;
  ground_slip_ = 0.0;
  v_recent_ = 0.0;
  v_recent_t_ = 0.0;
}

double MpcController::traction_use() const {
  // Janosi-Hanamoto over the contact length at slip i: F / F_max = 1 - (1 - exp(-x)) / x,
  // x = i L / K.
  const double x = ground_slip_ * opt_.contact_length_m / opt_.ground_shear_modulus_m;
  if (x < 1e-6) return 0.5 * x;
  return 1.0 + std::expm1(-x) / x;
}

bool MpcController::pivot_allowed() const {
  // A pivot (radius 0) needs the outer track's reserve B (F_max - R) to overcome the turning
  // moment mu_t W L / (4 * 0.925) (Wong's mu(R) at R = 0). With mu_t = r 2 F_max / W and the
  // straight-driving use u = R / F_max: u + r L / (2 B 0.925) <= u_max.
  const double need =
      opt_.turn_resistance_ratio * opt_.contact_length_m / (2.0 * opt_.ocp.track_gauge_m * 0.925);
  return traction_use() + need <= opt_.traction_use_max;
}

void MpcController::observe_ground(const ControlInput& in) {
  // The straight-driving slip: the mean of the two tracks while the vehicle drives straight (in
  // a turn the outer track's slip is the turn's, not the ground's).
  const VehicleState& st = in.state;
  if (0.5 * (std::abs(st.v_l) + std::abs(st.v_r)) < opt_.ground_min_speed_mps) return;
  if (std::abs(st.wz) > opt_.ground_max_yaw_rate_radps) return;
  const double i = std::clamp(0.5 * (st.slip_l + st.slip_r), 0.0, 1.0);
  const double a =
      opt_.ground_slip_tau_s > 0.0 ? std::min(1.0, in.dt / opt_.ground_slip_tau_s) : 1.0;
  ground_slip_ += a * (i - ground_slip_);
}

void MpcController::restart() {
  ++generation_;  // a solve in flight is for a step that will not come
  rule_->reset();
  have_good_ = have_warm_ = have_cont_ = false;
  failures_ = 0;
  drive_ = Drive::kMpc;
  handover_ = Handover::kNone;
  drive_reason_.clear();
  u_applied_.setZero();
  path_->have_s = false;
  last_ = SolveResult{};
  have_prev_ = false;
  stall_s_ = 0.0;
  off_path_ = false;
  corner_slip_ = false;
  params_.speed_floor = 0.0;
}

void MpcController::do_take_over(const ControlInput& in, const DbwCommand& applied) {
  restart();
  rule_->take_over(in, applied);
  if (!opt_.throttle_table || !opt_.brake_table) return;
  const int dir = in.setpoints.speed_mps < 0.0 ? -1 : 1;
  direction_ = dir;
  double bl = opt_.brake_table->inverse(applied.brake_l);
  double br = opt_.brake_table->inverse(applied.brake_r);
  if (dir < 0) std::swap(bl, br);
  const double th = applied.throttle > 0.0 ? opt_.throttle_table->inverse(applied.throttle) : 0.0;
  u_applied_ = InputVec(th, bl, br).cwiseMax(0.0).cwiseMin(1.0);
}

void MpcController::observe_disturbance(const ControlInput& in, int dir) {
  const VehicleState& st = in.state;
  StateVec s;
  s << st.pose.x, st.pose.y, dir > 0 ? st.pose.yaw : wrap_angle(st.pose.yaw + kPi),
      dir > 0 ? st.v_l : -st.v_r, dir > 0 ? st.v_r : -st.v_l;
  const double dt = in.t - t_prev_;
  // Near standstill the model's resistance term (tanh(V / v_eps)) does not hold the plant's
  // static resistance: the observer is held there (the stall watchdog covers a stall).
  const double v_then = 0.5 * (s_prev_(3) + s_prev_(4));
  if (have_prev_ && opt_.disturbance_tau_s > 0.0 && dt > 0.0 && dt <= 0.5 &&
      std::abs(v_then) >= ocp_->model().v_eps) {
    // Residual of the measured mean track-speed change against the model under the last
    // command. (The differential D is not observed: on mud one spinning track makes its
    // residual swing between the bounds, and the slips already carry the yaw mismatch.)
    const double f = ocp_->track_model_rates(s_prev_, u_applied_)(0);
    const double r = (0.5 * (s(3) + s(4)) - v_then) / dt - f;
    dist_ += std::min(1.0, dt / opt_.disturbance_tau_s) * (r - dist_);
    dist_ = std::clamp(dist_, -opt_.disturbance_max_mps2, opt_.disturbance_max_mps2);
  }
  // The D response to the last command's brake difference, for the track model fit.
  if (fit_ && have_prev_ && dt <= 0.5) {
    fit_->add(s_prev_(4) - s_prev_(3), v_then, u_applied_(1) - u_applied_(2), s(4) - s(3), dt);
  }
  if (turn_fit_) {
    turn_fit_->add(dir > 0 ? st.slip_l : st.slip_r, dir > 0 ? st.slip_r : st.slip_l, s(3), s(4),
                   in.dt);
  }
  s_prev_ = s;
  t_prev_ = in.t;
  have_prev_ = true;
}

ControlOutput MpcController::run_rule(const ControlInput& in, int dir, Handover why,
                                      std::string reason) {
  // A hand-over is bumpless: the rule controller takes over from the last command sent (its
  // integrators preset from it), as when the selector switches controllers; but not from the
  // throttle that spun a track, which it starts afresh from.
  if (drive_ != Drive::kRule && why == Handover::kSpinningTrack) {
    rule_->reset();
  } else if (drive_ != Drive::kRule) {
    rule_->take_over(in, command_of(u_applied_, dir));
  }
  drive_ = Drive::kRule;
  handover_ = why;
  drive_reason_ = reason;
  ControlOutput out = rule_->update(in);
  // Keep the rate limits and the observer meaningful: the demands of this command.
  double bl = opt_.brake_table->inverse(out.command.brake_l);
  double br = opt_.brake_table->inverse(out.command.brake_r);
  if (dir < 0) std::swap(bl, br);
  u_applied_ = InputVec(opt_.throttle_table->inverse(out.command.throttle), bl, br);
  out.reason = reason + (out.reason.empty() ? "" : " (" + out.reason + ")");
  if (out.status == ControlStatus::kOk) out.status = ControlStatus::kFallback;
  return out;
}

ControlOutput MpcController::finish(const InputVec& u, int dir, ControlStatus st, Drive drive,
                                    std::string reason) {
  u_applied_ = u.cwiseMax(0.0).cwiseMin(1.0);
  drive_ = drive;
  handover_ = Handover::kNone;
  drive_reason_ = reason;
  ControlOutput out;
  out.status = st;
  out.reason = std::move(reason);
  out.command = command_of(u_applied_, dir);
  return out;
}

DbwCommand MpcController::command_of(const InputVec& u, int dir) const {
  double bl = u(1), br = u(2);
  if (dir < 0) std::swap(bl, br);  // the travel frame is the vehicle turned by pi
  DbwCommand c;
  c.throttle = (*opt_.throttle_table)(u(0));
  c.brake_l = (*opt_.brake_table)(bl);
  c.brake_r = (*opt_.brake_table)(br);
  c.gear = dir > 0 ? Gear::kForward : Gear::kReverse;
  return c;
}

bool MpcController::build_parameters(const ControlInput& in, int dir, const WarmStart* warm,
                                     WarmStart* guess) {
  const VehicleState& st = in.state;
  const int n = ocp_->horizon();
  const double h = opt_.ocp.step_s;
  OcpParameters& p = params_;
  p.resize(n);
  // The travel frame: reversing is forward driving of the vehicle turned by pi, tracks swapped.
  const double sl = std::clamp(st.slip_l, opt_.slip_min, opt_.slip_max);
  const double sr = std::clamp(st.slip_r, opt_.slip_min, opt_.slip_max);
  const double ss = std::clamp(st.slip_s, -0.5, 0.5);
  const double yaw = dir > 0 ? st.pose.yaw : wrap_angle(st.pose.yaw + kPi);
  p.s0 << st.pose.x, st.pose.y, yaw, dir > 0 ? st.v_l : -st.v_r, dir > 0 ? st.v_r : -st.v_l;
  p.slip_l = dir > 0 ? sl : sr;
  p.slip_r = dir > 0 ? sr : sl;
  p.slip_s = ss;
  p.yaw_slip_gain = 0.0;
  if (turn_fit_) {
    // The turn's part of the slip difference, kappa r, goes with the planned track speeds; the
    // rest (delta) is held. At s0 the model's yaw rate is the held slips' (file comment of
    // ocp.hpp).
    const double vl = p.s0(3), vr = p.s0(4), v = 0.5 * (vl + vr);
    const double kappa = turn_fit_->gain();
    const double di = p.slip_r - p.slip_l - kappa * turn_fit_->ratio(vl, vr);
    const double im = 0.5 * (p.slip_l + p.slip_r);
    p.slip_l = std::clamp(im - 0.5 * di, opt_.slip_min, opt_.slip_max);
    p.slip_r = std::clamp(im + 0.5 * di, opt_.slip_min, opt_.slip_max);
    const double g = kappa * std::max(v, 0.0) / std::hypot(v, opt_.turn_slip.v_soft_mps);
    p.yaw_slip_gain = std::min(g, 0.8 * std::min(1.0 - p.slip_l, 1.0 - p.slip_r));
  }
  p.roll = std::clamp(st.roll, -0.7, 0.7);
  p.pitch = std::clamp(st.pitch, -0.7, 0.7);
  p.u_prev = u_applied_;
  p.v_ref = std::min(std::abs(in.setpoints.speed_mps), opt_.ocp.max_speed_mps);
  // Before the rollout below: it must not predict with the previous step's disturbance and
  // fitted scales (after a reset they would be a reset controller's memory).
  complete_parameters(st);
  // The nominal trajectory: the warm start, or a rollout at the input that holds v_ref.
  if (warm) {
    *guess = *warm;
    // The estimate's yaw is wrapped to (-pi, pi], the shifted solution's is continuous: where
    // the yaw crossed +-pi since, the whole warm start turns by the same 2 pi (the dynamics do
    // not change with it), or it would start every stage a full turn from the reference.
    const double turns = std::round((p.s0(2) - guess->primal.states[0](2)) / (2.0 * kPi));
    if (std::isfinite(turns) && turns != 0.0) {
      for (StateVec& x : guess->primal.states) x(2) += 2.0 * kPi * turns;
    }
    guess->primal.states[0] = p.s0;
  } else {
    const TrackModel& m = opt_.track_model;
    InputVec u0((m.c1 * p.v_ref + m.c0) / m.k_u, 0.0, 0.0);
    u0 = u0.cwiseMax(0.0).cwiseMin(1.0);
    guess->primal.resize(n);
    guess->lambda.clear();
    guess->z_lower.clear();
    guess->z_upper.clear();
    // Ramp from the previous command within the rate limits.
    InputVec prev = p.u_prev;
    const InputVec lim(opt_.ocp.rate_throttle_per_s * h, opt_.ocp.rate_brake_per_s * h,
                       opt_.ocp.rate_brake_per_s * h);
    for (int k = 0; k < n; ++k) {
      prev = prev + (u0 - prev).cwiseMax(-lim).cwiseMin(lim);
      guess->primal.inputs[k] = prev;
    }
    ocp_->rollout(guess->primal.inputs, p, &guess->primal.states);
  }
  // Reference: project the nominal positions onto the path, monotone in arc length.
  const Path& path = *in.path;
  path_->bind(path, in.path_revision);
  const Eigen::Vector2d q0(st.pose.x, st.pose.y);
  Eigen::Vector2d pt = q0;
  double head = 0.0;
  if (!path_->have_s) {
    path_->s = path_->project(q0, 0.0, path_->length(), &pt, &head);
    path_->have_s = true;
  } else {
    path_->s = path_->project(q0, path_->s - 2.0, path_->s + 15.0, &pt, &head);
  }
  // The distance to the path (signed: left positive), not the normal component: past a vertex
  // the projection is clamped there and the normal component stays near zero.
  const Eigen::Vector2d off = q0 - pt;
  path_->cross_track =
      std::copysign(off.norm(), Eigen::Vector2d(-std::sin(head), std::cos(head)).dot(off));
  path_->heading_error = wrap_angle(yaw - head);
  // Beyond the path's end (a waypoint passed wide): the tangent's extension is no reference.
  path_->past_end = path_->s >= path_->length() - 1e-6 &&
                    Eigen::Vector2d(std::cos(head), std::sin(head)).dot(q0 - pt) > 0.5;
  const double head0 = head;  // the path's heading at the vehicle
  double s_prev = path_->s;
  double s_from = path_->s;
  double turn_ahead = 0.0;  // the largest heading change of the path over the horizon
  double unwrap_ref = yaw;
  const double step_max = 2.0 * h * std::max(opt_.ocp.max_speed_mps, 1.0) + 1.0;
  for (int k = 0; k < n; ++k) {
    const StateVec& sn = guess->primal.states[k + 1];
    const Eigen::Vector2d q(sn(0), sn(1));
    const double s = path_->project(q, s_prev, s_prev + step_max, &pt, &head);
    s_prev = s;
    p.ref_point[k] = pt;
    // The normal is the direction from the reference point to the nominal position (the
    // segment's normal where the projection falls inside a segment). Where the projection is
    // clamped (at a vertex on the outside of a corner, or at the window's end), the segment's
    // normal would measure the offset to that segment's line extended past the clamp, and a plan
    // could follow the next leg's line backwards, away from the corner, at no cost. Not at the
    // path's end: there the last leg's line extended is the reference (arrival is guidance's,
    // and a point there would pull every plan to a stop on it).
    const Eigen::Vector2d nrm(-std::sin(head), std::cos(head));
    const Eigen::Vector2d dq = q - pt;
    const double dn = dq.norm();
    const bool at_end = s >= path_->length() - 1e-9;
    p.ref_normal[k] = dn > 1e-3 && !at_end ? (dq.dot(nrm) >= 0.0 ? 1.0 : -1.0) * dq / dn : nrm;
    p.ref_heading[k] = unwrap_ref + wrap_angle(head - unwrap_ref);
    unwrap_ref = p.ref_heading[k];
    // The stage whose reference passes a corner vertex is pulled to it.
    p.corner_on[k] = 0.0;
    for (size_t c : path_->corners) {
      const double sc = path_->cum[c];
      if (sc > s_from && sc <= s) {
        p.corner_on[k] = 1.0;
        p.corner_point[k] = path.points[c];
        break;
      }
    }
    s_from = s;
    turn_ahead = std::max(turn_ahead, std::abs(wrap_angle(head - head0)));
    // Obstacles: the distance field linearised at the nominal position.
    if (in.map && in.map->has_distance_field()) {
      const double r = in.map->resolution();
      const double d = in.map->distance(q);
      const double gx = (in.map->distance(q + Eigen::Vector2d(r, 0)) -
                         in.map->distance(q - Eigen::Vector2d(r, 0))) /
                        (2 * r);
      const double gy = (in.map->distance(q + Eigen::Vector2d(0, r)) -
                         in.map->distance(q - Eigen::Vector2d(0, r))) /
                        (2 * r);
      Eigen::Vector2d g(gx, gy);
      if (!g.allFinite() || !std::isfinite(d)) g.setZero();
      if (g.norm() > 1.0) g.normalize();
      p.obs_distance[k] = std::isfinite(d) ? std::min(d, 1e3) : 1e3;
      p.obs_gradient[k] = g;
      p.obs_point[k] = q;
    }
  }
  // The corner in play: the next one within the horizon, or the one whose leg the vehicle is
  // on while its yaw still lags behind that leg's heading (the turn is being made).
  double corner = 0.0;  // its signed turn [rad]; 0: none
  double dpsi = 0.0;    // the turn still to make [rad]
  for (size_t j = 0; j < path_->corners.size(); ++j) {
    const size_t c = path_->corners[j];
    const double sc = path_->cum[c], tj = path_->corner_turn[j];
    if (sc > path_->s && sc <= s_prev) {  // ahead, within the horizon
      corner = tj;
      dpsi = std::max(turn_ahead, std::abs(wrap_angle(head0 + tj - yaw)));
      break;
    }
    const double lag = wrap_angle(head0 - yaw);  // > 0: the yaw lags a CCW turn
    if (sc <= path_->s && path_->s < path_->cum[c + 1] && lag * tj > 0.0) {  // on its leg
      corner = tj;
      dpsi = std::abs(lag);
    }
  }
  // Speed floor where the ground allows no pivot: the turn is made while moving, with the
  // inner track braked; both tracks' thrusts then cancel and the vehicle decelerates at about
  // the rolling resistance f_r g, so a turn by dpsi at radius R needs v^2 >= 2 f_r g R dpsi.
  // Only for a corner still to turn by corner_min_turn_rad or more, not above the recent speed
  // setpoint, and not where the reference reaches the path's end.
  p.speed_floor = 0.0;
  const bool to_end = s_prev >= path_->length() - 1e-6;
  if (opt_.ocp.w_speed_floor > 0.0 && !pivot_allowed() && !to_end && corner != 0.0 &&
      dpsi >= opt_.corner_min_turn_rad) {
    const double v = std::sqrt(2.0 * opt_.turn_decel_mps2 * opt_.min_turn_radius_m * dpsi);
    p.speed_floor = std::min({v, v_recent_, opt_.ocp.max_speed_mps});
  }
  return true;
}

std::optional<std::string> MpcController::do_check() const {
  if (!opt_.throttle_table || !opt_.brake_table)
    return std::string("calibration tables not loaded");
  return std::nullopt;
}

std::optional<std::string> MpcController::fault() const {
  return drive_ == Drive::kRule ? rule_->fault() : std::nullopt;
}

ControlOutput MpcController::do_update(const ControlInput& in) {
  // Inputs validation is Controller::update()'s (a bad input restarts: on_bad_input()).
  const VehicleState& s = in.state;
  // Direction and gear, as the rule-based controller.
  const int dir = in.setpoints.speed_mps < 0.0 ? -1 : 1;
  const Gear gear = dir > 0 ? Gear::kForward : Gear::kReverse;
  if (std::abs(in.setpoints.speed_mps) < opt_.very_small_speed_mps) {
    restart();
    return ControlOutput::safe(in.engaged_gear == Gear::kNeutral ? gear : in.engaged_gear,
                               ControlStatus::kStopped, "speed setpoint very small");
  }
  if (dir != direction_ || in.engaged_gear != gear) {
    direction_ = dir;
    if (in.engaged_gear != gear) {
      restart();
      return ControlOutput::safe(gear, ControlStatus::kStopped,
                                 std::string("stopping to engage ") + to_string(gear));
    }
  }
  observe_disturbance(in, dir);
  observe_ground(in);
  // The highest speed setpoint of about the last speed_floor_window_s (the speed floor's cap).
  if (const double v = std::abs(in.setpoints.speed_mps);
      v >= v_recent_ || in.t - v_recent_t_ > opt_.speed_floor_window_s) {
    v_recent_ = v;
    v_recent_t_ = in.t;
  }
  if (!in.path || in.path->points.size() < 2) {
    // No reference path: the MPC has nothing to track; the rule controller steers to the
    // heading setpoint.
    return run_rule(in, dir, Handover::kNoPath, "mpc: no reference path: rule controller");
  }
  // A spinning track (slip beyond max_model_slip): the OCP holds the slips over the horizon
  // while the track speeds evolve, which then predicts turns that do not happen.
  // In a corner under the speed floor the outer track runs near saturation by design; the
  // higher limit holds from the last solve with a floor until the slip is back in range.
  const double sl_max = std::max(s.slip_l, s.slip_r);
  if (params_.speed_floor > 0.0) {
    corner_slip_ = true;
  } else if (sl_max <= opt_.max_model_slip) {
    corner_slip_ = false;
  }
  const double slip_lim = corner_slip_ ? opt_.turn_max_model_slip : opt_.max_model_slip;
  if (const double sl = sl_max; sl > slip_lim) {
    have_warm_ = false;
    char buf[100];
    std::snprintf(buf, sizeof buf, "mpc: track slip %.2f beyond the model's range: rule controller",
                  sl);
    return run_rule(in, dir, Handover::kSpinningTrack, buf);
  }
  // Stall watchdog: solving but not moving.
  if (in.t < stall_until_) {
    return run_rule(in, dir, Handover::kStall, "mpc: stalled: rule controller");
  }
  const bool driving = std::abs(in.setpoints.speed_mps) >= 2.0 * opt_.stall_speed_mps;
  stall_s_ = driving && std::abs(s.vx) < opt_.stall_speed_mps ? stall_s_ + in.dt : 0.0;
  if (stall_s_ >= opt_.stall_time_s) {
    stall_s_ = 0.0;
    stall_until_ = in.t + opt_.stall_handover_s;
    have_warm_ = false;
    char buf[120];
    std::snprintf(buf, sizeof buf, "mpc: stalled (|V_x| < %.2f m/s for %.1f s): rule controller",
                  opt_.stall_speed_mps, opt_.stall_time_s);
    return run_rule(in, dir, Handover::kStall, buf);
  }
  // Warm start: the previous solution shifted by the time since it was computed.
  WarmStart warm, guess;
  const bool use_warm = warm_start_at(in.t, &warm);
  build_parameters(in, dir, use_warm ? &warm : nullptr, &guess);
  if (path_->past_end) {
    have_warm_ = false;
    return run_rule(in, dir, Handover::kPastEnd,
                    "mpc: past the end of the reference path: rule controller");
  }
  // Far off the path the tracking problem has poor local minima (standing still while turned
  // away): the rule controller brings the vehicle back.
  {
    const double ct = std::abs(path_->cross_track), he = std::abs(path_->heading_error);
    const double f = off_path_ ? 0.5 : 1.0;  // hysteresis
    off_path_ = ct > f * opt_.max_cross_track_m || he > f * opt_.max_heading_error_rad;
    if (off_path_) {
      have_warm_ = false;
      char buf[120];
      std::snprintf(buf, sizeof buf, "mpc: off the path (%.1f m, %.0f deg): rule controller", ct,
                    rad_to_deg(he));
      return run_rule(in, dir, Handover::kOffPath, buf);
    }
  }
  const double budget = opt_.budget_fraction * in.dt;
  const int max_it = opt_.step_max_iterations > 0 ? opt_.step_max_iterations : -1;
  bool taken = false;
  if (ahead_ && ahead_->pending()) {
    Ahead::Job& j = ahead_->take();
    // The map: the same object (its obstacles as one period before, like the state).
    if (j.generation == generation_ && j.dir == dir && j.path == in.path &&
        j.revision == in.path_revision && j.map == in.map && std::abs(j.t - in.t) <= 0.25 * in.dt) {
      std::swap(last_, j.result);
      taken = true;
      ++ahead_steps_;
    }
  }
  if (!taken) last_ = solver_->solve(params_, &guess, budget, max_it);
  ControlOutput out = use_result(in, dir, gear);
  // The next step's solve, while this command drives (not after a hand-over or a safe stop).
  if (ahead_ &&
      (drive_ == Drive::kShifted || (drive_ == Drive::kMpc && out.status == ControlStatus::kOk))) {
    launch_ahead(in, dir, budget, max_it);
  }
  return out;
}

void MpcController::complete_parameters(const VehicleState& s) {
  params_.dist_v = dist_;
  const double sg = s.position_sigma_m, s0 = opt_.dead_reckoning_sigma_m;
  params_.cross_track_scale =
      sg > s0 ? std::max(opt_.dead_reckoning_min_scale, (s0 / sg) * (s0 / sg)) : 1.0;
  const Eigen::Vector2d sc = track_model_scales();
  params_.k_d_scale = sc(0);
  params_.c_d_scale = sc(1);
  params_.turn_rate_rest = pivot_allowed() ? opt_.pivot_rate_radps : 0.0;
  params_.turn_curvature = 1.0 / opt_.min_turn_radius_m;
}

bool MpcController::warm_start_at(double t, WarmStart* w) const {
  if (!have_warm_ || !(have_cont_ || have_good_)) return false;
  *w = have_cont_ ? shift_solution(cont_, t - cont_t_, opt_.ocp.step_s)
                  : shift_solution(good_, t - good_t_, opt_.ocp.step_s);
  return true;
}

void MpcController::launch_ahead(const ControlInput& in, int dir, double budget_s,
                                 int max_iterations) {
  // The state one control period ahead under the command just decided (explicit Euler, as the
  // OCP's model: a step of dt is the fraction dt / h of the model's step).
  ControlInput nx = in;
  nx.t = in.t + in.dt;
  const StateVec s0 = params_.s0;
  const StateVec s1 = s0 + (in.dt / opt_.ocp.step_s) * (ocp_->step(s0, u_applied_, params_) - s0);
  VehicleState& st = nx.state;
  st.t = in.state.t + in.dt;
  st.pose.x = s1(0);
  st.pose.y = s1(1);
  st.pose.yaw = dir > 0 ? wrap_angle(s1(2)) : wrap_angle(s1(2) - kPi);
  st.v_l = dir > 0 ? s1(3) : -s1(4);
  st.v_r = dir > 0 ? s1(4) : -s1(3);
  WarmStart warm;
  const bool use_warm = warm_start_at(nx.t, &warm);
  Ahead::Job& j = ahead_->prepare();
  build_parameters(nx, dir, use_warm ? &warm : nullptr, &j.guess);
  j.t = nx.t;
  j.generation = generation_;
  j.dir = dir;
  j.path = in.path;
  j.map = in.map;
  j.revision = in.path_revision;
  j.params = params_;
  j.budget_s = budget_s;
  j.max_iterations = max_iterations;
  if (!ahead_->start()) ahead_.reset();  // no thread: every step solves itself
}

ControlOutput MpcController::use_result(const ControlInput& in, int dir, Gear gear) {
  have_cont_ = false;
  // An iterate stopped by the per-step iteration limit is driven when it is a trajectory the
  // model can follow within its limits (a timeout stays a failure: it may not have moved from
  // the start); the next solve continues from it.
  const bool usable = last_.status == SolveStatus::kMaxIterations && opt_.usable_violation > 0.0 &&
                      last_.violation <= opt_.usable_violation;
  if (usable) ++unconverged_steps_;

  if (converged(last_.status) || usable) {
    // Predicted clearance along the horizon (the soft constraint's slack beyond d_safe).
    const double worst = opt_.ocp.clearance_m - last_.max_slack_m;
    failures_ = 0;
    good_ = last_;
    good_t_ = in.t;
    have_good_ = have_warm_ = true;
    const bool was_rule = rule_active();
    if (worst < opt_.min_clearance_m) {
      have_warm_ = false;
      drive_ = Drive::kMpc;
      handover_ = Handover::kNone;
      drive_reason_ = "mpc: obstacle clearance cannot be kept";
      u_applied_ = InputVec(0.0, 1.0, 1.0);
      char buf[120];
      std::snprintf(buf, sizeof buf,
                    "mpc: obstacle clearance cannot be kept (%.2f m predicted): braking", worst);
      return ControlOutput::safe(gear, ControlStatus::kSafeStop, buf);
    }
    return finish(last_.solution.inputs[0], dir, ControlStatus::kOk, Drive::kMpc,
                  was_rule ? "mpc: solved again, rule controller released" : "");
  }
  // Failure: the warm start is discarded (an iterate stopped by the per-step iteration limit is
  // continued instead); the shifted previous solution, then the rule.
  ++failures_;
  have_cont_ = opt_.step_max_iterations > 0 && last_.status == SolveStatus::kMaxIterations &&
               std::isfinite(last_.violation);
  if (have_cont_) {
    cont_ = last_;
    cont_t_ = in.t;
  }
  have_warm_ = have_cont_;
  const std::string what = std::string("mpc: ") + to_string(last_.status);
  const double age = in.t - good_t_;
  const double horizon_s = opt_.ocp.step_s * ocp_->horizon();
  if (have_good_ && failures_ < opt_.max_failures && age < horizon_s) {
    const WarmStart shifted = shift_solution(good_, age, opt_.ocp.step_s);
    return finish(shifted.primal.inputs[0], dir, ControlStatus::kFallback, Drive::kShifted,
                  what + ": shifted previous solution");
  }
  const std::string tail =
      failures_ >= opt_.max_failures
          ? std::to_string(failures_) + " consecutive failures: rule controller"
          : "no previous solution: rule controller";
  return run_rule(in, dir, Handover::kSolverFailures, what + ": " + tail);
}

// ---- YAML ----

MpcControllerOptions load_mpc_options(const std::string& path) {
  const YAML::Node root = load_yaml_file(path);
  YamlMap m(root, path, "");
  MpcControllerOptions o;
  auto rel = [&](const YAML::Node& n, const char* key) { return yaml_file_path(n, path, key); };
  m.get("backend", &o.backend);
  m.get("horizon", &o.ocp.horizon);
  m.get("step_s", &o.ocp.step_s);
  m.get("w_cross_track", &o.ocp.w_cross_track);
  m.get("w_heading", &o.ocp.w_heading);
  m.get("w_speed", &o.ocp.w_speed);
  m.get("w_throttle", &o.ocp.w_throttle);
  m.get("w_brake", &o.ocp.w_brake);
  m.get("w_dthrottle", &o.ocp.w_dthrottle);
  m.get("w_dbrake", &o.ocp.w_dbrake);
  m.get("w_terminal_cross_track", &o.ocp.w_terminal_cross_track);
  m.get("w_terminal_heading", &o.ocp.w_terminal_heading);
  m.get("w_terminal_speed", &o.ocp.w_terminal_speed);
  m.get("w_obstacle", &o.ocp.w_obstacle);
  m.get("w_corner", &o.ocp.w_corner);
  m.get("w_turn_limit", &o.ocp.w_turn_limit);
  m.get("w_speed_floor", &o.ocp.w_speed_floor);
  m.get("contact_length_m", &o.contact_length_m);
  m.get("ground_shear_modulus_m", &o.ground_shear_modulus_m);
  m.get("turn_resistance_ratio", &o.turn_resistance_ratio);
  m.get("traction_use_max", &o.traction_use_max);
  m.get("pivot_rate_radps", &o.pivot_rate_radps);
  m.get("min_turn_radius_m", &o.min_turn_radius_m);
  m.get("ground_slip_tau_s", &o.ground_slip_tau_s);
  m.get("ground_min_speed_mps", &o.ground_min_speed_mps);
  m.get("ground_max_yaw_rate_radps", &o.ground_max_yaw_rate_radps);
  m.get("turn_decel_mps2", &o.turn_decel_mps2);
  m.get("speed_floor_window_s", &o.speed_floor_window_s);
  m.get("turn_max_model_slip", &o.turn_max_model_slip);
  if (YAML::Node n = m.take("corner_min_turn_deg"); n.IsDefined()) {
    o.corner_min_turn_rad = deg_to_rad(yaml_double(n, path, "corner_min_turn_deg"));
  }
  m.get("clearance_m", &o.ocp.clearance_m);
  m.get("max_speed_mps", &o.ocp.max_speed_mps);
  m.get("speed_limit_decel_mps2", &o.ocp.speed_limit_decel_mps2);
  m.get("rate_throttle_per_s", &o.ocp.rate_throttle_per_s);
  m.get("rate_brake_per_s", &o.ocp.rate_brake_per_s);
  m.get("max_iterations", &o.solver.max_iterations);
  m.get("tolerance", &o.solver.tolerance);
  m.get("acceptable_tolerance", &o.solver.acceptable_tolerance);
  m.get("warm_start_multipliers", &o.solver.warm_start_multipliers);
  m.get("budget_fraction", &o.budget_fraction);
  m.get("max_failures", &o.max_failures);
  m.get("step_max_iterations", &o.step_max_iterations);
  m.get("usable_violation", &o.usable_violation);
  m.get("solve_ahead", &o.solve_ahead);
  m.get("very_small_speed_mps", &o.very_small_speed_mps);
  m.get("max_state_age_s", &o.max_state_age_s);
  m.get("min_clearance_m", &o.min_clearance_m);
  m.get("slip_min", &o.slip_min);
  m.get("slip_max", &o.slip_max);
  m.get("disturbance_tau_s", &o.disturbance_tau_s);
  m.get("disturbance_max_mps2", &o.disturbance_max_mps2);
  m.get("dead_reckoning_sigma_m", &o.dead_reckoning_sigma_m);
  m.get("dead_reckoning_min_scale", &o.dead_reckoning_min_scale);
  m.get("adapt_track_model", &o.adapt_track_model);
  m.get("adapt_tau_s", &o.adapt.tau_s);
  m.get("adapt_prior_weight", &o.adapt.prior_weight);
  m.get("adapt_kd_scale_max", &o.adapt.kd_scale_max);
  m.get("adapt_cd_scale_min", &o.adapt.cd_scale_min);
  m.get("adapt_min_speed_mps", &o.adapt.min_speed_mps);
  m.get("turn_slip_model", &o.turn_slip_model);
  m.get("turn_slip_tau_s", &o.turn_slip.tau_s);
  m.get("turn_slip_prior_gain", &o.turn_slip.prior_gain);
  m.get("turn_slip_prior_weight", &o.turn_slip.prior_weight);
  m.get("turn_slip_gain_max", &o.turn_slip.gain_max);
  m.get("turn_slip_max_ratio", &o.turn_slip.max_ratio);
  m.get("turn_slip_min_speed_mps", &o.turn_slip.min_speed_mps);
  m.get("max_model_slip", &o.max_model_slip);
  m.get("max_cross_track_m", &o.max_cross_track_m);
  if (YAML::Node n = m.take("max_heading_error_deg"); n.IsDefined()) {
    o.max_heading_error_rad = deg_to_rad(yaml_double(n, path, "max_heading_error_deg"));
  }
  m.get("stall_speed_mps", &o.stall_speed_mps);
  m.get("stall_time_s", &o.stall_time_s);
  m.get("stall_handover_s", &o.stall_handover_s);
  if (YAML::Node n = m.take("calibration"); n.IsDefined()) {
    const std::string f = rel(n, "calibration");
    control::RuleControllerOptions tables;
    control::load_calibration(f, &tables);
    o.throttle_table = tables.throttle_table;
    o.brake_table = tables.brake_table;
    o.track_model = load_track_model(f);
  }
  if (YAML::Node n = m.take("rule"); n.IsDefined())
    o.rule = control::load_rule_options(rel(n, "rule"));
  m.finish();
  validate_from_yaml(o, root, path);
  return o;
}

}  // namespace vcm::mpc
