// PCD reading (pcl::io), kept apart from the filters so that either compiles alone.
#include <pcl/PCLPointCloud2.h>
#include <pcl/conversions.h>
#include <pcl/io/pcd_io.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <iterator>
#include <limits>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "vcm/perception/point_clouds.hpp"

namespace vcm::perception {
namespace {

// PCL's reader trusts the header: an empty file, a count that does not fit the data or a
// compressed block shorter than it claims crash it or make it allocate without bound. So the
// header is checked first against the PCD v0.7 layout and the size of what follows it.
[[noreturn]] void bad_pcd(const std::string& path, const std::string& what) {
  throw std::runtime_error(path + ": not a PCD file PCL can read: " + what);
}

bool parse_count(const std::string& s, uint64_t* out) {
  if (s.empty() || s.size() > 12) return false;
  uint64_t v = 0;
  for (const char c : s) {
    if (c < '0' || c > '9') return false;
    v = v * 10 + static_cast<uint64_t>(c - '0');
  }
  *out = v;
  return true;
}

// A header line's words as PCL splits them: at spaces, tabs and carriage returns only (a form
// feed or a vertical tab is part of a word there), runs of them as one.
std::vector<std::string> pcl_words(const std::string& l) {
  std::vector<std::string> out;
  std::string w;
  for (const char c : l) {
    if (c == ' ' || c == '\t' || c == '\r') {
      if (!w.empty()) out.push_back(w);
      w.clear();
    } else {
      w += c;
    }
  }
  if (!w.empty()) out.push_back(w);
  return out;
}

void check_pcd(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw std::runtime_error(path + ": cannot read the PCD file");
  const std::string file((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  // Keywords in the order the format gives them; VERSION, COUNT, HEIGHT and VIEWPOINT optional.
  static const char* kOrder[] = {"VERSION", "FIELDS", "SIZE",      "TYPE",   "COUNT",
                                 "WIDTH",   "HEIGHT", "VIEWPOINT", "POINTS", "DATA"};
  int next = 0;
  std::vector<std::string> fields;
  std::vector<uint64_t> sizes, counts;
  std::string types, data;
  uint64_t width = 0, height = 1, points = 0;
  size_t at = 0;
  while (data.empty()) {
    if (at >= file.size()) bad_pcd(path, "the header has no DATA line");
    const size_t end = file.find('\n', at);
    const std::string text = file.substr(at, end == std::string::npos ? end : end - at);
    at = end == std::string::npos ? file.size() : end + 1;
    if (text.empty()) continue;
    std::vector<std::string> values = pcl_words(text);
    // PCL ends its header at a line of blanks alone (one without DATA reads from nowhere).
    if (values.empty()) bad_pcd(path, "a line of blanks in the header");
    const std::string key = values.front();
    if (key[0] == '#') continue;
    values.erase(values.begin());
    int k = next;
    while (k < 10 && key != kOrder[k]) ++k;
    if (k == 10) bad_pcd(path, "'" + key + "' where the header expects " + kOrder[next]);
    next = k + 1;
    if (key == "FIELDS") {
      fields = values;
      counts.assign(fields.size(), 1);
    } else if (key == "SIZE" || key == "COUNT") {
      std::vector<uint64_t>& to = key == "SIZE" ? sizes : counts;
      to.clear();
      for (const std::string& v : values) {
        uint64_t n = 0;
        if (!parse_count(v, &n) || n < 1 || n > 4096) bad_pcd(path, key + " '" + v + "'");
        to.push_back(n);
      }
    } else if (key == "TYPE") {
      for (const std::string& v : values) {
        if (v.size() != 1 || (v[0] != 'F' && v[0] != 'I' && v[0] != 'U')) {
          bad_pcd(path, "TYPE '" + v + "' (expected F, I or U)");
        }
        types += v[0];
      }
    } else if (key == "WIDTH" || key == "HEIGHT" || key == "POINTS") {
      uint64_t& to = key == "WIDTH" ? width : key == "HEIGHT" ? height : points;
      if (values.size() != 1 || !parse_count(values[0], &to)) bad_pcd(path, key + " value");
    } else if (key == "DATA") {
      if (values.size() != 1 ||
          (values[0] != "ascii" && values[0] != "binary" && values[0] != "binary_compressed")) {
        bad_pcd(path, "DATA must be ascii, binary or binary_compressed");
      }
      data = values[0];
    }
  }
  // PCL goes on reading header lines after DATA until one is neither blank, a comment nor a
  // keyword (by prefix), and takes the last values: a second header inside the data would change
  // the layout after the buffer was sized for the first.
  for (size_t p = at; p < file.size();) {
    const size_t end = file.find('\n', p);
    const std::string l = file.substr(p, end == std::string::npos ? end : end - p);
    p = end == std::string::npos ? file.size() : end + 1;
    if (l.empty()) continue;
    const std::vector<std::string> words = pcl_words(l);
    if (words.empty()) break;
    const std::string& first = words.front();
    if (first[0] == '#') continue;
    for (const char* k : {"VERSION", "FIELDS", "COLUMNS", "SIZE", "TYPE", "COUNT", "WIDTH",
                          "HEIGHT", "VIEWPOINT", "POINTS", "DATA"}) {
      if (first.rfind(k, 0) == 0)
        bad_pcd(path, std::string("a header line (") + k + ") after DATA");
    }
    break;
  }
  if (fields.empty() || sizes.size() != fields.size() || types.size() != fields.size() ||
      counts.size() != fields.size()) {
    bad_pcd(path, "FIELDS, SIZE, TYPE and COUNT must name every field once");
  }
  uint64_t point_bytes = 0, values_per_point = 0;
  for (size_t i = 0; i < fields.size(); ++i) {
    const bool ok = types[i] == 'F' ? (sizes[i] == 4 || sizes[i] == 8)
                                    : (sizes[i] == 1 || sizes[i] == 2 || sizes[i] == 4);
    if (!ok) bad_pcd(path, "field '" + fields[i] + "' has a size its TYPE cannot have");
    point_bytes += sizes[i] * counts[i];
    values_per_point += counts[i];
  }
  constexpr uint64_t kMax32 = std::numeric_limits<uint32_t>::max();
  if (width == 0 || height == 0 || width > kMax32 || height > kMax32 || points != width * height) {
    bad_pcd(path, "POINTS must be WIDTH x HEIGHT, both above 0");
  }
  const uint64_t rest = file.size() - at;
  if (data == "ascii") {
    // A point per line: a character and a blank or line end per value at least.
    if (points > rest / (2 * values_per_point) + 1) bad_pcd(path, "fewer lines than POINTS");
  } else if (data == "binary") {
    if (points > rest / point_bytes) bad_pcd(path, "fewer data bytes than POINTS need");
  } else {
    if (rest < 8) bad_pcd(path, "no compressed block sizes");
    uint32_t sz[2];
    file.copy(reinterpret_cast<char*>(sz), 8, at);  // little-endian, as PCL writes them
    if (sz[0] > rest - 8 || sz[0] == 0) bad_pcd(path, "a compressed block longer than the file");
    if (points > kMax32 / point_bytes || sz[1] != points * point_bytes) {
      bad_pcd(path, "an uncompressed size other than POINTS need");
    }
  }
}

bool has_field(const pcl::PCLPointCloud2& c, const std::string& name) {
  for (const auto& f : c.fields) {
    if (f.name == name) return true;
  }
  return false;
}

pcl::PCLPointCloud2 read(const std::string& path) {
  check_pcd(path);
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
