// Reads a runtime log.csv for the estimator tests: the header's columns by name, the rows as
// strings (split at commas; the event column is last and holds no commas the tests rely on).
#pragma once

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace vcm::testing {

struct LogCsv {
  std::vector<std::string> head;
  std::vector<std::vector<std::string>> rows;

  explicit LogCsv(const std::string& path) {
    std::ifstream f(path);
    std::string line;
    if (!std::getline(f, line)) ADD_FAILURE() << path << ": empty or missing";
    head = split(line);
    while (std::getline(f, line)) rows.push_back(split(line));
  }
  /// Index of column `name` (a test failure if it is missing).
  size_t col(const std::string& name) const {
    for (size_t i = 0; i < head.size(); ++i) {
      if (head[i] == name) return i;
    }
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
  static std::vector<std::string> split(const std::string& line) {
    std::vector<std::string> v;
    std::stringstream ss(line);
    std::string c;
    while (std::getline(ss, c, ',')) v.push_back(c);
    return v;
  }
};

}  // namespace vcm::testing
