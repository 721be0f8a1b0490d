// Thread A's block matcher: x-Sobel prefilter, SAD over a window by running column sums,
// winner-takes-all, texture / uniqueness / left-right checks, sub-pixel parabola.
#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <limits>
#include <stdexcept>
#include <string>

#include "vcm/core/validate.hpp"
#include "vcm/perception/stages.hpp"

namespace vcm::perception {
namespace {

// The messages are "Type.field must be ...", not check::Fields' "Type.field: ...".
using check::require;

/// x-Sobel (1 2 1 smoothing in y), clipped to [-cap, cap], stored as value + cap.
std::vector<uint8_t> prefilter(const uint8_t* img, int w, int h, int cap) {
  std::vector<uint8_t> out(static_cast<size_t>(w) * static_cast<size_t>(h),
                           static_cast<uint8_t>(cap));
  for (int y = 1; y + 1 < h; ++y) {
    const uint8_t* a = img + static_cast<size_t>(y - 1) * w;
    const uint8_t* b = img + static_cast<size_t>(y) * w;
    const uint8_t* c = img + static_cast<size_t>(y + 1) * w;
    uint8_t* o = out.data() + static_cast<size_t>(y) * w;
    for (int x = 1; x + 1 < w; ++x) {
      const int s = (a[x + 1] - a[x - 1]) + 2 * (b[x + 1] - b[x - 1]) + (c[x + 1] - c[x - 1]);
      o[x] = static_cast<uint8_t>(std::clamp(s, -cap, cap) + cap);
    }
  }
  return out;
}

/// Removes 4-connected regions of similar disparity smaller than max_size pixels (in place).
/// Rows are row_step apart (the rows in between are not matched).
void filter_speckles(DisparityImage* img, int max_size, double range, int row_step) {
  const int w = img->width, h = img->height;
  std::vector<int32_t> label(img->d.size(), 0);
  std::vector<int> stack, region;
  int next = 0;
  for (int start = 0; start < w * h; ++start) {
    if (label[static_cast<size_t>(start)] != 0 || std::isnan(img->d[static_cast<size_t>(start)]))
      continue;
    ++next;
    region.clear();
    stack.assign(1, start);
    label[static_cast<size_t>(start)] = next;
    while (!stack.empty()) {
      const int i = stack.back();
      stack.pop_back();
      region.push_back(i);
      const int x = i % w, y = i / w;
      const float di = img->d[static_cast<size_t>(i)];
      const int sw = row_step * w;
      const int nb[4] = {x > 0 ? i - 1 : -1, x + 1 < w ? i + 1 : -1, y >= row_step ? i - sw : -1,
                         y + row_step < h ? i + sw : -1};
      for (int j : nb) {
        if (j < 0 || label[static_cast<size_t>(j)] != 0) continue;
        const float dj = img->d[static_cast<size_t>(j)];
        if (std::isnan(dj) || std::fabs(dj - di) > range) continue;
        label[static_cast<size_t>(j)] = next;
        stack.push_back(j);
      }
    }
    if (static_cast<int>(region.size()) < max_size) {
      for (int i : region) img->d[static_cast<size_t>(i)] = std::numeric_limits<float>::quiet_NaN();
    }
  }
}

}  // namespace

void StereoMatchOptions::validate() const {
  require(min_disparity >= 0, "StereoMatchOptions.min_disparity must be >= 0");
  require(num_disparities >= 1 && num_disparities <= 1024,
          "StereoMatchOptions.num_disparities must be in [1, 1024]");
  require(window >= 3 && window <= 31 && window % 2 == 1,
          "StereoMatchOptions.window must be odd in [3, 31]");
  require(prefilter_cap >= 1 && prefilter_cap <= 127,
          "StereoMatchOptions.prefilter_cap must be in [1, 127]");
  require(check::nonnegative(uniqueness_ratio) && uniqueness_ratio < 1.0,
          "StereoMatchOptions.uniqueness_ratio must be in [0, 1)");
  require(check::nonnegative(texture_threshold),
          "StereoMatchOptions.texture_threshold must be finite and >= 0");
  require(row_step >= 1 && row_step <= 16, "StereoMatchOptions.row_step must be in [1, 16]");
  require(speckle_size_px >= 0, "StereoMatchOptions.speckle_size_px must be >= 0");
  require(check::nonnegative(speckle_range_px),
          "StereoMatchOptions.speckle_range_px must be finite and >= 0");
}

// Integer arithmetic only: every version gives the same disparities.
// Not under ThreadSanitizer: g++ instruments the clones' ifunc resolver (__tsan_func_entry),
// which the loader runs before the TSan runtime is set up, and the program dies at load.
#if defined(__GNUC__) && defined(__x86_64__) && !defined(__clang__) && !defined(__SANITIZE_THREAD__)
__attribute__((target_clones("arch=x86-64-v4", "avx2", "default")))
#endif
DisparityImage
match_stereo(const uint8_t* left, const uint8_t* right, int w, int h, const StereoMatchOptions& o) {
  o.validate();
  require(left != nullptr && right != nullptr, "match_stereo: null image");
  require(w >= o.window && h >= o.window, "match_stereo: images of " + std::to_string(w) + " x " +
                                              std::to_string(h) + " are smaller than the window " +
                                              std::to_string(o.window));
  const int D = o.num_disparities, d0 = o.min_disparity, r = o.window / 2, cap = o.prefilter_cap;
  const std::vector<uint8_t> pl = prefilter(left, w, h, cap);
  const std::vector<uint8_t> pr = prefilter(right, w, h, cap);

  DisparityImage out;
  out.width = w;
  out.height = h;
  out.d.assign(static_cast<size_t>(w) * static_cast<size_t>(h),
               std::numeric_limits<float>::quiet_NaN());

  // The right row reversed and padded, so that R(x - d0 - d) is rr[(w - 1 - x + d0) + d]:
  // ascending in d (vectorises); positions left of the image replicate column 0.
  const int rr_len = w + d0 + D;
  std::vector<uint8_t> rr(static_cast<size_t>(rr_len));
  std::vector<uint16_t> colsum(static_cast<size_t>(w) * D, 0);  // AD summed over the window rows
  std::vector<uint32_t> texcol(static_cast<size_t>(w), 0);
  std::vector<int32_t> run(static_cast<size_t>(D));
  // This row's window costs packed with their disparity, key = cost << 10 | d: one minimum gives
  // the best cost and (ties to the smaller) disparity, and the loops vectorise.
  std::vector<int32_t> key(static_cast<size_t>(w) * D);
  std::vector<int> best_d(static_cast<size_t>(w));
  std::vector<int32_t> rbest(static_cast<size_t>(w));
  std::vector<int32_t> dlist(static_cast<size_t>(D));
  for (int d = 0; d < D; ++d) dlist[static_cast<size_t>(d)] = d;

  auto accumulate_row = [&](int y, int sign) {
    const uint8_t* a = pl.data() + static_cast<size_t>(y) * w;
    const uint8_t* b = pr.data() + static_cast<size_t>(y) * w;
    for (int k = 0; k < rr_len; ++k) rr[static_cast<size_t>(k)] = b[std::max(0, w - 1 - k)];
    for (int x = 0; x < w; ++x) {
      const int ax = a[x];
      const uint8_t* rp = rr.data() + (w - 1 - x + d0);
      uint16_t* cs = colsum.data() + static_cast<size_t>(x) * D;
      if (sign > 0) {
        for (int d = 0; d < D; ++d) cs[d] = static_cast<uint16_t>(cs[d] + std::abs(ax - rp[d]));
      } else {
        for (int d = 0; d < D; ++d) cs[d] = static_cast<uint16_t>(cs[d] - std::abs(ax - rp[d]));
      }
      texcol[static_cast<size_t>(x)] += static_cast<uint32_t>(sign * std::abs(ax - cap));
    }
  };
  for (int y = 0; y < 2 * r; ++y) accumulate_row(y, +1);
  const double tex_min = o.texture_threshold * o.window * o.window;
  const double uniq = 1.0 - o.uniqueness_ratio;
  constexpr int32_t kBig = std::numeric_limits<int32_t>::max();
  const int32_t* dl = dlist.data();

  for (int y = r; y + r < h; ++y) {
    accumulate_row(y + r, +1);
    if (y > r) accumulate_row(y - r - 1, -1);
    if ((y - r) % o.row_step != 0) continue;
    // Horizontal window sums for x in [r, w - r).
    std::fill(run.begin(), run.end(), 0);
    uint32_t tex = 0;
    for (int x = 0; x < 2 * r; ++x) {
      const uint16_t* cs = colsum.data() + static_cast<size_t>(x) * D;
      for (int d = 0; d < D; ++d) run[static_cast<size_t>(d)] += cs[d];
      tex += texcol[static_cast<size_t>(x)];
    }
    std::fill(rbest.begin(), rbest.end(), kBig);
    int32_t* rb = rbest.data();
    int32_t* rn = run.data();
    for (int x = r; x + r < w; ++x) {
      if (x - r - 1 >= 0) {
        const uint16_t* sub = colsum.data() + static_cast<size_t>(x - r - 1) * D;
        for (int d = 0; d < D; ++d) rn[d] -= sub[d];
        tex -= texcol[static_cast<size_t>(x - r - 1)];
      }
      const uint16_t* add = colsum.data() + static_cast<size_t>(x + r) * D;
      for (int d = 0; d < D; ++d) rn[d] += add[d];
      tex += texcol[static_cast<size_t>(x + r)];
      best_d[static_cast<size_t>(x)] = -1;
      // Disparities whose right window leaves the image are not candidates.
      const int dmax = std::min(D - 1, x - r - d0);
      if (dmax < 0) continue;
      int32_t* k = key.data() + static_cast<size_t>(x) * D;
      int32_t kmin = kBig;
      for (int d = 0; d <= dmax; ++d) {
        k[d] = (rn[d] << 10) | dl[d];
        kmin = std::min(kmin, k[d]);
      }
      // The right view's costs: right pixel x - d0 - d at disparity d costs the same.
      int32_t* rbx = rb + (x - d0);
      for (int d = 0; d <= dmax; ++d) rbx[-d] = std::min(rbx[-d], k[d]);
      if (tex < tex_min) continue;
      const int bd = kmin & 1023;
      int32_t second = kBig;
      for (int d = 0; d < std::min(bd - 1, dmax + 1); ++d) second = std::min(second, k[d]);
      for (int d = bd + 2; d <= dmax; ++d) second = std::min(second, k[d]);
      if (second == kBig || static_cast<double>(kmin >> 10) < uniq * (second >> 10)) {
        best_d[static_cast<size_t>(x)] = bd;
      }
    }
    float* row = out.d.data() + static_cast<size_t>(y) * w;
    for (int x = r; x + r < w; ++x) {
      const int bd = best_d[static_cast<size_t>(x)];
      if (bd < 0) continue;
      if (o.lr_tolerance_px >= 0) {
        const int32_t rk = rbest[static_cast<size_t>(x - d0 - bd)];
        if (rk == kBig || std::abs((rk & 1023) - bd) > o.lr_tolerance_px) continue;
      }
      double disp = d0 + bd;
      const int dmax = std::min(D - 1, x - r - d0);
      if (o.subpixel && bd > 0 && bd < dmax) {
        const int32_t* k = key.data() + static_cast<size_t>(x) * D;
        const double cm = k[bd - 1] >> 10, c0 = k[bd] >> 10, cp = k[bd + 1] >> 10;
        const double den = cm - 2.0 * c0 + cp;
        if (den > 0.0) disp += std::clamp(0.5 * (cm - cp) / den, -0.5, 0.5);
      }
      row[x] = static_cast<float>(disp);
    }
  }
  if (o.speckle_size_px > 0) {
    // A region's size in matched pixels; with row_step > 1 each stands for row_step pixels.
    filter_speckles(&out, (o.speckle_size_px + o.row_step - 1) / o.row_step, o.speckle_range_px,
                    o.row_step);
  }
  return out;
}

DisparityImage match_stereo(const StereoFrame& f, const StereoMatchOptions& o) {
  require(f.width > 0 && f.height > 0, "match_stereo: StereoFrame has no size");
  require(f.channels == 1 || f.channels == 3,
          "match_stereo: StereoFrame.channels must be 1 or 3, got " + std::to_string(f.channels));
  const size_t n = static_cast<size_t>(f.width) * static_cast<size_t>(f.height);
  require(f.left.size() == n * f.channels && f.right.size() == n * f.channels,
          "match_stereo: StereoFrame images do not have width * height * channels bytes");
  if (f.channels == 1) return match_stereo(f.left.data(), f.right.data(), f.width, f.height, o);
  auto grey = [n](const std::vector<uint8_t>& rgb) {
    std::vector<uint8_t> g(n);
    for (size_t i = 0; i < n; ++i) {
      g[i] = static_cast<uint8_t>((rgb[3 * i] + 2 * rgb[3 * i + 1] + rgb[3 * i + 2]) / 4);
    }
    return g;
  };
  const std::vector<uint8_t> l = grey(f.left), r = grey(f.right);
  return match_stereo(l.data(), r.data(), f.width, f.height, o);
}

std::vector<Eigen::Vector3f> disparity_to_points(const DisparityImage& disp,
                                                 const CameraIntrinsics& k, double baseline_m,
                                                 int stride, double min_depth_m,
                                                 double max_depth_m) {
  require(stride >= 1, "disparity_to_points: stride must be >= 1");
  require(k.fx > 0.0 && k.fy > 0.0 && baseline_m > 0.0,
          "disparity_to_points: fx, fy and baseline must be > 0");
  std::vector<Eigen::Vector3f> pts;
  const double fb = k.fx * baseline_m;
  for (int v = 0; v < disp.height; v += stride) {
    for (int u = 0; u < disp.width; u += stride) {
      const float d = disp.at(u, v);
      if (!(d > 0.0f)) continue;
      const double z = fb / d;
      if (z < min_depth_m || z > max_depth_m) continue;
      pts.emplace_back(static_cast<float>((u - k.cx) * z / k.fx),
                       static_cast<float>((v - k.cy) * z / k.fy), static_cast<float>(z));
    }
  }
  return pts;
}

}  // namespace vcm::perception
