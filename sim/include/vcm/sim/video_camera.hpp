// The operator's video camera: the left camera of the stereo pair's mount, rendered like it (see
// stereo_camera.hpp) at its own rate and resolution, and JPEG-encoded (libjpeg-turbo) as an IP
// camera or a frame grabber with a hardware encoder delivers it. Grey images. Units SI.
// It sits on the pan-tilt head (set_head): pan turns its view about the vertical exactly; tilt
// shifts the horizon row by fy tan(tilt), as a shift lens would (the renderer casts level
// columns), which is close to a true tilt near the image centre.
// Deterministic for a seed. Throws std::invalid_argument on bad parameters.
#pragma once

#include <cstdint>
#include <deque>
#include <vector>

#include "vcm/core/sensor_messages.hpp"
#include "vcm/sim/stereo_camera.hpp"

namespace vcm::sim {

struct VideoCameraParams {
  double rate_hz = 10.0;
  int width = 640;
  int height = 480;
  double hfov_deg = 77.3;  ///< horizontal field of view (the stereo pair's at 640 x 480)
  double horizon_row =
      0.3125;              ///< the level horizon's row as a fraction of the height from the top
  int jpeg_quality = 75;   ///< libjpeg's quality, [1, 100]
  double noise_dn = 2.0;   ///< 1-sigma pixel noise [grey levels], before encoding
  double latency_s = 0.0;  ///< delivery delay after the time of validity (encoding, link)
  double mount_x_m = 2.0;  ///< optical centre in the vehicle's level frame [m]
  double mount_y_m = 0.25;
  double mount_z_m = 2.5;
  double max_range_m = 150.0;
  void validate() const;
};

/// Encodes a grey image (width * height bytes, row-major) as a baseline JPEG of `quality`
/// [1, 100]. Throws std::invalid_argument on a bad size or quality, std::runtime_error when the
/// encoder fails.
std::vector<uint8_t> encode_jpeg_grey(const uint8_t* pixels, int width, int height, int quality);

class VideoCameraModel {
 public:
  /// The world must outlive the model.
  VideoCameraModel(const VideoCameraParams& p, const World& world, const ObstacleHeights& heights,
                   Rng rng);
  /// Called every physics step; renders and queues a frame when one is due.
  void update(const PlantState& s);
  void drain(double t, std::vector<CompressedImage>* out);
  /// Renders and encodes one frame of the truth state s now (advances the noise and sequence).
  CompressedImage render(const PlantState& s);
  /// The raw grey image render() would encode (advances the noise stream likewise).
  std::vector<uint8_t> render_raw(const PlantState& s) {
    return camera_.render_left(s, pan_, tilt_);
  }
  /// The head's angles for the next frames: pan positive to the left, tilt positive up [rad].
  void set_head(double pan_rad, double tilt_rad) {
    pan_ = pan_rad;
    tilt_ = tilt_rad;
  }
  const VideoCameraParams& params() const { return p_; }

 private:
  VideoCameraParams p_;
  StereoCameraModel camera_;
  uint64_t seq_ = 0;
  double pan_ = 0.0, tilt_ = 0.0;
  std::deque<CompressedImage> queue_;
  SampleClock clock_;
};

}  // namespace vcm::sim
