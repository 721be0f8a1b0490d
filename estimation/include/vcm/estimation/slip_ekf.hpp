// The extended Kalman filter behind `--estimator slip` and `--estimator noslip`: the numerical
// core (state, prediction, corrections, gating, covariance conditioning) without any buffering.
// SlipEstimator (slip_estimator.hpp) wraps it with message ordering, delay handling and health.
//
// State (StateIndex), world ENU / body REP-103, SI units:
//   x, y   position of the vehicle reference point [m]
//   yaw    psi, counter-clockwise from world x [rad], wrapped to (-pi, pi]
//   i_L, i_R, i_s   the seed's track slips and side slip [-] (bounded random walks); i_L, i_R
//                   without the mean slip's rise in a turn (slip_turn_rise, effective_slips)
//   b_g    gyro bias [rad/s] (random walk)
//   roll, pitch   phi (left side up) and theta (nose down) [rad] (random walks)
//   v      the body's forward speed over the ground [m/s], driven by the accelerometer
//   b_ax, b_ay    the x and y accelerometer biases [m/s^2] (random walks)
//   b_e, b_n      the GNSS position error correlated in time (code multipath, the atmosphere's
//                 residual), east and north [m]: first-order Gauss-Markov, a fix measures
//                 the position plus it
//
// Prediction (inputs: track speeds V_L, V_R from the encoders, gyro rate w_g):
//   [x_dot, y_dot] = c_theta * SkidSteerKinematics::pose_rate(...)[0..1]   (the seed's model,
//                    c_theta = cos(pitch) if project_on_slope, else 1: the horizontal projection)
//   psi_dot = (w_g - b_g) cos(phi)/cos(theta)                (the seed's attitude equation)
//   slips, bias, attitude: random walks.
// A free track (sliding or spinning while the other grips: EkfState::free, chosen by the
// caller with set_free_track, or by predict() with the speed rule free_track_speed_mps /
// free_track_ratio) has its contact patch speed from the rigid body instead,
// V_P = V_Q - (w_g - b_g) b (or V_Q = V_P + ...), its slip held; the yaw-rate constraint is
// then skipped.
// Corrections: GNSS position, GNSS velocity (speed and course as ENU components), the yaw-rate
// constraint w_g = w_z(V_L, V_R, i_L, i_R) + b_g with w_z = (V_R(1-i_R) - V_L(1-i_L))/b (the
// seed's track-speed yaw rate in the REP-103 sign; this is what makes the slips observable),
// and the IMU's roll and pitch.
// With a 6-axis IMU (EkfInput::has_spec_force, use_accelerometers): v is predicted by
//   v_dot = f_x - b_ax + g sin(theta)
// (the w_z v_y term of the body's acceleration is left out: v_y is the side slip's, the least
// known state, and below 0.01 m/s on the plant in its turns)
// and tied to the track model by the speed link v = V_x(V_L, V_R, slips) (update_speed_link):
// a change of the ground under the tracks shows as a change of speed the tracks do not make, and
// moves the slips even without GNSS. The lateral specific force f_y = w_z v + b_ay + g sin(phi)
// cos(theta) measures v in a turn (update_lateral_accel). Without accelerometer data v and the
// biases are held and take no part. Docs: docs/ESTIMATOR.md.
//
// Throws: the constructor throws std::invalid_argument when options.validate() fails. The
// predict/update functions do not throw; non-finite results are reported by healthy().
#pragma once

#include <cstdint>
#include <optional>

#include <Eigen/Core>

#include "vcm/core/kinematic_model.hpp"
#include "vcm/core/sensor_messages.hpp"

namespace vcm::estimation {

enum StateIndex : int {
  kX = 0,
  kY,
  kYaw,
  kSlipL,
  kSlipR,
  kSlipS,
  kGyroBias,
  kRoll,
  kPitch,
  kSpeed,
  kAccelBiasX,
  kAccelBiasY,
  kGnssBiasE,
  kGnssBiasN,
  kStateDim
};
using StateVec = Eigen::Matrix<double, kStateDim, 1>;
using StateCov = Eigen::Matrix<double, kStateDim, kStateDim>;

struct SlipEkfOptions {
  // --- Vehicle geometry and sensors (the estimator may know these, never the plant's state).
  double track_gauge_m = 2.5;      ///< b, between the track centre lines [m]
  double sprocket_radius_m = 0.3;  ///< [m]
  double counts_per_rev = 4096.0;  ///< encoder counts per sprocket revolution
  /// false: `noslip`, the slips are fixed at zero (not estimated, no yaw-rate constraint
  /// except at standstill).
  bool estimate_slips = true;
  /// Multiply the horizontal motion by cos(pitch) (the plant moves along the slope).
  bool project_on_slope = true;

  // --- Process noise (continuous-time densities).
  double position_noise = 0.01;             ///< [m/sqrt(s)]
  double position_noise_per_speed = 0.003;  ///< extra [m/sqrt(s) per m/s of forward speed]
  /// The track slips walk in the basis of their mean (i_L + i_R)/2, set by the total traction
  /// demand (soil, load, grade: slow), and their difference i_R - i_L, set by the turning
  /// moment (changes with every steering action) [1/sqrt(s)].
  /// The mean walks faster while the tracks accelerate (the drive force changes): its density
  /// is the root sum of squares of slip_mean_walk, slip_mean_walk_per_accel * (|a| - deadband)
  /// with a the tracks' mean acceleration, and slip_mean_walk_per_slip * |mean slip|.
  double slip_mean_walk = 0.002;
  /// ... in its place while the accelerometers take part: they see the speed change a slip
  /// change makes, so the slip may follow the ground faster [1/sqrt(s)].
  double slip_mean_walk_with_accel = 0.002;
  double slip_mean_walk_per_accel = 0.1;  ///< [1/sqrt(s) per m/s^2]
  double slip_accel_deadband = 0.1;       ///< |a| below this counts as steady [m/s^2]
  /// ... and faster at high slip, where the thrust-slip curve flattens and a small change of
  /// the drive force moves the slip a lot: plus slip_mean_walk_per_slip * |mean slip|.
  double slip_mean_walk_per_slip = 0.05;  ///< [1/sqrt(s)]
  double slip_diff_walk = 0.15;
  /// Mean slip rise in a turn. The thrust-slip curve F(i) is concave, so at the same total
  /// thrust a slip difference d = i_R - i_L raises the mean slip m by -F''/(8 F') d^2. For a
  /// Janosi-Hanamoto curve that is (h / m) d^2, with h a function of the thrust fraction
  /// F/F_max alone (0.04 at 0.2, 0.11 at 0.5, 0.21 at 0.75): this is h, the value at one half
  /// (docs/ESTIMATOR.md). The slip states are then the straight-driving (base) slips and each
  /// track's slip is base + rise, rise = c d^2 with c = h / m of the base mean m, |rise| <= |m|;
  /// below |m| = slip_turn_rise_min_slip, c fades linearly to 0 at m = 0 (no net thrust: h,
  /// a function of the thrust fraction, goes to 0); no rise while a track is held or free.
  /// 0: off (the states are the slips).
  double slip_turn_rise = 0.11;
  double slip_turn_rise_min_slip = 0.02;  ///< [-], see slip_turn_rise
  /// Each track's slip also walks while its own speed V changes: whether the contact patch
  /// follows the track (slip kept) or the body's inertia holds it (slip changes by
  /// (1 - i) dV/V) depends on the thrust-slip curve; density this * (1 - i) |a| / max(|V|,
  /// free_track_speed_mps) with a the track's acceleration [sqrt(s)].
  double slip_track_accel_walk = 0.5;
  double side_slip_walk = 0.003;  ///< i_s random walk [1/sqrt(s)]
  /// Dead reckoning (EkfInput::dead_reckoning): the acceleration terms and the side slip's walk
  /// in place of slip_mean_walk_per_accel, slip_track_accel_walk and side_slip_walk. With GNSS
  /// the walks let the slips follow a transient the GNSS velocity then shows; without, a slip
  /// that follows a throttle step comes back when the step is over, and summing the transients
  /// as a walk would make the covariance outgrow the error many times over.
  double slip_mean_walk_per_accel_dr = 0.02;
  double slip_track_accel_walk_dr = 0.1;
  double side_slip_walk_dr = 0.001;
  double gyro_noise_density = 2e-4;  ///< gyro white noise [rad/s/sqrt(Hz)]
  double gyro_bias_walk = 5e-5;      ///< [rad/s/sqrt(s)]
  double attitude_walk = 0.1;        ///< roll and pitch random walk [rad/sqrt(s)]

  // --- Accelerometers (6-axis IMU). Used only with estimate_slips (docs/ESTIMATOR.md,
  // "Accelerometers, laser odometry, dead reckoning").
  bool use_accelerometers = true;
  /// Specific force white noise at standstill, and its growth with speed (the tracks'
  /// vibration) [m/s^2/sqrt(Hz), and per m/s of speed]: the speed state's random walk.
  double accel_noise_density = 0.0015;
  double accel_vibration_density_per_mps = 0.005;
  double accel_bias_walk = 1.5e-4;              ///< [m/s^2/sqrt(s)]
  double initial_accel_bias_sigma_mps2 = 0.01;  ///< [m/s^2]
  double accel_bias_max_mps2 = 0.1;             ///< |b_ax|, |b_ay| <= this [m/s^2]
  /// The speed link's 1-sigma: how far the body speed may stray from the track model's at any
  /// instant beyond the slips' walk (plus the track speeds' quantisation) [m/s].
  double speed_link_sigma_mps = 0.03;
  /// The lateral measurement's model error (the lateral acceleration d(v_y)/dt, the vertical
  /// terms) [m/s^2].
  double lateral_accel_model_sigma_mps2 = 0.05;

  // --- Measurement noise.
  double gyro_sigma_radps = 0.002;            ///< 1-sigma per gyro sample [rad/s]
  double yaw_rate_model_sigma_radps = 0.004;  ///< instantaneous gyro vs interval-mean speeds
  double attitude_sigma_rad = 0.003;          ///< IMU roll and pitch 1-sigma [rad]
  double gnss_velocity_sigma_mps = 0.05;      ///< per ENU component at HDOP 1 [m/s]
  /// Per fix kind, 1-sigma per axis at HDOP 1 [m], used when a fix reports no sigma_m > 0.
  double sigma_gps_m = 2.5;
  double sigma_dgps_m = 0.5;
  double sigma_rtk_float_m = 0.2;
  double sigma_rtk_fixed_m = 0.02;
  double gnss_sigma_floor_m = 0.01;  ///< no fix is trusted more than this [m]
  /// The share of a fix's sigma that is correlated in time: the GNSS bias states' steady
  /// 1-sigma is this times the fix's sigma, the white rest sqrt(1 - this^2) times it. 0: the
  /// fixes' errors are white (the bias states are held at 0).
  double gnss_bias_fraction = 0.8;
  double gnss_bias_tau_s = 30.0;  ///< the bias's correlation time [s]

  // --- Bounds (the random walks are clamped to a physical range after every correction).
  double slip_min = -1.0;
  double slip_max = 1.0;
  double side_slip_max = 0.5;  ///< |i_s| <= this
  double gyro_bias_max_radps = 0.05;
  double attitude_max_rad = 1.2;  ///< |roll|, |pitch| <= this (< pi/2)

  /// A track's slip is held (not updated, no process noise) while |V| < this; i_s while
  /// |V_x| < this. The seed's slips are undefined at standstill.
  double slip_hold_speed_mps = 0.1;
  /// A track slower than this while the other is at least this fast is "free": braked or
  /// locked, its contact patch still slides with the body, which V(1 - i) cannot represent
  /// (i -> -inf). Its patch speed is then the other track's minus the gyro's w_z b (rigid
  /// body), its slip is held in the state and reported from that patch speed. 0: never.
  double free_track_speed_mps = 0.5;
  /// ... or slower than this fraction of the other track's speed (a tight turn, where the
  /// inner track's V(1 - i) is small and its slip poorly observed). 0: absolute only.
  double free_track_ratio = 0.7;
  /// Without GNSS (free_track(s, u)) a track the ratio proposes becomes free only if it
  /// slides: its slip below this (e.g. -0.3). A braked inner track that grips then keeps the
  /// yaw-rate constraint. A track already free stays free while the ratio proposes it (its
  /// held slip would restart from a patch speed that is poorly known while the track is slow).
  /// 1: the ratio alone, as shipped (docs/ESTIMATOR.md, "Dead reckoning through a tight turn":
  /// -0.3 was worse on held-out generated ground) [-].
  double free_track_slide_slip = 1.0;
  /// true: predict() keeps s.free as it is and the caller chooses the free track
  /// (set_free_track; SlipEstimator picks it by the GNSS velocity); false: predict() applies
  /// the speed rule above.
  bool free_track_by_gnss = true;

  // --- Gating: a measurement whose NIS exceeds the chi-square quantile is rejected.
  double gate_probability = 0.9995;
  /// After this many consecutive rejections of one measurement kind, the next one is applied
  /// without the gate (the filter, not the sensor, is then assumed wrong).
  int gate_force_after = 10;

  // --- Initialisation (at the first GNSS fix).
  std::optional<double> initial_yaw;  ///< [rad]; empty: from the first fix with a course
  double initial_yaw_sigma_rad = 0.05;
  double course_yaw_sigma_rad = 0.2;  ///< when the yaw comes from a GNSS course
  double initial_slip_sigma = 0.1;
  double initial_side_slip_sigma = 0.01;
  double initial_gyro_bias_sigma_radps = 0.005;
  double initial_attitude_sigma_rad = 0.02;

  // --- Integration.
  double max_step_s = 0.02;  ///< longer predictions are split into steps of at most this

  /// Throws std::invalid_argument naming the first bad field and the valid range.
  void validate() const;
};

/// What drives one prediction interval (and linearises the corrections in it).
struct EkfInput {
  double v_l = 0.0;          ///< left track speed V_L [m/s]
  double v_r = 0.0;          ///< right track speed V_R [m/s]
  double gyro = 0.0;         ///< raw gyro yaw rate w_g, bias included [rad/s]
  double speed_sigma = 0.0;  ///< 1-sigma of each track speed (encoder quantisation) [m/s]
  double accel = 0.0;        ///< mean track acceleration, low-passed [m/s^2]
  double accel_l = 0.0;      ///< left track acceleration, low-passed [m/s^2]
  double accel_r = 0.0;      ///< right track acceleration, low-passed [m/s^2]
  /// The IMU's mean specific force over the interval, body x [m/s^2], when it has
  /// accelerometers.
  bool has_spec_force = false;
  double spec_force_x = 0.0;
  /// No GNSS fix for a while: the dead-reckoning walks apply (SlipEkfOptions::*_dr).
  bool dead_reckoning = false;
};

struct EkfState {
  double t = 0.0;  ///< time of validity [s]
  StateVec x = StateVec::Zero();
  StateCov P = StateCov::Identity();
  int free = -1;  ///< the free track (-1 none, 0 left, 1 right) the model uses
  /// The speed state has been set from the track model (the first speed link with
  /// accelerometer data, again after kUnlinkAfterS without).
  bool speed_linked = false;
  double without_accel_s = 0.0;  ///< time predicted without accelerometer data [s]
  /// The GNSS bias's steady 1-sigma for the fixes of late [m] (0 before the first fix).
  double gnss_bias_sigma = 0.0;
};

enum class UpdateResult { kAccepted, kGated, kSkipped };

struct UpdateInfo {
  UpdateResult result = UpdateResult::kSkipped;
  double nis = 0.0;  ///< normalised innovation squared y' S^-1 y
  int dof = 0;
  double innovation = 0.0;      ///< y of a 1-dof measurement
  double innovation_var = 0.0;  ///< its S
};

class SlipEkf {
 public:
  explicit SlipEkf(const SlipEkfOptions& options);

  const SlipEkfOptions& options() const { return opt_; }
  const SkidSteerKinematics& kinematics() const { return kin_; }

  /// The state at the first fix: position (1-sigma pos_sigma per axis) from it, yaw given,
  /// slips and bias 0, attitude given; the initial sigmas of the options.
  EkfState initial_state(double t, double x, double y, double pos_sigma, double yaw,
                         double yaw_sigma, double roll, double pitch) const;

  /// Predicts s by dt >= 0 seconds with input u held over the interval (split into steps of at
  /// most max_step_s). Slips are held while their track is (nearly) stationary.
  void predict(EkfState& s, const EkfInput& u, double dt) const;

  /// Corrections. `force` skips the gate. Returns whether the measurement was applied.
  UpdateInfo update_position(EkfState& s, const EkfInput& u, double x, double y, double sigma_m,
                             bool force = false) const;
  /// GNSS ground velocity, ENU components [m/s].
  UpdateInfo update_velocity(EkfState& s, const EkfInput& u, double ve, double vn, double sigma_mps,
                             bool force = false) const;
  /// Yaw-rate constraint: the gyro reading against the track model (with slips) plus the bias.
  /// In `noslip` mode applied only when both tracks are stationary (then w_z = 0: the gyro
  /// measures its bias).
  UpdateInfo update_yaw_rate(EkfState& s, const EkfInput& u, double gyro, bool force = false) const;
  /// The speed link: the speed state against the track model's forward speed (applied at every
  /// encoder interval). Skipped without accelerometer data. The Jacobian is taken at `lin`
  /// (the same input with smoothed track speeds). dead_reckoning (no recent GNSS): the
  /// accelerometer's bias and the attitude are not corrected by it.
  UpdateInfo update_speed_link(EkfState& s, const EkfInput& u, const EkfInput& lin,
                               bool dead_reckoning, bool force = false) const;
  /// The lateral specific force f_y [m/s^2], a mean over n_samples IMU samples of 1-sigma
  /// sample_sigma each, at the input's gyro rate. Skipped without accelerometer data.
  UpdateInfo update_lateral_accel(EkfState& s, const EkfInput& u, double f_y, double sample_sigma,
                                  int n_samples, bool force = false) const;
  /// Whether the accelerometer states take part for this input.
  bool accel_active(const EkfInput& u) const {
    return opt_.use_accelerometers && opt_.estimate_slips && u.has_spec_force;
  }
  /// Adds sigma^2 to the variance of the mean slip (i_L + i_R)/2, as a change of the ground
  /// would (the tracks' slips each, and their covariance); held tracks are left alone.
  void boost_mean_slip(EkfState& s, const EkfInput& u, double sigma) const;
  /// The specific force's 1-sigma per IMU sample at the given forward speed and rate [m/s^2].
  double accel_sample_sigma(double speed_mps, double rate_hz) const;
  /// The body's mean forward and lateral velocity over an interval (laser odometry) [m/s],
  /// its 2x2 covariance R [(m/s)^2], against the model's at `lin` (the input with the track
  /// speeds smoothed over about that interval).
  UpdateInfo update_body_velocity(EkfState& s, const EkfInput& lin, double vx, double vy,
                                  const Eigen::Matrix2d& R, bool force = false) const;
  /// IMU roll and pitch [rad].
  UpdateInfo update_attitude(EkfState& s, const EkfInput& u, double roll, double pitch,
                             bool force = false) const;

  /// 1-sigma per axis for a fix: its own sigma_m when > 0, else the fix kind's value times HDOP;
  /// at least gnss_sigma_floor_m. Empty for FixKind::kNone or an unknown kind.
  std::optional<double> gnss_sigma(const GnssFix& f) const;

  /// Body velocity of the model at the state and input (REP-103).
  BodyVelocity body_velocity(const EkfState& s, const EkfInput& u) const;

  /// The speed rule's free track (free_track_speed_mps): -1 none, 0 left, 1 right.
  int free_track(const EkfInput& u) const;
  /// The speed rule checked against the slips of s (for dead reckoning, where no GNSS
  /// velocity arbitrates): a track the ratio proposes becomes free only if it slides
  /// (free_track_slide_slip) and stays free while proposed; one slower than
  /// free_track_speed_mps is free.
  int free_track(const EkfState& s, const EkfInput& u) const;

  /// Makes `free` (-1 none, 0 left, 1 right; none in noslip) the free track of s. A track that
  /// stops being free restarts its held slip from its patch speed (1-sigma initial_slip_sigma).
  void set_free_track(EkfState& s, const EkfInput& u, int free) const;

  /// Log-likelihood of a GNSS velocity (ENU [m/s], 1-sigma per component) under the model of
  /// s: how well its free-track choice explains it.
  double velocity_log_likelihood(const EkfState& s, const EkfInput& u, double ve, double vn,
                                 double sigma_mps) const;

  /// The model's track slips at state x with free track `free` and input u: the base slips
  /// plus the turn rise (slip_turn_rise; none while a track is free or held), clamped to
  /// [slip_min, slip_max]; E (optional) is their Jacobian with respect to the states
  /// [i_L, i_R]. A free track's slip is not replaced here.
  void effective_slips(const StateVec& x, int free, const EkfInput& u, double* slip_l,
                       double* slip_r, Eigen::Matrix2d* E = nullptr) const;

  /// The seed's slips i_L, i_R as the plant reports them: 0 while |V| < slip_hold_speed_mps,
  /// a free track's from its patch speed, clamped to [-1, 1].
  void track_slips(const EkfState& s, const EkfInput& u, double* slip_l, double* slip_r) const;

  /// Symmetrises P, removes the rows and columns of states not estimated (noslip), and floors
  /// its eigenvalues at min_variance if it is not positive definite. False when P or x is not
  /// finite (nothing can be repaired).
  bool condition(EkfState& s) const;

  /// Chi-square gate threshold for 1 or 2 degrees of freedom.
  double gate(int dof) const { return dof == 1 ? gate1_ : gate2_; }

  static constexpr double kMinVariance = 1e-12;
  /// The speed state's initial variance [(m/s)^2]: unknown until the speed link.
  static constexpr double kInitialSpeedVariance = 1.0;
  /// Without accelerometer data for this long the speed state is set afresh at the next link
  /// (a lost frame or two only holds it) [s].
  static constexpr double kUnlinkAfterS = 0.25;

 private:
  SlipEkfOptions opt_;
  SkidSteerKinematics kin_;
  double gate1_ = 0.0, gate2_ = 0.0;

  void step(EkfState& s, const EkfInput& u, double h) const;
  /// GNSS velocity innovation y, its Jacobian H and noise R (the fix's sigma plus the track
  /// speeds' quantisation through the model), shared by the update and the likelihood.
  void velocity_innovation(const EkfState& s, const EkfInput& u, double ve, double vn,
                           double sigma_mps, Eigen::Vector2d* y,
                           Eigen::Matrix<double, 2, kStateDim>* H, Eigen::Matrix2d* R) const;
  /// The model's input with a free track replaced by its patch speed (slip 0).
  /// The model's input; when given, *eff gets the effective [i_L, i_R] (before a free track's
  /// zeroing) and *E their Jacobian (effective_slips).
  KinematicInput model_input(const EkfState& s, const EkfInput& u, Eigen::Vector2d* eff = nullptr,
                             Eigen::Matrix2d* E = nullptr) const;
  /// Horizontal velocity [x_dot, y_dot] of the model, its Jacobian with respect to the state
  /// and (optionally) to the track speeds [V_L, V_R].
  Eigen::Vector2d ground_velocity(const EkfState& s, const EkfInput& u,
                                  Eigen::Matrix<double, 2, kStateDim>* J,
                                  Eigen::Matrix2d* G = nullptr) const;
  /// Which states a correction may change (slips held at standstill or not estimated).
  void held_mask(const EkfState& s, const EkfInput& u, bool held[kStateDim]) const;
  void clamp(StateVec& x) const;
  /// The GNSS bias states at 0 with their steady variance sigma^2, uncorrelated.
  void reset_gnss_bias(EkfState& s, double sigma) const;
  template <int M>
  UpdateInfo apply(EkfState& s, const EkfInput& u, const Eigen::Matrix<double, M, 1>& y,
                   const Eigen::Matrix<double, M, kStateDim>& H,
                   const Eigen::Matrix<double, M, M>& R, bool force, bool rate_only,
                   uint32_t frozen = 0) const;
};

/// Upper quantile of the chi-square distribution with 1 or 2 degrees of freedom:
/// P(X <= q) = p. Throws std::invalid_argument unless p in (0, 1) and dof in {1, 2}.
double chi2_quantile(double p, int dof);

}  // namespace vcm::estimation
