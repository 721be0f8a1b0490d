// The `replay` devices backend: the device messages of a recording (vcm/drivers/recording.hpp)
// handed to a runtime again, step by step, in the order and with the times they were received.
// A step of the recording ends with its /vcm/estimate message (the runtime writes it after the
// step); the device messages before it are the ones that step read. Commands sent to the replay
// drive-by-wire unit go nowhere (the recorded commands drove the vehicle); they are kept for the
// caller's comparison.
#pragma once

#include <map>
#include <memory>
#include <string>
#include <vector>

#include "vcm/drivers/devices.hpp"
#include "vcm/drivers/mcap.hpp"
#include "vcm/drivers/recording.hpp"

namespace vcm::drivers {

/// One recorded control step: its time and the JSON text of the step's runtime messages by topic
/// (the estimate always; the state, the command and the truth when recorded).
struct ReplayStep {
  double t = 0.0;
  std::map<std::string, std::string> messages;
};

class ReplayDevices {
 public:
  /// Reads and decodes the file. counts_per_rev and sprocket radius come from the recording's
  /// "vcm.recording" metadata (encoder_counts_per_rev, sprocket_radius_m). Throws ConfigError
  /// naming the file (and the offset or the message) on a bad, truncated or foreign file.
  explicit ReplayDevices(const std::string& path);
  ~ReplayDevices();

  /// Hands the next step's device messages to the devices; false after the last step.
  bool next_step();
  /// The current step (after next_step() returned true).
  const ReplayStep& step() const { return steps_.at(cur_); }
  size_t step_count() const { return steps_.size(); }
  /// The "vcm.recording" metadata.
  const std::map<std::string, std::string>& metadata() const { return meta_; }
  const std::string& path() const { return path_; }

  DriveByWire& dbw();
  Encoders& encoders();
  Gnss& gnss();
  Imu& imu();
  Health& health();  ///< the recorded temperatures (none in a recording without them)
  /// The command the runtime sent in the current step (what the controllers would have done).
  const DbwCommand& sent() const;
  bool sent_this_step() const;

  struct Queues;

 private:
  std::string path_;
  std::map<std::string, std::string> meta_;
  std::vector<ReplayStep> steps_;
  struct StepDevices;
  std::vector<StepDevices> step_devs_;
  size_t cur_ = static_cast<size_t>(-1);
  std::unique_ptr<Queues> q_;
};

}  // namespace vcm::drivers
