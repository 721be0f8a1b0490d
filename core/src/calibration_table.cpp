#include "vcm/core/calibration_table.hpp"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

#include "vcm/core/yaml_config.hpp"

namespace vcm {
namespace {

// Linear interpolation in a table whose abscissa `xs` is strictly increasing.
double interp(const std::vector<double>& xs, const std::vector<double>& ys, double x) {
  if (x <= xs.front()) return ys.front();
  if (x >= xs.back()) return ys.back();
  const size_t i = static_cast<size_t>(std::upper_bound(xs.begin(), xs.end(), x) - xs.begin());
  const double t = (x - xs[i - 1]) / (xs[i] - xs[i - 1]);
  return ys[i - 1] + t * (ys[i] - ys[i - 1]);
}

}  // namespace

CalibrationTable::CalibrationTable() : x_{0.0, 1.0}, y_{0.0, 1.0} {}

CalibrationTable::CalibrationTable(std::vector<double> x, std::vector<double> y)
    : x_(std::move(x)), y_(std::move(y)) {
  if (x_.size() != y_.size()) {
    throw std::invalid_argument("CalibrationTable: x has " + std::to_string(x_.size()) +
                                " values but y has " + std::to_string(y_.size()));
  }
  if (x_.size() < 2) {
    throw std::invalid_argument("CalibrationTable: needs at least 2 points, got " +
                                std::to_string(x_.size()));
  }
  for (size_t i = 0; i < x_.size(); ++i) {
    if (!std::isfinite(x_[i]) || !std::isfinite(y_[i])) {
      throw std::invalid_argument("CalibrationTable: point " + std::to_string(i) +
                                  " is not finite");
    }
  }
  increasing_ = y_[1] > y_[0];
  for (size_t i = 1; i < x_.size(); ++i) {
    if (!(x_[i] > x_[i - 1])) {
      throw std::invalid_argument("CalibrationTable: x must be strictly increasing, but x[" +
                                  std::to_string(i) + "] = " + std::to_string(x_[i]) + " <= x[" +
                                  std::to_string(i - 1) + "]");
    }
    const bool up = y_[i] > y_[i - 1];
    const bool down = y_[i] < y_[i - 1];
    if (!(increasing_ ? up : down)) {
      throw std::invalid_argument(
          "CalibrationTable: y must be strictly monotone (so that the table is invertible), "
          "but it changes direction or is flat at index " +
          std::to_string(i));
    }
  }
}

double CalibrationTable::operator()(double x) const {
  return interp(x_, y_, x);
}

double CalibrationTable::inverse(double y) const {
  if (increasing_) return interp(y_, x_, y);
  // Decreasing: interpolate on the reversed table.
  std::vector<double> ry(y_.rbegin(), y_.rend()), rx(x_.rbegin(), x_.rend());
  return interp(ry, rx, y);
}

CalibrationTable CalibrationTable::from_yaml(const YAML::Node& node, const std::string& file,
                                             const std::string& path) {
  YamlMap m(node, file, path);
  YAML::Node xn = m.take_required("x");
  YAML::Node yn = m.take_required("y");
  YAML::Node desc = m.take("description");  // optional free text
  (void)desc;
  m.finish();
  std::vector<double> x = yaml_doubles(xn, file, m.child_path("x"));
  std::vector<double> y = yaml_doubles(yn, file, m.child_path("y"));
  try {
    return CalibrationTable(std::move(x), std::move(y));
  } catch (const std::invalid_argument& e) {
    throw ConfigError(yaml_where(node, file, path.empty() ? "(top level)" : path) + ": " +
                      e.what());
  }
}

CalibrationTable CalibrationTable::load(const std::string& path) {
  return from_yaml(load_yaml_file(path), path);
}

}  // namespace vcm
