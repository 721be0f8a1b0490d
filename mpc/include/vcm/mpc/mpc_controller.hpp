// The nonlinear MPC as a control::Controller (`--controller mpc --solver ipopt|nlopt`).
//
// Each step: validate the input (as the rule-based controller does) -> speed direction and gear
// (as the rule-based controller: the sign of the speed setpoint, gear changes at standstill;
// reversing is solved as forward driving of the vehicle turned by pi with the tracks swapped)
// -> very small setpoint: full brake, reset -> the OCP's parameters (the estimate's pose, track
// speeds, slips, roll and pitch; the reference by projecting the nominal trajectory, the shifted
// previous solution, onto the path; the distance field linearised along it) -> solve within the
// time budget (default half the control period) -> command = calibration tables(u_0).
//
// Failures (no convergence, timeout, numerical trouble): the shifted previous solution's input
// is sent (status kFallback, reason "mpc: <status>: shifted previous solution"), and the warm
// start is discarded (the next solve starts cold). After max_failures consecutive failures, or
// with no previous solution, the rule-based controller drives (kFallback, reason "mpc: ...: rule
// controller") until the MPC solves again. A solution whose predicted clearance (linearised
// distance field) drops below min_clearance_m within the horizon gives the safe command
// (kSafeStop, "mpc: obstacle clearance cannot be kept").
//
// Offset-free tracking: the disturbance d_V of the track-speed model (what the identified model
// misses on this soil and slope: mud, a climb) is estimated each step from the residual of the
// measured mean track speed against the model's prediction under the last command, low-pass
// filtered (disturbance_tau_s), bounded, held near standstill, and passed to the OCP.
//
// Online adaptation of the track-speed difference model (adapt_track_model): k_d and c_d
// (identified on sandy loam) are scaled by TrackModelAdapter, a forgetting least-squares fit of the
// measured D response to the brake difference, and the OCP predicts with the fitted values. On mud
// one braked track lets the other spin up: D responds several times faster than identified, and
// with the identified model the MPC steers with full brakes and oscillates.
//
// The slip difference of a turn (turn_slip_model): the outer track slips more, the more so the
// larger the track-speed difference. TurnSlipFit fits i_R - i_L = delta + kappa D / V_s to the
// estimated slips online; the OCP holds delta and lets kappa's part go with the planned track
// speeds (OcpParameters::yaw_slip_gain). Holding the whole slip difference made a plan that
// straightens the tracks predict the turn's slips still on (a phantom turn), and overrated
// the yaw that a track-speed difference buys on soft ground.
//
// Dead reckoning (the estimate's position 1-sigma above dead_reckoning_sigma_m, e.g. in a GNSS
// outage): the cross-track weights are scaled by (sigma_0 / sigma)^2, not below
// dead_reckoning_min_scale. The cross-track error is then known only to sigma, and chasing it
// with the brakes excites slip transients that dead reckoning cannot follow.
//
// Off the path (|cross-track| above max_cross_track_m or |heading error| above
// max_heading_error_rad, back below half of both): the rule-based controller drives (kFallback,
// "mpc: off the path ..."); far from the path the tracking problem has poor local minima.
//
// Past the end of the reference path (a waypoint passed wide, so guidance keeps the leg): the
// rule-based controller steers to guidance's heading setpoint.
//
// A track slipping beyond max_model_slip (spinning on mud): the rule-based controller drives;
// beyond it the slip no longer follows the track-speed difference as the turn's slip model
// has it (a track near its saturation slip), so the OCP would predict turns that do not happen.
//
// Corners (OcpOptions::w_turn_limit > 0): the OCP penalises yaw rates beyond
// turn_rate_rest + turn_curvature V_x. The ground's traction use in straight driving is read
// from the estimated slips through the Janosi-Hanamoto thrust-slip curve; a pivot is allowed
// (turn_rate_rest = pivot_rate_radps) only where the outer track's traction reserve can
// overcome the turning moment at radius 0, otherwise turn_rate_rest is 0 and the vehicle turns
// only while it moves. There (OcpOptions::w_speed_floor > 0) a corner ahead or being turned sets
// a speed floor, the speed whose momentum pays for the turn, and the spinning-track hand-over
// waits for turn_max_model_slip until the slip is back below max_model_slip (docs/MPC.md,
// "Corners on soft ground").
//
// Solving ahead (solve_ahead): the step that drives on the MPC's solution also launches the
// next step's solve on a thread of its own, from the state predicted one control period ahead
// under the command just sent (the OCP's model, explicit Euler), and the next step takes that
// solution instead of solving: the control step does not wait for the solver unless a solve
// overran the period. The solve's wall-time budget is the same fraction of the period. A solve
// is taken only by the step it was made for (same time, path revision and direction, no
// restart since); otherwise, and after a hand-over, the step solves as before. The thread
// runs one priority below the control thread where that is a real-time one. In a simulation
// (faster than real time) the next step waits for the solve, so the run stays deterministic.
//
// Stall watchdog: if the MPC keeps solving but the vehicle has not moved (|V_x| below
// stall_speed_mps for stall_time_s with a speed setpoint of at least 2 stall_speed_mps), the
// rule-based controller drives for stall_handover_s (kFallback, "mpc: stalled ...").
//
// Units SI; yaw CCW positive (REP-103). Frames: world ENU. The constructor throws
// std::invalid_argument on bad options; update() never throws.
#pragma once

#include <memory>
#include <optional>
#include <string>

#include "vcm/control/controller.hpp"
#include "vcm/control/rule_controller.hpp"
#include "vcm/core/calibration_table.hpp"
#include "vcm/mpc/ocp.hpp"
#include "vcm/mpc/solver.hpp"
#include "vcm/mpc/track_model_adapter.hpp"
#include "vcm/mpc/turn_slip_fit.hpp"

namespace vcm::mpc {

struct MpcControllerOptions {
  std::string backend = "ipopt";  ///< ipopt | nlopt
  OcpOptions ocp;
  SolverOptions solver;
  TrackModel track_model;
  /// Time budget per solve as a fraction of the control period (solver.time_budget_s is set
  /// from it each step). Above 1 only for tests that must not depend on the machine's load.
  double budget_fraction = 0.5;
  int max_failures = 3;  ///< K: consecutive failures before the rule controller
  /// Real-time iterations: every solve stops after this many iterations (0: it runs to
  /// convergence or the budget), and the next step's solve continues from an unconverged
  /// iterate (warm, the barrier where it stopped) instead of starting cold.
  int step_max_iterations = 0;
  /// An iterate stopped by step_max_iterations whose constraint violation
  /// (SolveResult::violation) is at most this is driven as a solution; 0: never.
  double usable_violation = 0.0;
  /// Solve the next step's OCP on a thread of its own while the vehicle drives (see the file
  /// comment).
  bool solve_ahead = false;
  double very_small_speed_mps = 0.1;       ///< |setpoint| below: full brake, reset
  double max_state_age_s = 0.5;            ///< older estimates are stale
  double min_clearance_m = 1.0;            ///< predicted clearance below it: safe command
  double slip_min = -0.5, slip_max = 0.8;  ///< estimator slips clamped into this range
  double disturbance_tau_s = 1.0;          ///< observer time constant [s]; 0: no observer
  double disturbance_max_mps2 = 3.0;       ///< |d_V| bound [m/s^2]
  double dead_reckoning_sigma_m = 0.5;     ///< position 1-sigma where the discount starts [m]
  double dead_reckoning_min_scale = 0.5;   ///< the cross-track weights' smallest scale
  bool adapt_track_model = true;           ///< fit k_d, c_d online (TrackModelAdapter)
  TrackModelAdapterOptions adapt;          ///< the fit's options
  /// Model the slip difference a turn makes (TurnSlipFit, the OCP's yaw_slip_gain) instead of
  /// holding the estimated slips over the horizon.
  bool turn_slip_model = true;
  TurnSlipFitOptions turn_slip;           ///< its fit's options
  double corner_min_turn_rad = 0.5236;    ///< path vertices turning more are corners (30 deg)
  double max_model_slip = 0.8;            ///< a track slipping more: rule controller
  double max_cross_track_m = 3.0;         ///< off the path beyond it: rule controller [m]
  double max_heading_error_rad = 1.0472;  ///< ... or beyond this yaw error (60 deg) [rad]
  double stall_speed_mps = 0.2;           ///< the watchdog's "not moving" [m/s]
  double stall_time_s = 4.0;              ///< not moving this long while driving: rule
  double stall_handover_s = 5.0;          ///< how long the rule controller then drives [s]
  // The ground's turning limits (used when ocp.w_turn_limit > 0).
  double contact_length_m = 3.8;         ///< L, one track's ground contact length [m]
  double ground_shear_modulus_m = 0.08;  ///< K assumed in the thrust-slip curve [m]
  double turn_resistance_ratio = 1.0;    ///< mu_t over the traction coefficient 2 F_max / W [-]
  double traction_use_max = 1.0;         ///< F / F_max the outer track may reach in a pivot
  double pivot_rate_radps = 0.5;         ///< yaw-rate limit at standstill where a pivot is possible
  double min_turn_radius_m = 2.5;        ///< tightest turn while moving [m]
  double ground_slip_tau_s = 1.0;        ///< low-pass time of the slip seen [s]
  double ground_min_speed_mps = 0.5;     ///< the slip is read only above this mean track speed
  double ground_max_yaw_rate_radps = 0.05;  ///< ... and below this yaw rate (driving straight)
  /// Deceleration in a brake-steer turn where no pivot is possible: the rolling resistance f_r g
  /// (TERRAMECHANICS.md: f_r 0.15-0.2 in mud) [m/s^2]; sets the speed floor (w_speed_floor).
  double turn_decel_mps2 = 1.5;
  double speed_floor_window_s = 10.0;  ///< the floor is capped at the highest recent setpoint
  /// The spinning-track hand-over's slip while the speed floor is active (a brake-steer turn on
  /// soft ground runs the outer track near its saturation slip by design).
  double turn_max_model_slip = 0.8;
  /// Identified calibration tables (demand -> command); empty: refuse to drive (safe command).
  std::optional<CalibrationTable> throttle_table;
  std::optional<CalibrationTable> brake_table;
  /// The fallback controller's options (its tables default to the ones above).
  control::RuleControllerOptions rule;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// Reads config/controllers/mpc.yaml: every key optional (see that file), unknown keys are
/// ConfigErrors with file and line; `calibration: FILE` loads the tables and the track model,
/// `rule: FILE` the fallback's options (both relative to the YAML file). Throws ConfigError.
MpcControllerOptions load_mpc_options(const std::string& path);

class MpcController final : public control::Controller {
 public:
  /// Throws std::invalid_argument on bad options, vcm::NotBuiltError for a backend not built.
  explicit MpcController(MpcControllerOptions options);
  ~MpcController() override;
  std::string name() const override { return "mpc"; }
  /// restart(), and forgets what was learnt (the observers, the fitted models) and what the
  /// solver keeps between solves: the controller then acts as a new one.
  void reset() override;
  /// Clears the last command, the warm start and the fallbacks; keeps the disturbance observer
  /// and the fitted track model (what was learnt of the terrain).
  void restart() override;
  /// The rule controller's latched EXCEPTION while it drives.
  std::optional<std::string> fault() const override;

  const MpcControllerOptions& options() const { return opt_; }
  /// The last solve's result (status kInvalidInput before the first solve).
  const SolveResult& last_result() const { return last_; }
  /// Consecutive failures so far.
  int failures() const { return failures_; }
  /// Steps driven on an unconverged but usable iterate (usable_violation) since construction.
  long unconverged_steps() const { return unconverged_steps_; }
  /// Steps that took a solution solved ahead (solve_ahead) since construction.
  long ahead_steps() const { return ahead_steps_; }
  /// Who produced the last command: the solution of this step, the shifted previous solution,
  /// or the rule-based controller; and why (the condition that made it so).
  enum class Drive { kMpc, kShifted, kRule };
  Drive drive() const { return drive_; }
  /// What put the rule controller in charge (kNone while the MPC or its shifted solution drives).
  enum class Handover {
    kNone,
    kSolverFailures,
    kNoPath,
    kSpinningTrack,
    kStall,
    kPastEnd,
    kOffPath
  };
  Handover handover() const { return handover_; }
  /// The reason of the last command's state ("" while the MPC's own solution drives).
  const std::string& drive_reason() const { return drive_reason_; }
  /// True while the rule-based controller drives because the solver kept failing.
  bool rule_active() const {
    return drive_ == Drive::kRule && handover_ == Handover::kSolverFailures;
  }
  /// The estimated disturbance d_V [m/s^2].
  double disturbance() const { return dist_; }
  /// Demands (throttle, brake_l, brake_r in [0, 1], travel frame) of the last command, as the
  /// rate limits and the observers see them.
  const InputVec& last_demands() const { return u_applied_; }
  /// The fitted scales of the identified k_d and c_d (1, 1 before any data or when off).
  Eigen::Vector2d track_model_scales() const {
    return fit_ ? fit_->scales() : Eigen::Vector2d::Ones();
  }
  /// The fitted slip difference per r = D / V_s of a turn (TurnSlipFit's kappa; 0 when off).
  double turn_slip_gain() const { return turn_fit_ ? turn_fit_->gain() : 0.0; }
  /// The ground as the turn limit sees it: the low-passed straight-driving slip (mean of the
  /// tracks), the traction use
  /// F / F_max it means on the thrust-slip curve, and whether a pivot is allowed.
  double ground_slip() const { return ground_slip_; }
  double traction_use() const;
  bool pivot_allowed() const;
  /// The parameters of the last solve (for tests and logs).
  const OcpParameters& last_parameters() const { return params_; }

 private:
  struct PathCache;
  class Ahead;
  control::ControlOutput finish(const InputVec& u, int dir, control::ControlStatus st, Drive drive,
                                std::string reason);
  /// The drive-by-wire command of demands u in the travel frame of direction dir (+1, -1).
  DbwCommand command_of(const InputVec& u, int dir) const;
  bool build_parameters(const control::ControlInput& in, int dir, const WarmStart* warm,
                        WarmStart* guess);
  control::ControlOutput do_update(const control::ControlInput& in) override;
  std::optional<std::string> do_check() const override;
  void on_bad_input() override { restart(); }
  /// restart(), then the applied command's demands as the last input: the first solve ramps
  /// from it within the OCP's rate limits; the fallback rule controller takes over likewise.
  void do_take_over(const control::ControlInput& in, const DbwCommand& applied) override;
  void observe_disturbance(const control::ControlInput& in, int dir);
  control::ControlOutput run_rule(const control::ControlInput& in, int dir, Handover why,
                                  std::string reason);
  /// The parameters of build_parameters() that come from the observers and fits (disturbance,
  /// dead-reckoning discount, fitted scales, turn limits).
  void complete_parameters(const VehicleState& s);
  /// What the step does with last_: drive it, the safe command, or a fallback.
  control::ControlOutput use_result(const control::ControlInput& in, int dir, Gear gear);
  /// The warm start for a solve at time t [s]: the iterate to continue, else the last converged
  /// solution, shifted to t; false (w untouched) when there is none.
  bool warm_start_at(double t, WarmStart* w) const;
  /// Launches the solve for the next step (solve_ahead).
  void launch_ahead(const control::ControlInput& in, int dir, double budget_s, int max_iterations);

  MpcControllerOptions opt_;
  std::unique_ptr<Ocp> ocp_;
  std::unique_ptr<MpcSolver> solver_;
  std::unique_ptr<Ahead> ahead_;  ///< after solver_: destroyed (joined) first
  uint64_t generation_ = 0;       ///< counts restarts: a solve launched before one is not taken
  long ahead_steps_ = 0;
  std::unique_ptr<control::RuleController> rule_;
  std::unique_ptr<PathCache> path_;
  OcpParameters params_;
  SolveResult last_;
  SolveResult good_;  ///< the last converged solution
  double good_t_ = 0.0;
  bool have_good_ = false;
  bool have_warm_ = false;
  int failures_ = 0;
  long unconverged_steps_ = 0;
  SolveResult cont_;  ///< an unconverged iterate the next solve continues from
  double cont_t_ = 0.0;
  bool have_cont_ = false;
  Drive drive_ = Drive::kMpc;            ///< who produced the last command
  Handover handover_ = Handover::kNone;  ///< with kRule: why
  std::string drive_reason_;
  int direction_ = 1;
  InputVec u_applied_ = InputVec::Zero();   ///< demands of the last command (in the travel frame)
  double dist_ = 0.0;                       ///< d_V
  std::unique_ptr<TrackModelAdapter> fit_;  ///< null when adapt_track_model is off
  std::unique_ptr<TurnSlipFit> turn_fit_;   ///< null when turn_slip_model is off
  StateVec s_prev_ = StateVec::Zero();      ///< travel-frame state of the last step
  double t_prev_ = 0.0;
  bool have_prev_ = false;
  double stall_s_ = 0.0;       ///< how long the vehicle has not moved while driving
  double stall_until_ = -1.0;  ///< the watchdog's hand-over ends at this time
  bool off_path_ = false;
  double ground_slip_ = 0.0;                  ///< low-passed straight-driving slip
  double v_recent_ = 0.0, v_recent_t_ = 0.0;  ///< highest recent speed setpoint, and when
  bool corner_slip_ = false;                  ///< the spinning-track limit is turn_max_model_slip
  void observe_ground(const control::ControlInput& in);
};

}  // namespace vcm::mpc
