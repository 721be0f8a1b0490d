// The stall keys of drive.json and of vcm vehicle's summary.json.
#pragma once

#include <nlohmann/json.hpp>

#include "vcm/app/stall_log.hpp"

namespace vcm::app {

inline void put_stalls(const StallLog& log, nlohmann::ordered_json* j) {
  (*j)["long_gap_threshold_ms"] = log.threshold_ms();
  (*j)["long_gaps_total"] = log.total();
  nlohmann::ordered_json a = nlohmann::ordered_json::array();
  for (const Stall& s : log.kept()) a.push_back({{"t_s", s.t_s}, {"ms", s.ms}});
  (*j)["long_gaps"] = std::move(a);
}

}  // namespace vcm::app
