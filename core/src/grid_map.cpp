#include "vcm/core/grid_map.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace vcm {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

// 1-D squared distance transform of f (Felzenszwalb & Huttenlocher 2012), in cell units.
// f[i] is 0 at sites and +inf elsewhere; out receives min_j ((i-j)^2 + f[j]).
void edt_1d(const std::vector<double>& f, std::vector<double>& out, std::vector<int>& v,
            std::vector<double>& z) {
  const int n = static_cast<int>(f.size());
  int k = -1;
  for (int q = 0; q < n; ++q) {
    if (!std::isfinite(f[q])) continue;
    while (k >= 0) {
      const double s =
          ((f[q] + q * static_cast<double>(q)) - (f[v[k]] + v[k] * static_cast<double>(v[k]))) /
          (2.0 * (q - v[k]));
      if (s <= z[k]) {
        --k;
      } else {
        break;
      }
    }
    ++k;
    v[k] = q;
    z[k] = k == 0 ? -kInf
                  : ((f[q] + q * static_cast<double>(q)) -
                     (f[v[k - 1]] + v[k - 1] * static_cast<double>(v[k - 1]))) /
                        (2.0 * (q - v[k - 1]));
    z[k + 1] = kInf;
  }
  if (k < 0) {
    std::fill(out.begin(), out.end(), kInf);
    return;
  }
  int j = 0;
  for (int q = 0; q < n; ++q) {
    while (z[j + 1] < q) ++j;
    const double d = q - v[j];
    out[q] = d * d + f[v[j]];
  }
}

}  // namespace

GridMap::GridMap(int width, int height, double resolution, Vec2 origin, int8_t fill)
    : width_(width), height_(height), resolution_(resolution), origin_(origin) {
  if (width <= 0 || height <= 0) {
    throw std::invalid_argument("GridMap: width and height must be > 0, got " +
                                std::to_string(width) + " x " + std::to_string(height));
  }
  if (!std::isfinite(resolution) || resolution <= 0.0) {
    throw std::invalid_argument("GridMap: resolution must be finite and > 0 m, got " +
                                std::to_string(resolution));
  }
  if (!origin.allFinite()) throw std::invalid_argument("GridMap: origin must be finite");
  cells_.assign(static_cast<size_t>(width) * static_cast<size_t>(height), fill);
}

void GridMap::out_of_range(int col, int row) const {
  throw std::out_of_range("GridMap: cell (" + std::to_string(col) + ", " + std::to_string(row) +
                          ") outside " + std::to_string(width_) + " x " + std::to_string(height_));
}

void GridMap::set(int col, int row, int8_t value) {
  cells_[index(col, row)] = value;
  distance_.clear();  // stale
}

Vec2 GridMap::cell_center(int col, int row) const {
  return origin_ + resolution_ * Vec2(col + 0.5, row + 0.5);
}

void GridMap::fill_disk(const Vec2& center, double radius, int8_t value) {
  const int c0 =
      std::max(0, static_cast<int>(std::floor((center.x() - radius - origin_.x()) / resolution_)));
  const int c1 = std::min(
      width_ - 1, static_cast<int>(std::floor((center.x() + radius - origin_.x()) / resolution_)));
  const int r0 =
      std::max(0, static_cast<int>(std::floor((center.y() - radius - origin_.y()) / resolution_)));
  const int r1 = std::min(
      height_ - 1, static_cast<int>(std::floor((center.y() + radius - origin_.y()) / resolution_)));
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      if ((cell_center(c, r) - center).norm() <= radius) cells_[r * width_ + c] = value;
    }
  }
  int cc, rr;
  if (world_to_cell(center, &cc, &rr)) cells_[rr * width_ + cc] = value;
  distance_.clear();
}

void GridMap::fill_polygon(const std::vector<Vec2>& polygon, int8_t value) {
  if (polygon.size() < 3) return;
  double xmin = kInf, xmax = -kInf, ymin = kInf, ymax = -kInf;
  for (const Vec2& p : polygon) {
    xmin = std::min(xmin, p.x());
    xmax = std::max(xmax, p.x());
    ymin = std::min(ymin, p.y());
    ymax = std::max(ymax, p.y());
  }
  const int c0 = std::max(0, static_cast<int>(std::floor((xmin - origin_.x()) / resolution_)));
  const int c1 =
      std::min(width_ - 1, static_cast<int>(std::floor((xmax - origin_.x()) / resolution_)));
  const int r0 = std::max(0, static_cast<int>(std::floor((ymin - origin_.y()) / resolution_)));
  const int r1 =
      std::min(height_ - 1, static_cast<int>(std::floor((ymax - origin_.y()) / resolution_)));
  const size_t n = polygon.size();
  for (int r = r0; r <= r1; ++r) {
    for (int c = c0; c <= c1; ++c) {
      const Vec2 q = cell_center(c, r);
      bool inside = false;
      for (size_t i = 0, j = n - 1; i < n; j = i++) {
        const Vec2& a = polygon[i];
        const Vec2& b = polygon[j];
        if ((a.y() > q.y()) != (b.y() > q.y()) &&
            q.x() < (b.x() - a.x()) * (q.y() - a.y()) / (b.y() - a.y()) + a.x()) {
          inside = !inside;
        }
      }
      if (inside) cells_[r * width_ + c] = value;
    }
  }
  distance_.clear();
}

void GridMap::compute_distance_field(const GridMap* previous, int8_t threshold,
                                     bool unknown_is_occupied, bool outside_is_occupied) {
  if (previous && previous->has_distance_field() && previous->width_ == width_ &&
      previous->height_ == height_ && previous->resolution_ == resolution_ &&
      previous->origin_ == origin_ && previous->df_threshold_ == threshold &&
      previous->df_unknown_occupied_ == unknown_is_occupied &&
      previous->outside_occupied_ == outside_is_occupied) {
    bool same = true;
    auto occ = [&](int8_t v) { return v < 0 ? unknown_is_occupied : v >= threshold; };
    for (size_t i = 0; i < cells_.size() && same; ++i) {
      same = occ(cells_[i]) == occ(previous->cells_[i]);
    }
    if (same) {
      distance_ = previous->distance_;
      df_threshold_ = threshold;
      df_unknown_occupied_ = unknown_is_occupied;
      outside_occupied_ = outside_is_occupied;
      return;
    }
  }
  compute_distance_field(threshold, unknown_is_occupied, outside_is_occupied);
}

void GridMap::compute_distance_field(int8_t threshold, bool unknown_is_occupied,
                                     bool outside_is_occupied) {
  df_threshold_ = threshold;
  df_unknown_occupied_ = unknown_is_occupied;
  // Pad by one cell of obstacles on every side when the outside counts as occupied.
  const int pad = outside_is_occupied ? 1 : 0;
  const int w = width_ + 2 * pad, h = height_ + 2 * pad;
  std::vector<double> grid(static_cast<size_t>(w) * h, kInf);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const int mc = c - pad, mr = r - pad;
      const bool occ = !in_bounds(mc, mr) || occupied(mc, mr, threshold, unknown_is_occupied);
      if (occ) grid[static_cast<size_t>(r) * w + c] = 0.0;
    }
  }
  const int n = std::max(w, h);
  std::vector<double> f(n), out(n), z(n + 1);
  std::vector<int> v(n);
  // Columns, then rows.
  f.resize(h);
  out.resize(h);
  for (int c = 0; c < w; ++c) {
    for (int r = 0; r < h; ++r) f[r] = grid[static_cast<size_t>(r) * w + c];
    edt_1d(f, out, v, z);
    for (int r = 0; r < h; ++r) grid[static_cast<size_t>(r) * w + c] = out[r];
  }
  f.resize(w);
  out.resize(w);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) f[c] = grid[static_cast<size_t>(r) * w + c];
    edt_1d(f, out, v, z);
    for (int c = 0; c < w; ++c) grid[static_cast<size_t>(r) * w + c] = out[c];
  }
  distance_.assign(cells_.size(), 0.0f);
  for (int r = 0; r < height_; ++r) {
    for (int c = 0; c < width_; ++c) {
      const double d2 = grid[static_cast<size_t>(r + pad) * w + (c + pad)];
      distance_[static_cast<size_t>(r) * width_ + c] =
          std::isfinite(d2) ? static_cast<float>(std::sqrt(d2) * resolution_)
                            : std::numeric_limits<float>::infinity();
    }
  }
  outside_occupied_ = outside_is_occupied;
}

double GridMap::distance_at(int col, int row) const {
  if (distance_.empty()) {
    throw std::logic_error("GridMap::distance_at: call compute_distance_field() first");
  }
  return distance_[index(col, row)];
}

double GridMap::distance(const Vec2& p) const {
  if (distance_.empty()) {
    throw std::logic_error("GridMap::distance: call compute_distance_field() first");
  }
  const double fx = (p.x() - origin_.x()) / resolution_ - 0.5;
  const double fy = (p.y() - origin_.y()) / resolution_ - 0.5;
  if (outside_occupied_ &&
      (p.x() < origin_.x() || p.y() < origin_.y() || p.x() >= origin_.x() + width_ * resolution_ ||
       p.y() >= origin_.y() + height_ * resolution_)) {
    return 0.0;
  }
  const int c0 = std::clamp(static_cast<int>(std::floor(fx)), 0, width_ - 1);
  const int r0 = std::clamp(static_cast<int>(std::floor(fy)), 0, height_ - 1);
  const int c1 = std::min(c0 + 1, width_ - 1), r1 = std::min(r0 + 1, height_ - 1);
  const double tx = std::clamp(fx - c0, 0.0, 1.0), ty = std::clamp(fy - r0, 0.0, 1.0);
  const double d00 = distance_[static_cast<size_t>(r0) * width_ + c0];
  const double d10 = distance_[static_cast<size_t>(r0) * width_ + c1];
  const double d01 = distance_[static_cast<size_t>(r1) * width_ + c0];
  const double d11 = distance_[static_cast<size_t>(r1) * width_ + c1];
  if (!std::isfinite(d00 + d10 + d01 + d11)) return std::min({d00, d10, d01, d11});
  return (1 - ty) * ((1 - tx) * d00 + tx * d10) + ty * ((1 - tx) * d01 + tx * d11);
}

}  // namespace vcm
