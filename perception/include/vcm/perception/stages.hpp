// The perception stages, each a pure function of its input (deterministic, thread-safe):
//   thread A: stereo  match_stereo() -> disparity -> 3D points -> process_stereo()
//   thread B: laser   process_laser(): crop, voxel grid, ground segmentation, outlier removal
//   thread C: fusion  OccupancyFusion (vcm/perception/fusion.hpp)
// Stages A and B hand an Observation to C: points in the world frame (horizontal position) with
// their height above the locally estimated ground and a class.
//
// Frames (REP-103): world ENU; a sensor's stabilised frame has x along the vehicle's heading
// (horizontal), y left, z up, origin at the sensor's optical centre; the camera's optical frame has
// z forward, x right, y down (vcm::StereoFrame). The pose given with a frame is the vehicle's
// (estimated) world pose at the frame's time; the sensor's mount offsets come with the frame.
// Units: metres, radians, pixels for image quantities; times in ms are wall-clock costs.
//
// Ground segmentation (both stages, GroundOptions): points are binned into a local raster in the
// sensor's stabilised frame; each cell's lowest point gives a raw surface; a progressive
// morphological filter (Zhang et al. 2003: openings with growing windows, height thresholds
// growing with the window times the terrain's max_slope) marks the cells whose lowest point is
// ground; the local ground of every cell is a least-squares plane through the lowest points of
// the ground cells within ground_radius_cells (wider boxes where there are none, e.g. behind a
// wall; a level plane at their mean height when they are too few or in a line; the opened surface
// where there are none at all). A point's height above ground is its z minus that plane at the
// point's x, y: below ground_tolerance_m it is ground, from
// obstacle_min_height_m to obstacle_max_height_m an obstacle; in between, or above (overhangs
// such as canopy the vehicle passes under), it is neither. A smooth slope within max_slope stays
// ground.
//
// Every function throws std::invalid_argument on bad options (validate() names the field) or an
// inconsistent input (image sizes), and nothing else.
#pragma once

#include <cstdint>
#include <vector>

#include "vcm/core/sensor_messages.hpp"
#include "vcm/core/types.hpp"

namespace vcm::perception {

/// Disparity of the left view [px], row-major, NaN where no match passed the checks.
struct DisparityImage {
  int width = 0;
  int height = 0;
  std::vector<float> d;
  float at(int u, int v) const {
    return d[static_cast<size_t>(v) * static_cast<size_t>(width) + static_cast<size_t>(u)];
  }
};

/// Block matching: sum of absolute differences over a window of the images after an x-Sobel
/// prefilter clipped to +-prefilter_cap (robust to brightness offsets), winner-takes-all over
/// [min_disparity, min_disparity + num_disparities), then the checks: texture (the window's sum
/// of |prefiltered| at least texture_threshold per pixel), uniqueness (the best cost below
/// (1 - uniqueness_ratio) times the best cost at a disparity more than 1 px away), left-right
/// consistency (the right view's own best disparity at u - d within lr_tolerance_px), a
/// parabola through the three costs around the best for sub-pixel disparity, and a speckle filter.
struct StereoMatchOptions {
  int min_disparity = 0;
  int num_disparities = 96;  ///< 1..1024
  int window = 9;            ///< odd, 3..31
  int prefilter_cap = 31;    ///< 1..127
  double uniqueness_ratio = 0.10;
  double texture_threshold = 2.0;  ///< mean |prefiltered| per pixel over the window
  int lr_tolerance_px = 1;         ///< < 0 disables the left-right check
  bool subpixel = true;
  /// Speckle filter: 4-connected regions whose neighbouring disparities differ by at most
  /// speckle_range_px, smaller than speckle_size_px pixels, are mismatches and are removed
  /// (0 disables).
  int speckle_size_px = 150;
  /// Match every row_step-th row only (from row window / 2; the others stay NaN): the 3D points
  /// use every StereoOptions::stride-th row anyway.
  int row_step = 1;
  double speckle_range_px = 1.0;
  void validate() const;
};

/// Matches a rectified 8-bit grey pair (row-major, width * height bytes each). Throws
/// std::invalid_argument on bad options or sizes.
DisparityImage match_stereo(const uint8_t* left, const uint8_t* right, int width, int height,
                            const StereoMatchOptions& o);
/// The same on a StereoFrame (RGB frames are converted to grey: (r + 2g + b) / 4).
DisparityImage match_stereo(const StereoFrame& f, const StereoMatchOptions& o);

struct GroundOptions {
  double cell_m = 0.5;               ///< raster cell of the segmentation
  double max_slope = 0.45;           ///< steepest terrain still ground [m/m] (24 degrees)
  double initial_threshold_m = 0.2;  ///< height threshold of the first (3-cell) opening
  double max_threshold_m = 2.0;
  int max_window_cells = 17;    ///< largest opening window (odd); obstacles wider stay ground
  int ground_radius_cells = 2;  ///< local ground plane fitted over ground cells within this radius
  double ground_tolerance_m = 0.15;
  double obstacle_min_height_m = 0.3;
  double obstacle_max_height_m = 3.5;  ///< above: overhang, ignored
  void validate() const;
};

struct LaserOptions {
  double min_range_m = 1.0;
  double max_range_m = 40.0;  ///< horizontal crop
  double min_z_m = -10.0;     ///< crop in the stabilised frame (z up)
  double max_z_m = 5.0;
  /// Points within this half-length / half-width box around the vehicle's reference point
  /// (level frame) are the vehicle itself and are dropped.
  double self_half_length_m = 3.75;
  double self_half_width_m = 2.0;
  double voxel_m = 0.15;  ///< voxel grid leaf (0 disables)
  /// Radius outlier removal on obstacle points: fewer than min_neighbors other obstacle points
  /// within radius_m -> dropped (0 neighbours disables).
  double outlier_radius_m = 0.8;
  int outlier_min_neighbors = 2;
  GroundOptions ground;
  void validate() const;
};

/// Defaults fit the simulated camera (vcm/sim/stereo_camera.hpp): 96 disparities reach 2.1 m
/// (fx B = 200 px m), nearer than its bottom row sees flat ground (3 m) or a 13 degree upslope.
struct StereoOptions {
  StereoMatchOptions match = [] {
    StereoMatchOptions m;
    m.row_step = 2;
    return m;
  }();
  int stride = 2;             ///< use every stride-th pixel of the disparity in u and v
  double min_depth_m = 2.0;   ///< along the optical axis
  double max_depth_m = 20.0;  ///< farther points are too uncertain (dZ = Z^2 / (fx B) dd)
  double voxel_m = 0.15;
  double outlier_radius_m = 0.6;
  int outlier_min_neighbors = 4;
  GroundOptions ground;
  void validate() const;
};

enum class PointClass : uint8_t { kGround = 0, kObstacle = 1, kOther = 2 };

struct ClassifiedPoint {
  float x = 0.0f;  ///< world east [m]
  float y = 0.0f;  ///< world north [m]
  float h = 0.0f;  ///< height above the estimated local ground [m]
  PointClass cls = PointClass::kOther;
};

enum class Source : uint8_t { kLaser = 0, kStereo = 1 };

/// What one frame contributes to the grid.
struct Observation {
  Source source = Source::kLaser;
  uint64_t seq = 0;  ///< the pipeline's sequence number (fusion order)
  double t = 0.0;
  Pose2 pose;                    ///< vehicle pose used
  Vec2 sensor_xy{0.0, 0.0};      ///< world position of the sensor's optical centre [m]
  double sensor_height_m = 0.0;  ///< above the ground under the vehicle [m]
  /// Laser only: each point is a beam end, and the cells along the beam are free where the beam
  /// runs low enough (FusionOptions::clear_below_m).
  bool beams = false;
  std::vector<ClassifiedPoint> points;
  double process_ms = 0.0;  ///< wall-clock cost of the stage
};

/// Thread B. Throws std::invalid_argument on bad options.
Observation process_laser(const LaserScan& scan, const Pose2& pose, const LaserOptions& o);
/// Thread A. Throws std::invalid_argument on bad options or an inconsistent frame.
Observation process_stereo(const StereoFrame& frame, const Pose2& pose, const StereoOptions& o);

/// Points of a disparity image in the left camera's optical frame (z forward, x right, y down)
/// [m], every stride-th pixel, depth within [min_depth_m, max_depth_m].
std::vector<Eigen::Vector3f> disparity_to_points(const DisparityImage& disp,
                                                 const CameraIntrinsics& k, double baseline_m,
                                                 int stride, double min_depth_m,
                                                 double max_depth_m);

/// Ground segmentation of points in a stabilised frame (z up, local origin): the class and the
/// height above ground of each point, in input order. Throws on bad options.
void segment_ground(const std::vector<Eigen::Vector3f>& pts, const GroundOptions& o,
                    std::vector<PointClass>* cls, std::vector<float>* height);

}  // namespace vcm::perception
