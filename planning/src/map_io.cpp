#include "vcm/planning/map_io.hpp"

#include <cctype>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "vcm/core/error.hpp"
#include "vcm/core/yaml_config.hpp"

namespace vcm::planning {
namespace {

namespace fs = std::filesystem;

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ConfigError(path + ": cannot open file for reading");
  std::ostringstream ss;
  ss << in.rdbuf();
  return ss.str();
}

[[noreturn]] void fail_at(const std::string& file, int line, const std::string& what) {
  throw ConfigError(file + ":" + std::to_string(line) + ": " + what);
}

// Splits text into lines, dropping a trailing '\r' on each (CRLF) and accepting a missing final
// newline.
std::vector<std::string> split_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::string cur;
  for (char ch : text) {
    if (ch == '\n') {
      if (!cur.empty() && cur.back() == '\r') cur.pop_back();
      lines.push_back(cur);
      cur.clear();
    } else {
      cur.push_back(ch);
    }
  }
  if (!cur.empty()) {
    if (cur.back() == '\r') cur.pop_back();
    lines.push_back(cur);
  }
  return lines;
}

std::string trim(const std::string& s) {
  size_t a = 0, b = s.size();
  while (a < b && std::isspace(static_cast<unsigned char>(s[a]))) ++a;
  while (b > a && std::isspace(static_cast<unsigned char>(s[b - 1]))) --b;
  return s.substr(a, b - a);
}

bool parse_int(const std::string& s, int* out) {
  if (s.empty()) return false;
  size_t pos = 0;
  try {
    const long v = std::stol(s, &pos);
    if (pos != s.size() || v < -2147483647L || v > 2147483647L) return false;
    *out = static_cast<int>(v);
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

bool parse_double(const std::string& s, double* out) {
  if (s.empty()) return false;
  size_t pos = 0;
  try {
    const double v = std::stod(s, &pos);
    if (pos != s.size() || !std::isfinite(v)) return false;
    *out = v;
    return true;
  } catch (const std::exception&) {
    return false;
  }
}

// ---------------------------------------------------------------- PGM

struct PgmImage {
  int width = 0;
  int height = 0;
  int maxval = 0;
  std::vector<int> pixels;  // row-major, row 0 = top
};

// Tokenizer over a PGM header / ASCII body that tracks line numbers and skips # comments.
class PgmTokens {
 public:
  PgmTokens(const std::string& data, std::string file) : d_(data), file_(std::move(file)) {}
  std::string next(const char* expected) {
    skip_space_and_comments();
    if (pos_ >= d_.size())
      fail_at(file_, line_, std::string("unexpected end of file; expected ") + expected);
    const size_t a = pos_;
    while (pos_ < d_.size() && !std::isspace(static_cast<unsigned char>(d_[pos_])) &&
           d_[pos_] != '#') {
      ++pos_;
    }
    return d_.substr(a, pos_ - a);
  }
  int next_int(const char* expected, int lo, int hi) {
    const int l = (skip_space_and_comments(), line_);
    const std::string t = next(expected);
    int v = 0;
    if (!parse_int(t, &v) || v < lo || v > hi) {
      fail_at(file_, l,
              "'" + t + "': expected " + expected + " (an integer in [" + std::to_string(lo) +
                  ", " + std::to_string(hi) + "])");
    }
    return v;
  }
  // After maxval exactly one whitespace byte precedes binary data.
  size_t binary_start() {
    if (pos_ < d_.size()) ++pos_;
    return pos_;
  }
  int line() const { return line_; }

 private:
  void skip_space_and_comments() {
    while (pos_ < d_.size()) {
      const char c = d_[pos_];
      if (c == '#') {
        while (pos_ < d_.size() && d_[pos_] != '\n') ++pos_;
      } else if (std::isspace(static_cast<unsigned char>(c))) {
        if (c == '\n') ++line_;
        ++pos_;
      } else {
        break;
      }
    }
  }
  const std::string& d_;
  std::string file_;
  size_t pos_ = 0;
  int line_ = 1;
};

PgmImage read_pgm(const std::string& path) {
  const std::string data = read_file(path);
  PgmTokens tok(data, path);
  const std::string magic = tok.next("the magic number P5 or P2");
  if (magic != "P5" && magic != "P2") {
    fail_at(path, 1, "'" + magic + "': expected a PGM image (magic number P5 or P2)");
  }
  PgmImage img;
  img.width = tok.next_int("the image width", 1, 1 << 16);
  img.height = tok.next_int("the image height", 1, 1 << 16);
  img.maxval = tok.next_int("the maximum grey value", 1, 255);
  const size_t n = static_cast<size_t>(img.width) * img.height;
  if (magic == "P5") {
    const int header_line = tok.line();
    const size_t start = tok.binary_start();
    if (data.size() - std::min(start, data.size()) < n) {
      fail_at(path, header_line,
              "binary data holds " + std::to_string(data.size() - std::min(start, data.size())) +
                  " bytes; expected " + std::to_string(n) + " (width x height)");
    }
    img.pixels.resize(n);
    for (size_t i = 0; i < n; ++i) img.pixels[i] = static_cast<unsigned char>(data[start + i]);
  } else {
    // A value takes a digit and a separator at least: the pixels are not allocated before the
    // file could hold them.
    if (data.size() / 2 + 1 < n) {
      fail_at(path, tok.line(),
              "ASCII data of " + std::to_string(data.size()) + " bytes cannot hold " +
                  std::to_string(n) + " grey values (width x height)");
    }
    img.pixels.resize(n);
    for (size_t i = 0; i < n; ++i) img.pixels[i] = tok.next_int("a grey value", 0, img.maxval);
  }
  return img;
}

std::string mode_name(MapServerMode m) {
  switch (m) {
    case MapServerMode::kScale:
      return "scale";
    case MapServerMode::kRaw:
      return "raw";
    default:
      return "trinary";
  }
}

}  // namespace

// ---------------------------------------------------------------- map_server

GridMap load_map_server(const std::string& yaml_path, MapServerInfo* info_out) {
  const YAML::Node root = load_yaml_file(yaml_path);
  YamlMap m(root, yaml_path, "");
  MapServerInfo info;
  info.image = yaml_string(m.take_required("image"), yaml_path, "image");
  info.resolution = yaml_double(m.take_required("resolution"), yaml_path, "resolution");
  if (!(info.resolution > 0.0)) {
    throw ConfigError(yaml_where(root["resolution"], yaml_path, "resolution") +
                      ": expected a resolution > 0 m/cell");
  }
  const YAML::Node on = m.take_required("origin");
  const std::vector<double> o = yaml_doubles(on, yaml_path, "origin", 3);
  info.origin = {o[0], o[1], o[2]};
  if (std::abs(o[2]) > 1e-12) {
    throw ConfigError(yaml_where(on, yaml_path, "origin") +
                      ": origin yaw must be 0 (rotated maps are not supported); got " +
                      std::to_string(o[2]));
  }
  if (m.has("negate")) {
    const YAML::Node n = m.take("negate");
    const std::string s = n.IsScalar() ? n.Scalar() : "";
    if (s == "0" || s == "false") {
      info.negate = false;
    } else if (s == "1" || s == "true") {
      info.negate = true;
    } else {
      throw ConfigError(yaml_where(n, yaml_path, "negate") + ": expected 0 or 1, got '" + s + "'");
    }
  }
  m.get("occupied_thresh", &info.occupied_thresh);
  m.get("free_thresh", &info.free_thresh);
  if (!(info.free_thresh >= 0.0 && info.free_thresh < info.occupied_thresh &&
        info.occupied_thresh <= 1.0)) {
    throw ConfigError(yaml_where(root["free_thresh"].IsDefined() ? root["free_thresh"] : root,
                                 yaml_path, "free_thresh") +
                      ": expected 0 <= free_thresh < occupied_thresh <= 1, got free_thresh " +
                      std::to_string(info.free_thresh) + ", occupied_thresh " +
                      std::to_string(info.occupied_thresh));
  }
  if (m.has("mode")) {
    const YAML::Node n = m.take("mode");
    const std::string s = yaml_string(n, yaml_path, "mode");
    if (s == "trinary") {
      info.mode = MapServerMode::kTrinary;
    } else if (s == "scale") {
      info.mode = MapServerMode::kScale;
    } else if (s == "raw") {
      info.mode = MapServerMode::kRaw;
    } else {
      throw ConfigError(yaml_where(n, yaml_path, "mode") + ": '" + s +
                        "'; expected trinary, scale or raw");
    }
  }
  m.finish();

  fs::path img_path(info.image);
  if (img_path.is_relative()) img_path = fs::path(yaml_path).parent_path() / img_path;
  const PgmImage img = read_pgm(img_path.string());
  GridMap map(img.width, img.height, info.resolution, Vec2(info.origin.x, info.origin.y));
  for (int ir = 0; ir < img.height; ++ir) {
    const int row = img.height - 1 - ir;  // image row 0 is the top
    for (int c = 0; c < img.width; ++c) {
      const int v = img.pixels[static_cast<size_t>(ir) * img.width + c];
      int8_t cell = GridMap::kUnknown;
      if (info.mode == MapServerMode::kRaw) {
        cell = v <= 100 ? static_cast<int8_t>(v) : GridMap::kUnknown;
      } else {
        const double p = info.negate ? static_cast<double>(v) / img.maxval
                                     : static_cast<double>(img.maxval - v) / img.maxval;
        if (p > info.occupied_thresh) {
          cell = GridMap::kOccupied;
        } else if (p < info.free_thresh) {
          cell = GridMap::kFree;
        } else if (info.mode == MapServerMode::kScale) {
          const double f = (p - info.free_thresh) / (info.occupied_thresh - info.free_thresh);
          cell = static_cast<int8_t>(std::clamp(std::lround(1 + 98 * f), 1L, 99L));
        }
      }
      map.set(c, row, cell);
    }
  }
  if (info_out) *info_out = info;
  return map;
}

void save_map_server(const GridMap& map, const std::string& yaml_path) {
  if (map.empty()) throw std::invalid_argument("save_map_server: empty map");
  const fs::path yp(yaml_path);
  fs::path pgm = yp;
  pgm.replace_extension(".pgm");
  {
    std::ofstream f(pgm, std::ios::binary);
    f << "P5\n# vcm save_map_server\n" << map.width() << " " << map.height() << "\n255\n";
    std::string row(static_cast<size_t>(map.width()), '\0');
    for (int ir = 0; ir < map.height(); ++ir) {
      const int r = map.height() - 1 - ir;
      for (int c = 0; c < map.width(); ++c) {
        const int8_t v = map.at(c, r);
        const unsigned char px = v < 0 ? 205 : (v >= 50 ? 0 : 254);
        row[static_cast<size_t>(c)] = static_cast<char>(px);
      }
      f.write(row.data(), static_cast<std::streamsize>(row.size()));
    }
    if (!f) throw std::runtime_error(pgm.string() + ": cannot write");
  }
  std::ofstream y(yaml_path, std::ios::binary);
  y.precision(17);
  y << "image: " << pgm.filename().string() << "\n"
    << "mode: " << mode_name(MapServerMode::kTrinary) << "\n"
    << "resolution: " << map.resolution() << "\n"
    << "origin: [" << map.origin().x() << ", " << map.origin().y() << ", 0.0]\n"
    << "negate: 0\n"
    << "occupied_thresh: 0.65\n"
    << "free_thresh: 0.196\n";
  if (!y) throw std::runtime_error(yaml_path + ": cannot write");
}

// ---------------------------------------------------------------- MovingAI

GridMap load_movingai_map(const std::string& path) {
  const std::vector<std::string> lines = split_lines(read_file(path));
  auto header = [&](size_t i, const std::string& key) -> std::string {
    if (i >= lines.size()) {
      fail_at(path, static_cast<int>(i + 1), "unexpected end of file; expected '" + key + "'");
    }
    const std::string l = trim(lines[i]);
    const size_t sp = l.find_first_of(" \t");
    const std::string k = l.substr(0, sp);
    if (k != key) {
      fail_at(path, static_cast<int>(i + 1),
              "'" + l + "'; expected '" + key + (key == "map" ? "'" : " ...'"));
    }
    return sp == std::string::npos ? "" : trim(l.substr(sp));
  };
  const std::string type = header(0, "type");
  if (type != "octile") fail_at(path, 1, "type '" + type + "'; expected 'type octile'");
  int height = 0, width = 0;
  const std::string hs = header(1, "height");
  if (!parse_int(hs, &height) || height <= 0) {
    fail_at(path, 2, "height '" + hs + "'; expected a positive integer");
  }
  const std::string ws = header(2, "width");
  if (!parse_int(ws, &width) || width <= 0) {
    fail_at(path, 3, "width '" + ws + "'; expected a positive integer");
  }
  if (!header(3, "map").empty()) fail_at(path, 4, "'" + lines[3] + "'; expected 'map'");
  // Every row is there and as wide as said before the cells are allocated.
  for (int r = 0; r < height; ++r) {
    const size_t li = 4 + static_cast<size_t>(r);
    const int ln = static_cast<int>(li + 1);
    if (li >= lines.size()) {
      fail_at(path, ln,
              "unexpected end of file after " + std::to_string(r) + " map rows; expected " +
                  std::to_string(height) + " rows (height)");
    }
    if (lines[li].size() != static_cast<size_t>(width)) {
      fail_at(path, ln,
              "map row " + std::to_string(r) + " has " + std::to_string(lines[li].size()) +
                  " characters; expected " + std::to_string(width) + " (width)");
    }
  }
  GridMap map(width, height, 1.0, Vec2::Zero());
  for (int r = 0; r < height; ++r) {
    const size_t li = 4 + static_cast<size_t>(r);
    const int ln = static_cast<int>(li + 1);
    const std::string& l = lines[li];
    for (int c = 0; c < width; ++c) {
      const char ch = l[static_cast<size_t>(c)];
      int8_t v = 0;
      switch (ch) {
        case '.':
        case 'G':
        case 'S':
          v = GridMap::kFree;
          break;
        case '@':
        case 'O':
        case 'T':
        case 'W':
          v = GridMap::kOccupied;
          break;
        default:
          fail_at(path, ln,
                  "column " + std::to_string(c + 1) + ": character '" + std::string(1, ch) +
                      "'; expected one of . G S (free) @ O T W (blocked)");
      }
      map.set(c, r, v);
    }
  }
  for (size_t li = 4 + static_cast<size_t>(height); li < lines.size(); ++li) {
    if (!trim(lines[li]).empty()) {
      fail_at(path, static_cast<int>(li + 1),
              "text after the last of " + std::to_string(height) + " map rows; expected nothing");
    }
  }
  return map;
}

std::vector<ScenProblem> load_movingai_scen(const std::string& path) {
  const std::vector<std::string> lines = split_lines(read_file(path));
  if (lines.empty()) fail_at(path, 1, "empty file; expected 'version 1'");
  {
    const std::string v = trim(lines[0]);
    if (v != "version 1" && v != "version 1.0") {
      fail_at(path, 1, "'" + v + "'; expected 'version 1'");
    }
  }
  std::vector<ScenProblem> out;
  for (size_t li = 1; li < lines.size(); ++li) {
    const int ln = static_cast<int>(li + 1);
    const std::string l = trim(lines[li]);
    if (l.empty()) continue;
    std::vector<std::string> f;
    std::istringstream ss(l);
    std::string tok;
    while (ss >> tok) f.push_back(tok);
    if (f.size() != 9) {
      fail_at(path, ln,
              std::to_string(f.size()) +
                  " fields; expected 9: bucket map map_width map_height start_x start_y goal_x "
                  "goal_y optimal_length");
    }
    ScenProblem p;
    p.line = ln;
    p.map = f[1];
    static const char* kNames[] = {"bucket",  "map",    "map_width", "map_height",    "start_x",
                                   "start_y", "goal_x", "goal_y",    "optimal_length"};
    int* ints[] = {&p.bucket,  nullptr,    &p.map_width, &p.map_height,
                   &p.start_x, &p.start_y, &p.goal_x,    &p.goal_y};
    for (int i = 0; i < 8; ++i) {
      if (i == 1) continue;
      if (!parse_int(f[static_cast<size_t>(i)], ints[i]) || *ints[i] < 0) {
        fail_at(path, ln,
                std::string(kNames[i]) + " '" + f[static_cast<size_t>(i)] +
                    "'; expected a non-negative integer");
      }
    }
    if (!parse_double(f[8], &p.optimal_length) || p.optimal_length < 0.0) {
      fail_at(path, ln, "optimal_length '" + f[8] + "'; expected a non-negative number");
    }
    if (p.start_x >= p.map_width || p.goal_x >= p.map_width || p.start_y >= p.map_height ||
        p.goal_y >= p.map_height) {
      fail_at(path, ln, "start or goal outside the map_width x map_height given on the line");
    }
    out.push_back(p);
  }
  return out;
}

GridMap load_map(const std::string& path) {
  const std::string ext = fs::path(path).extension().string();
  if (ext == ".yaml" || ext == ".yml") return load_map_server(path);
  if (ext == ".map") return load_movingai_map(path);
  throw ConfigError(path + ": unknown map file extension '" + ext +
                    "'; expected .yaml or .yml (ROS map_server) or .map (MovingAI)");
}

}  // namespace vcm::planning
