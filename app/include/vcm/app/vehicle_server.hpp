// `vcm vehicle`: the simulated vehicle in real time behind its drive-by-wire unit, its devices
// served on the wire (DESIGN.md section 6; ports and layouts in docs/DRIVERS.md):
//
//   CAN frames (UDP at `listen`, or SocketCAN): the unit's commands in; its reports (50 Hz), the
//       encoders (50 Hz) and the IMU (100 Hz) out, to the module that last sent a frame
//   tcp://listen+1: the GNSS receiver's NMEA 0183 (GGA, RMC, GST per fix)
//   tcp://listen+2: the sensor stream (laser scans, stereo pairs), to the one connected client
//
// The plant steps at physics_dt_s on the wall clock; frames are handed to the unit
// (dbw_unit.hpp) at the step of their arrival (the kernel's receive time), and the unit's applied
// command drives the plant. A step that falls behind the wall clock (a camera frame rendered) is
// caught up at once. The mission is scored against the truth and the mission polyline (start, then
// the waypoints: the vehicle does not know the module's planned path). Ends when the scenario's
// duration is over, when the mission is complete and the vehicle has stood still for
// end_standstill_s with the unit released by the module (or 5 s standing at the latest), or when
// stop says so (SIGINT / SIGTERM); writes DIR/summary.json and DIR/vehicle.csv, and at the start
// DIR/prior_map.yaml (+ .pgm): the static obstacles as a surveyed prior map for the module.
#pragma once

#include <array>

#include <atomic>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>

#include "vcm/app/metrics.hpp"
#include "vcm/app/recording.hpp"
#include "vcm/app/scenario.hpp"
#include "vcm/app/stall_log.hpp"
#include "vcm/drivers/dbw_unit.hpp"
#include "vcm/drivers/net.hpp"
#include "vcm/drivers/nmea_writer.hpp"

namespace vcm::app {

struct VehicleServerOptions {
  drivers::HostPort listen = drivers::HostPort::parse("127.0.0.1:47800");
  std::string can;  ///< "can://IFACE": the CAN frames there instead of UDP at `listen`
  std::optional<uint64_t> seed;
  std::string out_dir;          ///< empty: no files
  double physics_dt_s = 0.001;  ///< plant step and the unit's tick [s]
  bool cameras = true;          ///< laser and stereo pair rendered and served
  bool video = true;            ///< the operator's video (the left camera, JPEG) served
  double end_standstill_s = 1.0;
  drivers::dbw::UnitOptions unit;
  drivers::NmeaWriterOptions nmea;
  /// --record: the vehicle's sensors as they gave their readings (before the wire), the command
  /// the unit applied, the plant's true state and the events, every 10 ms (an MCAP file).
  RecordOptions record;
  /// Polled every step: true ends the run (a signal).
  const std::atomic<bool>* stop = nullptr;
  /// Called about once a second with (time, duration).
  std::function<void(double, double)> progress;
  /// Throws ConfigError naming the option.
  void validate() const;
};

/// What `vcm vehicle` adds to the summary keys of `vcm sim`.
struct VehicleSummary {
  Summary base;  ///< the keys that apply (controller, estimator: null)
  long watchdog_trips = 0;
  long frames_rejected = 0;
  long dbw_faults = 0;
  long overrides = 0;
  long enables = 0;
  long commands_applied = 0;
  long resyncs = 0;         ///< command sequences the unit took up again after a burst of losses
  long stream_dropped = 0;  ///< sensor records a slow client could not take
  long nmea_dropped = 0;    ///< NMEA epochs likewise
  /// The longest wall time between two loop steps [ms] and when it began [s of wall time since
  /// the loop started, the steady clock's clock_origin_s then]: a stall of this process or of
  /// the machine (vcm drive's drive.json has the same on the same clock).
  double loop_gap_ms_max = 0.0, loop_gap_max_t_s = 0.0, clock_origin_s = 0.0;
  /// Every gap between loop steps longer than 20 ms, with when it began (summary.json:
  /// long_gaps).
  StallLog stalls{20.0};
  /// The hottest each simulated temperature got [deg C] (HealthSensor order; NaN: not simulated).
  std::array<double, kHealthSensorCount> temp_max_c{};
};

/// summary.json of `vcm vehicle`.
std::string vehicle_summary_json(const VehicleSummary& s);

/// Runs the vehicle until the end. Throws ConfigError on bad options, std::runtime_error when a
/// port cannot be bound or the output folder cannot be written.
VehicleSummary run_vehicle(const Scenario& scenario, const VehicleServerOptions& options);

}  // namespace vcm::app
