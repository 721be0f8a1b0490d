#include "vcm/app/metrics.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <sstream>

#include <nlohmann/json.hpp>

namespace vcm::app {

std::optional<double> Rms::value() const {
  if (n_ == 0) return std::nullopt;
  return std::sqrt(sum2_ / static_cast<double>(n_));
}

void SpeedTracking::add(double setpoint_mps, double v_mps) {
  if (!std::isfinite(setpoint_mps) || !std::isfinite(v_mps)) return;
  if (std::abs(setpoint_mps) < kMinSetpointMps) return;
  const double r = v_mps / setpoint_mps;
  ratio_sum_ += r;
  if (r > 1.0 + kOverFraction) ++over_;
  ++n_;
}

std::optional<double> SpeedTracking::ratio_mean() const {
  if (n_ == 0) return std::nullopt;
  return ratio_sum_ / static_cast<double>(n_);
}

std::optional<double> SpeedTracking::overspeed_share() const {
  if (n_ == 0) return std::nullopt;
  return static_cast<double>(over_) / static_cast<double>(n_);
}

std::optional<double> percentile(std::vector<double> v, double p) {
  if (v.empty()) return std::nullopt;
  std::sort(v.begin(), v.end());
  const double pos = std::clamp(p, 0.0, 100.0) / 100.0 * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(std::floor(pos));
  const size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
}

const std::vector<std::string>& summary_timing_keys() {
  static const std::vector<std::string> keys = {"ctrl_ms_p50",       "ctrl_ms_p99",
                                                "ctrl_ms_max",       "wall_time_s",
                                                "perception_ms_p50", "perception_ms_p99"};
  return keys;
}

namespace {

nlohmann::ordered_json opt(const std::optional<double>& v) {
  if (!v || !std::isfinite(*v)) return nullptr;
  return *v;
}

}  // namespace

std::string summary_to_json(const Summary& s) {
  nlohmann::ordered_json j;
  j["scenario"] = s.scenario;
  j["controller"] = s.controller;
  j["solver"] = s.solver ? nlohmann::ordered_json(*s.solver) : nlohmann::ordered_json(nullptr);
  j["estimator"] = s.estimator;
  j["seed"] = s.seed;
  j["completed"] = s.completed;
  j["reason"] = s.reason;
  j["sim_time_s"] = s.sim_time_s;
  j["distance_m"] = s.distance_m;
  j["waypoints_reached"] = s.waypoints_reached;
  j["waypoints_total"] = s.waypoints_total;
  j["cross_track_rms_m"] = opt(s.cross_track_rms_m);
  j["cross_track_max_m"] = opt(s.cross_track_max_m);
  j["heading_rms_deg"] = opt(s.heading_rms_deg);
  j["speed_rms_mps"] = opt(s.speed_rms_mps);
  j["collisions"] = s.collisions;
  j["min_clearance_m"] = opt(s.min_clearance_m);
  j["est_position_rms_m"] = opt(s.est_position_rms_m);
  j["est_heading_rms_deg"] = opt(s.est_heading_rms_deg);
  j["est_slip_rms"] = opt(s.est_slip_rms);
  j["ctrl_ms_p50"] = opt(s.ctrl_ms_p50);
  j["ctrl_ms_p99"] = opt(s.ctrl_ms_p99);
  j["ctrl_ms_max"] = opt(s.ctrl_ms_max);
  j["fallbacks"] = s.fallbacks;
  j["exceptions"] = s.exceptions;
  j["wall_time_s"] = s.wall_time_s;
  j["perception_precision"] = opt(s.perception_precision);
  j["perception_recall"] = opt(s.perception_recall);
  j["perception_ms_p50"] = opt(s.perception_ms_p50);
  j["perception_ms_p99"] = opt(s.perception_ms_p99);
  j["holds"] = s.holds;
  auto opt_long = [](const std::optional<long>& v) {
    return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
  };
  j["laser_odometry_ok"] = opt_long(s.laser_odometry_ok);
  j["laser_odometry_degenerate"] = opt_long(s.laser_odometry_degenerate);
  j["laser_odometry_failed"] = opt_long(s.laser_odometry_failed);
  j["switches"] =
      s.switches ? nlohmann::ordered_json(*s.switches) : nlohmann::ordered_json(nullptr);
  j["auto_mpc_share"] = opt(s.auto_mpc_share);
  j["derating_s"] = opt(s.derating_s);
  j["health_stops"] =
      s.health_stops ? nlohmann::ordered_json(*s.health_stops) : nlohmann::ordered_json(nullptr);
  j["speed_ratio_mean"] = opt(s.speed_ratio_mean);
  j["overspeed_share"] = opt(s.overspeed_share);
  return j.dump(2) + "\n";
}

std::string summary_table(const Summary& s) {
  std::ostringstream os;
  auto num = [](const std::optional<double>& v, const char* fmt) {
    if (!v || !std::isfinite(*v)) return std::string("n/a");
    char buf[64];
    std::snprintf(buf, sizeof buf, fmt, *v);
    return std::string(buf);
  };
  auto row = [&](const char* k, const std::string& v) {
    char buf[160];
    std::snprintf(buf, sizeof buf, "  %-22s %s\n", k, v.c_str());
    os << buf;
  };
  os << "vcm sim: " << s.scenario << " | controller " << s.controller
     << (s.solver ? " (" + *s.solver + ")" : std::string()) << " | estimator " << s.estimator
     << " | seed " << s.seed << "\n";
  row("completed", std::string(s.completed ? "yes" : "no") + " (" + s.reason + ")");
  row("sim time", num(s.sim_time_s, "%.1f s"));
  row("distance", num(s.distance_m, "%.1f m"));
  row("waypoints", std::to_string(s.waypoints_reached) + " / " + std::to_string(s.waypoints_total));
  row("cross-track rms / max",
      num(s.cross_track_rms_m, "%.2f m") + " / " + num(s.cross_track_max_m, "%.2f m"));
  row("heading rms", num(s.heading_rms_deg, "%.2f deg"));
  row("speed rms", num(s.speed_rms_mps, "%.2f m/s"));
  row("speed / setpoint",
      num(s.speed_ratio_mean, "%.3f") + " (" +
          num(s.overspeed_share ? std::optional<double>(100.0 * *s.overspeed_share) : std::nullopt,
              "%.1f %%") +
          " of the steps 10 % above)");
  row("collisions", std::to_string(s.collisions));
  row("min clearance", num(s.min_clearance_m, "%.2f m"));
  row("est. position rms", num(s.est_position_rms_m, "%.3f m"));
  row("est. heading rms", num(s.est_heading_rms_deg, "%.3f deg"));
  row("est. slip rms", num(s.est_slip_rms, "%.4f"));
  row("control p50 / p99", num(s.ctrl_ms_p50, "%.4f ms") + " / " + num(s.ctrl_ms_p99, "%.4f ms"));
  row("fallbacks / exceptions", std::to_string(s.fallbacks) + " / " + std::to_string(s.exceptions));
  if (s.switches) {
    row("auto: switches / mpc",
        std::to_string(*s.switches) + " / " +
            num(s.auto_mpc_share ? std::optional<double>(100.0 * *s.auto_mpc_share) : std::nullopt,
                "%.0f %% of the time"));
  }
  row("wall time", num(s.wall_time_s, "%.2f s"));
  if (s.perception_precision || s.perception_recall || s.perception_ms_p50) {
    row("perception prec / rec",
        num(s.perception_precision, "%.3f") + " / " + num(s.perception_recall, "%.3f"));
    row("perception p50 / p99",
        num(s.perception_ms_p50, "%.1f ms") + " / " + num(s.perception_ms_p99, "%.1f ms"));
  }
  return os.str();
}

}  // namespace vcm::app
