// Recording the devices into an MCAP file (vcm/drivers/mcap.hpp), and the JSON codec of their
// messages that replay (vcm/drivers/replay.hpp) reads back. Every message is JSON (message
// encoding "json") with a JSON Schema in its Schema record: Foxglove's published schemas for
// foxglove.* (read from a folder of NAME.json files, config/mcap/ as shipped), ours (vcm.*) written
// out by this module.
//
// Times: a message's log_time is the control step that received it (the runtime's clock),
// its publish_time the message's own time of validity; both in ns, negative times clamped to 0.
// The JSON fields carry the exact doubles (shortest round-trip text): replay reads back the very
// values the runtime saw. Non-finite doubles are written as null and read back as NaN.
#pragma once

#include <condition_variable>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <mutex>
#include <string>
#include <string_view>
#include <thread>
#include <utility>
#include <vector>

#include "vcm/drivers/devices.hpp"
#include "vcm/drivers/json_out.hpp"
#include "vcm/drivers/mcap.hpp"

namespace vcm::drivers {

/// Topics of the device channels (the messages as the runtime received them).
inline constexpr const char* kTopicEncoders = "/vcm/encoders";
inline constexpr const char* kTopicImu = "/vcm/imu";
inline constexpr const char* kTopicHealth = "/vcm/health";
inline constexpr const char* kTopicGnss = "/vcm/gnss";
inline constexpr const char* kTopicDbwFeedback = "/vcm/dbw/feedback";
inline constexpr const char* kTopicCamera = "/vcm/camera/left";
inline constexpr const char* kTopicLaser = "/vcm/laser";
/// The runtime's estimate, one per control step, written after the step (replay's step marker).
inline constexpr const char* kTopicEstimate = "/vcm/estimate";

struct RecorderOptions {
  /// The folder of Foxglove's JSON schemas (foxglove.NAME.json); required.
  std::string foxglove_schema_dir;
  /// The stereo pair's left image at most this often (0: none) [Hz].
  double camera_hz = 1.0;
  /// Laser scans at most this often (0: none) [Hz]; a scan is about 1 MB of JSON.
  double laser_hz = 1.0;
  uint64_t chunk_size_bytes = 1 << 20;
  /// Encode and write on a thread of the recorder's own, the caller's thread only copying each
  /// message into a queue; false: encode and write in the caller's thread.
  bool thread = true;
  /// Messages that may wait for that thread; past it, commit() waits (counted in waits()).
  size_t queue_messages = 1 << 16;
  /// Throws std::invalid_argument naming the field.
  void validate() const;
};

/// The JSON text of each device message (the vcm.* schemas below) and back. The decoders throw
/// std::invalid_argument naming the missing or mistyped field.
std::string to_json(const EncoderReading& m);
std::string to_json(const ImuReading& m);
std::string to_json(const HealthReading& m);
std::string to_json(const GnssFix& m);
std::string to_json(const DbwFeedback& m);
EncoderReading encoder_reading_from_json(const std::string& text);
ImuReading imu_reading_from_json(const std::string& text);
HealthReading health_reading_from_json(const std::string& text);
GnssFix gnss_fix_from_json(const std::string& text);
DbwFeedback dbw_feedback_from_json(const std::string& text);

/// The JSON Schema text of one of our schemas (vcm.EncoderReading, vcm.ImuReading, vcm.GnssFix,
/// vcm.DbwFeedback, vcm.Command, vcm.Estimate, vcm.State, vcm.Truth); throws
/// std::invalid_argument for another name.
const std::string& vcm_schema(const std::string& name);

/// An MCAP file being recorded: schemas registered once by name, channels by topic. One thread
/// (the control thread) calls it; with options.thread the messages are encoded and written in
/// the order given by a thread of the recorder's own, and an I/O error there is thrown by the
/// next commit() or by close(). Throws std::runtime_error naming the file on an I/O error,
/// std::invalid_argument for a foxglove schema whose file is not in the folder.
class Recorder {
 public:
  /// Where a posted job encodes: `text` is empty when the job starts; write() records it as
  /// one message on the channel and empties it. Used on the recorder's thread only.
  class Out {
   public:
    std::string text;
    void write(uint16_t channel, double log_time_s, double publish_time_s);

   private:
    friend class Recorder;
    explicit Out(Recorder* r) : rec_(r) {}
    Recorder* rec_;
  };
  using Job = std::function<void(Out&)>;

  Recorder(const std::string& path, RecorderOptions options);
  /// Ends the file if close() was not called (errors then are lost: call close()).
  ~Recorder();
  Recorder(const Recorder&) = delete;
  Recorder& operator=(const Recorder&) = delete;

  /// The channel on topic with the schema (foxglove.* or vcm.*), created on first use.
  uint16_t channel(const std::string& topic, const std::string& schema);
  /// One JSON message (copied); times in s (see the file's comment).
  void write(uint16_t channel, double log_time_s, double publish_time_s, std::string_view json);
  /// A job that encodes and writes messages, run after everything queued before it. It must
  /// hold copies of what it writes.
  void post(Job job);
  /// Hands what was queued to the recorder's thread now (done every 512 messages and by
  /// close()). Throws the recorder thread's error.
  void commit();
  void metadata(const std::string& name, const std::map<std::string, std::string>& md);
  /// The control step whose device messages come next (their log time).
  void set_step_time(double t) { step_t_ = t; }
  double step_time() const { return step_t_; }
  const RecorderOptions& options() const { return opt_; }
  /// Writes what is queued and ends the file (summary, index, footer). Throws
  /// std::runtime_error on an I/O error.
  void close();
  /// After close(): the messages and bytes of the file.
  uint64_t message_count() const;
  uint64_t bytes_written() const;
  /// How often commit() waited for the recorder's thread to make room.
  uint64_t waits() const { return waits_; }

  // The device messages as received, on their channels.
  void record(const EncoderReading& m);
  void record(const ImuReading& m);
  void record(const HealthReading& m);
  void record(const GnssFix& m);
  void record(const DbwFeedback& m);
  /// The left image, at most camera_hz (grey mono8 or rgb8, as foxglove.RawImage).
  void record(const StereoFrame& m);
  /// A scan, at most laser_hz, as foxglove.PointCloud in the scanner's stabilised frame
  /// (frame "laser", pose: the mount in the level frame), float32 x, y, z per return (returns
  /// without a range left out); the scan's seq and max_range_m as two more keys.
  void record(const LaserScan& m);

 private:
  uint16_t channel_locked(const std::string& topic, const std::string& schema);
  /// A device message copied into a job that encodes it on its topic (a string literal).
  template <class Msg>
  void record_device(const Msg& m, const char* topic, const char* schema);
  /// channel() for the device topics, looked up by the literal's address (recorder's thread).
  uint16_t cached_channel(const char* topic, const char* schema);
  void run_jobs(std::vector<Job>* jobs);
  void thread_main();
  void stop_thread();

  RecorderOptions opt_;
  double step_t_ = 0.0;
  double last_camera_t_ = -1e300;
  double last_laser_t_ = -1e300;
  std::vector<Job> pending_;  ///< queued by the caller, not yet committed
  uint64_t waits_ = 0;
  bool closed_ = false;

  // The file and what encodes into it: the recorder's thread's while it runs a batch.
  mutable std::mutex file_mutex_;
  mcap::Writer w_;
  std::map<std::string, uint16_t> schemas_;
  std::map<std::string, uint16_t> channels_;
  std::vector<std::pair<const char*, uint16_t>> cached_;
  std::vector<uint8_t> buf_;
  Out out_{this};

  // The queue between the threads.
  std::mutex queue_mutex_;
  std::condition_variable ready_, space_;
  std::vector<Job> queue_;
  bool stop_ = false;
  bool idle_ = false;  ///< the recorder's thread waits for work
  std::string error_;  ///< the recorder thread's first error; later jobs are dropped
  std::thread thread_;
};

/// A Foxglove time object {"sec": S, "nsec": N} of t_s (negative and NaN as 0) as the next value.
void foxglove_time(JsonOut* j, double t_s);

/// The devices of a runtime with every message they deliver recorded on its way; each wrapper
/// forwards to the device it wraps (which the caller keeps alive), so the run is the same with
/// or without them.
struct RecordingDevices {
  std::unique_ptr<DriveByWire> dbw;
  std::unique_ptr<Encoders> encoders;
  std::unique_ptr<Gnss> gnss;
  std::unique_ptr<Imu> imu;
  std::unique_ptr<StereoCamera> stereo;  ///< null when given none
  std::unique_ptr<Laser> laser;          ///< likewise
  std::unique_ptr<Health> health;        ///< likewise
};
/// Any of the devices may be null (its wrapper is then null). The DriveByWire wrapper records
/// each feedback() the runtime takes; commands are the runtime's to record (with their step).
RecordingDevices wrap_for_recording(Recorder* rec, DriveByWire* dbw, Encoders* enc, Gnss* gnss,
                                    Imu* imu, StereoCamera* stereo, Laser* laser = nullptr,
                                    Health* health = nullptr);

}  // namespace vcm::drivers
