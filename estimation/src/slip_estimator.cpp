#include "vcm/estimation/slip_estimator.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <stdexcept>
#include <tuple>

#include <Eigen/LU>

#include "vcm/core/units.hpp"
#include "vcm/core/validate.hpp"

namespace vcm::estimation {
namespace {

std::string num(double v, const char* fmt = "%.3g") {
  char buf[64];
  std::snprintf(buf, sizeof buf, fmt, v);
  return buf;
}

// The messages are "SlipEstimatorOptions.field must be ..., got v", not check::Fields'
// "Type.field: ...".
void positive(const char* field, double v) {
  if (!check::positive(v)) {
    throw std::invalid_argument(std::string("SlipEstimatorOptions.") + field +
                                " must be finite and > 0, got " + num(v, "%.17g"));
  }
}

bool finite(double v) {
  return std::isfinite(v);
}

}  // namespace

void SlipEstimatorOptions::validate() const {
  ekf.validate();
  positive("history_s", history_s);
  if (max_messages < 16) {
    throw std::invalid_argument("SlipEstimatorOptions.max_messages must be >= 16, got " +
                                std::to_string(max_messages));
  }
  positive("max_lookahead_s", max_lookahead_s);
  positive("gnss_timeout_s", gnss_timeout_s);
  positive("encoder_timeout_s", encoder_timeout_s);
  positive("imu_timeout_s", imu_timeout_s);
  positive("lost_position_sigma_m", lost_position_sigma_m);
  positive("lost_yaw_sigma_rad", lost_yaw_sigma_rad);
  positive("max_track_speed_mps", max_track_speed_mps);
  positive("accel_filter_s", accel_filter_s);
  positive("free_track_choice_horizon_s", free_track_choice_horizon_s);
  positive("track_heading_distance_m", track_heading_distance_m);
  positive("max_motion_interval_s", max_motion_interval_s);
  positive("link_window_s", link_window_s);
  if (!(std::isfinite(link_change_sigmas) && link_change_sigmas >= 0.0)) {
    throw std::invalid_argument(
        "SlipEstimatorOptions.link_change_sigmas must be finite and >= 0, got " +
        std::to_string(link_change_sigmas));
  }
  positive("link_boost", link_boost);
}

SlipEstimator::SlipEstimator(const SlipEstimatorOptions& options)
    : opt_((options.validate(), options)),
      ekf_(options.ekf),
      count_len_m_(2.0 * kPi * options.ekf.sprocket_radius_m / options.ekf.counts_per_rev),
      multi_(options.ekf.estimate_slips && options.ekf.free_track_by_gnss) {
  msgs_.reserve(std::min<size_t>(opt_.max_messages, 1024));
  ckpt_.reserve(std::min<size_t>(opt_.max_messages, 1024));
  reset();
}

std::string SlipEstimator::name() const {
  return opt_.ekf.estimate_slips ? "slip" : "noslip";
}

void SlipEstimator::reset() {
  // Keep the heading of a filter that still knew it (a fix gives none at standstill).
  Core prior;
  prior.restarted = out_.initialised || out_.restarted;
  if (out_.initialised && !out_.blown) {
    const double yaw = out_.ekf.x[kYaw], var = out_.ekf.P(kYaw, kYaw);
    const double sigma = std::sqrt(var);
    if (std::isfinite(yaw) && std::isfinite(var) && sigma <= opt_.lost_yaw_sigma_rad) {
      prior.have_yaw_prior = true;
      prior.yaw_prior = yaw;
      prior.yaw_prior_sigma = std::max(sigma, opt_.ekf.initial_yaw_sigma_rad);
      const double bias = out_.ekf.x[kGyroBias];
      prior.bias_prior = std::isfinite(bias) ? bias : 0.0;
    }
  }
  msgs_.clear();
  ckpt_.clear();
  committed_ = 0;
  base_ = prior;
  have_base_t_ = false;
  base_t_ = 0.0;
  seq_ = 0;
  have_enc_ = have_imu_ = false;
  last_enc_rx_ = last_imu_rx_ = 0.0;
  have_update_ = false;
  t_update_ = 0.0;
  out_ = prior;
  estimate_ = VehicleState{};
  status_ = EstimatorStatus::kUninitialised;
  reason_ = "waiting for the first GNSS fix";
  diag_ = EstimatorDiagnostics{};
}

void SlipEstimator::refuse(uint64_t* counter, const std::string& why) {
  ++*counter;
  diag_.last_refusal = why;
}

// ---------------------------------------------------------------------------------------------
// Input

void SlipEstimator::add(const EncoderReading& m) {
  if (!finite(m.t)) return refuse(&diag_.refused_nonfinite, "encoder reading with t = " + num(m.t));
  Msg msg;
  msg.t = m.t;
  msg.kind = kEnc;
  msg.enc = m;
  insert(msg);
}

void SlipEstimator::add(const ImuReading& m) {
  if (!finite(m.t) || !finite(m.yaw_rate) || !finite(m.roll) || !finite(m.pitch)) {
    return refuse(&diag_.refused_nonfinite,
                  "IMU reading at t = " + num(m.t, "%.3f") + " with a non-finite field (yaw_rate " +
                      num(m.yaw_rate) + ", roll " + num(m.roll) + ", pitch " + num(m.pitch) + ")");
  }
  if (m.six_axis && !(finite(m.accel_x) && finite(m.accel_y) && finite(m.accel_z) &&
                      finite(m.roll_rate) && finite(m.pitch_rate))) {
    return refuse(&diag_.refused_nonfinite, "IMU reading at t = " + num(m.t, "%.3f") +
                                                " with a non-finite specific force or rate");
  }
  Msg msg;
  msg.t = m.t;
  msg.kind = kImu;
  msg.imu = m;
  insert(msg);
}

void SlipEstimator::add(const MotionDelta& m) {
  bool ok = finite(m.t0) && finite(m.t1) && finite(m.dx) && finite(m.dy) && finite(m.dyaw);
  for (double c : m.cov) ok = ok && finite(c);
  if (!ok) {
    return refuse(&diag_.refused_nonfinite,
                  "motion delta at t = " + num(m.t1, "%.3f") + " with a non-finite field");
  }
  const double dt = m.t1 - m.t0;
  const Eigen::Matrix2d c =
      (Eigen::Matrix2d() << m.cov[0], m.cov[1], m.cov[3], m.cov[4]).finished();
  const bool symmetric = std::abs(m.cov[1] - m.cov[3]) <= 1e-9 * (m.cov[0] + m.cov[4]);
  if (!(dt > 0.0 && dt <= opt_.max_motion_interval_s) || !(c(0, 0) > 0.0 && c(1, 1) > 0.0) ||
      !symmetric || c.determinant() <= 0.0) {
    return refuse(&diag_.refused_implausible,
                  "motion delta over [" + num(m.t0, "%.3f") + ", " + num(m.t1, "%.3f") +
                      "]: the interval must be in (0, " + num(opt_.max_motion_interval_s) +
                      "] s and the covariance symmetric and positive definite");
  }
  Msg msg;
  msg.t = m.t1;
  msg.kind = kMotion;
  msg.motion = m;
  insert(msg);
}

void SlipEstimator::add(const GnssFix& m) {
  const bool vel_ok = !m.has_velocity || (finite(m.speed_mps) && finite(m.course));
  if (!finite(m.t) || !finite(m.x) || !finite(m.y) || !finite(m.sigma_m) || !finite(m.hdop) ||
      !vel_ok) {
    return refuse(&diag_.refused_nonfinite, "GNSS fix at t = " + num(m.t, "%.3f") +
                                                " with a non-finite field (x " + num(m.x) + ", y " +
                                                num(m.y) + ", sigma " + num(m.sigma_m) + ", hdop " +
                                                num(m.hdop) + ")");
  }
  if (m.kind == FixKind::kNone || !ekf_.gnss_sigma(m)) {
    return refuse(&diag_.refused_implausible, std::string("GNSS fix at t = ") + num(m.t, "%.3f") +
                                                  " with fix kind " + to_string(m.kind));
  }
  Msg msg;
  msg.t = m.t;
  msg.kind = kGnss;
  msg.gnss = m;
  insert(msg);
}

void SlipEstimator::insert(const Msg& in) {
  if (have_base_t_ && in.t <= base_t_) {
    return refuse(&diag_.refused_too_old, "message at t = " + num(in.t, "%.3f") +
                                              " is older than the history (from " +
                                              num(base_t_, "%.3f") + ")");
  }
  if (msgs_.size() >= opt_.max_messages) trim();
  if (msgs_.size() >= opt_.max_messages) {
    return refuse(
        &diag_.refused_too_old,
        "message history full (" + std::to_string(opt_.max_messages) + " messages): call update()");
  }
  Msg m = in;
  m.seq = seq_++;
  auto key = [](const Msg& a) { return std::make_tuple(a.t, static_cast<int>(a.kind), a.seq); };
  // Usually the newest: search from the back.
  size_t j = msgs_.size();
  while (j > 0 && key(m) < key(msgs_[j - 1])) --j;
  msgs_.insert(msgs_.begin() + static_cast<std::ptrdiff_t>(j), m);
  ckpt_.insert(ckpt_.begin() + static_cast<std::ptrdiff_t>(j), Core{});
  ++diag_.accepted;
  if (m.kind == kEnc) {
    last_enc_rx_ = have_enc_ ? std::max(last_enc_rx_, m.t) : m.t;
    have_enc_ = true;
  } else if (m.kind == kImu) {
    last_imu_rx_ = have_imu_ ? std::max(last_imu_rx_, m.t) : m.t;
    have_imu_ = true;
  }
  // What has to be re-applied: from the message itself; for an input sample, from just after
  // the previous sample of its kind (those steps looked ahead to the next sample).
  size_t inv = j;
  if (m.kind == kEnc || m.kind == kImu) {
    inv = 0;
    for (size_t p = j; p > 0; --p) {
      if (msgs_[p - 1].kind == m.kind) {
        inv = p;
        break;
      }
    }
  }
  if (inv < committed_) {
    committed_ = inv;
    ++diag_.replays;
  }
}

// ---------------------------------------------------------------------------------------------
// Processing

bool SlipEstimator::encoder_speeds(const Core& c, const EncoderReading& e, double* v_l, double* v_r,
                                   double* sigma) const {
  if (!c.have_counts) return false;
  const double dt = e.t - c.enc_t;
  if (!(dt > 0.0)) return false;
  const double vl = static_cast<double>(e.left_counts - c.counts_l) * count_len_m_ / dt;
  const double vr = static_cast<double>(e.right_counts - c.counts_r) * count_len_m_ / dt;
  if (!(std::abs(vl) <= opt_.max_track_speed_mps && std::abs(vr) <= opt_.max_track_speed_mps)) {
    return false;
  }
  *v_l = vl;
  *v_r = vr;
  // Quantisation: both ends of the difference uniform over one count.
  *sigma = count_len_m_ / (dt * std::sqrt(6.0));
  return true;
}

EkfInput SlipEstimator::held_input(const Core& c, double t_to) const {
  EkfInput u;
  u.v_l = c.v_l;
  u.v_r = c.v_r;
  u.speed_sigma = c.v_sigma;
  u.gyro = c.gyro;
  u.accel = c.accel;
  u.accel_l = c.accel_l;
  u.accel_r = c.accel_r;
  u.dead_reckoning = c.initialised && t_to - c.last_fix_t > opt_.gnss_timeout_s;
  u.has_spec_force = c.six_axis;
  u.spec_force_x = c.fx;
  return u;
}

EkfInput SlipEstimator::smoothed(const Core& c, const EkfInput& u) {
  EkfInput lin = u;
  lin.v_l = c.vf_l;
  lin.v_r = c.vf_r;
  return lin;
}

EkfInput SlipEstimator::input_for(const Core& c, double t_to, size_t i) const {
  EkfInput u = held_input(c, t_to);
  const double horizon = t_to + opt_.max_lookahead_s;
  bool enc_done = false, imu_done = false;
  for (size_t j = i; j < msgs_.size() && !(enc_done && imu_done); ++j) {
    const Msg& m = msgs_[j];
    if (m.t > horizon) break;
    if (m.kind == kEnc && !enc_done) {
      enc_done = true;
      double vl, vr, sg;
      if (m.t >= t_to && encoder_speeds(c, m.enc, &vl, &vr, &sg)) {
        u.v_l = vl;
        u.v_r = vr;
        u.speed_sigma = sg;
      }
    } else if (m.kind == kImu && !imu_done) {
      imu_done = true;
      if (c.have_imu && m.t > c.imu_t && m.t >= t_to) {
        // Mean of the linear interpolation over [c.ekf.t, t_to]: its value at the midpoint.
        const double tm = 0.5 * (std::max(c.ekf.t, c.imu_t) + t_to);
        const double a = std::clamp((tm - c.imu_t) / (m.t - c.imu_t), 0.0, 1.0);
        u.gyro = c.gyro + a * (m.imu.yaw_rate - c.gyro);
        // The specific force is the sample's mean over the interval it ends.
        u.has_spec_force = m.imu.six_axis;
        u.spec_force_x = m.imu.accel_x;
      }
    }
  }
  return u;
}

template <class F>
void SlipEstimator::correct(Core& c, Meas kind, F&& fn) const {
  const bool force = c.rejects[kind] >= opt_.ekf.gate_force_after;
  const UpdateInfo r = fn(force);
  if (r.result == UpdateResult::kGated) {
    ++c.rejects[kind];
    ++c.gated;
  } else if (r.result == UpdateResult::kAccepted) {
    if (force) ++c.forced;
    c.rejects[kind] = 0;
    if (kind == kPos) c.last_fix_t = c.ekf.t;
  }
}

void SlipEstimator::initialise(Core& c, const GnssFix& f, double sigma) const {
  double yaw = 0.0, yaw_sigma = 0.0;
  const bool backwards = c.have_speeds && c.v_l + c.v_r < 0.0;
  if (c.have_yaw_prior) {
    yaw = c.yaw_prior;
    yaw_sigma = c.yaw_prior_sigma;
  } else if (opt_.ekf.initial_yaw && !c.restarted) {
    yaw = *opt_.ekf.initial_yaw;
    yaw_sigma = opt_.ekf.initial_yaw_sigma_rad;
  } else if (f.has_velocity) {
    yaw = wrap_angle(f.course + (backwards ? kPi : 0.0));
    yaw_sigma = opt_.ekf.course_yaw_sigma_rad;
  } else if (!c.have_track) {
    c.have_track = true;  // the chord starts here
    c.track_x = f.x;
    c.track_y = f.y;
    c.track_yaw = 0.0;
    return;
  } else {
    const double d = std::hypot(f.x - c.track_x, f.y - c.track_y);
    if (d < std::max(opt_.track_heading_distance_m, 4.0 * sigma)) return;  // not yet
    yaw = wrap_angle(std::atan2(f.y - c.track_y, f.x - c.track_x) + (backwards ? kPi : 0.0) +
                     0.5 * c.track_yaw);
    // Both ends' errors across the chord, and the half-turn's assumption of a steady rate.
    yaw_sigma = std::max(opt_.ekf.course_yaw_sigma_rad,
                         std::atan2(2.0 * sigma, d) + 0.25 * std::abs(c.track_yaw));
  }
  c.ekf = ekf_.initial_state(f.t, f.x, f.y, sigma, yaw, yaw_sigma, c.have_imu ? c.roll : 0.0,
                             c.have_imu ? c.pitch : 0.0);
  if (c.have_yaw_prior) c.ekf.x[kGyroBias] = c.bias_prior;
  c.initialised = true;
  c.last_fix_t = f.t;
  c.last_choice_t = f.t;
  for (int& r : c.rejects) r = 0;
}

void SlipEstimator::process(Core& c, size_t i) const {
  const Msg& m = msgs_[i];
  const EkfInput u = input_for(c, m.t, i);
  if (multi_ && c.initialised) {
    // Between fixes the speed rule proposes: when its choice changes, the filter that has
    // followed that choice since the last fix takes over at once (the next fix arbitrates).
    // Without a recent fix the other choices are not tested: they restart from the chosen
    // filter at every message (a free-track filter without GNSS for seconds has nothing
    // bounding its slip difference).
    const int proposal = ekf_.free_track(u);
    if (c.ekf.t - c.last_choice_t > opt_.free_track_choice_horizon_s) {
      const int free = ekf_.free_track(c.ekf, u);
      if (free != c.ekf.free) ekf_.set_free_track(c.ekf, u, free);
      reseed(c, u);
    } else if (proposal != c.rule_free && proposal != c.ekf.free) {
      for (EkfState& a : c.alt) {
        if (a.free == proposal) std::swap(c.ekf, a);
      }
    }
    c.rule_free = proposal;
  }
  if (c.initialised && m.t > c.ekf.t) {
    const double dt = m.t - c.ekf.t;
    ekf_.predict(c.ekf, u, dt);
    if (multi_) {
      for (EkfState& a : c.alt) ekf_.predict(a, u, dt);
    }
  }
  switch (m.kind) {
    case kEnc: {
      double vl, vr, sg;
      if (encoder_speeds(c, m.enc, &vl, &vr, &sg)) {
        // Mean track acceleration: derivative of the low-passed mean speed, low-passed again
        // (the quantisation noise of one interval's speed is ~1 m/s^2 in a raw difference).
        const double dt = m.t - c.enc_t;
        const double alpha = dt / (opt_.accel_filter_s + dt);
        const double v_prev = c.v_filt;
        c.v_filt += alpha * (0.5 * (vl + vr) - c.v_filt);
        c.accel += alpha * ((c.v_filt - v_prev) / dt - c.accel);
        const double vl_prev = c.vf_l, vr_prev = c.vf_r;
        c.vf_l += alpha * (vl - c.vf_l);
        c.vf_r += alpha * (vr - c.vf_r);
        c.accel_l += alpha * ((c.vf_l - vl_prev) / dt - c.accel_l);
        c.accel_r += alpha * ((c.vf_r - vr_prev) / dt - c.accel_r);
        // Between the two intervals' mid-points: (previous length + this length) / 2.
        const double span = 0.5 * (c.enc_dt + dt);
        c.a_l = c.have_speeds && span > 0.0 ? (vl - c.v_l) / span : 0.0;
        c.a_r = c.have_speeds && span > 0.0 ? (vr - c.v_r) / span : 0.0;
        c.enc_dt = dt;
        c.have_speeds = true;
        c.v_l = vl;
        c.v_r = vr;
        c.v_sigma = sg;
        if (c.initialised) {
          const bool dr = m.t - c.last_fix_t > opt_.gnss_timeout_s;
          const EkfInput lin = smoothed(c, u);
          UpdateInfo li;
          correct(c, kLink, [&](bool f) {
            li = ekf_.update_speed_link(c.ekf, u, lin, dr, f);
            return li;
          });
          watch_link(c, u, li, m.t);
          if (multi_) {
            for (EkfState& a : c.alt) ekf_.update_speed_link(a, u, lin, dr);
          }
        }
      } else if (c.have_counts) {
        ++c.implausible;  // time not increasing or a jump: re-baseline, keep the last speeds
        if (!(m.t > c.enc_t)) break;
      }
      c.have_counts = true;
      c.counts_l = m.enc.left_counts;
      c.counts_r = m.enc.right_counts;
      c.enc_t = m.t;
      break;
    }
    case kImu: {
      if (!c.initialised && c.have_imu && m.t > c.imu_t) {
        const double w = 0.5 * (c.gyro + m.imu.yaw_rate) - c.bias_prior;
        if (c.have_yaw_prior) c.yaw_prior = wrap_angle(c.yaw_prior + (m.t - c.imu_t) * w);
        if (c.have_track) c.track_yaw += (m.t - c.imu_t) * w;
      }
      if (c.have_imu && m.t > c.imu_t) c.imu_dt = m.t - c.imu_t;
      c.have_imu = true;
      c.gyro = m.imu.yaw_rate;
      c.imu_t = m.t;
      c.roll = m.imu.roll;
      c.pitch = m.imu.pitch;
      c.six_axis = m.imu.six_axis;
      c.fx = m.imu.accel_x;
      c.fy = m.imu.accel_y;
      if (!c.initialised) break;
      if (m.imu.six_axis) {
        c.fy_sum += m.imu.accel_y;
        if (++c.fy_n >= kLateralSamples) {
          const double mean = c.fy_sum / c.fy_n;
          const double sig =
              ekf_.accel_sample_sigma(std::abs(c.ekf.x[kSpeed]), 1.0 / std::max(c.imu_dt, 1e-3));
          const int n = c.fy_n;
          correct(c, kLat,
                  [&](bool f) { return ekf_.update_lateral_accel(c.ekf, u, mean, sig, n, f); });
          if (multi_) {
            for (EkfState& a : c.alt) ekf_.update_lateral_accel(a, u, mean, sig, n);
          }
          c.fy_sum = 0.0;
          c.fy_n = 0;
        }
      } else {
        c.fy_sum = 0.0;
        c.fy_n = 0;
      }
      correct(c, kRate, [&](bool f) { return ekf_.update_yaw_rate(c.ekf, u, m.imu.yaw_rate, f); });
      correct(c, kAtt,
              [&](bool f) { return ekf_.update_attitude(c.ekf, u, m.imu.roll, m.imu.pitch, f); });
      if (multi_) {
        for (EkfState& a : c.alt) {
          ekf_.update_yaw_rate(a, u, m.imu.yaw_rate);
          ekf_.update_attitude(a, u, m.imu.roll, m.imu.pitch);
        }
      }
      break;
    }
    case kMotion: {
      if (!c.initialised || !c.have_speeds) break;
      // The mean velocity over the interval, in the level frame at its start: rotated by half
      // the turn to the body's mean heading.
      const MotionDelta& d = m.motion;
      const double dt = d.t1 - d.t0;
      const double h = 0.5 * d.dyaw, ch = std::cos(h), sh = std::sin(h);
      const double vx = (ch * d.dx + sh * d.dy) / dt, vy = (-sh * d.dx + ch * d.dy) / dt;
      Eigen::Matrix2d rot;
      rot << ch, sh, -sh, ch;
      const Eigen::Matrix2d cov =
          (Eigen::Matrix2d() << d.cov[0], d.cov[1], d.cov[3], d.cov[4]).finished();
      // Plus the model's change over the interval: the track speeds' acceleration times half
      // the interval.
      Eigen::Matrix2d R = rot * cov * rot.transpose() / (dt * dt);
      R(0, 0) += std::pow(0.5 * dt * c.accel, 2);
      const EkfInput lin = smoothed(c, u);
      correct(c, kOdo, [&](bool f) { return ekf_.update_body_velocity(c.ekf, lin, vx, vy, R, f); });
      if (multi_) {
        for (EkfState& a : c.alt) ekf_.update_body_velocity(a, lin, vx, vy, R);
      }
      break;
    }
    case kGnss: {
      const std::optional<double> sigma = ekf_.gnss_sigma(m.gnss);
      if (!sigma) {
        ++c.implausible;
        break;
      }
      if (!c.initialised) {
        initialise(c, m.gnss, *sigma);
        if (c.initialised) reseed(c, u);
        break;
      }
      const bool vel = m.gnss.has_velocity;
      const double ve = vel ? m.gnss.speed_mps * std::cos(m.gnss.course) : 0.0;
      const double vn = vel ? m.gnss.speed_mps * std::sin(m.gnss.course) : 0.0;
      const double hdop = m.gnss.hdop > 0.0 ? m.gnss.hdop : 1.0;
      const double sv = opt_.ekf.gnss_velocity_sigma_mps * std::max(1.0, hdop);
      if (multi_ && vel) {
        choose_free_track(c, u, ve, vn, sv);
        c.last_choice_t = c.ekf.t;
      }
      correct(c, kPos, [&](bool f) {
        return ekf_.update_position(c.ekf, u, m.gnss.x, m.gnss.y, *sigma, f);
      });
      if (vel) {
        correct(c, kVel, [&](bool f) { return ekf_.update_velocity(c.ekf, u, ve, vn, sv, f); });
      }
      reseed(c, u);
      break;
    }
  }
  if (c.initialised && !c.blown && !ekf_.condition(c.ekf)) c.blown = true;
  if (multi_ && c.initialised && !c.blown) {
    for (EkfState& a : c.alt) {
      if (ekf_.condition(a)) continue;
      const int m = a.free;  // beyond repair: a fresh copy of the chosen filter
      a = c.ekf;
      ekf_.set_free_track(a, u, m);
    }
  }
}

void SlipEstimator::watch_link(Core& c, const EkfInput& u, const UpdateInfo& li, double t) const {
  if (li.result == UpdateResult::kSkipped || !(opt_.link_change_sigmas > 0.0)) {
    c.link_n = 0;
    return;
  }
  if (c.link_n == 0) {
    c.link_sum = c.link_var = c.link_speed = 0.0;
    c.link_t0 = t;
  }
  c.link_sum += li.innovation;
  c.link_var += li.innovation_var;
  c.link_speed += 0.5 * std::abs(u.v_l + u.v_r);
  ++c.link_n;
  if (t - c.link_t0 < opt_.link_window_s) return;
  // A filter that models the ground rightly has white innovations: their sum over the window
  // has the sum of their variances.
  const double speed = c.link_speed / c.link_n;
  if (speed > 1.0 && std::abs(c.link_sum) > opt_.link_change_sigmas * std::sqrt(c.link_var)) {
    const double sigma = opt_.link_boost * std::abs(c.link_sum) / speed;
    ekf_.boost_mean_slip(c.ekf, u, sigma);
    for (EkfState& a : c.alt) ekf_.boost_mean_slip(a, u, sigma);
    ++c.slip_boosts;
  }
  c.link_n = 0;
}

void SlipEstimator::reseed(Core& c, const EkfInput& u) const {
  if (!multi_) return;
  int k = 0;
  for (int m = -1; m <= 1; ++m) {
    if (m == c.ekf.free) continue;
    c.alt[k] = c.ekf;
    ekf_.set_free_track(c.alt[k], u, m);
    ++k;
  }
}

void SlipEstimator::choose_free_track(Core& c, const EkfInput& u, double ve, double vn,
                                      double sigma) const {
  // Each choice predicted the last fix interval from the same state; a change of choice needs
  // a likelihood ratio beyond the prior odds of staying (kStayProbability). A track is free
  // only in a turn (the slower track below kTurnSpeedRatio of the other) or by the speed rule:
  // driving straight, the choices explain a fix alike and the free ones only add the
  // encoders' quantisation to the reported slip.
  const double lo = std::min(std::abs(u.v_l), std::abs(u.v_r));
  const double hi = std::max(std::abs(u.v_l), std::abs(u.v_r));
  const int rule = ekf_.free_track(u);
  auto allowed = [&](int m) { return m < 0 || m == rule || lo < kTurnSpeedRatio * hi; };
  const double stay = std::log(kStayProbability), move = std::log(0.5 * (1.0 - kStayProbability));
  double best = allowed(c.ekf.free) ? ekf_.velocity_log_likelihood(c.ekf, u, ve, vn, sigma) + stay
                                    : -std::numeric_limits<double>::infinity();
  int pick = -1;
  for (int k = 0; k < 2; ++k) {
    if (!allowed(c.alt[k].free)) continue;
    const double ll = ekf_.velocity_log_likelihood(c.alt[k], u, ve, vn, sigma) + move;
    if (!std::isfinite(ll)) continue;
    if (ll > best) {  // best is -inf while the choice in use is not allowed
      best = ll;
      pick = k;
    }
  }
  if (pick >= 0) {
    std::swap(c.ekf, c.alt[pick]);
    ++c.switches;
  }
}

void SlipEstimator::trim() {
  // Keep every message within history_s of the latest update (and everything not committed).
  const double keep_from = t_update_ - opt_.history_s;
  size_t k = 0;
  while (k < committed_ && msgs_[k].t < keep_from) ++k;
  if (msgs_.size() >= opt_.max_messages && k == 0 && committed_ > 0) k = committed_ / 2;
  if (k == 0) return;
  // Trim in batches: erasing from the front shifts the rest.
  if (k < 64 && msgs_.size() < opt_.max_messages) return;
  base_ = ckpt_[k - 1];
  base_t_ = msgs_[k - 1].t;
  have_base_t_ = true;
  msgs_.erase(msgs_.begin(), msgs_.begin() + static_cast<std::ptrdiff_t>(k));
  ckpt_.erase(ckpt_.begin(), ckpt_.begin() + static_cast<std::ptrdiff_t>(k));
  committed_ -= k;
}

void SlipEstimator::update(double t) {
  if (!finite(t)) throw std::invalid_argument("SlipEstimator::update: t is " + num(t));
  if (have_update_ && t < t_update_) {
    throw std::invalid_argument("SlipEstimator::update: t = " + num(t, "%.6f") +
                                " is before the previous update's " + num(t_update_, "%.6f"));
  }
  have_update_ = true;
  t_update_ = t;

  // Commit up to the latest time at which both input streams are known (a stale stream does
  // not hold the filter back: its last values are held).
  double horizon = t;
  if (have_enc_ && t - last_enc_rx_ <= opt_.encoder_timeout_s) {
    horizon = std::min(horizon, last_enc_rx_);
  }
  if (have_imu_ && t - last_imu_rx_ <= opt_.imu_timeout_s) {
    horizon = std::min(horizon, last_imu_rx_);
  }
  Core c = committed_ > 0 ? ckpt_[committed_ - 1] : base_;
  while (committed_ < msgs_.size() && msgs_[committed_].t <= horizon) {
    process(c, committed_);
    ckpt_[committed_] = c;
    ++committed_;
  }
  // The rest up to t on a copy, then predict to t with the inputs held.
  for (size_t i = committed_; i < msgs_.size() && msgs_[i].t <= t; ++i) process(c, i);
  if (c.initialised && !c.blown && t > c.ekf.t) {
    ekf_.predict(c.ekf, held_input(c, t), t - c.ekf.t);
    if (!ekf_.condition(c.ekf)) c.blown = true;
  }
  out_ = c;
  assess();
  trim();
}

void SlipEstimator::assess() {
  const Core& c = out_;
  const double t = t_update_;
  EstimatorStatus st = EstimatorStatus::kOk;
  std::string why;
  if (c.blown) {
    st = EstimatorStatus::kLost;
    why = "covariance or state not finite (call reset())";
  } else if (!c.initialised) {
    st = EstimatorStatus::kUninitialised;
    why = (c.have_yaw_prior || opt_.ekf.initial_yaw)
              ? "waiting for the first GNSS fix"
              : "waiting for a GNSS fix with a course (no initial yaw given)";
  } else {
    const double sp = std::sqrt(std::max(c.ekf.P(kX, kX), c.ekf.P(kY, kY)));
    const double sy = std::sqrt(c.ekf.P(kYaw, kYaw));
    const double enc_age = have_enc_ ? t - last_enc_rx_ : INFINITY;
    const double imu_age = have_imu_ ? t - last_imu_rx_ : INFINITY;
    const double gnss_age = t - c.last_fix_t;
    if (!(enc_age <= opt_.encoder_timeout_s)) {
      st = EstimatorStatus::kLost;
      why =
          "encoders stale: " +
          (have_enc_ ? "last reading " + num(enc_age) + " s ago" : std::string("no reading yet")) +
          " (limit " + num(opt_.encoder_timeout_s) + " s)";
    } else if (!(imu_age <= opt_.imu_timeout_s)) {
      st = EstimatorStatus::kLost;
      why =
          "IMU stale: " +
          (have_imu_ ? "last reading " + num(imu_age) + " s ago" : std::string("no reading yet")) +
          " (limit " + num(opt_.imu_timeout_s) + " s)";
    } else if (!(sp <= opt_.lost_position_sigma_m)) {
      st = EstimatorStatus::kLost;
      why = "position 1-sigma " + num(sp) + " m beyond " + num(opt_.lost_position_sigma_m) + " m";
    } else if (!(sy <= opt_.lost_yaw_sigma_rad)) {
      st = EstimatorStatus::kLost;
      why = "yaw 1-sigma " + num(sy) + " rad beyond " + num(opt_.lost_yaw_sigma_rad) + " rad";
    } else if (gnss_age > opt_.gnss_timeout_s) {
      st = EstimatorStatus::kDegraded;
      why = "GNSS stale: no fix accepted for " + num(gnss_age) + " s; dead reckoning";
    }
  }
  const uint64_t refused =
      diag_.refused_nonfinite + diag_.refused_too_old + diag_.refused_implausible;
  if (st != EstimatorStatus::kOk && refused > 0) {
    why += "; " + std::to_string(refused) + " input(s) refused (last: " + diag_.last_refusal + ")";
  }
  status_ = st;
  reason_ = st == EstimatorStatus::kOk ? std::string() : why;

  VehicleState s;
  s.t = t;
  if (c.initialised && !c.blown) {
    const StateVec& x = c.ekf.x;
    EkfInput u;
    u.v_l = c.v_l;
    u.v_r = c.v_r;
    u.gyro = c.gyro;
    const BodyVelocity v = ekf_.body_velocity(c.ekf, u);
    s.pose = Pose2{x[kX], x[kY], x[kYaw]};
    s.vx = v.vx;
    s.vy = v.vy;
    s.wz = c.gyro - x[kGyroBias];
    s.roll = x[kRoll];
    s.pitch = x[kPitch];
    s.v_l = c.v_l;
    s.v_r = c.v_r;
    // A slip is undefined while its track (or the body, for i_s) is nearly stationary: the
    // filter holds its value, the estimate reports the seed's convention 0 (as the plant does).
    const double v0 = opt_.ekf.slip_hold_speed_mps;
    ekf_.track_slips(c.ekf, u, &s.slip_l, &s.slip_r);
    // The interval-mean speed is up to 1.5 intervals old at t: a track braking at 7 m/s^2
    // is then ~0.15 m/s slower than it says, and may have stopped. Its speed now, extrapolated
    // from the last two intervals (at most two intervals ahead), gives the probability that it
    // is still above the hold speed; the report is the slip times that probability (the plant
    // reports 0 below it): the least mean-square answer where the hold may have begun. Its
    // 1-sigma: the count quantisation of v + L (v - v_prev), three readings of which two are
    // shared, sigma_v sqrt(1 + 3L + 3L^2) with L the lead in intervals, plus a quarter of the
    // extrapolated change (the deceleration itself changes).
    if (c.enc_dt > 0.0) {
      const double lead_s = std::clamp(t - c.enc_t + 0.5 * c.enc_dt, 0.0, 2.0 * c.enc_dt);
      const double lead = lead_s / c.enc_dt;
      auto moving = [&](double v, double a) {
        const double now = v + a * lead_s;
        const double sigma = c.v_sigma * std::sqrt(1.0 + 3.0 * lead + 3.0 * lead * lead) +
                             0.25 * std::abs(a) * lead_s;
        const double z =
            ((now * v > 0.0 ? std::abs(now) : -std::abs(now)) - v0) / std::max(sigma, 1e-6);
        return 0.5 * std::erfc(-z / std::sqrt(2.0));
      };
      s.slip_l *= moving(c.v_l, c.a_l);
      s.slip_r *= moving(c.v_r, c.a_r);
    }
    s.slip_s = std::abs(v.vx) < v0 ? 0.0 : x[kSlipS];
    s.position_sigma_m = std::sqrt(std::max(c.ekf.P(kX, kX), c.ekf.P(kY, kY)));  // as for kLost
    const StateCov& cp = c.ekf.P;
    s.pose_cov = {cp(kX, kX), cp(kX, kY), cp(kX, kYaw), cp(kY, kY), cp(kY, kYaw), cp(kYaw, kYaw)};
  }
  s.valid = st == EstimatorStatus::kOk || st == EstimatorStatus::kDegraded;
  estimate_ = s;
}

EstimatorDiagnostics SlipEstimator::diagnostics() const {
  EstimatorDiagnostics d = diag_;
  d.gated = out_.gated;
  d.forced = out_.forced;
  d.free_track_switches = out_.switches;
  d.slip_boosts = out_.slip_boosts;
  d.refused_implausible += out_.implausible;
  return d;
}

}  // namespace vcm::estimation
