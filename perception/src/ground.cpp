// Ground segmentation that holds on slopes: a progressive morphological filter on the raster of
// lowest points, then the height of every point above the mean of nearby ground cells.
#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

#include <Eigen/Dense>

#include "vcm/core/validate.hpp"
#include "vcm/perception/stages.hpp"

namespace vcm::perception {
namespace {

constexpr float kEmpty = std::numeric_limits<float>::infinity();

// The messages are "Type.field must be ...", not check::Fields' "Type.field: ...".
using check::require;

/// Separable min (erode) or max (dilate) filter over a (2 half + 1)^2 window; empty cells
/// (kEmpty in `valid`'s sense) neither contribute nor receive a value.
void filter(const std::vector<float>& in, const std::vector<uint8_t>& valid, int nx, int ny,
            int half, bool take_min, std::vector<float>* out) {
  std::vector<float> tmp(in.size());
  const float init = take_min ? kEmpty : -kEmpty;
  auto better = [take_min](float a, float b) { return take_min ? std::min(a, b) : std::max(a, b); };
  for (int y = 0; y < ny; ++y) {
    for (int x = 0; x < nx; ++x) {
      float v = init;
      for (int k = std::max(0, x - half); k <= std::min(nx - 1, x + half); ++k) {
        const size_t i = static_cast<size_t>(y) * nx + k;
        if (valid[i]) v = better(v, in[i]);
      }
      tmp[static_cast<size_t>(y) * nx + x] = v;
    }
  }
  out->assign(in.size(), kEmpty);
  for (int y = 0; y < ny; ++y) {
    for (int x = 0; x < nx; ++x) {
      const size_t i0 = static_cast<size_t>(y) * nx + x;
      if (!valid[i0]) continue;
      float v = init;
      for (int k = std::max(0, y - half); k <= std::min(ny - 1, y + half); ++k) {
        v = better(v, tmp[static_cast<size_t>(k) * nx + x]);
      }
      (*out)[i0] = v;
    }
  }
}

}  // namespace

void GroundOptions::validate() const {
  require(check::positive(cell_m), "GroundOptions.cell_m must be finite and > 0");
  require(check::nonnegative(max_slope), "GroundOptions.max_slope must be >= 0");
  require(check::positive(initial_threshold_m), "GroundOptions.initial_threshold_m must be > 0");
  require(std::isfinite(max_threshold_m) && max_threshold_m >= initial_threshold_m,
          "GroundOptions.max_threshold_m must be >= initial_threshold_m");
  require(max_window_cells >= 3 && max_window_cells % 2 == 1 && max_window_cells <= 129,
          "GroundOptions.max_window_cells must be odd in [3, 129]");
  require(ground_radius_cells >= 0 && ground_radius_cells <= 32,
          "GroundOptions.ground_radius_cells must be in [0, 32]");
  require(check::positive(ground_tolerance_m), "GroundOptions.ground_tolerance_m must be > 0");
  require(std::isfinite(obstacle_min_height_m) && obstacle_min_height_m >= ground_tolerance_m,
          "GroundOptions.obstacle_min_height_m must be >= ground_tolerance_m");
  require(std::isfinite(obstacle_max_height_m) && obstacle_max_height_m > obstacle_min_height_m,
          "GroundOptions.obstacle_max_height_m must be > obstacle_min_height_m");
}

void LaserOptions::validate() const {
  require(check::nonnegative(min_range_m), "LaserOptions.min_range_m must be finite and >= 0");
  require(std::isfinite(max_range_m) && max_range_m > min_range_m,
          "LaserOptions.max_range_m must be > min_range_m");
  require(std::isfinite(min_z_m) && std::isfinite(max_z_m) && min_z_m < max_z_m,
          "LaserOptions.min_z_m < max_z_m");
  require(check::nonnegative(self_half_length_m) && check::nonnegative(self_half_width_m),
          "LaserOptions.self_half_length_m and self_half_width_m must be >= 0");
  require(check::nonnegative(voxel_m), "LaserOptions.voxel_m must be >= 0");
  require(check::positive(outlier_radius_m), "LaserOptions.outlier_radius_m must be > 0");
  require(outlier_min_neighbors >= 0, "LaserOptions.outlier_min_neighbors must be >= 0");
  ground.validate();
}

void StereoOptions::validate() const {
  match.validate();
  require(stride >= 1 && stride <= 16, "StereoOptions.stride must be in [1, 16]");
  require(check::positive(min_depth_m) && std::isfinite(max_depth_m) && max_depth_m > min_depth_m,
          "StereoOptions: 0 < min_depth_m < max_depth_m");
  require(check::nonnegative(voxel_m), "StereoOptions.voxel_m must be >= 0");
  require(check::positive(outlier_radius_m), "StereoOptions.outlier_radius_m must be > 0");
  require(outlier_min_neighbors >= 0, "StereoOptions.outlier_min_neighbors must be >= 0");
  ground.validate();
}

void segment_ground(const std::vector<Eigen::Vector3f>& pts, const GroundOptions& o,
                    std::vector<PointClass>* cls, std::vector<float>* height) {
  o.validate();
  cls->assign(pts.size(), PointClass::kOther);
  height->assign(pts.size(), 0.0f);
  if (pts.empty()) return;
  float xmin = kEmpty, ymin = kEmpty, xmax = -kEmpty, ymax = -kEmpty;
  for (const auto& p : pts) {
    xmin = std::min(xmin, p.x());
    xmax = std::max(xmax, p.x());
    ymin = std::min(ymin, p.y());
    ymax = std::max(ymax, p.y());
  }
  const double c = o.cell_m;
  const int nx = static_cast<int>(std::floor((xmax - xmin) / c)) + 1;
  const int ny = static_cast<int>(std::floor((ymax - ymin) / c)) + 1;
  require(static_cast<double>(nx) * ny <= 16.0e6,
          "segment_ground: the points span more than 16 million cells; crop them first");
  const size_t n = static_cast<size_t>(nx) * static_cast<size_t>(ny);
  std::vector<int> cell(pts.size());
  std::vector<float> zmin(n, kEmpty);
  for (size_t i = 0; i < pts.size(); ++i) {
    const int cx = std::min(nx - 1, static_cast<int>((pts[i].x() - xmin) / c));
    const int cy = std::min(ny - 1, static_cast<int>((pts[i].y() - ymin) / c));
    cell[i] = cy * nx + cx;
    zmin[static_cast<size_t>(cell[i])] = std::min(zmin[static_cast<size_t>(cell[i])], pts[i].z());
  }
  std::vector<uint8_t> valid(n), ground(n);
  for (size_t i = 0; i < n; ++i) valid[i] = ground[i] = zmin[i] < kEmpty;

  // Progressive morphological filter (Zhang et al. 2003), windows 3, 5, 9, 17, ... cells.
  std::vector<float> surface = zmin, eroded, opened;
  int prev_w = 1;
  for (int w = 3; w <= o.max_window_cells; w = 2 * w - 1) {
    const int half = w / 2;
    filter(surface, valid, nx, ny, half, true, &eroded);
    filter(eroded, valid, nx, ny, half, false, &opened);
    const double dh = std::min(
        o.max_threshold_m, prev_w == 1 ? o.initial_threshold_m
                                       : o.initial_threshold_m + o.max_slope * (w - prev_w) * c);
    for (size_t i = 0; i < n; ++i) {
      if (valid[i] && surface[i] - opened[i] > dh) ground[i] = 0;
    }
    surface.swap(opened);
    prev_w = w;
    if (w == o.max_window_cells) break;
    if (2 * w - 1 > o.max_window_cells) w = (o.max_window_cells + 1) / 2;  // last: the max
  }

  // The lowest point of each ground cell, relative to the raster's corner (conditioning).
  std::vector<int> low(n, -1);
  for (size_t i = 0; i < pts.size(); ++i) {
    const size_t k = static_cast<size_t>(cell[i]);
    if (pts[i].z() == zmin[k] && low[k] < 0) low[k] = static_cast<int>(i);
  }
  // Summed-area tables of the moments of those points, for local least-squares planes
  // z = a + b x + c y over the ground cells of a box.
  constexpr int kM = 9;  // n, x, y, z, xx, xy, yy, xz, yz
  const size_t sw = static_cast<size_t>(nx) + 1;
  std::vector<double> sat(sw * (static_cast<size_t>(ny) + 1) * kM, 0.0);
  for (int y = 0; y < ny; ++y) {
    for (int x = 0; x < nx; ++x) {
      const size_t i = static_cast<size_t>(y) * nx + x;
      double m[kM] = {0, 0, 0, 0, 0, 0, 0, 0, 0};
      if (ground[i] && low[i] >= 0) {
        const Eigen::Vector3f& p = pts[static_cast<size_t>(low[i])];
        const double px = p.x() - xmin, py = p.y() - ymin, pz = p.z();
        const double v[kM] = {1, px, py, pz, px * px, px * py, py * py, px * pz, py * pz};
        std::copy(v, v + kM, m);
      }
      const size_t j = ((static_cast<size_t>(y) + 1) * sw + x + 1) * kM;
      for (int k = 0; k < kM; ++k) {
        sat[j + k] = m[k] + sat[j - kM + k] + sat[j - sw * kM + k] - sat[j - sw * kM - kM + k];
      }
    }
  }
  struct Plane {
    double a = 0.0, b = 0.0, c = 0.0;
  };
  auto box_plane = [&](int x, int y, int rad, Plane* pl) {
    const int x0 = std::max(0, x - rad), x1 = std::min(nx - 1, x + rad);
    const int y0 = std::max(0, y - rad), y1 = std::min(ny - 1, y + rad);
    const size_t ia = (static_cast<size_t>(y0) * sw + x0) * kM;
    const size_t ib = (static_cast<size_t>(y0) * sw + x1 + 1) * kM;
    const size_t ic = ((static_cast<size_t>(y1) + 1) * sw + x0) * kM;
    const size_t id = ((static_cast<size_t>(y1) + 1) * sw + x1 + 1) * kM;
    double m[kM];
    for (int k = 0; k < kM; ++k) m[k] = sat[id + k] - sat[ib + k] - sat[ic + k] + sat[ia + k];
    if (m[0] < 0.5) return false;
    // Normal equations of the plane fit; a level plane (mean height) when they are singular
    // (fewer than 3 cells, or cells in a line).
    Eigen::Matrix3d A;
    A << m[0], m[1], m[2], m[1], m[4], m[5], m[2], m[5], m[6];
    const Eigen::Vector3d rhs(m[3], m[7], m[8]);
    if (m[0] >= 3.0 && std::fabs(A.determinant()) > 1e-6 * m[0] * m[0] * m[0] * c * c * c * c) {
      const Eigen::Vector3d sol = A.ldlt().solve(rhs);
      // A fitted plane steeper than the admissible slope is no ground (noise in few cells).
      if (std::hypot(sol.y(), sol.z()) <= 1.5 * o.max_slope + 0.05) {
        *pl = {sol.x(), sol.y(), sol.z()};
        return true;
      }
    }
    *pl = {m[3] / m[0], 0.0, 0.0};
    return true;
  };
  std::vector<Plane> plane(n);
  std::vector<uint8_t> has_plane(n, 0);
  const int r0 = o.ground_radius_cells;
  for (size_t i = 0; i < n; ++i) {
    if (!valid[i]) continue;
    const int x = static_cast<int>(i % static_cast<size_t>(nx));
    const int y = static_cast<int>(i / static_cast<size_t>(nx));
    // Wider and wider neighbourhoods where there is no ground nearby (behind a wall); last the
    // opened surface, level.
    has_plane[i] = box_plane(x, y, r0, &plane[i]) || box_plane(x, y, 3 * r0 + 2, &plane[i]) ||
                   box_plane(x, y, 6 * r0 + 6, &plane[i]);
    if (!has_plane[i]) plane[i] = {surface[i], 0.0, 0.0};
  }
  for (size_t i = 0; i < pts.size(); ++i) {
    const Plane& pl = plane[static_cast<size_t>(cell[i])];
    const float h = static_cast<float>(
        pts[i].z() - (pl.a + pl.b * (pts[i].x() - xmin) + pl.c * (pts[i].y() - ymin)));
    (*height)[i] = h;
    if (h < o.ground_tolerance_m) {
      (*cls)[i] = PointClass::kGround;
    } else if (h >= o.obstacle_min_height_m && h <= o.obstacle_max_height_m) {
      (*cls)[i] = PointClass::kObstacle;
    }
  }
}

}  // namespace vcm::perception
