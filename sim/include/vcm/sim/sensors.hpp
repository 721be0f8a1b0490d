// Sensor models fed by the plant's truth: sprocket encoders, DGPS, IMU. Each is sampled at its own
// rate on the simulation clock and queues messages that become available after its latency.
// Deterministic for a seed. Units SI; frames as in vcm/core/types.hpp.
//
// update(s) is called with the plant state after every physics step (times non-decreasing; a
// state earlier than the previous one throws std::invalid_argument). The first state seen starts
// the sensor's sampling clock (see SampleClock). drain(t) moves every message whose delivery time
// (time of validity + latency, within SampleClock::kTolerance) is <= t. Each sample draws a fixed
// number of random numbers whether or not it is emitted (outages), so that the noise of a run does
// not depend on its outages.
#pragma once

#include <cstdint>
#include <deque>
#include <utility>
#include <vector>

#include "vcm/core/sensor_messages.hpp"
#include "vcm/sim/plant.hpp"
#include "vcm/sim/random.hpp"

namespace vcm::sim {

struct EncoderParams {
  double rate_hz = 50.0;
  double counts_per_rev = 4096.0;  ///< per sprocket revolution
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

struct GnssParams {
  double rate_hz = 10.0;
  double sigma_m = 0.3;  ///< 1-sigma horizontal error per axis for the configured fix
  FixKind fix = FixKind::kDgps;
  double latency_s = 0.1;         ///< delivery delay after the time of validity
  double speed_sigma_mps = 0.05;  ///< 1-sigma of the speed and of each velocity component
  double hdop = 0.9;
  std::vector<std::pair<double, double>> outages;  ///< [t0, t1) intervals with no messages
  void validate() const;
};

struct ImuParams {
  double rate_hz = 100.0;
  double gyro_noise_radps = 0.002;    ///< white noise 1-sigma per sample
  double gyro_bias_radps = 0.003;     ///< 1-sigma of the initial bias
  double gyro_bias_walk = 1e-5;       ///< bias random walk [rad/s/sqrt(s)]
  double attitude_noise_rad = 0.003;  ///< roll and pitch white noise 1-sigma
  void validate() const;
};

/// Default 1-sigma horizontal error for a fix kind when the scenario gives none [m]:
/// RTK fixed 0.02, RTK float 0.2, DGPS 0.5, GPS 2.5. Throws std::invalid_argument for kNone.
double default_sigma_for_fix(FixKind kind);

/// A sensor's sampling instants t0 + k/rate_hz, with t0 the time of the first state it sees and
/// k an integer (no accumulated drift). A sample is due at the first state whose time reaches the
/// next instant (within kTolerance); a state that skips several instants gives one sample.
class SampleClock {
 public:
  static constexpr double kTolerance = 1e-9;  ///< [s]
  explicit SampleClock(double rate_hz = 1.0) : rate_hz_(rate_hz) {}
  /// True when a sample is due at time t; then advances to the first instant after t.
  /// Throws std::invalid_argument when t is not finite or earlier than the previous call's.
  bool due(double t);
  bool started() const { return started_; }
  /// The next sampling instant (t0 + k/rate_hz); 0 before the first state.
  double next_time() const { return t0_ + static_cast<double>(k_) / rate_hz_; }

 private:
  double rate_hz_;
  bool started_ = false;
  double t0_ = 0.0;
  double last_t_ = 0.0;  ///< time of the previous state
  uint64_t k_ = 0;       ///< index of the next instant
};

class EncoderModel {
 public:
  EncoderModel(const EncoderParams& p, double sprocket_radius_m);
  /// Called every physics step; samples when a period has elapsed.
  void update(const PlantState& s);
  /// Moves the readings available at time t into out (appends).
  void drain(double t, std::vector<EncoderReading>* out);
  const EncoderParams& params() const { return p_; }
  double sprocket_radius() const { return radius_; }
  /// Integrated sprocket angles [rad] (the truth behind the counts).
  double angle_left() const { return angle_l_; }
  double angle_right() const { return angle_r_; }

 private:
  EncoderParams p_;
  double radius_;
  double next_t_ = 0.0;
  double angle_l_ = 0.0, angle_r_ = 0.0;  ///< integrated sprocket angles [rad]
  double last_t_ = -1.0;
  std::deque<EncoderReading> queue_;
  SampleClock clock_;
};

class GnssModel {
 public:
  GnssModel(const GnssParams& p, Rng rng);
  void update(const PlantState& s);
  void drain(double t, std::vector<GnssFix>* out);
  const GnssParams& params() const { return p_; }
  bool in_outage(double t) const;

 private:
  GnssParams p_;
  Rng rng_;
  double next_t_ = 0.0;
  std::deque<GnssFix> queue_;  ///< ordered by delivery time t + latency
  SampleClock clock_;
};

class ImuModel {
 public:
  ImuModel(const ImuParams& p, Rng rng);
  void update(const PlantState& s);
  void drain(double t, std::vector<ImuReading>* out);
  const ImuParams& params() const { return p_; }
  double bias() const { return bias_; }

 private:
  ImuParams p_;
  Rng rng_;
  double bias_;
  double next_t_ = 0.0;
  double last_t_ = 0.0;
  std::deque<ImuReading> queue_;
  SampleClock clock_;
};

}  // namespace vcm::sim
