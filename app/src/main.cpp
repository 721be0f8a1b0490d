// The `vcm` command line (DESIGN.md section 3). Exit codes: 0 ran (even if the mission failed),
// 2 bad arguments or bad input files, 1 internal error.
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "vcm/app/identify.hpp"
#include "vcm/app/plan_command.hpp"
#include "vcm/app/runtime.hpp"
#include "vcm/app/scenario.hpp"
#include "vcm/app/trial.hpp"
#include "vcm/core/error.hpp"

namespace {

constexpr int kExitOk = 0;
constexpr int kExitInternal = 1;
constexpr int kExitBadInput = 2;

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

int run_identify(const vcm::app::IdentifyOptions& o, const std::string& out) {
  try {
    o.validate();
  } catch (const std::invalid_argument& e) {
    throw vcm::ConfigError(e.what());
  }
  const std::string yaml = vcm::app::calibration_yaml(vcm::app::identify_calibration(o), o);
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
  sim->add_option("--controller", opt.controller, "pid|rule|mpc")->capture_default_str();
  sim->add_option("--solver", opt.solver, "ipopt|nlopt (with --controller mpc)")
      ->capture_default_str();
  sim->add_option("--estimator", opt.estimator, "slip|noslip|truth")->capture_default_str();
  // DESIGN.md: `--map perceived` by default once it exists (RunOptions' library default and
  // `vcm trial`'s stay `truth`, the oracle: a trial compares controllers).
  opt.map = "perceived";
  sim->add_option("--map", opt.map, "truth|perceived")->capture_default_str();
  CLI::Option* seed_opt = sim->add_option("--seed", seed, "Overrides the scenario's seed");
  sim->add_option("--out", opt.out_dir, "Output folder (created if missing)")
      ->capture_default_str();
  sim->add_flag("--quiet", quiet, "No progress and no summary table");

  vcm::app::IdentifyOptions id_opt;
  std::string id_out;
  CLI::App* identify =
      app.add_subcommand("identify", "Identify the calibration tables on the simulator");
  identify->add_option("--vehicle", id_opt.vehicle, "Vehicle preset")->capture_default_str();
  identify->add_option("--soil", id_opt.soil, "Soil of the flat test ground")
      ->capture_default_str();
  identify->add_option("--out", id_out, "Calibration YAML to write (default: stdout)");

  vcm::app::TrialOptions trial_opt;
  std::string controllers_csv, seeds = "1", shard = "1/1";
  bool no_report = false;
  CLI::App* trial = app.add_subcommand("trial", "A/B trial over scenarios, controllers and seeds");
  trial->add_option("--scenarios", trial_opt.scenarios, "Scenario files");
  trial->add_option("--controllers", controllers_csv, "Comma-separated: pid,rule,mpc,mpc:ipopt");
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
    if (identify->parsed()) return run_identify(id_opt, id_out);
    if (merge->parsed()) return run_merge(merge_dirs, merge_out, no_report, quiet);
    if (trial->parsed()) {
      trial_opt.controllers = split_list(controllers_csv);
      vcm::app::parse_seed_range(seeds, &trial_opt.seed_first, &trial_opt.seed_last);
      vcm::app::parse_shard(shard, &trial_opt.shard_index, &trial_opt.shard_count);
      trial_opt.progress = !quiet;
      trial_opt.report = !no_report;
      return run_trial_command(trial_opt, quiet);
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
  } catch (const std::exception& e) {
    std::cerr << "vcm: internal error: " << e.what() << "\n";
    return kExitInternal;
  }
}
