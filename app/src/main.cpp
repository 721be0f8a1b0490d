// The `vcm` command line (DESIGN.md section 3). Exit codes: 0 ran (even if the mission failed),
// 2 bad arguments or bad input files, 1 internal error.
#include <unistd.h>

#include <atomic>
#include <csignal>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "vcm/app/drive.hpp"
#include "vcm/app/identify.hpp"
#include "vcm/app/plan_command.hpp"
#include "vcm/app/replay.hpp"
#include "vcm/app/runtime.hpp"
#include "vcm/app/scenario.hpp"
#include "vcm/app/scenario_generator.hpp"
#include "vcm/app/trial.hpp"
#include "vcm/app/vehicle_server.hpp"
#include "vcm/core/error.hpp"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitInternal = 1;
constexpr int kExitBadInput = 2;

std::atomic<bool> g_stop{false};

void on_signal(int) {
  g_stop.store(true);
}

void catch_stop_signals() {
  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, nullptr);
  sigaction(SIGTERM, &sa, nullptr);
}

int run_vehicle_command(const std::string& scenario_file, vcm::app::VehicleServerOptions o,
                        bool quiet) {
  const vcm::app::Scenario sc =
      scenario_file.empty() ? vcm::app::default_scenario() : vcm::app::load_scenario(scenario_file);
  catch_stop_signals();
  o.stop = &g_stop;
  if (!quiet) {
    std::fprintf(stderr, "vcm vehicle: %s on %s (GNSS tcp %s, sensors tcp %s), %.0f s at most\n",
                 sc.name.c_str(),
                 o.can.empty() ? ("udp://" + o.listen.str()).c_str() : o.can.c_str(),
                 o.listen.plus(vcm::drivers::kNmeaPortOffset).str().c_str(),
                 o.listen.plus(vcm::drivers::kSensorStreamPortOffset).str().c_str(), sc.duration_s);
  }
  const vcm::app::VehicleSummary s = vcm::app::run_vehicle(sc, o);
  if (!quiet) {
    std::cout << vcm::app::summary_table(s.base);
    std::printf(
        "  watchdog trips         %ld\n  frames rejected        %ld\n  dbw faults             "
        "%ld\n",
        s.watchdog_trips, s.frames_rejected, s.dbw_faults);
    if (!o.out_dir.empty()) {
      std::cout << "  outputs                " << o.out_dir << "/vehicle.csv, " << o.out_dir
                << "/summary.json\n";
    }
  }
  return kExitOk;
}

int run_drive_command(vcm::app::DriveOptions o, bool quiet) {
  catch_stop_signals();
  o.stop = &g_stop;
  if (!quiet) o.say = [](const std::string& line) { std::cerr << line << "\n"; };
  const vcm::app::DriveSummary s = vcm::app::run_drive(o);
  if (!quiet) {
    std::printf(
        "vcm drive: %s after %ld steps; loop period p50 %.2f ms, p99 %.2f ms, max %.2f ms; "
        "%ld deadline misses; %zu failsafes\n",
        s.exit_reason.c_str(), s.steps, s.period_ms_p50, s.period_ms_p99, s.period_ms_max,
        s.deadline_misses, s.failsafes.size());
    std::cout << "  outputs " << o.out_dir << "/log.csv, " << o.out_dir << "/drive.json\n";
  }
  return kExitOk;
}

void progress_bar(double t, double duration) {
  const int width = 40;
  const double frac = duration > 0 ? std::min(1.0, t / duration) : 1.0;
  const int filled = static_cast<int>(frac * width);
  std::fprintf(stderr, "\r[%.*s%*s] %5.1f / %.0f s", filled,
               "========================================", width - filled, "", t, duration);
  std::fflush(stderr);
}

int run_sim(const std::string& scenario_file, vcm::app::RunOptions opt, bool quiet) {
  const vcm::app::Scenario sc =
      scenario_file.empty() ? vcm::app::default_scenario() : vcm::app::load_scenario(scenario_file);
  const bool tty = isatty(STDERR_FILENO) == 1;
  if (!quiet && tty) opt.progress = progress_bar;
  const vcm::app::Summary s = vcm::app::run_mission(sc, opt);
  if (opt.progress) std::fprintf(stderr, "\r%60s\r", "");
  if (!quiet) {
    std::cout << vcm::app::summary_table(s);
    std::cout << "  outputs                " << opt.out_dir << "/log.csv, " << opt.out_dir
              << "/summary.json\n";
  }
  return kExitOk;
}

std::vector<std::string> split_list(const std::string& csv) {
  std::vector<std::string> out;
  std::string item;
  for (char c : csv + ",") {
    if (c == ',') {
      if (!item.empty()) out.push_back(item);
      item.clear();
    } else if (c != ' ') {
      item += c;
    }
  }
  return out;
}

void print_trial(const vcm::app::TrialSummary& s, const std::string& dir) {
  std::printf("vcm trial: %d runs (%d resumed, %d run, %d failed) in %.1f s\n", s.total, s.resumed,
              s.ran, s.failed, s.wall_time_s);
  std::printf("  results  %s/results.csv, %s/stats.json\n", dir.c_str(), dir.c_str());
  std::printf("  report   %s\n", s.report.c_str());
}

int run_trial_command(const vcm::app::TrialOptions& o, bool quiet) {
  const vcm::app::TrialSummary s = vcm::app::run_trial(o);
  if (!quiet) print_trial(s, o.out_dir);
  return kExitOk;
}

int run_merge(const std::vector<std::string>& dirs, const std::string& out, bool no_report,
              bool quiet) {
  const vcm::app::TrialSummary s = vcm::app::merge_trials(dirs, out, !no_report);
  if (!quiet) print_trial(s, out);
  return kExitOk;
}

int run_identify(const vcm::app::IdentifyOptions& o, const std::string& out, bool thrust_slip) {
  try {
    o.validate();
  } catch (const std::invalid_argument& e) {
    throw vcm::ConfigError(e.what());
  }
  const std::string yaml = thrust_slip
                               ? vcm::app::thrust_slip_yaml(vcm::app::identify_thrust_slip(o), o)
                               : vcm::app::calibration_yaml(vcm::app::identify_calibration(o), o);
  if (out.empty()) {
    std::cout << yaml;
    return kExitOk;
  }
  std::ofstream f(out, std::ios::binary);
  f << yaml;
  if (!f) throw std::runtime_error(out + ": cannot write");
  std::cerr << "vcm identify: wrote " << out << "\n";
  return kExitOk;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"vcm: Vehicle Control Module for a skid-steered tracked vehicle"};
  app.require_subcommand(1);

  vcm::app::RunOptions opt = vcm::app::default_run_options();
  opt.out_dir = "vcm-out";
  std::string scenario_file;
  bool quiet = false;
  uint64_t seed = 0;
  CLI::App* sim = app.add_subcommand("sim", "Run one mission in the simulator");
  sim->add_option("--scenario", scenario_file, "Scenario YAML (default: the built-in mission)");
  sim->add_option("--controller", opt.controller, "pid|rule|mpc|auto")->capture_default_str();
  sim->add_option("--solver", opt.solver, "ipopt|nlopt (with --controller mpc)")
      ->capture_default_str();
  sim->add_option("--estimator", opt.estimator, "slip|noslip|truth")->capture_default_str();
  sim->add_option("--estimator-config", opt.estimator_config,
                  "The estimator's tuning YAML (default: config/estimator/slip.yaml)");
  sim->add_option("--health-config", opt.health_config,
                  "The health monitor's table (default: config/health/tracked_15t.yaml)");
  sim->add_flag("--laser-odometry", opt.laser_odometry,
                "Laser odometry (scan-to-scan registration) into the estimator");
  // DESIGN.md: `--map perceived` by default once it exists (RunOptions' library default and
  // `vcm trial`'s stay `truth`, the oracle: a trial compares controllers).
  opt.map = "perceived";
  sim->add_option("--map", opt.map, "truth|perceived")->capture_default_str();
  CLI::Option* seed_opt = sim->add_option("--seed", seed, "Overrides the scenario's seed");
  sim->add_option("--out", opt.out_dir, "Output folder (created if missing)")
      ->capture_default_str();
  sim->add_flag("--quiet", quiet, "No progress and no summary table");
  sim->add_option("--record", opt.record.path,
                  "Record the run into this MCAP file (devices, estimate, commands, truth)");
  sim->add_option("--record-camera-hz", opt.record.camera_hz,
                  "With --record: the left camera image at most this often (0: none)")
      ->capture_default_str();
  sim->add_option("--record-laser-hz", opt.record.laser_hz,
                  "With --record: laser scans at most this often (0: none)")
      ->capture_default_str();
  sim->add_option("--record-map-hz", opt.record.map_hz,
                  "With --record: the obstacle map, when it changed, at most this often (0: none)")
      ->capture_default_str();

  vcm::app::ReplayOptions rp_opt;
  std::string rp_estimator, rp_controller, rp_solver, rp_estimator_config;
  CLI::App* replay = app.add_subcommand(
      "replay", "Feed a recording's device messages to the estimator and the controllers again");
  replay->add_option("file", rp_opt.file, "The MCAP recording (vcm sim --record)")->required();
  CLI::Option* rp_est =
      replay->add_option("--estimator", rp_estimator, "slip|noslip (default: the recording's)");
  CLI::Option* rp_ctrl = replay->add_option("--controller", rp_controller,
                                            "pid|rule|mpc|auto (default: the recording's)");
  CLI::Option* rp_solv =
      replay->add_option("--solver", rp_solver, "ipopt|nlopt (default: the recording's)");
  CLI::Option* rp_cfg =
      replay->add_option("--estimator-config", rp_estimator_config,
                         "The estimator's tuning YAML (default: the recording's)");
  replay->add_option("--out", rp_opt.out_dir, "Output folder (created if missing)")
      ->capture_default_str();
  replay->add_flag("--quiet", quiet, "No summary line");

  vcm::app::IdentifyOptions id_opt;
  std::string id_out;
  CLI::App* identify =
      app.add_subcommand("identify", "Identify the calibration tables on the simulator");
  identify->add_option("--vehicle", id_opt.vehicle, "Vehicle preset")->capture_default_str();
  identify->add_option("--soil", id_opt.soil, "Soil of the flat test ground")
      ->capture_default_str();
  identify->add_option("--out", id_out, "Calibration YAML to write (default: stdout)");
  bool id_thrust_slip = false;
  identify->add_flag("--thrust-slip", id_thrust_slip,
                     "The soil's thrust-slip curve instead of the calibration (docs/MPC.md)");
  identify->add_option("--speed-noise", id_opt.speed_noise_mps,
                       "With --thrust-slip: noise on the measured speeds [m/s, 1 sigma]");

  vcm::app::TrialOptions trial_opt;
  std::string controllers_csv, seeds = "1", shard = "1/1";
  bool no_report = false;
  CLI::App* trial = app.add_subcommand("trial", "A/B trial over scenarios, controllers and seeds");
  trial->add_option("--scenarios", trial_opt.scenarios, "Scenario files");
  trial->add_option("--controllers", controllers_csv,
                    "Comma-separated: pid,rule,mpc,mpc:ipopt,auto");
  trial->add_option("--seeds", seeds, "Seed range A-B (or one seed)")->capture_default_str();
  trial->add_option("--jobs", trial_opt.jobs, "Parallel runs (default: the number of cores)");
  trial->add_option("--map", trial_opt.map, "truth|perceived: the obstacle map of every run")
      ->capture_default_str();
  trial->add_option("--out", trial_opt.out_dir, "Trial folder (created if missing)");
  trial->add_option("--shard", shard, "Run only shard I of N (I/N, 1-based)")
      ->capture_default_str();
  trial->add_flag("--quiet", quiet, "No progress");
  trial->add_flag("--no-report", no_report, "Write results.csv and stats.json only");
  trial->add_option("--bench-json", trial_opt.bench_json,
                    "Google Benchmark JSON files to show in the report");
  std::vector<std::string> merge_dirs;
  std::string merge_out;
  CLI::App* merge = trial->add_subcommand("merge", "Merge trial folders (shards) into one");
  merge->add_option("dirs", merge_dirs, "Trial folders")->required();
  merge->add_option("--out", merge_out, "Merged trial folder")->required();
  merge->add_flag("--no-report", no_report, "Write results.csv and stats.json only");
  merge->add_flag("--quiet", quiet, "No summary");
  vcm::app::VehicleServerOptions veh_opt;
  std::string veh_scenario, veh_listen = "127.0.0.1:47800";
  uint64_t veh_seed = 0;
  CLI::App* vehicle =
      app.add_subcommand("vehicle", "The simulated vehicle in real time, on the wire");
  vehicle->add_option("--scenario", veh_scenario, "Scenario YAML (default: the built-in mission)");
  CLI::Option* veh_seed_opt =
      vehicle->add_option("--seed", veh_seed, "Overrides the scenario's seed");
  vehicle->add_option("--listen", veh_listen, "HOST:PORT of the drive-by-wire UDP port")
      ->capture_default_str();
  vehicle->add_option("--can", veh_opt.can, "can://IFACE: the CAN frames on SocketCAN instead");
  vehicle->add_option("--out", veh_opt.out_dir, "Output folder (created if missing)");
  vehicle->add_flag("--quiet", quiet, "No progress and no summary table");
  bool no_cameras = false, no_video = false;
  vehicle->add_flag(
      "--no-cameras", no_cameras,
      "Do not render the laser and the stereo pair (a module without --map perceived)");
  vehicle->add_flag("--no-video", no_video, "Do not render the operator's video camera");
  vehicle->add_option("--record", veh_opt.record.path,
                      "Record the vehicle into this MCAP file (its sensors, the applied command, "
                      "the true state)");
  vehicle
      ->add_option("--record-camera-hz", veh_opt.record.camera_hz,
                   "With --record: the left camera image at most this often (0: none)")
      ->capture_default_str();
  vehicle
      ->add_option("--record-laser-hz", veh_opt.record.laser_hz,
                   "With --record: laser scans at most this often (0: none)")
      ->capture_default_str();
  veh_opt.out_dir = "vcm-out";

  vcm::app::DriveOptions drv_opt;
  std::string drv_vehicle = "127.0.0.1:47800", drv_ocu;
  bool no_realtime = false;
  CLI::App* drive = app.add_subcommand("drive", "The on-vehicle runtime against the wire");
  drive->add_option("--vehicle", drv_vehicle, "HOST:PORT of the vehicle's drive-by-wire UDP port")
      ->capture_default_str();
  drive->add_option("--can", drv_opt.wire.can,
                    "can://IFACE or udp://HOST:PORT: the CAN frames there instead");
  drive->add_option("--gnss", drv_opt.wire.gnss_url,
                    "gpsd://HOST:PORT: the fixes from gpsd (default: the vehicle's NMEA stream)");
  drive->add_option("--mission", drv_opt.mission_file,
                    "Scenario file whose mission to drive (default: wait in MANUAL)");
  drive->add_option("--controller", drv_opt.controller, "pid|rule|mpc|auto")->capture_default_str();
  drive->add_option("--solver", drv_opt.solver, "ipopt|nlopt (with --controller mpc)")
      ->capture_default_str();
  drive->add_option("--estimator", drv_opt.estimator, "slip|noslip")->capture_default_str();
  drive->add_option("--estimator-config", drv_opt.estimator_config,
                    "The estimator's tuning YAML (default: config/estimator/slip.yaml)");
  drive->add_option("--health-config", drv_opt.health_config,
                    "The health monitor's table (default: config/health/tracked_15t.yaml)");
  drive->add_option("--map", drv_opt.map, "perceived|none|FILE (a map_server YAML)")
      ->capture_default_str();
  drive->add_option("--vehicle-config", drv_opt.vehicle_file,
                    "Vehicle description YAML (default: config/vehicles/tracked_15t.yaml)");
  CLI::Option* ocu_opt =
      drive
          ->add_option("--ocu", drv_ocu,
                       "Serve the operator station at HOST:PORT (--ocu alone: 127.0.0.1:8080)")
          ->expected(0, 1);
  drive->add_option("--ocu-web", drv_opt.ocu_web_dir,
                    "Serve the operator station's page from this folder (default: built in)");
  drive->add_option("--out", drv_opt.out_dir, "Output folder (created if missing)")
      ->capture_default_str();
  drive->add_flag("--no-realtime", no_realtime, "No pinning, SCHED_FIFO or mlockall");
  drive->add_flag("--clear-dbw-fault", drv_opt.clear_fault,
                  "Clear a fault the drive-by-wire unit latched before this run");
  drive->add_flag("--quiet", quiet, "Only errors");
  drive->add_option("--record", drv_opt.record.path,
                    "Record the run into this MCAP file (devices, estimate, commands)");
  drive
      ->add_option("--record-camera-hz", drv_opt.record.camera_hz,
                   "With --record: the left camera image at most this often (0: none)")
      ->capture_default_str();
  drive
      ->add_option("--record-laser-hz", drv_opt.record.laser_hz,
                   "With --record: laser scans at most this often (0: none)")
      ->capture_default_str();
  drive
      ->add_option("--record-map-hz", drv_opt.record.map_hz,
                   "With --record: the obstacle map, when it changed, at most this often (0: none)")
      ->capture_default_str();

  vcm::app::PlanCommandOptions plan_opt;
  double plan_radius = 0.0;
  CLI::App* plan = app.add_subcommand("plan", "Plan a path on a grid map");
  plan->add_option("--map", plan_opt.map, "Map: .yaml (ROS map_server) or .map (MovingAI)")
      ->required();
  plan->add_option("--start", plan_opt.start, "X,Y[,YAW_DEG] in map coordinates (required)");
  plan->add_option("--goal", plan_opt.goal, "X,Y[,YAW_DEG] in map coordinates (required)");
  plan->add_option("--planner", plan_opt.planner,
                   "rrtconnect|rrtstar|informedrrtstar|bitstar|prmstar")
      ->capture_default_str();
  plan->add_option("--time", plan_opt.time_s, "Wall-time budget [s]")->capture_default_str();
  CLI::Option* plan_radius_opt = plan->add_option(
      "--radius", plan_radius, "Robot radius [m] (default: tracked_15t circumscribed; 0 = point)");
  plan->add_option("--out", plan_opt.out, "Path CSV to write (x,y or x,y,yaw)");

  vcm::app::GeneratorOptions gen_opt;
  CLI::App* scenarios = app.add_subcommand("scenarios", "Scenario files");
  scenarios->require_subcommand(1);
  CLI::App* generate = scenarios->add_subcommand(
      "generate", "Random estimator and controller scenarios on untuned ground");
  generate->add_option("--count", gen_opt.count, "Number of scenarios")->capture_default_str();
  generate->add_option("--seed", gen_opt.seed, "Seed of the draw")->capture_default_str();
  generate->add_option("--out", gen_opt.out_dir, "Folder for gen_<seed>_<k>.yaml and index.json")
      ->required();

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    app.exit(e);
    return kExitBadInput;
  }

  try {
    if (sim->parsed()) {
      if (seed_opt->count() > 0) opt.seed = seed;
      return run_sim(scenario_file, opt, quiet);
    }
    if (identify->parsed()) return run_identify(id_opt, id_out, id_thrust_slip);
    if (replay->parsed()) {
      if (rp_est->count() > 0) rp_opt.estimator = rp_estimator;
      if (rp_ctrl->count() > 0) rp_opt.controller = rp_controller;
      if (rp_solv->count() > 0) rp_opt.solver = rp_solver;
      if (rp_cfg->count() > 0) rp_opt.estimator_config = rp_estimator_config;
      const vcm::app::ReplaySummary s = vcm::app::run_replay(rp_opt);
      if (!quiet) {
        std::printf(
            "vcm replay: %ld steps (%.1f s recorded) in %.2f s; estimator %s: %s; outputs "
            "%s/log.csv, "
            "%s/summary.json\n",
            s.steps, s.sim_time_s, s.wall_time_s, s.estimator.c_str(),
            s.estimate_mismatches == 0
                ? "the recorded estimate reproduced exactly"
                : (std::to_string(s.estimate_mismatches) + " steps differ from the recording")
                      .c_str(),
            rp_opt.out_dir.c_str(), rp_opt.out_dir.c_str());
      }
      return kExitOk;
    }
    if (vehicle->parsed()) {
      if (veh_seed_opt->count() > 0) veh_opt.seed = veh_seed;
      veh_opt.cameras = !no_cameras;
      veh_opt.video = !no_video;
      try {
        veh_opt.listen = vcm::drivers::HostPort::parse(veh_listen);
      } catch (const std::invalid_argument& e) {
        throw vcm::ConfigError(std::string("--listen ") + e.what());
      }
      return run_vehicle_command(veh_scenario, veh_opt, quiet);
    }
    if (drive->parsed()) {
      if (ocu_opt->count() > 0) drv_opt.ocu = drv_ocu.empty() ? "127.0.0.1:8080" : drv_ocu;
      try {
        drv_opt.wire.vehicle = vcm::drivers::HostPort::parse(drv_vehicle);
      } catch (const std::invalid_argument& e) {
        throw vcm::ConfigError(std::string("--vehicle ") + e.what());
      }
      drv_opt.realtime = !no_realtime;
      drv_opt.wire.sensor_stream = drv_opt.map == "perceived" || !drv_opt.ocu.empty();
      if (drv_opt.vehicle_file.empty()) {
        drv_opt.vehicle_file = vcm::app::config_dir() + "/vehicles/tracked_15t.yaml";
      }
      const vcm::app::VehicleDescription vd =
          vcm::app::load_vehicle_description(drv_opt.vehicle_file);
      drv_opt.wire.counts_per_rev = vd.encoder_counts_per_rev;
      drv_opt.wire.sprocket_radius_m = vd.sprocket_radius_m;
      return run_drive_command(drv_opt, quiet);
    }
    if (merge->parsed()) return run_merge(merge_dirs, merge_out, no_report, quiet);
    if (trial->parsed()) {
      trial_opt.controllers = split_list(controllers_csv);
      vcm::app::parse_seed_range(seeds, &trial_opt.seed_first, &trial_opt.seed_last);
      vcm::app::parse_shard(shard, &trial_opt.shard_index, &trial_opt.shard_count);
      trial_opt.progress = !quiet;
      trial_opt.report = !no_report;
      return run_trial_command(trial_opt, quiet);
    }
    if (generate->parsed()) {
      const vcm::app::GenerateResult r = vcm::app::generate_scenarios(gen_opt);
      std::printf(
          "{\"generated\": %zu, \"seed\": %llu, \"outages\": %d, \"path_m\": %.1f, "
          "\"index\": \"%s\"}\n",
          r.files.size(), static_cast<unsigned long long>(gen_opt.seed), r.outages, r.total_path_m,
          r.index.c_str());
      return kExitOk;
    }
    if (plan->parsed()) {
      if (plan_radius_opt->count() > 0) plan_opt.radius_m = plan_radius;
      return vcm::app::run_plan_command(plan_opt, std::cout, std::cerr);
    }
    std::cerr << "vcm: no verb\n";
    return kExitBadInput;
  } catch (const vcm::ConfigError& e) {
    std::cerr << "vcm: error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const vcm::NotBuiltError& e) {
    std::cerr << "vcm: error: " << e.what() << "\n";
    return kExitBadInput;
  } catch (const std::runtime_error& e) {
    std::cerr << "vcm: error: " << e.what() << "\n";
    return kExitInternal;
  } catch (const std::exception& e) {
    std::cerr << "vcm: internal error: " << e.what() << "\n";
    return kExitInternal;
  }
}
