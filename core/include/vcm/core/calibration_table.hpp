// Piecewise-linear, strictly monotone, invertible calibration table y = f(x), for example
// "commanded throttle fraction -> actuator fraction that gives a linear response".
// Outside [x_front, x_back] the table clamps to the end values (no extrapolation).
#pragma once

#include <string>
#include <vector>

namespace YAML {
class Node;
}

namespace vcm {

class CalibrationTable {
 public:
  /// Identity on [0, 1].
  CalibrationTable();
  /// Throws std::invalid_argument unless x and y have the same size >= 2, are finite, x is
  /// strictly increasing and y strictly monotone (increasing or decreasing).
  CalibrationTable(std::vector<double> x, std::vector<double> y);

  /// f(x), clamped at the ends.
  double operator()(double x) const;
  /// f^-1(y), clamped at the ends.
  double inverse(double y) const;

  const std::vector<double>& x() const { return x_; }
  const std::vector<double>& y() const { return y_; }
  bool increasing() const { return increasing_; }

  /// Reads {x: [...], y: [...], description: "..."} from a YAML node; `file` and `path` (the
  /// key path, may be empty) name it in messages. Throws ConfigError with file, line and key on a
  /// missing key, an unknown key, a wrong type or a non-monotone table.
  static CalibrationTable from_yaml(const YAML::Node& node, const std::string& file,
                                    const std::string& path = "");
  /// Reads a file holding the map above at its top level.
  static CalibrationTable load(const std::string& path);

 private:
  std::vector<double> x_;
  std::vector<double> y_;
  bool increasing_ = true;
};

}  // namespace vcm
