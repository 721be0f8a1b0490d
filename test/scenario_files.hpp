// The scenario files shipped in config/scenarios/ (sorted), for tests that run the whole suite.
#pragma once

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

namespace vcm::testing {

inline std::vector<std::string> scenario_files() {
  std::vector<std::string> files;
  for (const auto& e :
       std::filesystem::directory_iterator(std::string(VCM_SOURCE_DIR) + "/config/scenarios")) {
    if (e.path().extension() == ".yaml") files.push_back(e.path().string());
  }
  std::sort(files.begin(), files.end());
  return files;
}

}  // namespace vcm::testing
