// The perception pipeline for the runtime: thread A (stereo) and thread B (laser) process frames
// in parallel, thread C fuses their Observations into the grid in the order the frames were
// pushed, tracks the moving obstacles in the laser frames (ObstacleTracker), and publishes an
// immutable snapshot and the moving tracks after each.
//
// Determinism: every frame gets a sequence number when pushed; the stages are pure functions; the
// fusion applies frame k only after frames 0..k-1, whatever the threads' timing. So the snapshot
// after frame k is the same in both modes and on every run. Queues are bounded
// (queue_capacity frames per stage): push() blocks while the stage's queue is full (never drops).
// The runtime pushes the frames of a control step and calls wait() before the next control step
// ("process frame k before the control step that follows it"), which keeps a simulated mission
// deterministic while A and B still run in parallel. Without wait(), latest() returns whatever has
// been fused so far (for a real vehicle).
//
// Modes: kThreaded (three worker threads) or kSynchronous (everything in push(), on the caller's
// thread; for tests and single-core use).
//
// Errors: the constructor throws std::invalid_argument on bad options or extent. An exception in
// a stage (a bad frame: std::invalid_argument) is rethrown by the next push() or wait(), and by
// every one after it (the pipeline stops fusing: frames after the bad one are never fused).
#pragma once

#include <cstdint>
#include <memory>
#include <vector>

#include "vcm/core/grid_map.hpp"
#include "vcm/core/sensor_messages.hpp"
#include "vcm/perception/fusion.hpp"
#include "vcm/perception/stages.hpp"
#include "vcm/perception/tracker.hpp"

namespace vcm::perception {

struct PipelineOptions {
  enum class Mode { kThreaded, kSynchronous };
  Mode mode = Mode::kThreaded;
  int queue_capacity = 4;  ///< frames waiting per stage, >= 1
  LaserOptions laser;
  StereoOptions stereo;
  FusionOptions fusion;
  TrackerOptions tracker;  ///< moving obstacles in the laser frames (thread C)
  void validate() const;
};

/// Wall-clock costs of one frame [ms].
struct FrameTiming {
  uint64_t seq = 0;
  Source source = Source::kLaser;
  double t = 0.0;           ///< the frame's time of validity [s]
  double process_ms = 0.0;  ///< stage A or B
  double fusion_ms = 0.0;   ///< stage C, snapshot included
  double latency_ms = 0.0;  ///< push() to its snapshot being published
};

class Pipeline {
 public:
  /// Grid over [origin, origin + world_size_m]. Throws std::invalid_argument.
  Pipeline(const PipelineOptions& o, const Vec2& world_size_m, const Vec2& origin = Vec2::Zero());
  ~Pipeline();  ///< stops and joins the threads (frames not yet fused are dropped)
  Pipeline(const Pipeline&) = delete;
  Pipeline& operator=(const Pipeline&) = delete;

  /// Queues a frame with the vehicle's pose estimate at its time; returns its sequence number.
  uint64_t push(LaserScan scan, const Pose2& pose);
  uint64_t push(StereoFrame frame, const Pose2& pose);
  /// Like push(), but never waits: false (the frame dropped, counted in dropped()) when the
  /// stage's queue is full. For a caller on the wall clock that must not block.
  bool try_push(LaserScan scan, const Pose2& pose);
  bool try_push(StereoFrame frame, const Pose2& pose);
  /// Frames try_push() dropped.
  uint64_t dropped() const;
  /// The time of validity of the newest frame fused [s] (NaN before the first).
  double latest_t() const;
  /// Blocks until every pushed frame is fused; rethrows a stage's exception.
  void wait();
  /// The latest snapshot (never null: an all-unknown grid before the first frame).
  std::shared_ptr<const GridMap> latest() const;
  /// The moving obstacles tracked up to the latest fused laser frame (thread C publishes them
  /// with its snapshot), predicted to time t [s] (ObstacleTracker::moving).
  std::vector<Track> moving(double t) const;
  /// Drops the tracks (the pose estimate was re-initialised, so the old positions are in another
  /// frame); tracking starts over with the next laser frame.
  void reset_tracks();
  /// Frames fused so far.
  uint64_t fused() const;
  /// One entry per fused frame, in sequence order.
  std::vector<FrameTiming> timings() const;
  /// Per instant with both a laser scan and a stereo frame (same t within 1 ms), fused: the
  /// "one frame pair into the grid" cost [ms]: wall time from the first of the two pushes to the
  /// publication of the later one's snapshot.
  std::vector<double> pair_ms() const;
  const PipelineOptions& options() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace vcm::perception
