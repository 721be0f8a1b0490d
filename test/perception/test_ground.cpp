// Ground segmentation: PCL's test clouds with known planes, and synthetic scenes with known
// answers (a slope is ground, a person-sized cylinder is an obstacle).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <functional>
#include <string>

#include "vcm/perception/point_clouds.hpp"
#include "vcm/perception/stages.hpp"
#include "vcm/sim/random.hpp"

namespace vcm::perception {
namespace {

std::string pcd(const std::string& name) {
  return std::string(VCM_DATA_DIR) + "/pcd/" + name;
}

#define REQUIRE_DATA(path)                                                      \
  if (!std::filesystem::exists(path)) {                                         \
    GTEST_SKIP() << "real data not found: " << (path) << " (set VCM_DATA_DIR)"; \
  }

// PCL's own test: RANSAC with 0.03 m finds > 2000 inliers and a/d, b/d, c/d = (-0.8964, -0.5868,
// -1.208) +- 0.1 (README section 3; 2519 points lie within 3 cm of that plane).
TEST(GroundPlane, SacPlaneTestCloud) {
  const std::string path = pcd("sac_plane_test.pcd");
  REQUIRE_DATA(path);
  const auto pts = load_pcd_xyz(path);
  ASSERT_EQ(pts.size(), 3283u);
  const PlaneFit f = fit_plane_ransac(pts, 0.03);
  ASSERT_TRUE(f.found);
  std::printf("sac_plane_test: %zu inliers, a/d %.4f b/d %.4f c/d %.4f\n", f.inliers.size(),
              f.a / f.d, f.b / f.d, f.c / f.d);
  EXPECT_GT(f.inliers.size(), 2000u);
  EXPECT_LE(f.inliers.size(), 2600u);  // 2519 lie within 3 cm of the reference plane
  EXPECT_NEAR(f.a / f.d, -0.8964, 0.1);
  EXPECT_NEAR(f.b / f.d, -0.5868, 0.1);
  EXPECT_NEAR(f.c / f.d, -1.208, 0.1);
}

// five_people.pcd: Kinect frame (y down), floor (-0.0103586, 0.997011, 0.0765573, -1.26614);
// 36401 points lie within 5 cm of it. Then person clusters 1.3..2.3 m tall above it.
TEST(GroundPlane, FivePeopleFloorAndPersons) {
  const std::string path = pcd("five_people.pcd");
  REQUIRE_DATA(path);
  const auto pts = load_pcd_xyz(path);
  ASSERT_EQ(pts.size(), 239075u);
  // The floor: a plane whose normal is within 20 degrees of the camera's y axis (the largest
  // plane of the scene could be a wall otherwise).
  const PlaneFit f = fit_plane_ransac(pts, 0.05, 1000, Eigen::Vector3f(0, 1, 0), 20.0 * M_PI / 180);
  ASSERT_TRUE(f.found);
  // Orient like the reference (b > 0).
  const double s = f.b > 0 ? 1.0 : -1.0;
  const Eigen::Vector3d n(s * f.a, s * f.b, s * f.c), ref(-0.0103586, 0.997011, 0.0765573);
  const double angle_deg = std::acos(std::min(1.0, n.dot(ref.normalized()))) * 180.0 / M_PI;
  std::printf(
      "five_people floor: %zu inliers, n = (%.4f %.4f %.4f) d = %.4f, %.2f deg from the "
      "reference\n",
      f.inliers.size(), n.x(), n.y(), n.z(), s * f.d, angle_deg);
  EXPECT_LT(angle_deg, 2.0);
  EXPECT_NEAR(s * f.d, -1.26614, 0.05);
  EXPECT_GT(f.inliers.size(), 0.9 * 36401);
  EXPECT_LT(f.inliers.size(), 1.2 * 36401);

  // Above the floor (the camera side: signed distance < 0 with this orientation).
  std::vector<Eigen::Vector3f> above;
  for (const auto& p : pts) {
    const double h = -(n.dot(p.cast<double>()) + s * f.d);
    if (h > 0.10 && h < 2.4) above.push_back(p);
  }
  const auto vox = voxel_downsample(above, 0.06);
  const auto clusters = euclidean_clusters(vox, 0.12, 30, 100000);
  // A person: top 1.3..2.3 m, standing on the floor, narrower than 1 m, and vertically continuous
  // (no gap over 0.3 m between the heights of its points: a person has no hole between legs and
  // head, a background panel seen in fragments does).
  auto is_person = [](const UprightCluster& u) {
    return u.top_m >= 1.3 && u.top_m <= 2.3 && u.bottom_m < 0.5 && u.width_m < 1.0 &&
           u.max_gap_m < 0.3;
  };
  const Eigen::Vector3f up(-n.cast<float>());
  const float offset = static_cast<float>(-s * f.d);
  // Plain Euclidean clusters (no merging or splitting: every cluster taken as it is).
  HeadSplitOptions plain;
  plain.merge_distance_m = 0.0;
  plain.min_head_distance_m = 100.0;
  int plain_persons = 0;
  for (const auto& u : split_by_heads(vox, clusters, up, offset, Eigen::Vector3f(1, 0, 0), plain)) {
    plain_persons += is_person(u);
  }
  // With head-based merging and splitting (PCL's people defaults: heads 0.3 m apart, fragments
  // within 0.4 m merged).
  int persons = 0;
  std::vector<Eigen::Vector3f> centres;
  for (const auto& u : split_by_heads(vox, clusters, up, offset, Eigen::Vector3f(1, 0, 0))) {
    Eigen::Vector3f c = Eigen::Vector3f::Zero();
    for (int i : u.indices) c += vox[static_cast<size_t>(i)];
    c /= static_cast<float>(u.indices.size());
    const bool person = is_person(u);
    std::printf(
        "  cluster %zu pts: height %.2f..%.2f m (gap %.2f), width %.2f m, centre x %.2f z %.2f%s\n",
        u.indices.size(), u.bottom_m, u.top_m, u.max_gap_m, u.width_m, c.x(), c.z(),
        person ? "  <- person" : "");
    if (!person) continue;
    ++persons;
    centres.push_back(c);
  }
  std::printf("five_people: %d persons (plain Euclidean clusters: %d)\n", persons, plain_persons);
  // Plain clustering merges the two pairs walking side by side (green shirt and blue top on the
  // left, white and grey shirts in the middle): 3. The head-based split separates them.
  EXPECT_EQ(plain_persons, 3);
  EXPECT_EQ(persons, 5);
  // The five walk 1.7..3.2 m ahead of the camera across x -1.3..1.1 m (the RGB image); no two are
  // the same person (centres at least 0.3 m apart on the floor).
  for (size_t a = 0; a < centres.size(); ++a) {
    EXPECT_GT(centres[a].z(), 1.5);
    EXPECT_LT(centres[a].z(), 3.5);
    EXPECT_GT(centres[a].x(), -1.5);
    EXPECT_LT(centres[a].x(), 1.3);
    for (size_t b = a + 1; b < centres.size(); ++b) {
      EXPECT_GT(std::hypot(centres[a].x() - centres[b].x(), centres[a].z() - centres[b].z()), 0.3);
    }
  }
}

// A lamp post (5.9 m along z) is not ground: fitting a horizontal plane to it finds no large
// plane, and the segmentation marks its upper part as obstacle/overhang, not ground.
TEST(GroundPlane, LampPostIsNotGround) {
  const std::string path = pcd("lamppost.pcd");
  REQUIRE_DATA(path);
  auto pts = load_pcd_xyz(path);
  ASSERT_EQ(pts.size(), 1771u);
  float zmin = 1e9f;
  for (const auto& p : pts) zmin = std::min(zmin, p.z());
  std::vector<PointClass> cls;
  std::vector<float> h;
  GroundOptions g;
  g.obstacle_max_height_m = 10.0;
  segment_ground(pts, g, &cls, &h);
  int ground_high = 0, high = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    if (pts[i].z() - zmin > 1.0) {
      ++high;
      ground_high += cls[i] == PointClass::kGround;
    }
  }
  ASSERT_GT(high, 1000);
  EXPECT_LT(ground_high, 0.02 * high);
}

/// Grid of points on z = f(x, y) with noise, every `step` metres.
std::vector<Eigen::Vector3f> surface(double x0, double x1, double y0, double y1, double step,
                                     double noise, const std::function<double(double, double)>& f) {
  sim::Rng rng(11);
  std::vector<Eigen::Vector3f> pts;
  for (double x = x0; x <= x1; x += step)
    for (double y = y0; y <= y1; y += step) pts.emplace_back(x, y, f(x, y) + noise * rng.normal());
  return pts;
}

TEST(GroundSegmentation, SlopeIsGround) {
  // A 20 degree ramp (tan = 0.364) rising along x from flat ground, and a 6 m hill.
  auto ramp = [](double x, double) { return x < 5 ? -2.5 : -2.5 + 0.364 * (x - 5); };
  const auto pts = surface(1, 30, -10, 10, 0.2, 0.02, ramp);
  std::vector<PointClass> cls;
  std::vector<float> h;
  segment_ground(pts, GroundOptions{}, &cls, &h);
  int ground = 0, obstacle = 0;
  for (auto c : cls) {
    ground += c == PointClass::kGround;
    obstacle += c == PointClass::kObstacle;
  }
  EXPECT_GT(ground, 0.99 * pts.size());
  EXPECT_EQ(obstacle, 0);

  auto hill = [](double x, double y) {
    const double r = std::hypot(x - 20, y);
    return -2.5 + (r < 25 ? 3.0 * (1 + std::cos(M_PI * r / 25)) : 0.0);
  };
  const auto hp = surface(1, 40, -20, 20, 0.25, 0.02, hill);
  segment_ground(hp, GroundOptions{}, &cls, &h);
  obstacle = 0;
  for (auto c : cls) obstacle += c == PointClass::kObstacle;
  EXPECT_LT(obstacle, 0.002 * hp.size()) << "a smooth 6 m hill (max slope 0.38) is ground";
}

TEST(GroundSegmentation, PersonSizedCylinderIsAnObstacle) {
  // Flat ground 2.5 m below the sensor on a slope of 10 degrees across, and a cylinder of
  // radius 0.3 m, 1.8 m tall at (12, 3).
  auto g = [](double, double y) { return -2.5 + 0.176 * y; };
  auto pts = surface(1, 30, -10, 10, 0.2, 0.02, g);
  const size_t n_ground = pts.size();
  const double zc = g(12, 3);
  for (double z = 0.05; z <= 1.8; z += 0.05)
    for (double a = -1.5; a <= 1.5; a += 0.1)  // the side facing the sensor
      pts.emplace_back(12 - 0.3 * std::cos(a), 3 + 0.3 * std::sin(a), zc + z);
  std::vector<PointClass> cls;
  std::vector<float> h;
  segment_ground(pts, GroundOptions{}, &cls, &h);
  int cyl_obst = 0, cyl_tall = 0, ground_obst = 0;
  for (size_t i = 0; i < pts.size(); ++i) {
    if (i < n_ground) {
      ground_obst += cls[i] == PointClass::kObstacle;
    } else if (pts[i].z() - zc >= 0.35) {
      ++cyl_tall;
      cyl_obst += cls[i] == PointClass::kObstacle;
      EXPECT_NEAR(h[i], pts[i].z() - zc, 0.1);
    }
  }
  EXPECT_GT(cyl_obst, 0.98 * cyl_tall);
  EXPECT_LT(ground_obst, 5);
}

TEST(GroundSegmentation, RejectsBadOptions) {
  GroundOptions g;
  g.max_window_cells = 4;
  std::vector<PointClass> cls;
  std::vector<float> h;
  EXPECT_THROW(segment_ground({}, g, &cls, &h), std::invalid_argument);
  g = GroundOptions{};
  g.obstacle_min_height_m = 0.1;  // below the ground tolerance
  EXPECT_THROW(g.validate(), std::invalid_argument);
}

}  // namespace
}  // namespace vcm::perception
