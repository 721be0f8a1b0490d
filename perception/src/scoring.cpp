// Precision and recall of a perceived obstacle grid against the truth raster.
#include "vcm/perception/scoring.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <vector>

#include "vcm/core/units.hpp"

namespace vcm::perception {

void ScoreOptions::validate() const {
  if (!(std::isfinite(radius_m) && radius_m > 0.0)) {
    throw std::invalid_argument("ScoreOptions.radius_m must be finite and > 0");
  }
  if (tolerance_cells < 0 || tolerance_cells > 16) {
    throw std::invalid_argument("ScoreOptions.tolerance_cells must be in [0, 16]");
  }
}

GridScore score_grid(const GridMap& perceived, const GridMap& truth, const Vec2& vehicle,
                     const ScoreOptions& o) {
  o.validate();
  if (perceived.width() != truth.width() || perceived.height() != truth.height() ||
      std::fabs(perceived.resolution() - truth.resolution()) > 1e-9 ||
      (perceived.origin() - truth.origin()).norm() > 1e-9) {
    throw std::invalid_argument(
        "score_grid: the perceived and the truth grids differ in size, resolution or origin");
  }
  const int w = truth.width(), h = truth.height(), tol = o.tolerance_cells;
  auto occ = [](const GridMap& g, int c, int r) { return g.at(c, r) >= 50; };
  auto near = [&](const GridMap& g, int c, int r) {
    for (int dr = -tol; dr <= tol; ++dr) {
      for (int dc = -tol; dc <= tol; ++dc) {
        if (g.in_bounds(c + dc, r + dr) && occ(g, c + dc, r + dr)) return true;
      }
    }
    return false;
  };
  auto in_range = [&](int c, int r) {
    return (truth.cell_center(c, r) - vehicle).norm() <= o.radius_m;
  };
  const double res = truth.resolution();
  const int rad = static_cast<int>(std::ceil(o.radius_m / res)) + 1;
  int vc = static_cast<int>(std::floor((vehicle.x() - truth.origin().x()) / res));
  int vr = static_cast<int>(std::floor((vehicle.y() - truth.origin().y()) / res));
  const int c0 = std::max(0, vc - rad), c1 = std::min(w - 1, vc + rad);
  const int r0 = std::max(0, vr - rad), r1 = std::min(h - 1, vr + rad);

  GridScore s;
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      if (!in_range(c, r) || !occ(perceived, c, r)) continue;
      ++s.perceived;
      if (near(truth, c, r)) ++s.true_positive;
    }
  }
  // Truth cells counted for recall.
  std::vector<uint8_t> counted(static_cast<size_t>(w) * static_cast<size_t>(h), 0);
  if (o.visible_only) {
    // 2D rays from the vehicle every quarter cell of arc at the radius, marching by quarter cells;
    // the first truth-occupied cell of each ray is visible.
    const int n_rays =
        std::max(360, static_cast<int>(std::ceil(2.0 * kPi * o.radius_m / (0.25 * res))));
    const double step = 0.25 * res;
    for (int k = 0; k < n_rays; ++k) {
      const double a = 2.0 * kPi * k / n_rays;
      const Vec2 d(std::cos(a), std::sin(a));
      for (double t = 0.0; t <= o.radius_m; t += step) {
        int c, r;
        if (!truth.world_to_cell(vehicle + t * d, &c, &r)) break;
        if (occ(truth, c, r)) {
          counted[static_cast<size_t>(r) * w + c] = 1;
          break;
        }
      }
    }
  } else {
    for (int r = r0; r <= r1; ++r) {
      for (int c = c0; c <= c1; ++c) {
        if (in_range(c, r) && occ(truth, c, r)) counted[static_cast<size_t>(r) * w + c] = 1;
      }
    }
  }
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      if (!counted[static_cast<size_t>(r) * w + c] || !in_range(c, r)) continue;
      ++s.truth;
      if (near(perceived, c, r)) ++s.detected;
    }
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  s.precision = s.perceived > 0 ? static_cast<double>(s.true_positive) / s.perceived : nan;
  s.recall = s.truth > 0 ? static_cast<double>(s.detected) / s.truth : nan;
  return s;
}

}  // namespace vcm::perception
