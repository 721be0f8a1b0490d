// Upright objects (people) from Euclidean clusters above a known ground plane: merging fragments,
// splitting clusters with several heads (after PCL's people::HeadBasedSubclustering).
#include <algorithm>
#include <cmath>
#include <numeric>
#include <stdexcept>
#include <string>

#include <Eigen/Geometry>

#include "vcm/core/validate.hpp"
#include "vcm/perception/point_clouds.hpp"

namespace vcm::perception {
namespace {

// The messages are "Type.field must be ...", not check::Fields' "Type.field: ...".
using check::require;

int find_root(std::vector<int>& parent, int i) {
  while (parent[static_cast<size_t>(i)] != i) {
    parent[static_cast<size_t>(i)] = parent[static_cast<size_t>(parent[static_cast<size_t>(i)])];
    i = parent[static_cast<size_t>(i)];
  }
  return i;
}

}  // namespace

void HeadSplitOptions::validate() const {
  require(check::positive(bin_m), "HeadSplitOptions.bin_m must be finite and > 0");
  require(check::positive(min_head_distance_m),
          "HeadSplitOptions.min_head_distance_m must be finite and > 0");
  require(check::nonnegative(merge_distance_m),
          "HeadSplitOptions.merge_distance_m must be finite and >= 0");
  require(std::isfinite(min_height_m) && std::isfinite(max_height_m) && min_height_m > 0.0 &&
              min_height_m < max_height_m,
          "HeadSplitOptions: 0 < min_height_m < max_height_m");
  require(min_points >= 1, "HeadSplitOptions.min_points must be >= 1");
}

std::vector<UprightCluster> split_by_heads(const std::vector<Eigen::Vector3f>& pts,
                                           const std::vector<std::vector<int>>& clusters,
                                           const Eigen::Vector3f& up_in, float offset,
                                           const Eigen::Vector3f& across_in,
                                           const HeadSplitOptions& o) {
  o.validate();
  require(up_in.norm() > 1e-6f, "split_by_heads: `up` must not be zero");
  const Eigen::Vector3f up = up_in.normalized();
  Eigen::Vector3f e1 = across_in - across_in.dot(up) * up;
  require(e1.norm() > 1e-6f, "split_by_heads: `across` must not be along `up`");
  e1.normalize();
  const Eigen::Vector3f e2 = up.cross(e1);
  const int n = static_cast<int>(pts.size());
  for (const auto& c : clusters) {
    for (int i : c) require(i >= 0 && i < n, "split_by_heads: index outside the points");
  }
  auto height = [&](int i) {
    return static_cast<double>(up.dot(pts[static_cast<size_t>(i)])) + offset;
  };
  auto floor_xy = [&](int i) {
    const Eigen::Vector3f& p = pts[static_cast<size_t>(i)];
    return Eigen::Vector2d(e1.dot(p), e2.dot(p));
  };

  // 1. Drop clusters taller than max_height_m (walls, furniture reaching the ceiling).
  std::vector<const std::vector<int>*> kept;
  for (const auto& c : clusters) {
    if (c.empty()) continue;
    double top = -1e300;
    for (int i : c) top = std::max(top, height(i));
    if (top <= o.max_height_m) kept.push_back(&c);
  }
  // 2. Merge clusters whose ground-plane centroids are within merge_distance_m (transitively).
  const int k = static_cast<int>(kept.size());
  std::vector<Eigen::Vector2d> centroid(static_cast<size_t>(k), Eigen::Vector2d::Zero());
  for (int a = 0; a < k; ++a) {
    for (int i : *kept[static_cast<size_t>(a)]) centroid[static_cast<size_t>(a)] += floor_xy(i);
    centroid[static_cast<size_t>(a)] /= static_cast<double>(kept[static_cast<size_t>(a)]->size());
  }
  std::vector<int> parent(static_cast<size_t>(k));
  std::iota(parent.begin(), parent.end(), 0);
  for (int a = 0; a < k; ++a) {
    for (int b = a + 1; b < k; ++b) {
      if ((centroid[static_cast<size_t>(a)] - centroid[static_cast<size_t>(b)]).norm() <
          o.merge_distance_m) {
        parent[static_cast<size_t>(find_root(parent, b))] = find_root(parent, a);
      }
    }
  }
  std::vector<std::vector<int>> merged;
  std::vector<int> slot(static_cast<size_t>(k), -1);
  for (int a = 0; a < k; ++a) {
    const int r = find_root(parent, a);
    if (slot[static_cast<size_t>(r)] < 0) {
      slot[static_cast<size_t>(r)] = static_cast<int>(merged.size());
      merged.emplace_back();
    }
    auto& m = merged[static_cast<size_t>(slot[static_cast<size_t>(r)])];
    m.insert(m.end(), kept[static_cast<size_t>(a)]->begin(), kept[static_cast<size_t>(a)]->end());
  }

  auto describe = [&](std::vector<int> idx) {
    UprightCluster u;
    std::vector<double> h;
    h.reserve(idx.size());
    double lo1 = 1e300, hi1 = -1e300, lo2 = 1e300, hi2 = -1e300;
    for (int i : idx) {
      h.push_back(height(i));
      const Eigen::Vector2d q = floor_xy(i);
      lo1 = std::min(lo1, q.x());
      hi1 = std::max(hi1, q.x());
      lo2 = std::min(lo2, q.y());
      hi2 = std::max(hi2, q.y());
    }
    std::sort(h.begin(), h.end());
    u.bottom_m = h.front();
    u.top_m = h.back();
    for (size_t j = 1; j < h.size(); ++j) u.max_gap_m = std::max(u.max_gap_m, h[j] - h[j - 1]);
    u.width_m = std::max(hi1 - lo1, hi2 - lo2);
    u.indices = std::move(idx);
    return u;
  };

  // 3. Heads: local maxima of the height map along e1, highest first, min_head_distance_m apart.
  std::vector<UprightCluster> out;
  for (auto& m : merged) {
    double top = -1e300, lo = 1e300, hi = -1e300;
    for (int i : m) {
      top = std::max(top, height(i));
      lo = std::min(lo, floor_xy(i).x());
      hi = std::max(hi, floor_xy(i).x());
    }
    if (top < o.min_height_m || top > o.max_height_m) continue;
    if (static_cast<int>(m.size()) <= o.min_points + o.min_points / 2) {
      out.push_back(describe(std::move(m)));
      continue;
    }
    const int bins = static_cast<int>((hi - lo) / o.bin_m) + 1;
    std::vector<double> bh(static_cast<size_t>(bins), -1e300);
    std::vector<int> bi(static_cast<size_t>(bins), -1);
    for (int i : m) {
      const int b = std::min(bins - 1, static_cast<int>((floor_xy(i).x() - lo) / o.bin_m));
      if (height(i) > bh[static_cast<size_t>(b)]) {
        bh[static_cast<size_t>(b)] = height(i);
        bi[static_cast<size_t>(b)] = i;
      }
    }
    std::vector<int> maxima;  // point indices
    for (int b = 0; b < bins; ++b) {
      if (bi[static_cast<size_t>(b)] < 0) continue;
      // A plateau counts once, at its middle.
      int e = b;
      while (e + 1 < bins && bh[static_cast<size_t>(e + 1)] == bh[static_cast<size_t>(b)]) ++e;
      const bool left = b == 0 || bh[static_cast<size_t>(b - 1)] < bh[static_cast<size_t>(b)];
      const bool right =
          e == bins - 1 || bh[static_cast<size_t>(e + 1)] < bh[static_cast<size_t>(b)];
      if (left && right) maxima.push_back(bi[static_cast<size_t>((b + e) / 2)]);
      b = e;
    }
    std::stable_sort(maxima.begin(), maxima.end(),
                     [&](int a, int b) { return height(a) > height(b); });
    std::vector<Eigen::Vector2d> heads;
    for (int i : maxima) {
      const Eigen::Vector2d q = floor_xy(i);
      bool far = true;
      for (const auto& h : heads) far = far && (q - h).norm() >= o.min_head_distance_m;
      if (far) heads.push_back(q);
    }
    if (heads.size() <= 1) {
      out.push_back(describe(std::move(m)));
      continue;
    }
    std::vector<std::vector<int>> sub(heads.size());
    for (int i : m) {
      const Eigen::Vector2d q = floor_xy(i);
      size_t best = 0;
      for (size_t h = 1; h < heads.size(); ++h) {
        if ((q - heads[h]).norm() < (q - heads[best]).norm()) best = h;
      }
      sub[best].push_back(i);
    }
    for (auto& s : sub) {
      if (static_cast<int>(s.size()) < o.min_points) continue;
      UprightCluster u = describe(std::move(s));
      if (u.top_m >= o.min_height_m) out.push_back(std::move(u));
    }
  }
  return out;
}

}  // namespace vcm::perception
