// `vcm drive`: the on-vehicle runtime. Autonomy (autonomy.hpp) on the wall clock against the
// devices on the wire (wire_devices.hpp); nothing of the plant in it (it is part of
// vcm_autonomy, which links no simulator).
//
// The control thread runs the loop: between control steps it waits on the sockets and pumps the
// devices (frames in, the command repeated); at each period it steps Autonomy. It is pinned to a
// core and SCHED_FIFO, and the process's memory locked (mlockall), where the process may have
// them; where not, the log says so and it runs as it can. With a mission it enables the
// drive-by-wire unit and starts in AUTO (HOLD until the estimate is valid and the unit applies
// commands); without one it waits in MANUAL. Failsafes never resume by themselves: the operator
// picks the next mode. With an operator station (ocu) the control thread hands it a snapshot each
// step and takes the operator's requests (docs/OCU.md); the run then ends only when told to.
// Writes DIR/log.csv (its own view, no truth) and DIR/drive.json.
#pragma once

#include <atomic>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "vcm/app/autonomy.hpp"
#include "vcm/app/recording.hpp"
#include "vcm/app/stall_log.hpp"
#include "vcm/drivers/payload_wire.hpp"
#include "vcm/drivers/wire_devices.hpp"

namespace vcm::app {

struct DriveOptions {
  drivers::WireOptions wire;  ///< where the vehicle is (the counts and sprocket: the vehicle's)
  std::string mission_file;   ///< a scenario file ("" : MANUAL, waiting for the operator)
  std::string controller = "rule";
  std::string solver = "ipopt";
  std::string estimator = "slip";
  std::string estimator_config;  ///< tuning YAML; empty: config/estimator/slip.yaml
  std::string health_config;     ///< health table; empty: config/health/tracked_15t.yaml
  std::string thermal_root = "/sys/class/thermal";  ///< where the computer's temperature is
  std::string map = "perceived";  ///< perceived | none | a map_server YAML (a prior map)
  std::string vehicle_file;       ///< config/vehicles/NAME.yaml ("" : tracked_15t)
  std::string ocu;                ///< HOST:PORT of the operator station ("" : none)
  std::string ocu_web_dir;        ///< serve the page from this folder ("" : the built-in copy)
  std::string out_dir = "vcm-out";
  /// An MCAP recording (record.path empty: none), written on the control thread; its datum
  /// is the GNSS receiver's.
  RecordOptions record;
  double control_rate_hz = 20.0;
  bool realtime = true;  ///< try the pinning, SCHED_FIFO and mlockall
  /// A finished mission: exit once the vehicle has stood still this long (<= 0: stay).
  double exit_after_done_s = 1.0;
  double enable_timeout_s = 2.0;  ///< the unit must report enabled within this
  /// Clear a fault the unit latched before this run (a disable at the start); otherwise a
  /// standing fault keeps the module in MANUAL with the reason.
  bool clear_fault = false;
  /// Ends the run when it becomes true (a signal).
  const std::atomic<bool>* stop = nullptr;
  /// One line for the operator's terminal (mode changes, failsafes, the end).
  std::function<void(const std::string&)> say;
  /// Throws ConfigError naming the option.
  void validate() const;
};

struct ModeChange {
  double t = 0.0;
  std::string mode;
  std::string reason;
};

struct DriveSummary {
  std::string exit_reason;
  bool mission_done = false;
  long steps = 0;
  /// The loop's period (between step starts) and a step's own time [ms]: p50 and p99 over the
  /// first percentile_steps steps, the maximum over all of them and when it began [s since
  /// start, the clock of mode_changes]. A long period with short steps is time the control
  /// thread was not run or its poll did not return; a long step is the module's own.
  double period_ms_p50 = 0.0, period_ms_p99 = 0.0, period_ms_max = 0.0, period_ms_max_t = 0.0;
  double step_ms_p50 = 0.0, step_ms_p99 = 0.0, step_ms_max = 0.0, step_ms_max_t = 0.0;
  long percentile_steps = 0;
  /// Every loop period longer than 1.5 control periods, with when it began (drive.json:
  /// long_gaps).
  StallLog stalls{75.0};
  /// The steady clock (CLOCK_MONOTONIC, one for the whole machine) at t = 0 [s]: the times of
  /// this run and of `vcm vehicle`'s summary on one axis.
  double clock_origin_s = 0.0;
  /// Heap allocations in one control step (null where the executable does not count them).
  std::optional<double> allocations_per_step_p50, allocations_per_step_max;
  long deadline_misses = 0;  ///< steps that ran past the next one's time, and periods skipped
  long fallbacks = 0;  ///< steps the controller drove on its fallback (the MPC's rule controller)
  std::optional<int> switches;  ///< --controller auto: the selector's switches
  std::vector<ModeChange> mode_changes;
  std::vector<ModeChange> failsafes;  ///< entries into HOLD or MANUAL that nobody asked for
  /// The health monitor: time derated [s], stops for a temperature past its limit, its changes
  /// of level (mode "health", the event as the reason), and where the computer's temperature
  /// came from ("not available: ..." without one).
  double derating_s = 0.0;
  int health_stops = 0;
  std::vector<ModeChange> health_events;
  std::string computer_temp;
  std::string realtime;  ///< what the control thread got (or why not)
  drivers::WireCounts wire;
  drivers::PayloadWireCounts payloads;  ///< the payload frames (0x080-0x08F) received
  long perception_fused = 0;            ///< frames fused into the perceived map
  long perception_dropped = 0;          ///< frames a busy perception stage could not take
  long governed_steps = 0;              ///< steps the speed governor cut the throttle or braked
  double speed_max_mps = 0.0;           ///< the estimate's largest |speed|
  /// The operator station (nullopt without one): the control thread's cost of the hand-over
  /// per step [ms], and the server's counts.
  std::optional<double> ocu_ms_p50, ocu_ms_max;
  long ocu_clients = 0, ocu_requests = 0, ocu_refused = 0, ocu_sent = 0, ocu_dropped_slow = 0,
       ocu_dropped_link = 0, ocu_handover_skipped = 0;
  int ocu_port = 0;
};

/// drive.json.
std::string drive_summary_json(const DriveSummary& s, const DriveOptions& o);

/// Runs until the mission is done (and the vehicle stands), or stop. Throws ConfigError on bad
/// options or a bad mission file, std::runtime_error when the vehicle cannot be reached or the
/// output cannot be written.
DriveSummary run_drive(const DriveOptions& options);

}  // namespace vcm::app
