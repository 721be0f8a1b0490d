#include "vcm/app/replay.hpp"

#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "vcm/app/autonomy.hpp"
#include "vcm/app/metrics.hpp"
#include "vcm/app/recording.hpp"
#include "vcm/core/error.hpp"
#include "vcm/core/units.hpp"
#include "vcm/drivers/replay.hpp"

namespace vcm::app {
namespace {

using nlohmann::json;

double num(const json& j, const char* key) {
  const auto it = j.find(key);
  if (it == j.end() || it->is_null()) return std::nan("");
  return it->get<double>();
}

json parse_meta(const std::string& file, const std::map<std::string, std::string>& md,
                const char* key) {
  const auto it = md.find(key);
  if (it == md.end()) throw ConfigError(file + ": metadata vcm.recording: no key " + key);
  json j = json::parse(it->second, nullptr, false);
  if (j.is_discarded()) throw ConfigError(file + ": metadata vcm.recording." + key + ": bad JSON");
  return j;
}

std::string meta(const std::map<std::string, std::string>& md, const char* key) {
  const auto it = md.find(key);
  return it == md.end() ? std::string() : it->second;
}

json opt_num(const std::optional<double>& v) {
  return v ? json(*v) : json(nullptr);
}

}  // namespace

void ReplayOptions::validate() const {
  if (file.empty()) throw ConfigError("vcm replay: FILE.mcap is required");
  if (estimator) require_name("--estimator", *estimator, {"slip", "noslip"}, {"slip", "noslip"});
  if (controller) {
    require_name("--controller", *controller, controller_names(), built_controller_names());
  }
  if (solver) require_name("--solver", *solver, {"ipopt", "nlopt"}, {"ipopt", "nlopt"});
  if (out_dir.empty()) throw ConfigError("--out: must name a folder");
}

std::string replay_summary_to_json(const ReplaySummary& s) {
  json j = {{"file", s.file},
            {"source", s.source},
            {"scenario", s.scenario},
            {"estimator", s.estimator},
            {"recorded_estimator", s.recorded_estimator},
            {"controller", s.controller},
            {"steps", s.steps},
            {"estimate_identical", s.estimate_mismatches == 0},
            {"estimate_mismatches", s.estimate_mismatches},
            {"first_mismatch_t", opt_num(s.first_mismatch_t)},
            {"truth", s.truth},
            {"est_position_rms_m", opt_num(s.est_position_rms_m)},
            {"est_heading_rms_deg", opt_num(s.est_heading_rms_deg)},
            {"est_slip_rms", opt_num(s.est_slip_rms)},
            {"recorded_est_position_rms_m", opt_num(s.recorded_est_position_rms_m)},
            {"recorded_est_heading_rms_deg", opt_num(s.recorded_est_heading_rms_deg)},
            {"recorded_est_slip_rms", opt_num(s.recorded_est_slip_rms)},
            {"throttle_diff_rms", opt_num(s.throttle_diff_rms)},
            {"brake_l_diff_rms", opt_num(s.brake_l_diff_rms)},
            {"brake_r_diff_rms", opt_num(s.brake_r_diff_rms)},
            {"gear_differs", s.gear_differs},
            {"sim_time_s", s.sim_time_s},
            {"wall_time_s", s.wall_time_s}};
  return j.dump(2) + "\n";
}

ReplaySummary run_replay(const ReplayOptions& opt) {
  opt.validate();
  const auto wall0 = std::chrono::steady_clock::now();
  drivers::ReplayDevices dev(opt.file);
  const auto& md = dev.metadata();
  const std::string& f = opt.file;

  ReplaySummary sum;
  sum.file = f;
  sum.source = meta(md, "source");
  sum.scenario = meta(md, "scenario");
  sum.recorded_estimator = meta(md, "estimator");
  AutonomyOptions ao;
  ao.estimator = opt.estimator.value_or(sum.recorded_estimator);
  if (!opt.estimator && sum.recorded_estimator == "truth") {
    throw ConfigError(f +
                      ": recorded with --estimator truth (the simulator's oracle): give "
                      "--estimator slip|noslip");
  }
  ao.controller = opt.controller.value_or(meta(md, "controller"));
  ao.solver = opt.solver.value_or(meta(md, "solver"));
  ao.estimator_config = opt.estimator_config.value_or(meta(md, "estimator_config"));
  ao.map = MapSource::kExternal;
  try {
    ao.control_rate_hz = std::stod(meta(md, "control_rate_hz"));
  } catch (const std::exception&) {
    throw ConfigError(f + ": metadata vcm.recording.control_rate_hz: not a number");
  }
  sum.estimator = ao.estimator;
  sum.controller = ao.controller;

  VehicleDescription vehicle;
  Mission mission;
  Pose2 start;
  try {
    const json v = parse_meta(f, md, "vehicle");
    vehicle.name = v.at("name").get<std::string>();
    vehicle.track_gauge_m = v.at("track_gauge_m").get<double>();
    vehicle.length_m = v.at("length_m").get<double>();
    vehicle.width_m = v.at("width_m").get<double>();
    vehicle.encoder_counts_per_rev = v.at("encoder_counts_per_rev").get<double>();
    vehicle.sprocket_radius_m = v.at("sprocket_radius_m").get<double>();
    // Recordings made before the estimator had GNSS bias states ran without them.
    vehicle.gnss_errors_correlated = v.value("gnss_errors_correlated", false);
    vehicle.validate();
    mission = mission_from_json(meta(md, "mission"));
    const json s = parse_meta(f, md, "start");
    start.x = s.at("x").get<double>();
    start.y = s.at("y").get<double>();
    start.yaw = s.at("yaw").get<double>();
  } catch (const json::exception& e) {
    throw ConfigError(f + ": metadata vcm.recording: " + e.what());
  } catch (const std::invalid_argument& e) {
    throw ConfigError(f + ": metadata vcm.recording: " + e.what());
  }

  Devices devices{&dev.dbw(), &dev.encoders(), &dev.gnss(),  &dev.imu(),
                  nullptr,    nullptr,         &dev.health()};
  std::unique_ptr<Autonomy> autonomy;
  try {
    autonomy = std::make_unique<Autonomy>(devices, vehicle, mission, start, ao);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(f + ": " + e.what());
  }

  std::error_code ec;
  std::filesystem::create_directories(opt.out_dir, ec);
  if (ec) throw std::runtime_error(opt.out_dir + ": cannot create folder: " + ec.message());
  const std::string log_path = opt.out_dir + "/log.csv";
  std::ofstream log(log_path, std::ios::binary);
  if (!log) throw std::runtime_error(log_path + ": cannot write");
  log << "t,est_x,est_y,est_yaw,est_vx,est_wz,est_slip_l,est_slip_r,est_sigma,est_valid,"
         "rec_est_x,rec_est_y,rec_est_yaw,rec_est_slip_l,rec_est_slip_r,x,y,yaw,slip_l,slip_r,"
         "throttle,brake_l,brake_r,gear,rec_throttle,rec_brake_l,rec_brake_r,rec_gear,"
         "controller_ran,mode\n";

  Rms pos, head, slip, rpos, rhead, rslip, dthr, dbl, dbr;
  char buf[1024];
  auto g = [](double v) { return exact(v); };
  while (dev.next_step()) {
    const drivers::ReplayStep& st = dev.step();
    const StepRecord& r = autonomy->step(st.t);
    ++sum.steps;
    sum.sim_time_s = st.t;
    const std::string& rec_text = st.messages.at(drivers::kTopicEstimate);
    if (estimate_json(r) != rec_text) {
      ++sum.estimate_mismatches;
      if (!sum.first_mismatch_t) sum.first_mismatch_t = st.t;
    }
    const json re = json::parse(rec_text);
    const VehicleState& e = r.estimate;
    const bool rec_valid = re.value("valid", false);
    // The truth, when the recording came from the simulator.
    double tx = NAN, ty = NAN, tyaw = NAN, tsl = NAN, tsr = NAN, tvx = NAN;
    const auto ti = st.messages.find("/vcm/truth");
    if (ti != st.messages.end()) {
      sum.truth = true;
      const json tr = json::parse(ti->second);
      tx = num(tr, "x");
      ty = num(tr, "y");
      tyaw = num(tr, "yaw");
      tsl = num(tr, "slip_l");
      tsr = num(tr, "slip_r");
      tvx = num(tr, "vx");
      if (tr.value("scored", false)) {
        if (e.valid) {
          pos.add(std::hypot(e.pose.x - tx, e.pose.y - ty));
          head.add(rad_to_deg(wrap_angle(e.pose.yaw - tyaw)));
          if (std::abs(tvx) > 1.0) {
            slip.add(e.slip_l - tsl);
            slip.add(e.slip_r - tsr);
          }
        }
        if (rec_valid) {
          rpos.add(std::hypot(num(re, "x") - tx, num(re, "y") - ty));
          rhead.add(rad_to_deg(wrap_angle(num(re, "yaw") - tyaw)));
          if (std::abs(tvx) > 1.0) {
            rslip.add(num(re, "slip_l") - tsl);
            rslip.add(num(re, "slip_r") - tsr);
          }
        }
      }
    }
    // The recorded command against the one the replayed runtime sent.
    double rthr = NAN, rbl = NAN, rbr = NAN;
    int rgear = 0;
    const auto ci = st.messages.find("/vcm/dbw/command");
    if (ci != st.messages.end()) {
      const json c = json::parse(ci->second);
      rthr = num(c, "throttle");
      rbl = num(c, "brake_l");
      rbr = num(c, "brake_r");
      rgear = c.value("gear", 0);
      const auto si = st.messages.find("/vcm/state");
      const bool rec_ran =
          si != st.messages.end() && json::parse(si->second).value("controller_ran", false);
      if (r.controller_ran && rec_ran) {
        dthr.add(r.command.throttle - rthr);
        dbl.add(r.command.brake_l - rbl);
        dbr.add(r.command.brake_r - rbr);
        if (static_cast<int>(r.command.gear) != rgear) ++sum.gear_differs;
      }
    }
    std::snprintf(
        buf, sizeof buf,
        "%s,%s,%s,%s,%s,%s,%s,%s,%s,%d,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%s,%d,%s,%s,%s,"
        "%d,%d,%s\n",
        g(st.t).c_str(), g(e.pose.x).c_str(), g(e.pose.y).c_str(), g(e.pose.yaw).c_str(),
        g(e.vx).c_str(), g(e.wz).c_str(), g(e.slip_l).c_str(), g(e.slip_r).c_str(),
        g(e.position_sigma_m).c_str(), e.valid ? 1 : 0, g(num(re, "x")).c_str(),
        g(num(re, "y")).c_str(), g(num(re, "yaw")).c_str(), g(num(re, "slip_l")).c_str(),
        g(num(re, "slip_r")).c_str(), g(tx).c_str(), g(ty).c_str(), g(tyaw).c_str(), g(tsl).c_str(),
        g(tsr).c_str(), g(r.command.throttle).c_str(), g(r.command.brake_l).c_str(),
        g(r.command.brake_r).c_str(), static_cast<int>(r.command.gear), g(rthr).c_str(),
        g(rbl).c_str(), g(rbr).c_str(), rgear, r.controller_ran ? 1 : 0,
        to_string(r.decision.mode));
    log << buf;
  }
  log.close();
  if (!log) throw std::runtime_error(log_path + ": write error");
  if (sum.truth) {
    sum.est_position_rms_m = pos.value();
    sum.est_heading_rms_deg = head.value();
    sum.est_slip_rms = slip.value();
    sum.recorded_est_position_rms_m = rpos.value();
    sum.recorded_est_heading_rms_deg = rhead.value();
    sum.recorded_est_slip_rms = rslip.value();
  }
  sum.throttle_diff_rms = dthr.value();
  sum.brake_l_diff_rms = dbl.value();
  sum.brake_r_diff_rms = dbr.value();
  sum.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - wall0).count();
  const std::string p = opt.out_dir + "/summary.json";
  std::ofstream out(p, std::ios::binary);
  out << replay_summary_to_json(sum);
  if (!out) throw std::runtime_error(p + ": write error");
  return sum;
}

}  // namespace vcm::app
