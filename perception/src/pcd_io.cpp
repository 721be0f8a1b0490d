// PCD reading (pcl::io), kept apart from the filters so that either compiles alone.
#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cmath>
#include <stdexcept>

#include "vcm/perception/point_clouds.hpp"

namespace vcm::perception {
namespace {

bool has_field(const pcl::PCLPointCloud2& c, const std::string& name) {
  for (const auto& f : c.fields) {
    if (f.name == name) return true;
  }
  return false;
}

pcl::PCLPointCloud2 read(const std::string& path) {
  pcl::PCLPointCloud2 blob;
  pcl::PCDReader reader;
  if (reader.read(path, blob) < 0) throw std::runtime_error(path + ": cannot read the PCD file");
  return blob;
}

}  // namespace

std::vector<Eigen::Vector3f> load_pcd_xyz(const std::string& path, bool drop_nan,
                                          std::vector<uint32_t>* rgba) {
  const pcl::PCLPointCloud2 blob = read(path);
  if (!has_field(blob, "x") || !has_field(blob, "y") || !has_field(blob, "z")) {
    throw std::runtime_error(path + ": the PCD file has no x, y, z fields");
  }
  const bool colour = has_field(blob, "rgba") || has_field(blob, "rgb");
  std::vector<Eigen::Vector3f> out;
  if (rgba) rgba->clear();
  auto keep = [&](float x, float y, float z, uint32_t c) {
    if (drop_nan && !(std::isfinite(x) && std::isfinite(y) && std::isfinite(z))) return;
    out.emplace_back(x, y, z);
    if (rgba) rgba->push_back(c);
  };
  if (colour) {
    pcl::PointCloud<pcl::PointXYZRGBA> cloud;
    pcl::fromPCLPointCloud2(blob, cloud);
    out.reserve(cloud.size());
    for (const auto& p : cloud) keep(p.x, p.y, p.z, p.rgba);
  } else {  // (converting to XYZRGBA would make PCL complain about the missing field)
    pcl::PointCloud<pcl::PointXYZ> cloud;
    pcl::fromPCLPointCloud2(blob, cloud);
    out.reserve(cloud.size());
    for (const auto& p : cloud) keep(p.x, p.y, p.z, 0u);
  }
  return out;
}

std::vector<uint8_t> load_pcd_grey_image(const std::string& path, int* width, int* height) {
  const pcl::PCLPointCloud2 blob = read(path);
  if (!has_field(blob, "rgba") && !has_field(blob, "rgb")) {
    throw std::runtime_error(path + ": the PCD file has no rgb or rgba field");
  }
  pcl::PointCloud<pcl::RGB> cloud;
  pcl::fromPCLPointCloud2(blob, cloud);
  *width = static_cast<int>(cloud.width);
  *height = static_cast<int>(cloud.height);
  std::vector<uint8_t> g(cloud.size());
  for (size_t i = 0; i < cloud.size(); ++i) {
    const auto& p = cloud[i];
    g[i] = static_cast<uint8_t>((p.r + 2 * p.g + p.b) / 4);
  }
  return g;
}

}  // namespace vcm::perception
