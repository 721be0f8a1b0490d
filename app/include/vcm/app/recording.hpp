// `--record FILE.mcap`: the runtime's MCAP recording (channels and schemas: docs/RECORDING.md).
// The device messages are recorded by wrappers around the devices as Autonomy reads them
// (vcm/drivers/recording.hpp); after each control step the runtime adds the step's estimate,
// command, state, events (foxglove.Log), the world -> base_link transform
// (foxglove.FrameTransform) and the estimate as a foxglove.LocationFix on a datum. The
// recording only observes: a run is the same with or without it.
#pragma once

#include <map>
#include <memory>
#include <optional>
#include <string>

#include "vcm/app/autonomy.hpp"
#include "vcm/core/mission.hpp"
#include "vcm/drivers/recording.hpp"

namespace vcm::app {

struct RecordOptions {
  std::string path;        ///< the MCAP file; empty: no recording
  double camera_hz = 1.0;  ///< the stereo pair's left image at most this often (0: none) [Hz]
  double laser_hz = 1.0;   ///< laser scans at most this often (0: none) [Hz]
  double map_hz = 0.2;     ///< the obstacle map, when it changed, at most this often (0: none) [Hz]
  /// The local plane's origin for foxglove.LocationFix [deg] (WGS-84).
  double datum_lat_deg = 45.0;
  double datum_lon_deg = 0.0;
  /// Throws ConfigError naming the option.
  void validate() const;
};

/// The recording's "vcm.recording" metadata: what replay needs to build the same runtime.
std::map<std::string, std::string> recording_metadata(const std::string& source,
                                                      const std::string& scenario,
                                                      const VehicleDescription& vehicle,
                                                      const drivers::Encoders& encoders,
                                                      const Mission& mission, const Pose2& start,
                                                      const AutonomyOptions& options);
/// A mission as JSON text and back (the scenario's mission keys, SI units: headings in rad).
/// mission_from_json throws std::invalid_argument naming the field.
std::string mission_to_json(const Mission& m);
Mission mission_from_json(const std::string& text);
/// The JSON of a vcm.Command, a vcm.Truth, a foxglove.Log (level 2 info, 3 warning) and a
/// foxglove.FrameTransform (world -> base_link, the pose with its roll and pitch [rad]),
/// appended to *out; times in s.
void append_command_json(double t, const DbwCommand& c, std::string* out);
void append_truth_json(double t, const VehicleState& truth, bool scored, std::string* out);
void append_log_json(double t, int level, const std::string& message, std::string* out);
void append_transform_json(double t, const Pose2& pose, double roll, double pitch,
                           std::string* out);
/// A foxglove.Grid of the map in frame "world" (occupancy 0..100 as uint8, unknown as 255) and
/// a foxglove.PosesInFrame of a path (each pose facing the next point).
void append_grid_json(double t, const GridMap& map, std::string* out);
void append_path_json(double t, const std::vector<Vec2>& points, std::string* out);
/// The step's /vcm/estimate message (vcm.Estimate): replay compares these texts, which are equal
/// exactly when every value is the same double.
std::string estimate_json(const StepRecord& r);
/// A double as the shortest text that reads back to the same value.
std::string exact(double v);

class StepRecorder {
 public:
  /// Opens the file and writes the metadata. Throws ConfigError on bad options,
  /// std::runtime_error naming the file when it cannot be written.
  StepRecorder(const RecordOptions& options, const std::map<std::string, std::string>& metadata);
  ~StepRecorder();

  /// The devices to hand Autonomy instead of `d` (the same devices, recorded on the way).
  Devices wrap(const Devices& d);
  /// Before Autonomy::step(t).
  void begin_step(double t) { rec_->set_step_time(t); }
  /// After the step: its estimate, command, state, events and transforms. `event` is the
  /// step's events as the caller logs them.
  void end_step(const StepRecord& r, const Autonomy& a, const std::string& event);
  /// The simulated plant's true state at the step (vcm.Truth on /vcm/truth; scoring only).
  void write_truth(double t, const VehicleState& truth, bool scored);
  drivers::Recorder& recorder() { return *rec_; }
  /// Ends the file. Throws std::runtime_error on an I/O error.
  void close();

 private:
  struct StepFields;
  void write_step(const StepFields& f, const std::string& event, drivers::Recorder::Out& o) const;

  RecordOptions opt_;
  std::unique_ptr<drivers::Recorder> rec_;
  drivers::RecordingDevices wrapped_;
  double lat0_, lon0_, m_per_deg_lat_, m_per_deg_lon_;
  uint16_t ch_estimate_ = 0, ch_command_ = 0, ch_state_ = 0, ch_log_ = 0, ch_tf_ = 0,
           ch_location_ = 0, ch_map_ = 0, ch_path_ = 0;
  std::shared_ptr<const GridMap> last_map_;
  double last_map_t_ = -1e300;
  std::optional<uint64_t> path_revision_;
  std::optional<uint16_t> ch_truth_;
};

}  // namespace vcm::app
