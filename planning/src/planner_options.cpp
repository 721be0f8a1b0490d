// The planner names, PlanStatus names and PlannerOptions::validate(): a leaf that the public
// entry (planner.cpp) and the backends both use.
#include <cmath>
#include <stdexcept>
#include <string>
#include <vector>

#include "backends.hpp"
#include "vcm/core/validate.hpp"
#include "vcm/planning/planner.hpp"

namespace vcm::planning {

const char* to_string(PlanStatus s) {
  switch (s) {
    case PlanStatus::kSolved:
      return "solved";
    case PlanStatus::kApproximate:
      return "approximate";
    case PlanStatus::kNoPath:
      return "no_path";
    case PlanStatus::kInvalidStart:
      return "invalid_start";
    case PlanStatus::kInvalidGoal:
      return "invalid_goal";
    case PlanStatus::kTimeout:
      return "timeout";
  }
  return "?";
}

const std::vector<std::string>& planner_names() {
  static const std::vector<std::string> kNames = {"rrtconnect", "rrtstar", "informedrrtstar",
                                                  "bitstar",    "prmstar", "astar"};
  return kNames;
}

namespace detail {

std::string planner_names_list() {
  std::string s;
  for (const std::string& n : planner_names()) s += (s.empty() ? "" : ", ") + n;
  return s;
}

}  // namespace detail

void PlannerOptions::validate() const {
  // The messages are "PlannerOptions.field must be ...", not check::Fields' "Type.field: ...".
  auto bad = [](const std::string& field, const std::string& what) {
    throw std::invalid_argument("PlannerOptions." + field + " " + what);
  };
  bool known = false;
  for (const std::string& n : planner_names()) known = known || n == planner;
  if (!known) {
    bad("planner", "'" + planner + "' is not a planner; valid: " + detail::planner_names_list());
  }
  if (!check::positive(time_limit_s)) {
    bad("time_limit_s", "must be finite and > 0 s, got " + std::to_string(time_limit_s));
  }
  if (!check::nonnegative(min_turning_radius_m)) {
    bad("min_turning_radius_m", "must be finite and >= 0 m (0 = turn on the spot), got " +
                                    std::to_string(min_turning_radius_m));
  }
  if (!check::fraction(guide_sample_fraction)) {
    bad("guide_sample_fraction", "must be in [0, 1], got " + std::to_string(guide_sample_fraction));
  }
  if (!check::nonnegative(guide_sigma_m)) {
    bad("guide_sigma_m",
        "must be finite and >= 0 m (0 = 2 cells), got " + std::to_string(guide_sigma_m));
  }
  if (!check::nonnegative(range_m)) {
    bad("range_m",
        "must be finite and >= 0 m (0 = planner default), got " + std::to_string(range_m));
  }
  if (!check::in_range(simplify_share, 0.0, 0.5)) {
    bad("simplify_share", "must be in [0, 0.5], got " + std::to_string(simplify_share));
  }
}

}  // namespace vcm::planning
