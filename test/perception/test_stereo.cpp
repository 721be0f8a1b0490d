// Stereo matching (thread A's matcher): synthetic pairs with known disparity, the Middlebury Aloe
// pair against its ground truth, and the simulated camera's flat ground end to end.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "image_io.hpp"
#include "vcm/perception/point_clouds.hpp"
#include "vcm/perception/stages.hpp"
#include "vcm/sim/random.hpp"
#include "vcm/sim/stereo_camera.hpp"

namespace vcm::perception {
namespace {

// Bounds of the Aloe test. Measured (the matcher is integer arithmetic, so exact on every
// platform): 4.76 % of the matched pixels off by more than 1 px, 71.2 % of the GT pixels matched,
// 32.2 % bad counting unmatched pixels as bad. The bounds leave room for tuning the defaults
// (about +25 % relative) but catch a broken check: without the left-right check, the uniqueness
// test and the speckle filter the same matcher is 25.6 % bad on the matched pixels (measured).
constexpr double BAD1_MATCHED_BOUND = 0.06;
constexpr double DENSITY_BOUND = 0.65;
constexpr double BAD1_ALL_BOUND = 0.36;

/// Random blocky texture (3 px blocks, so the prefilter sees edges), deterministic.
std::vector<uint8_t> texture(int w, int h, uint64_t seed) {
  sim::Rng rng(seed);
  std::vector<uint8_t> cells(static_cast<size_t>((w / 3 + 2) * (h / 3 + 2)));
  for (auto& c : cells) c = static_cast<uint8_t>(rng.next_u64() & 0xff);
  std::vector<uint8_t> img(static_cast<size_t>(w) * h);
  for (int y = 0; y < h; ++y)
    for (int x = 0; x < w; ++x)
      img[static_cast<size_t>(y) * w + x] = cells[(y / 3) * (w / 3 + 2) + x / 3];
  return img;
}

TEST(StereoMatch, ConstantShiftGivesThatDisparity) {
  const int w = 160, h = 120, shift = 12;
  const std::vector<uint8_t> left = texture(w + shift, h, 5);
  // left(x) = T(x), right(x) = T(x + shift): left x matches right x - shift, disparity 12.
  std::vector<uint8_t> l(static_cast<size_t>(w) * h), r(l.size());
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      l[static_cast<size_t>(y) * w + x] = left[static_cast<size_t>(y) * (w + shift) + x];
      r[static_cast<size_t>(y) * w + x] = left[static_cast<size_t>(y) * (w + shift) + x + shift];
    }
  }
  StereoMatchOptions o;
  o.num_disparities = 32;
  const DisparityImage d = match_stereo(l.data(), r.data(), w, h, o);
  int valid = 0, good = 0, considered = 0;
  for (int y = 8; y < h - 8; ++y) {
    for (int x = shift + 8; x < w - 8; ++x) {
      ++considered;
      const float v = d.at(x, y);
      if (std::isnan(v)) continue;
      ++valid;
      if (std::fabs(v - shift) <= 0.25) ++good;
    }
  }
  EXPECT_GT(valid, 0.95 * considered);
  EXPECT_GT(good, 0.99 * valid);
}

TEST(StereoMatch, LeftRightCheckRejectsOcclusions) {
  // A foreground square at disparity 20 over a background at 5: the background strip that the
  // square hides in the right view has no match and must not get a confident wrong disparity.
  const int w = 200, h = 100;
  const std::vector<uint8_t> bg = texture(w + 40, h, 7), fg = texture(w + 40, h, 8);
  std::vector<uint8_t> l(static_cast<size_t>(w) * h), r(l.size());
  auto in_square = [](int x, int y) { return x >= 90 && x < 140 && y >= 25 && y < 75; };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      // Left: world texture coordinate x; right pixel xr shows the point at left x = xr + d.
      l[static_cast<size_t>(y) * w + x] = in_square(x, y)
                                              ? fg[static_cast<size_t>(y) * (w + 40) + x]
                                              : bg[static_cast<size_t>(y) * (w + 40) + x];
      const int xf = x + 20, xb = x + 5;
      r[static_cast<size_t>(y) * w + x] = in_square(xf, y)
                                              ? fg[static_cast<size_t>(y) * (w + 40) + xf]
                                              : bg[static_cast<size_t>(y) * (w + 40) + xb];
    }
  }
  StereoMatchOptions o;
  o.num_disparities = 32;
  const DisparityImage d = match_stereo(l.data(), r.data(), w, h, o);
  int fg_good = 0, fg_n = 0, bg_good = 0, bg_n = 0, occ_wrong = 0, occ_n = 0;
  for (int y = 35; y < 65; ++y) {
    for (int x = 30; x < w - 10; ++x) {
      const float v = d.at(x, y);
      if (x >= 100 && x < 130) {
        ++fg_n;
        fg_good += std::fabs(v - 20.0f) <= 0.5f;
      } else if (x >= 145 && x < 185) {
        ++bg_n;
        bg_good += std::fabs(v - 5.0f) <= 0.5f;
      } else if (x >= 75 && x < 88) {  // background hidden by the square in the right view
        ++occ_n;
        occ_wrong += !std::isnan(v) && std::fabs(v - 5.0f) > 1.0f;
      }
    }
  }
  EXPECT_GT(fg_good, 0.95 * fg_n);
  EXPECT_GT(bg_good, 0.95 * bg_n);
  EXPECT_LT(occ_wrong, 0.10 * occ_n) << "the left-right check let occluded pixels through";
}

TEST(StereoMatch, RejectsBadInput) {
  std::vector<uint8_t> img(100, 0);
  StereoMatchOptions o;
  EXPECT_THROW(match_stereo(img.data(), img.data(), 5, 20, o), std::invalid_argument);
  o.window = 4;
  EXPECT_THROW(o.validate(), std::invalid_argument);
  StereoFrame f;
  f.width = 10;
  f.height = 10;
  f.left.resize(100);
  f.right.resize(99);
  EXPECT_THROW(match_stereo(f, StereoMatchOptions{}), std::invalid_argument);
}

// The Middlebury 2006 "Aloe" pair (full size, 1282 x 1110) against its ground-truth disparity of
// the left view: factor 1 (value = disparity in px), 0 = unknown (README section 4).
TEST(StereoMatch, AloeBadPixelRate) {
  const std::string dir = std::string(VCM_DATA_DIR) + "/stereo/";
  if (!std::filesystem::exists(dir + "aloeGT.png")) {
    GTEST_SKIP() << "real data not found: " << dir << "aloe{L.jpg,R.jpg,GT.png} (VCM_DATA_DIR)";
  }
  const test::GreyImage l = test::read_jpeg_grey(dir + "aloeL.jpg");
  const test::GreyImage r = test::read_jpeg_grey(dir + "aloeR.jpg");
  const test::GreyImage gt = test::read_png_grey(dir + "aloeGT.png");
  ASSERT_EQ(l.width, 1282);
  ASSERT_EQ(l.height, 1110);
  ASSERT_EQ(r.width, l.width);
  ASSERT_EQ(gt.width, l.width);
  ASSERT_EQ(gt.height, l.height);
  StereoMatchOptions o;
  o.min_disparity = 0;
  o.num_disparities = 240;  // GT spans 43..211 px
  o.window = 11;
  const DisparityImage d = match_stereo(l.px.data(), r.px.data(), l.width, l.height, o);
  long known = 0, matched = 0, bad_matched = 0;
  for (size_t i = 0; i < gt.px.size(); ++i) {
    if (gt.px[i] == 0) continue;
    ++known;
    const float v = d.d[i];
    if (std::isnan(v)) continue;
    ++matched;
    if (std::fabs(v - static_cast<float>(gt.px[i])) > 1.0f) ++bad_matched;
  }
  const double density = static_cast<double>(matched) / known;
  const double bad_of_matched = static_cast<double>(bad_matched) / matched;
  const double bad_all = static_cast<double>(bad_matched + (known - matched)) / known;
  std::printf(
      "Aloe: %ld GT pixels, density %.4f, bad-pixel rate (|d - GT| > 1 px) %.4f of the matched "
      "pixels, %.4f of all GT pixels counting unmatched as bad\n",
      known, density, bad_of_matched, bad_all);
  RecordProperty("aloe_density", std::to_string(density));
  RecordProperty("aloe_bad1_matched", std::to_string(bad_of_matched));
  RecordProperty("aloe_bad1_all", std::to_string(bad_all));
  // Bounds: see docs/PERCEPTION.md (measured value plus margin).
  EXPECT_LT(bad_of_matched, BAD1_MATCHED_BOUND);
  EXPECT_GT(density, DENSITY_BOUND);
  EXPECT_LT(bad_all, BAD1_ALL_BOUND);
}

// PCL's stereo test images (no ground truth): the reader and the matcher on a real indoor pair.
TEST(StereoMatch, PclStereoPairFromPcd) {
  const std::string dir = std::string(VCM_DATA_DIR) + "/pcd/";
  if (!std::filesystem::exists(dir + "stereo_left.pcd")) {
    GTEST_SKIP() << "real data not found: " << dir << "stereo_{left,right}.pcd (VCM_DATA_DIR)";
  }
  int w = 0, h = 0, w2 = 0, h2 = 0;
  const std::vector<uint8_t> l = load_pcd_grey_image(dir + "stereo_left.pcd", &w, &h);
  const std::vector<uint8_t> r = load_pcd_grey_image(dir + "stereo_right.pcd", &w2, &h2);
  ASSERT_EQ(w, 640);
  ASSERT_EQ(h, 480);
  ASSERT_EQ(w2, w);
  ASSERT_EQ(h2, h);
  StereoMatchOptions o;
  o.num_disparities = 64;
  const DisparityImage d = match_stereo(l.data(), r.data(), w, h, o);
  long valid = 0;
  for (float v : d.d) valid += !std::isnan(v);
  std::printf("PCL stereo pair: %.3f of the pixels matched\n",
              static_cast<double>(valid) / d.d.size());
  // Swapping the views makes every disparity negative, i.e. outside the search range: the checks
  // must then reject most pixels. The true pair must match far more.
  const DisparityImage sw = match_stereo(r.data(), l.data(), w, h, o);
  long valid_sw = 0;
  for (float v : sw.d) valid_sw += !std::isnan(v);
  EXPECT_GT(valid, 2 * valid_sw);
  EXPECT_GT(valid, 0.2 * d.d.size());
}

// End to end: the simulated camera over flat ground. A ground pixel in row v lies at depth
// Z = h fy / (v - cy) (level camera at height h), so its disparity is fx B / Z. This checks the
// renderer's geometry (baseline direction, rectification) and the matcher together.
TEST(StereoMatch, SimulatedFlatGroundHasTheRightDisparity) {
  sim::WorldSpec ws;
  ws.size_m = {200, 200};
  sim::World world(ws);
  sim::StereoCameraParams p;
  sim::StereoCameraModel cam(p, world, sim::ObstacleHeights{}, sim::Rng(3));
  sim::PlantState s;
  s.pose = {50, 50, 0.3};
  const StereoFrame f = cam.render(s);
  StereoMatchOptions o;
  const DisparityImage d = match_stereo(f, o);
  int n = 0, good = 0;
  for (int v = static_cast<int>(p.cy) + 20; v < p.height - 10; v += 5) {
    const double z = p.mount_z_m * p.fy / (v - p.cy);
    const double expect = p.fx * p.baseline_m / z;
    // Near rows only (Z <= 13 m): farther, the texture fades out with the pixel footprint.
    if (expect < 15.0 || expect >= o.num_disparities - 1) continue;
    for (int u = 80; u < p.width - 20; u += 7) {
      ++n;
      const float v_d = d.at(u, v);
      // Within 1 px: the ground is strongly slanted, so a 9-row window spans +-0.8 px of disparity.
      good += !std::isnan(v_d) && std::fabs(v_d - expect) <= 1.0;
    }
  }
  ASSERT_GT(n, 500);
  std::printf("simulated ground: %d of %d pixels within 1 px\n", good, n);
  EXPECT_GT(good, 0.95 * n) << good << " of " << n << " ground pixels within 1 px";
}

}  // namespace
}  // namespace vcm::perception
