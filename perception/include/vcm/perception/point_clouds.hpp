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
/// be read, has no x, y, z fields, or its header is malformed or promises more data than the file
/// holds (checked before PCL reads it).
std::vector<Eigen::Vector3f> load_pcd_xyz(const std::string& path, bool drop_nan = true,
                                          std::vector<uint32_t>* rgba = nullptr);
/// The rgba field of an organized PCD as an 8-bit grey image ((r + 2g + b) / 4), row-major.
/// Throws std::runtime_error when unreadable (as load_pcd_xyz) or without an rgb/rgba field.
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

/// Splitting and merging Euclidean clusters into upright objects (people) standing on a known
/// ground plane, after the idea of PCL's people::HeadBasedSubclustering (implemented here on core
/// types): clusters taller than max_height_m are dropped (walls); clusters whose centroids,
/// projected on the ground plane, lie within merge_distance_m are merged (fragments of one
/// person); a cluster with top in [min_height_m, max_height_m] gets a height map over bins of
/// bin_m along `across` (projected on the ground plane); its local maxima, highest first, at least
/// min_head_distance_m apart on the ground plane, are heads; with more than one head each point
/// goes to the nearest head on the ground plane, and sub-clusters of fewer than min_points points
/// or with their top below min_height_m are dropped. Heights are h(p) = up . p + offset (metres, up
/// a unit vector).
struct HeadSplitOptions {
  double bin_m = 0.06;
  double min_head_distance_m = 0.3;
  double merge_distance_m = 0.4;
  double min_height_m = 1.3;
  double max_height_m = 2.3;
  int min_points = 30;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// An upright object found by split_by_heads: indices into the points and its extent.
struct UprightCluster {
  std::vector<int> indices;
  double bottom_m = 0.0;   ///< lowest height above ground
  double top_m = 0.0;      ///< highest
  double width_m = 0.0;    ///< larger extent on the ground plane (along `across` and across it)
  double max_gap_m = 0.0;  ///< largest vertical gap between the heights of consecutive points
};

/// The clusters with top in [min_height_m, max_height_m] after merging and splitting (see
/// HeadSplitOptions), in a deterministic order (the input's, then heads highest first). Throws
/// std::invalid_argument on bad options, a zero `up` or `across` along `up`.
std::vector<UprightCluster> split_by_heads(const std::vector<Eigen::Vector3f>& pts,
                                           const std::vector<std::vector<int>>& clusters,
                                           const Eigen::Vector3f& up, float offset,
                                           const Eigen::Vector3f& across,
                                           const HeadSplitOptions& o = {});

}  // namespace vcm::perception
