// The `vcm` command line (DESIGN.md section 3). Exit codes: 0 ran (even if the mission failed),
// 2 bad arguments or bad input files, 1 internal error.
#include <unistd.h>

#include <cstdio>
#include <fstream>
#include <iostream>
#include <string>

#include <CLI/CLI.hpp>

#include "vcm/app/identify.hpp"
#include "vcm/app/runtime.hpp"
#include "vcm/app/scenario.hpp"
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

  CLI::App* trial = app.add_subcommand("trial", "A/B trial over scenarios, controllers and seeds");
  trial->allow_extras();
  CLI::App* plan = app.add_subcommand("plan", "Plan a path on a grid map");
  plan->allow_extras();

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
    const char* verb = trial->parsed() ? "trial" : "plan";
    std::cerr << "vcm " << verb << ": not built yet (available: sim)\n";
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
