// Exceptions thrown on misuse and bad configuration. Expected outcomes use statuses instead.
#pragma once

#include <stdexcept>
#include <string>

namespace vcm {

/// Bad configuration or input file. what() names the file, line, key and what would be valid.
class ConfigError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// A feature that exists in the interface but is not built (yet) in this binary.
class NotBuiltError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace vcm
