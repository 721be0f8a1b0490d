// The simulated stereo camera pair and its frame grabber: two level, rectified pinhole cameras on a
// stabilised mount (see vcm/sim/laser.hpp for the mount simplification and the scene), rendered
// one pixel column at a time (SceneCaster walks the column's vertical half-plane once for all its
// rows) against the terrain and the extruded obstacles, with procedural texture (value noise in
// world coordinates on the ground, on the side surfaces of obstacles; the ground's evaluated for a
// whole column at once in single precision, vectorised), Lambertian shading of obstacle sides, a
// texture-less sky, and per-pixel sensor noise.
//
// Frames: the left camera's optical frame has z forward along the vehicle's heading (horizontal),
// x right, y down; the right camera is baseline_m to the right of the left one (see
// vcm::StereoFrame). Images are 8-bit grey, row-major, top row first. Units SI.
// Deterministic for a seed. Throws std::invalid_argument on bad parameters.
#pragma once

#include <cstdint>
#include <deque>
#include <vector>

#include "vcm/core/sensor_messages.hpp"
#include "vcm/sim/laser.hpp"

namespace vcm::sim {

struct StereoCameraParams {
  double rate_hz = 10.0;
  int width = 640;
  int height = 480;
  double fx = 400.0;  ///< [px]; 400 gives a 77 degree horizontal field of view at 640 px
  double fy = 400.0;
  double cx = 319.5;
  double cy = 150.0;  ///< the horizon row: the optical axis is level, rows below look down
  double baseline_m = 0.5;
  double mount_x_m = 2.0;   ///< left camera's optical centre in the vehicle's level frame [m]
  double mount_y_m = 0.25;  ///< (so the pair is centred on the vehicle's axis)
  double mount_z_m = 2.5;
  double max_range_m = 150.0;  ///< horizontal; farther rays see the sky
  double noise_dn = 2.0;       ///< 1-sigma pixel noise [grey levels]
  double latency_s = 0.0;
  void validate() const;
};

class StereoCameraModel {
 public:
  /// The world must outlive the model.
  StereoCameraModel(const StereoCameraParams& p, const World& world, const ObstacleHeights& heights,
                    Rng rng);
  void update(const PlantState& s);
  void drain(double t, std::vector<StereoFrame>* out);
  /// Renders one pair of the truth state s now (advances the noise stream and the sequence).
  StereoFrame render(const PlantState& s);
  /// Renders the left view alone (grey, width * height bytes; advances the noise stream), turned
  /// by pan_rad about the vertical (positive to the left) and its horizon shifted by
  /// fy tan(tilt_rad) (positive up: the view rises).
  std::vector<uint8_t> render_left(const PlantState& s, double pan_rad = 0.0,
                                   double tilt_rad = 0.0);
  const StereoCameraParams& params() const { return p_; }

 private:
  /// A camera's optical centre in the world, `mount_y` to the left of the vehicle's axis [m].
  Eigen::Vector3d optical_centre(const PlantState& s, double mount_y) const;
  void render_view(const Eigen::Vector3d& origin, double yaw, double t, std::vector<uint8_t>* img,
                   double tilt_slope = 0.0);
  StereoCameraParams p_;
  SceneCaster caster_;
  Rng rng_;
  uint64_t seq_ = 0;
  std::vector<double> slopes_;  ///< per row from the bottom, for one column (recomputed)
  std::vector<ColumnHit> hits_;
  std::deque<StereoFrame> queue_;
  SampleClock clock_;
};

}  // namespace vcm::sim
