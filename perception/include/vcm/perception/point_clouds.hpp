// Point-cloud tools on core types, for real data and log replay (PCL underneath, not exposed).
// Points are in the cloud's own frame and units (metres for the PCL test clouds).
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace vcm::perception {

/// x, y, z of every point of a PCD file (ascii, binary or binary_compressed); NaN points of
/// organized clouds are dropped when drop_nan. `rgba`, when not null, receives the packed rgba
/// field per kept point (0 when the file has none). Throws std::runtime_error when the file cannot
/// be read or has no x, y, z fields.
std::vector<Eigen::Vector3f> load_pcd_xyz(const std::string& path, bool drop_nan = true,
                                          std::vector<uint32_t>* rgba = nullptr);
/// The rgba field of an organized PCD as an 8-bit grey image ((r + 2g + b) / 4), row-major.
/// Throws std::runtime_error when unreadable or without an rgb/rgba field.
std::vector<uint8_t> load_pcd_grey_image(const std::string& path, int* width, int* height);

/// Plane a x + b y + c z + d = 0 with (a, b, c) a unit normal.
struct PlaneFit {
  bool found = false;
  double a = 0.0, b = 0.0, c = 0.0, d = 0.0;
  std::vector<int> inliers;  ///< indices into the input
};

/// RANSAC plane (pcl::SACSegmentation, SACMODEL_PLANE) with a least-squares refit on the inliers;
/// deterministic (PCL's fixed internal seed). When `axis` is non-zero: with normal_along_axis the
/// plane's normal must lie within eps_angle_rad of it (SACMODEL_PERPENDICULAR_PLANE: a floor for a
/// vertical axis), otherwise the plane must be parallel to it (SACMODEL_PARALLEL_PLANE: a wall).
/// Throws std::invalid_argument on a threshold <= 0 or max_iterations < 1.
PlaneFit fit_plane_ransac(const std::vector<Eigen::Vector3f>& pts, double threshold_m,
                          int max_iterations = 1000,
                          const Eigen::Vector3f& axis = Eigen::Vector3f::Zero(),
                          double eps_angle_rad = 0.0, bool normal_along_axis = true);

/// Voxel-grid downsampling (pcl::VoxelGrid): one centroid per occupied voxel of `leaf_m`.
std::vector<Eigen::Vector3f> voxel_downsample(const std::vector<Eigen::Vector3f>& pts,
                                              double leaf_m);

/// Euclidean clusters (pcl::EuclideanClusterExtraction): indices per cluster, largest first.
std::vector<std::vector<int>> euclidean_clusters(const std::vector<Eigen::Vector3f>& pts,
                                                 double tolerance_m, int min_size, int max_size);

}  // namespace vcm::perception
