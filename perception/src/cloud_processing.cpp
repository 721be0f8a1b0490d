// The PCL side of perception (the only translation unit with PCL filters and segmentation):
// thread A's and thread B's point-cloud processing, RANSAC planes, voxel grids, clusters.
#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/filters/voxel_grid.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/sample_consensus/method_types.h>
#include <pcl/sample_consensus/model_types.h>
#include <pcl/search/kdtree.h>
#include <pcl/segmentation/extract_clusters.h>
#include <pcl/segmentation/sac_segmentation.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>

#include "vcm/perception/point_clouds.hpp"
#include "vcm/perception/stages.hpp"

namespace vcm::perception {
namespace {

using Cloud = pcl::PointCloud<pcl::PointXYZ>;

Cloud::Ptr to_cloud(const std::vector<Eigen::Vector3f>& pts) {
  Cloud::Ptr c(new Cloud);
  c->resize(pts.size());
  for (size_t i = 0; i < pts.size(); ++i)
    (*c)[i] = pcl::PointXYZ(pts[i].x(), pts[i].y(), pts[i].z());
  c->width = static_cast<uint32_t>(pts.size());
  c->height = 1;
  c->is_dense = true;
  return c;
}

std::vector<Eigen::Vector3f> voxelize(const std::vector<Eigen::Vector3f>& pts, double leaf) {
  if (leaf <= 0.0 || pts.empty()) return pts;
  Cloud::Ptr in = to_cloud(pts);
  Cloud out;
  pcl::VoxelGrid<pcl::PointXYZ> vg;
  vg.setInputCloud(in);
  const float l = static_cast<float>(leaf);
  vg.setLeafSize(l, l, l);
  vg.filter(out);
  std::vector<Eigen::Vector3f> res;
  res.reserve(out.size());
  for (const auto& p : out) res.emplace_back(p.x, p.y, p.z);
  return res;
}

/// Drops obstacle points with fewer than min_nb other obstacle points within radius (they become
/// kOther, so they neither mark nor clear).
void remove_obstacle_outliers(const std::vector<Eigen::Vector3f>& pts, double radius, int min_nb,
                              std::vector<PointClass>* cls) {
  if (min_nb <= 0) return;
  std::vector<int> idx;
  std::vector<Eigen::Vector3f> obst;
  for (size_t i = 0; i < pts.size(); ++i) {
    if ((*cls)[i] == PointClass::kObstacle) {
      idx.push_back(static_cast<int>(i));
      obst.push_back(pts[i]);
    }
  }
  if (obst.empty()) return;
  Cloud::Ptr c = to_cloud(obst);
  pcl::RadiusOutlierRemoval<pcl::PointXYZ> ror(true);  // keep the removed indices
  ror.setInputCloud(c);
  ror.setRadiusSearch(radius);
  ror.setMinNeighborsInRadius(min_nb);
  Cloud kept;
  ror.filter(kept);
  const pcl::IndicesConstPtr removed = ror.getRemovedIndices();
  for (int k : *removed)
    (*cls)[static_cast<size_t>(idx[static_cast<size_t>(k)])] = PointClass::kOther;
}

double ms_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
}

/// Sensor-frame points -> classified world points.
void classify_into(const std::vector<Eigen::Vector3f>& pts, const GroundOptions& g,
                   double outlier_radius, int outlier_nb, const Vec2& sensor_xy, double yaw,
                   Observation* obs) {
  std::vector<PointClass> cls;
  std::vector<float> h;
  segment_ground(pts, g, &cls, &h);
  remove_obstacle_outliers(pts, outlier_radius, outlier_nb, &cls);
  const double c = std::cos(yaw), s = std::sin(yaw);
  obs->points.resize(pts.size());
  for (size_t i = 0; i < pts.size(); ++i) {
    ClassifiedPoint& q = obs->points[i];
    q.x = static_cast<float>(sensor_xy.x() + c * pts[i].x() - s * pts[i].y());
    q.y = static_cast<float>(sensor_xy.y() + s * pts[i].x() + c * pts[i].y());
    q.h = h[i];
    q.cls = cls[i];
  }
}

Vec2 mount_xy(const Pose2& pose, double mx, double my) {
  const double c = std::cos(pose.yaw), s = std::sin(pose.yaw);
  return {pose.x + c * mx - s * my, pose.y + s * mx + c * my};
}

}  // namespace

Observation process_laser(const LaserScan& scan, const Pose2& pose, const LaserOptions& o) {
  o.validate();
  const auto t0 = std::chrono::steady_clock::now();
  Observation obs;
  obs.source = Source::kLaser;
  obs.t = scan.t;
  obs.pose = pose;
  obs.sensor_xy = mount_xy(pose, scan.mount_x_m, scan.mount_y_m);
  obs.sensor_height_m = scan.mount_z_m;
  obs.beams = true;
  // Crop: range, height, the vehicle's own body.
  std::vector<Eigen::Vector3f> pts;
  pts.reserve(scan.returns.size());
  for (const LaserReturn& r : scan.returns) {
    if (!(r.range_m > 0.0f) || !std::isfinite(r.range_m)) continue;
    const float ce = std::cos(r.elevation);
    const Eigen::Vector3f p(r.range_m * ce * std::cos(r.azimuth),
                            r.range_m * ce * std::sin(r.azimuth),
                            r.range_m * std::sin(r.elevation));
    const double hr = std::hypot(p.x(), p.y());
    if (hr < o.min_range_m || hr > o.max_range_m || p.z() < o.min_z_m || p.z() > o.max_z_m)
      continue;
    if (std::fabs(p.x() + scan.mount_x_m) < o.self_half_length_m &&
        std::fabs(p.y() + scan.mount_y_m) < o.self_half_width_m) {
      continue;
    }
    pts.push_back(p);
  }
  pts = voxelize(pts, o.voxel_m);
  classify_into(pts, o.ground, o.outlier_radius_m, o.outlier_min_neighbors, obs.sensor_xy, pose.yaw,
                &obs);
  obs.process_ms = ms_since(t0);
  return obs;
}

Observation process_stereo(const StereoFrame& frame, const Pose2& pose, const StereoOptions& o) {
  o.validate();
  const auto t0 = std::chrono::steady_clock::now();
  Observation obs;
  obs.source = Source::kStereo;
  obs.t = frame.t;
  obs.pose = pose;
  obs.sensor_xy = mount_xy(pose, frame.mount_x_m, frame.mount_y_m);
  obs.sensor_height_m = frame.mount_z_m;
  obs.beams = false;
  const DisparityImage disp = match_stereo(frame, o.match);
  std::vector<Eigen::Vector3f> pts = disparity_to_points(disp, frame.intrinsics, frame.baseline_m,
                                                         o.stride, o.min_depth_m, o.max_depth_m);
  // Optical (z forward, x right, y down) -> stabilised (x forward, y left, z up).
  for (auto& p : pts) p = Eigen::Vector3f(p.z(), -p.x(), -p.y());
  pts = voxelize(pts, o.voxel_m);
  classify_into(pts, o.ground, o.outlier_radius_m, o.outlier_min_neighbors, obs.sensor_xy, pose.yaw,
                &obs);
  obs.process_ms = ms_since(t0);
  return obs;
}

PlaneFit fit_plane_ransac(const std::vector<Eigen::Vector3f>& pts, double threshold_m,
                          int max_iterations, const Eigen::Vector3f& axis, double eps_angle_rad,
                          bool normal_along_axis) {
  if (!(threshold_m > 0.0))
    throw std::invalid_argument("fit_plane_ransac: threshold_m must be > 0");
  if (max_iterations < 1)
    throw std::invalid_argument("fit_plane_ransac: max_iterations must be >= 1");
  PlaneFit fit;
  if (pts.size() < 3) return fit;
  Cloud::Ptr c = to_cloud(pts);
  pcl::SACSegmentation<pcl::PointXYZ> seg;  // fixed internal seed: deterministic
  seg.setOptimizeCoefficients(true);
  if (axis.squaredNorm() > 0.0f) {
    seg.setModelType(normal_along_axis ? pcl::SACMODEL_PERPENDICULAR_PLANE
                                       : pcl::SACMODEL_PARALLEL_PLANE);
    seg.setAxis(axis.normalized());
    seg.setEpsAngle(eps_angle_rad);
  } else {
    seg.setModelType(pcl::SACMODEL_PLANE);
  }
  seg.setMethodType(pcl::SAC_RANSAC);
  seg.setDistanceThreshold(threshold_m);
  seg.setMaxIterations(max_iterations);
  seg.setInputCloud(c);
  pcl::PointIndices inl;
  pcl::ModelCoefficients coef;
  seg.segment(inl, coef);
  if (inl.indices.empty() || coef.values.size() != 4) return fit;
  const double nn = std::sqrt(coef.values[0] * coef.values[0] + coef.values[1] * coef.values[1] +
                              coef.values[2] * coef.values[2]);
  if (!(nn > 0.0)) return fit;
  fit.found = true;
  fit.a = coef.values[0] / nn;
  fit.b = coef.values[1] / nn;
  fit.c = coef.values[2] / nn;
  fit.d = coef.values[3] / nn;
  fit.inliers = inl.indices;
  return fit;
}

std::vector<Eigen::Vector3f> voxel_downsample(const std::vector<Eigen::Vector3f>& pts,
                                              double leaf_m) {
  if (!(leaf_m > 0.0)) throw std::invalid_argument("voxel_downsample: leaf_m must be > 0");
  return voxelize(pts, leaf_m);
}

std::vector<std::vector<int>> euclidean_clusters(const std::vector<Eigen::Vector3f>& pts,
                                                 double tolerance_m, int min_size, int max_size) {
  if (!(tolerance_m > 0.0) || min_size < 1 || max_size < min_size) {
    throw std::invalid_argument("euclidean_clusters: need tolerance_m > 0, 1 <= min <= max");
  }
  std::vector<std::vector<int>> out;
  if (pts.empty()) return out;
  Cloud::Ptr c = to_cloud(pts);
  pcl::search::KdTree<pcl::PointXYZ>::Ptr tree(new pcl::search::KdTree<pcl::PointXYZ>);
  tree->setInputCloud(c);
  pcl::EuclideanClusterExtraction<pcl::PointXYZ> ec;
  ec.setClusterTolerance(tolerance_m);
  ec.setMinClusterSize(min_size);
  ec.setMaxClusterSize(max_size);
  ec.setSearchMethod(tree);
  ec.setInputCloud(c);
  std::vector<pcl::PointIndices> cl;
  ec.extract(cl);
  for (const auto& pi : cl) out.push_back(pi.indices);
  std::stable_sort(
      out.begin(), out.end(),
      [](const std::vector<int>& a, const std::vector<int>& b) { return a.size() > b.size(); });
  return out;
}

}  // namespace vcm::perception
