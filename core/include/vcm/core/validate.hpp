// The one set of helpers behind every options struct's validate(): each check names the struct
// and the field, and says what would be valid.
//
//   void FooOptions::validate() const {
//     const check::Fields f("FooOptions");
//     f.require(check::positive(rate_hz), "rate_hz", "must be > 0");
//   }
//
// Throws std::invalid_argument("FooOptions.rate_hz: must be > 0"); validate_from_yaml()
// (yaml_config.hpp) turns that into a ConfigError pointing at the key's line.
#pragma once

#include <cmath>
#include <stdexcept>
#include <string>
#include <utility>

namespace vcm::check {

/// Finite.
inline bool finite(double v) {
  return std::isfinite(v);
}
/// Finite and > 0.
inline bool positive(double v) {
  return std::isfinite(v) && v > 0.0;
}
/// Finite and >= 0.
inline bool nonnegative(double v) {
  return std::isfinite(v) && v >= 0.0;
}
/// Finite and in [lo, hi].
inline bool in_range(double v, double lo, double hi) {
  return std::isfinite(v) && v >= lo && v <= hi;
}
/// Finite and in [0, 1].
inline bool fraction(double v) {
  return in_range(v, 0.0, 1.0);
}

/// Throws std::invalid_argument(message) unless ok, for messages that name the field themselves
/// ("LaserOptions.beams must be >= 1").
inline void require(bool ok, const std::string& message) {
  if (!ok) throw std::invalid_argument(message);
}

/// The field checks of one options struct.
class Fields {
 public:
  explicit Fields(std::string owner) : owner_(std::move(owner)) {}
  /// Throws std::invalid_argument("<owner>.<field>: <what>") unless ok.
  void require(bool ok, const std::string& field, const std::string& what) const {
    if (!ok) fail(field, what);
  }
  /// Throws std::invalid_argument("<owner>.<field>: <what>").
  [[noreturn]] void fail(const std::string& field, const std::string& what) const {
    throw std::invalid_argument(owner_ + "." + field + ": " + what);
  }

 private:
  std::string owner_;
};

}  // namespace vcm::check
