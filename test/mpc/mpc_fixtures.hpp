// Shared OCP fixtures of the MPC suites.
#pragma once

#include <cmath>
#include <string>

#include "vcm/core/units.hpp"
#include "vcm/mpc/ocp.hpp"
#include "vcm/mpc/solver.hpp"

namespace vcm::mpc::testing {

/// The shipped track model (config/calibration/tracked_15t.yaml).
inline TrackModel shipped_model() {
  return load_track_model(std::string(VCM_SOURCE_DIR) + "/config/calibration/tracked_15t.yaml");
}

inline OcpOptions fixture_options(int horizon = 20) {
  OcpOptions o;
  o.horizon = horizon;
  return o;
}

/// Reference: the straight line y = 0 heading east; no obstacles.
inline OcpParameters straight_params(const Ocp& ocp, double y0, double yaw0, double v0,
                                     double v_ref) {
  OcpParameters p;
  const int n = ocp.horizon();
  p.resize(n);
  p.s0 << 0.0, y0, yaw0, v0, v0;
  p.u_prev << 0.3, 0.0, 0.0;
  p.slip_l = 0.06;
  p.slip_r = 0.04;
  p.slip_s = 0.01;
  p.roll = 0.05;
  p.pitch = -0.03;
  p.v_ref = v_ref;
  for (int k = 0; k < n; ++k) {
    const double x = std::max(v0, 1.0) * ocp.options().step_s * (k + 1);
    p.ref_point[k] = Eigen::Vector2d(x, 0.0);
    p.ref_normal[k] = Eigen::Vector2d(0.0, 1.0);
    p.ref_heading[k] = 0.0;
    p.obs_point[k] = Eigen::Vector2d(x, y0);
  }
  return p;
}

/// A straight reference with an obstacle ahead, linearised at the nominal points: a disc of
/// radius r at (x_obs, y_obs).
inline void add_disc_obstacle(OcpParameters* p, double x_obs, double y_obs, double r) {
  const int n = static_cast<int>(p->ref_point.size());
  for (int k = 0; k < n; ++k) {
    const Eigen::Vector2d q = p->obs_point[k];
    const Eigen::Vector2d d = q - Eigen::Vector2d(x_obs, y_obs);
    const double dist = d.norm();
    p->obs_distance[k] = std::max(dist - r, 0.0);
    p->obs_gradient[k] = dist > 1e-9 ? Eigen::Vector2d(d / dist) : Eigen::Vector2d(0.0, 1.0);
  }
}

/// A varied, non-optimal trajectory for derivative checks (not at bounds).
inline Trajectory test_trajectory(const Ocp& ocp, const OcpParameters& p) {
  Trajectory t;
  const int n = ocp.horizon();
  t.resize(n);
  for (int k = 0; k < n; ++k) {
    t.inputs[k] = InputVec(0.4 + 0.2 * std::sin(0.7 * k), 0.2 + 0.1 * std::cos(0.3 * k),
                           0.3 + 0.1 * std::sin(1.1 * k));
  }
  ocp.rollout(t.inputs, p, &t.states);
  for (int k = 0; k <= n; ++k) {
    t.states[k](1) += 0.3 * std::sin(0.5 * k);  // off the dynamics a little
    t.states[k](2) += 0.05 * std::cos(0.9 * k);
  }
  t.states[0] = p.s0;
  for (int k = 0; k < n; ++k) t.slacks[k] = 0.1 + 0.05 * k;
  return t;
}

}  // namespace vcm::mpc::testing
