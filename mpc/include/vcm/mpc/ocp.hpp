// The optimal control problem of the nonlinear MPC, written once and shared by every backend.
//
// State s = [x, y, psi, V_L, V_R] (world ENU position [m], yaw [rad] CCW positive (REP-103),
// left and right track speeds [m/s]); input u = [throttle, brake_l, brake_r], the *demands* of
// the identified calibration tables in [0, 1] (the controller sends table(demand) to the
// drive-by-wire, as the rule-based controller does), so that the model is smooth across the
// actuators' dead-bands.
//
// Dynamics, explicit Euler with step h, F(s, u) = s + h f(s, u):
//   slip-aware kinematics (core/kinematic_model.hpp, REP-103 sign of the yaw rate)
//     V_x = (a_L V_L + a_R V_R)/2,  a = 1 - i,  V_y = i_s V_x
//     x_dot = V_x (cos psi - i_s sin psi),  y_dot = V_x (sin psi + i_s cos psi)
//     psi_dot = c ((a_R - g) V_R - (a_L - g) V_L)/b,  c = cos(roll)/cos(pitch)
//   where g (yaw_slip_gain) is the slip difference a turn itself makes: i_R - i_L = delta +
//   kappa D / V_s (the outer track delivers the turn's thrust, so it slips more), so that
//   a_R V_R - a_L V_L = (1 - i_m) D - (delta + kappa D / V_s) V; the OCP holds delta (in a_L, a_R)
//   and g = kappa V / V_s at the initial state, so that a plan that straightens the tracks also
//   takes back the turn's slip difference.
//   track-speed model (TrackModel, identified by `vcm identify`), V = (V_L+V_R)/2, D = V_R - V_L
//     V_dot = k_u u_t - c1 V - (c0 + k_b (b_l + b_r)/2) tanh(V/v_eps) + d_V
//     D_dot = k_d (b_l - b_r) tanh(V/v_eps) - c_d D
// The slips i_L, i_R (less the turn's part, g), i_s, the attitude (roll, pitch) and the
// disturbance d_V (what the
// identified model misses on this soil and slope: offset-free MPC, estimated by the controller)
// are parameters: current values, held over the horizon.
//
// Cost (each a named term, testable alone; k = 1..N on states, k = 0..N-1 on inputs):
//   cross_track  w_ct  sum (n_k . (p_k - r_k))^2     offset to the reference point along n_k
//   heading      w_h   sum (psi_k - theta_k)^2       theta_k unwrapped near the current yaw
//   speed        w_v   sum (V_x,k - v_ref)^2
//   effort       sum w_thr u_t^2 + w_brk (b_l^2 + b_r^2)
//   smoothness   sum w_dthr du_t^2 + w_dbrk (db_l^2 + db_r^2), du_0 against the previous command
//   terminal     w_T_ct e_N^2 + w_T_h (psi_N - theta_N)^2 + w_T_v (V_x,N - v_ref)^2
//   corner       w_c sum c_k |p_k - q_k|^2, c_k in {0, 1}: the stage whose reference passes a
//                path vertex q_k where the path turns (the projection slides round a vertex,
//                so cross-track alone lets the plan cut the corner and miss a waypoint)
//   obstacle     w_obs sum sigma_k^2 with the soft clearance constraint
//                d_k + g_k . (p_k - pbar_k) + sigma_k >= d_safe, sigma_k >= 0
//                (the distance field linearised at the nominal trajectory pbar_k).
//   turn_limit   w_tl sum max(0, |psi_dot_k| - (w_0 + kappa V_x,k))^2: the yaw rate the ground
//                lets the vehicle reach at its speed (a pivot rate w_0 where the ground allows a
//                pivot, and the curvature kappa of the tightest turn made while moving); both
//                are parameters set by the controller from the estimated slips. psi_dot and V_x
//                are linear in (V_L, V_R) at the held slips, so the term is piecewise quadratic.
//   speed_floor  w_sf sum max(0, v_floor - V_x,k)^2: where the ground allows no pivot, the
//                speed the vehicle must keep to make the turn ahead (set by the controller).
// Constraints: 0 <= u <= 1; |u_k - u_{k-1}| <= rate * h; V_x,k <= v_max,k (the speed limit, relaxed
// by a feasible deceleration when the vehicle starts above it).
//
// Units SI. Nothing here throws except the constructors and validate() (std::invalid_argument
// naming the field).
#pragma once

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace vcm::mpc {

constexpr int kNx = 5;  ///< state size
constexpr int kNu = 3;  ///< input size

using StateVec = Eigen::Matrix<double, kNx, 1>;
using InputVec = Eigen::Matrix<double, kNu, 1>;
using StateMat = Eigen::Matrix<double, kNx, kNx>;
using InputMat = Eigen::Matrix<double, kNx, kNu>;

/// Parameters of the track-speed model (see the file comment). Read from the `track_model:`
/// section of the calibration file written by `vcm identify`; the defaults are that file's
/// values for tracked_15t on sandy loam.
struct TrackModel {
  double k_u = 1.444;   ///< [m/s^2 per unit throttle demand]
  double c1 = 0.11185;  ///< [1/s]
  double c0 =
      -0.26846;  ///< [m/s^2]; negative: demand 0 is the table's dead-band edge, not zero drive
  double k_b = 5.5984;   ///< [m/s^2 per unit mean brake demand]
  double k_d = 0.82964;  ///< [m/s^2 per unit brake difference]
  double c_d = 0.83326;  ///< [1/s]
  double v_eps = 0.5;    ///< [m/s]
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// Reads `track_model:` of a calibration file (config/calibration/tracked_15t.yaml). Throws
/// ConfigError with file, line and key when the section or a key is missing or bad.
TrackModel load_track_model(const std::string& calibration_file);

/// Weights and limits of the OCP.
struct OcpOptions {
  int horizon = 20;            ///< N stages
  double step_s = 0.1;         ///< h [s]
  double track_gauge_m = 2.5;  ///< b [m]
  double w_cross_track = 2.0;  ///< [1/m^2]
  double w_heading = 4.0;      ///< [1/rad^2]
  double w_speed = 1.0;        ///< [s^2/m^2]
  double w_throttle = 0.05;    ///< effort
  double w_brake = 0.1;
  double w_dthrottle = 2.0;  ///< smoothness, per (demand change)^2
  double w_dbrake = 2.0;
  double w_terminal_cross_track = 10.0;
  double w_terminal_heading = 10.0;
  double w_terminal_speed = 2.0;
  double w_corner = 10.0;        ///< per m^2 from a corner vertex (0: off)
  double w_obstacle = 200.0;     ///< per m^2 of slack
  double w_turn_limit = 0.0;     ///< per (rad/s)^2 of yaw rate beyond the ground's limit (0: off)
  double w_speed_floor = 0.0;    ///< per (m/s)^2 of forward speed below the floor (0: off)
  double clearance_m = 2.5;      ///< d_safe: from the reference point to the nearest obstacle
  double max_speed_mps = 5.556;  ///< speed limit (20 km/h)
  double speed_limit_decel_mps2 = 1.5;  ///< relaxation of the limit when starting above it
  double rate_throttle_per_s = 2.0;     ///< |d throttle/dt| limit [1/s]
  double rate_brake_per_s = 4.0;        ///< |d brake/dt| limit [1/s]
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// Per-solve data: the initial state, the previous command, the estimator's slips and attitude,
/// the reference and the linearised obstacle constraints along the horizon. Stage arrays have
/// N entries, entry k for state k+1.
struct OcpParameters {
  StateVec s0 = StateVec::Zero();
  InputVec u_prev = InputVec::Zero();  ///< previous demands (the rate limits start from them)
  double slip_l = 0.0, slip_r = 0.0, slip_s = 0.0;
  /// g of the file comment: the yaw gain a track-speed difference loses to the slip difference
  /// it makes [-]. Finite, >= 0 and below min(1 - slip_l, 1 - slip_r) (0: slips held as given).
  double yaw_slip_gain = 0.0;
  double roll = 0.0, pitch = 0.0;  ///< [rad]
  double dist_v = 0.0;             ///< d_V [m/s^2], additive on V_dot
  double v_ref = 0.0;              ///< [m/s] along body x
  /// The track-speed difference model's k_d and c_d scaled by these (the controller adapts
  /// them online to the soil; 1: as identified). Finite, > 0.
  double k_d_scale = 1.0, c_d_scale = 1.0;
  /// Multiplies w_cross_track and w_terminal_cross_track (the controller discounts them while
  /// the estimate dead reckons). In [0, 1].
  double cross_track_scale = 1.0;
  /// The yaw-rate limit of the turn_limit term, |psi_dot| <= turn_rate_rest + turn_curvature V_x:
  /// the yaw rate at standstill [rad/s] (a pivot; 0 where the ground does not allow one) and
  /// the curvature of the tightest turn while moving [1/m]. Finite, >= 0.
  double turn_rate_rest = 10.0, turn_curvature = 1.0;
  /// The speed_floor term's floor [m/s] (0: off): on ground that does not allow a pivot, the
  /// speed below which the vehicle cannot make the turn ahead. Finite, >= 0.
  double speed_floor = 0.0;
  std::vector<Eigen::Vector2d> ref_point;  ///< r_k
  /// n_k, unit, on the left of the path: the segment's normal, or where the projection is
  /// clamped (a vertex on a corner's outside) the direction from r_k to the nominal position.
  std::vector<Eigen::Vector2d> ref_normal;
  std::vector<double> ref_heading;            ///< theta_k [rad], unwrapped
  std::vector<double> obs_distance;           ///< d_k at pbar_k [m] (large: none)
  std::vector<Eigen::Vector2d> obs_gradient;  ///< g_k
  std::vector<Eigen::Vector2d> obs_point;     ///< pbar_k
  std::vector<double> corner_on;              ///< c_k: 1 where stage k passes a corner, else 0
  std::vector<Eigen::Vector2d> corner_point;  ///< q_k

  /// Resizes every stage array to n with neutral values (a straight eastbound reference, no
  /// obstacles).
  void resize(int n);
  /// Empty when usable with horizon n, else the reason (size or non-finite value).
  std::string check(int n) const;
};

/// The named cost terms.
enum class CostTerm {
  kCrossTrack,
  kHeading,
  kSpeed,
  kEffort,
  kSmoothness,
  kTerminal,
  kCorner,
  kObstacle,
  kTurnLimit,
  kSpeedFloor
};
constexpr std::array<CostTerm, 10> kAllCostTerms = {
    CostTerm::kCrossTrack, CostTerm::kHeading,   CostTerm::kSpeed,  CostTerm::kEffort,
    CostTerm::kSmoothness, CostTerm::kTerminal,  CostTerm::kCorner, CostTerm::kObstacle,
    CostTerm::kTurnLimit,  CostTerm::kSpeedFloor};
const char* to_string(CostTerm t);

/// A trajectory over the horizon: states s_0..s_N, inputs u_0..u_{N-1}, slacks sigma_1..sigma_N.
struct Trajectory {
  std::vector<StateVec> states;
  std::vector<InputVec> inputs;
  std::vector<double> slacks;
  void resize(int n);
};

/// The OCP: dynamics with first and second derivatives, the cost terms, the constraints. Layout
/// of the multiple-shooting vector z: per stage k = 0..N-1 the block [u_k (3), s_{k+1} (5),
/// sigma_{k+1} (1)], so z has 9 N entries (s_0 is a parameter).
class Ocp {
 public:
  static constexpr int kBlock = kNu + kNx + 1;  ///< variables per stage
  static constexpr int kConPerStage = 10;       ///< 5 dynamics, 3 rate, 1 speed, 1 obstacle

  /// Throws std::invalid_argument if an option or the model does not validate.
  Ocp(OcpOptions options, TrackModel model);

  const OcpOptions& options() const { return opt_; }
  const TrackModel& model() const { return model_; }
  int horizon() const { return opt_.horizon; }
  int num_vars() const { return kBlock * opt_.horizon; }
  int num_constraints() const { return kConPerStage * opt_.horizon; }

  // ---- Dynamics ----
  /// F(s, u) = s + h f(s, u); A = dF/ds and B = dF/du when non-null.
  StateVec step(const StateVec& s, const InputVec& u, const OcpParameters& p, StateMat* a = nullptr,
                InputMat* b = nullptr) const;
  /// Second derivatives of lambda . F(s, u) with respect to (s, u) (8 x 8, symmetric).
  Eigen::Matrix<double, kNx + kNu, kNx + kNu> step_hessian(const StateVec& s, const InputVec& u,
                                                           const OcpParameters& p,
                                                           const StateVec& lambda) const;
  /// (V_dot, D_dot) of the identified track-speed model alone, without d_V, with k_d and c_d
  /// scaled by kd_scale and cd_scale.
  Eigen::Vector2d track_model_rates(const StateVec& s, const InputVec& u, double kd_scale = 1.0,
                                    double cd_scale = 1.0) const;
  /// Body forward speed V_x = (a_L V_L + a_R V_R)/2 of a state.
  double forward_speed(const StateVec& s, const OcpParameters& p) const;
  /// The model's yaw rate psi_dot = c ((a_R - g) V_R - (a_L - g) V_L)/b of a state [rad/s].
  double yaw_rate(const StateVec& s, const OcpParameters& p) const;
  /// Speed limit of state k+1 (k = 0..N-1).
  double speed_limit(int k, const OcpParameters& p) const;
  /// s_0 .. s_N from the inputs (single shooting); slacks left empty.
  void rollout(const std::vector<InputVec>& u, const OcpParameters& p,
               std::vector<StateVec>* states) const;

  // ---- Cost, stage-wise (what the backends call) ----
  /// State terms of state k+1 (k = 0..N-1): cross-track, heading, speed, corner, turn limit,
  /// and terminal at k = N-1. Adds gradient (5) and Hessian (5x5) when non-null.
  double state_cost(int k, const StateVec& s, const OcpParameters& p, StateVec* grad,
                    StateMat* hess) const;
  /// Effort and smoothness of u_k given u_{k-1} (u_prev for k = 0); gradient parts added to
  /// g_u (d/du_k) and g_prev (d/du_{k-1}) when non-null. The Hessian is constant: diagonal
  /// `effort_hessian()` + `smooth_hessian()` on u_k, u_{k-1} and -smooth on the cross term.
  double input_cost(const InputVec& u, const InputVec& u_before, InputVec* g_u,
                    InputVec* g_prev) const;
  InputVec effort_hessian() const;  ///< diagonal
  InputVec smooth_hessian() const;  ///< diagonal
  /// Obstacle slack needed at state k+1: max(0, d_safe - d_lin(p)), and its gradient in (x, y).
  double obstacle_violation(int k, const StateVec& s, const OcpParameters& p,
                            Eigen::Vector2d* grad) const;

  // ---- Cost, by term on the multiple-shooting vector z (what the tests call) ----
  /// Value of one term at z; its gradient (size 9N) when grad is non-null.
  double cost_term(CostTerm t, const Eigen::VectorXd& z, const OcpParameters& p,
                   Eigen::VectorXd* grad) const;
  /// Total cost = the sum of every term.
  double cost(const Eigen::VectorXd& z, const OcpParameters& p, Eigen::VectorXd* grad) const;
  /// Constraints c(z) (10 N) in the layout above, and their bounds.
  Eigen::VectorXd constraints(const Eigen::VectorXd& z, const OcpParameters& p) const;
  void constraint_bounds(const OcpParameters& p, Eigen::VectorXd* lo, Eigen::VectorXd* hi) const;

  /// Packs / unpacks a trajectory into z (states[0] is ignored on packing and set to p.s0).
  Eigen::VectorXd pack(const Trajectory& t) const;
  Trajectory unpack(const Eigen::VectorXd& z, const OcpParameters& p) const;

  static constexpr double kInf = 1e19;  ///< Ipopt's "no bound"

 private:
  OcpOptions opt_;
  TrackModel model_;
};

}  // namespace vcm::mpc
