// The vehicle-side runtime. Autonomy knows the vehicle only through the device interfaces of
// drivers/ and a VehicleDescription; nothing of the simulator reaches it (its library,
// vcm_autonomy, does not link vcm_sim). One step, in this order:
//
//   read devices -> estimator -> perception (frames with the estimate) -> behaviour (Navigator)
//   -> guidance (pure pursuit on the reference) -> supervisor (drive or hold) -> controller (only
//   when the supervisor lets it drive; restarted when it starts driving again) -> drive-by-wire
//
// Units SI, world frame ENU; t is the vehicle's clock [s] (simulated time under `vcm sim`).
#pragma once

#include <cstdint>
#include <limits>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "vcm/app/health_monitor.hpp"
#include "vcm/app/supervisor.hpp"
#include "vcm/app/vehicle.hpp"
#include "vcm/control/controller.hpp"
#include "vcm/control/guidance.hpp"
#include "vcm/core/mission.hpp"
#include "vcm/drivers/devices.hpp"
#include "vcm/estimation/estimator.hpp"
#include "vcm/planning/navigator.hpp"

namespace vcm::perception {
class Pipeline;
class LaserOdometry;
}  // namespace vcm::perception

namespace vcm::app {

/// The devices Autonomy reads and commands; the caller owns them and keeps them alive.
struct Devices {
  drivers::DriveByWire* dbw = nullptr;
  drivers::Encoders* encoders = nullptr;
  drivers::Gnss* gnss = nullptr;
  drivers::Imu* imu = nullptr;
  drivers::Laser* laser = nullptr;          ///< needed with MapSource::kPerceived
  drivers::StereoCamera* stereo = nullptr;  ///< likewise
  drivers::Health* health = nullptr;        ///< optional: the vehicle's temperatures
};

enum class MapSource {
  kExternal,   ///< set_obstacles() gives the snapshot (a prior map, or the simulator's truth)
  kPerceived,  ///< the laser and the stereo pair through the perception pipeline
};

struct AutonomyOptions {
  std::string controller = "rule";  ///< pid | rule | mpc (controller_names())
  std::string solver = "ipopt";     ///< mpc only: ipopt | nlopt
  std::string estimator = "slip";   ///< slip | noslip; another one can be handed in
  /// The estimator's tuning YAML; empty: config/estimator/slip.yaml.
  std::string estimator_config;
  /// Laser odometry (scan-to-scan registration) into the estimator, with the laser present:
  /// the motion over the ground where GNSS is gone. Costs a registration per scan on the
  /// control thread.
  bool laser_odometry = false;
  MapSource map = MapSource::kExternal;
  Vec2 map_size_m = Vec2(400.0, 300.0);  ///< kPerceived: the grid's extent from the origin [m]
  /// kPerceived: each step waits until its frames are fused (deterministic, the simulator's
  /// choice); false takes the newest snapshot and never waits (the wall-clock runtime's).
  bool perception_wait = true;
  /// Without perception_wait: frames are dropped rather than waited for when a stage is busy, a
  /// stage's failure freezes the map (logged), and a map whose newest frame is older than this
  /// holds the vehicle [s].
  double map_max_age_s = 1.0;
  double control_rate_hz = 20.0;
  /// An estimate lost again before it was valid after its reset is reset again this often [s].
  double estimate_retry_s = 5.0;
  SupervisorOptions supervisor;
  /// The health monitor's table; empty: config_dir()/health/tracked_15t.yaml.
  std::string health_config;
  Mode start_mode = Mode::kAuto;
  /// Guidance; its cruise speed and goal tolerance are the mission's.
  control::GuidanceOptions guidance;
  /// Behaviours; the robot radius defaults to the vehicle's circumscribed radius.
  planning::NavigatorOptions navigator;
  bool navigator_radius_from_vehicle = true;
  /// TELEOP: full drive asks for this speed (the mode's limit, 60 km/h) [m/s]
  double teleop_speed_limit_mps = kTeleopSpeedLimit;
  double teleop_max_yaw_rate = 0.5;  ///< full turn asks for this yaw rate [rad/s]
  /// The heading setpoint moves at turn x teleop_max_yaw_rate, at most this far ahead of the
  /// yaw (rate command, heading hold when the turn is let go) [rad]
  double teleop_max_lead_rad = 0.35;
  /// The speed governor of the driving modes: throttle cut above the mode's limit less this,
  /// brakes above the limit [m/s].
  double governor_margin_mps = 0.3;
  /// Throws ConfigError naming the option and the valid values, NotBuiltError for a name the
  /// interface knows and this build lacks.
  void validate() const;
};

/// Everything one step decided, for the log, the scorer and the operator.
struct StepRecord {
  double t = 0.0;
  VehicleState estimate;
  estimation::EstimatorStatus estimator_status = estimation::EstimatorStatus::kUninitialised;
  planning::NavOutput nav;
  bool nav_ran = false;              ///< false without a valid estimate
  control::GuidanceOutput guidance;  ///< setpoints (speed 0 when stopping) and the projection
  SupervisorDecision decision;
  drivers::DbwFeedback feedback;  ///< the drive-by-wire unit's report this step took
  bool controller_ran = false;
  control::ControlOutput control;  ///< the controller's output, or the supervisor's hold
  DbwCommand command;              ///< what was sent
  bool governed = false;           ///< the speed governor cut the throttle or braked
  double speed_limit_mps = 0.0;    ///< the mode's limit, derated (0 where it does not drive)
  double speed_factor = 1.0;       ///< the health monitor's derating of the speed limit
  double throttle_ceiling = 1.0;   ///< and of the throttle
  std::string event;               ///< this step's events, "; "-joined
};

/// The operator as the runtime sees it (from the operator station).
struct OperatorInput {
  double drive = 0.0;  ///< teleop: fraction of the speed limit, -1..1
  double turn = 0.0;   ///< teleop: fraction of the top yaw rate, -1..1, left positive
  double teleop_t = -std::numeric_limits<double>::infinity();  ///< when it was received [s]
  bool link_watched = false;  ///< an operator has held control: AUTO needs the link
  double heard_t = -std::numeric_limits<double>::infinity();  ///< the operator last heard [s]
};

class Autonomy {
 public:
  /// `start` is the mission's declared start pose (the operator's alignment: its yaw seeds the
  /// estimator's heading; its position begins the mission polyline). `estimator` and
  /// `controller` replace the ones named in the options when given. Throws ConfigError /
  /// NotBuiltError on bad options, std::invalid_argument on missing devices or a bad mission.
  Autonomy(const Devices& devices, const VehicleDescription& vehicle, const Mission& mission,
           const Pose2& start, AutonomyOptions options,
           std::unique_ptr<estimation::Estimator> estimator = nullptr,
           std::unique_ptr<control::Controller> controller = nullptr);
  ~Autonomy();
  Autonomy(const Autonomy&) = delete;
  Autonomy& operator=(const Autonomy&) = delete;

  /// MapSource::kExternal: the obstacles for the next step.
  void set_obstacles(planning::ObstacleSnapshot snapshot);
  /// The operator's newest input, for the next steps.
  void set_operator(const OperatorInput& in) { op_ = in; }
  /// A new mission from the operator, begun at the estimate's pose (the declared start while
  /// there is no valid estimate); the speed capped at AUTO's limit. Throws std::invalid_argument
  /// on a bad mission and changes nothing then.
  void set_mission(const Mission& mission);

  /// One control step at t (non-decreasing). Never throws on bad sensor data (it degrades to a
  /// hold with the reason); rethrows a perception stage's failure.
  const StepRecord& step(double t);

  const StepRecord& last() const { return rec_; }
  const planning::Navigator& navigator() const { return *nav_; }
  Supervisor& supervisor() { return sup_; }
  const Supervisor& supervisor() const { return sup_; }
  const estimation::Estimator& estimator() const { return *est_; }
  /// Laser odometry's scan pairs by outcome; null without laser odometry.
  struct OdometryCounts {
    long ok = 0, degenerate = 0, failed = 0;
  };
  const OdometryCounts* laser_odometry_counts() const { return odo_ ? &odo_counts_ : nullptr; }
  const control::Controller& controller() const { return *ctrl_; }
  /// The perception pipeline (null unless MapSource::kPerceived).
  const perception::Pipeline* perception() const { return pipe_.get(); }
  const planning::ObstacleSnapshot& obstacles() const { return obstacles_; }
  const AutonomyOptions& options() const { return opt_; }
  /// A reading of the runtime's own (the computer's temperature) for the next step.
  void add_health(const HealthReading& r) { health_buf_.push_back(r); }
  const HealthMonitor& health() const { return health_; }
  /// The newest GNSS fix the supervisor took (nullopt before the first).
  const std::optional<GnssFix>& last_fix() const { return last_fix_; }

 private:
  void read_sensors(double t);
  void perceive(double t, const VehicleState& est);

  Devices dev_;
  VehicleDescription vehicle_;
  AutonomyOptions opt_;
  std::unique_ptr<estimation::Estimator> est_;
  std::unique_ptr<control::Controller> ctrl_;
  std::unique_ptr<control::Controller> teleop_ctrl_;  ///< the rule controller, for TELEOP
  OperatorInput op_;
  std::optional<GnssFix> last_fix_;
  Pose2 start_;
  double teleop_heading_ = 0.0;
  bool teleop_active_ = false;  ///< TELEOP drove the last step (its heading setpoint is live)
  bool teleop_turning_ = false;
  double prev_vx_ = std::numeric_limits<double>::quiet_NaN();
  double accel_ = 0.0;  ///< the estimate's forward acceleration, smoothed [m/s^2]
  static constexpr double kGovernorLookaheadS = 0.25;
  std::unique_ptr<planning::Navigator> nav_;
  std::unique_ptr<perception::Pipeline> pipe_;
  std::unique_ptr<perception::LaserOdometry> odo_;
  OdometryCounts odo_counts_;
  bool odo_was_ok_ = false;
  double last_scan_t_ = -1e9;
  Supervisor sup_;
  HealthMonitor health_;
  std::vector<HealthReading> health_buf_;
  planning::ObstacleSnapshot obstacles_;
  StepRecord rec_;
  bool est_recovering_ = false;   ///< reset after a loss; holding until valid again
  double est_reset_t_ = 0.0;      ///< when the estimator was last reset [s]
  bool refusing_ = false;         ///< the last step refused a sensor message
  std::string perception_error_;  ///< a stage failed (no wait): the map is frozen
  std::vector<EncoderReading> enc_buf_;
  std::vector<GnssFix> gnss_buf_;
  std::vector<ImuReading> imu_buf_;
  std::vector<LaserScan> scan_buf_;
  std::vector<StereoFrame> stereo_buf_;
};

}  // namespace vcm::app
