#include "vcm/app/trial.hpp"

#include <fcntl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include <nlohmann/json.hpp>

#include "vcm/app/factories.hpp"
#include "vcm/app/metrics.hpp"
#include "vcm/app/runtime.hpp"
#include "vcm/app/scenario.hpp"
#include "vcm/app/stats.hpp"
#include "vcm/core/error.hpp"

namespace vcm::app {
namespace {

namespace fs = std::filesystem;
using Json = nlohmann::ordered_json;

// The keys of summary.json in its order (the columns of results.csv), from summary_to_json
// itself so that the two cannot drift apart.
const std::vector<std::string>& summary_keys() {
  static const std::vector<std::string> k = [] {
    std::vector<std::string> keys;
    const Json j = Json::parse(summary_to_json(Summary{}));
    for (auto it = j.begin(); it != j.end(); ++it) keys.push_back(it.key());
    return keys;
  }();
  return k;
}

// Metrics compared between controllers, and which way is better.
const std::vector<std::pair<std::string, Better>>& compared_metrics() {
  static const std::vector<std::pair<std::string, Better>> m = {
      {"completed", Better::kHigher},          {"cross_track_rms_m", Better::kLower},
      {"cross_track_max_m", Better::kLower},   {"heading_rms_deg", Better::kLower},
      {"speed_rms_mps", Better::kLower},       {"collisions", Better::kLower},
      {"min_clearance_m", Better::kHigher},    {"est_position_rms_m", Better::kLower},
      {"est_heading_rms_deg", Better::kLower}, {"est_slip_rms", Better::kLower},
      {"sim_time_s", Better::kLower},          {"ctrl_ms_p99", Better::kLower},
      {"fallbacks", Better::kLower},           {"exceptions", Better::kLower},
      {"overspeed_share", Better::kLower}};
  return m;
}

std::string read_text(const fs::path& p) {
  std::ifstream f(p, std::ios::binary);
  std::stringstream ss;
  ss << f.rdbuf();
  return ss.str();
}

void write_text(const fs::path& p, const std::string& text) {
  const fs::path tmp = p.string() + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary);
    f << text;
    if (!f) throw std::runtime_error(tmp.string() + ": write error");
  }
  fs::rename(tmp, p);
}

std::string safe_name(std::string s) {
  for (char& c : s) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '-' || c == '_' || c == '.')) c = '_';
  }
  return s;
}

std::string self_exe() {
  std::error_code ec;
  const fs::path p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("cannot find the vcm executable (/proc/self/exe)");
  return p.string();
}

Json scenario_geometry(const Scenario& s) {
  Json j;
  j["name"] = s.name;
  j["size_m"] = {s.world.size_m.x(), s.world.size_m.y()};
  j["default_soil"] = s.world.default_soil;
  auto pts = [](const std::vector<Vec2>& v) {
    Json a = Json::array();
    for (const Vec2& p : v) a.push_back({p.x(), p.y()});
    return a;
  };
  j["regions"] = Json::array();
  for (const auto& r : s.world.regions)
    j["regions"].push_back({{"soil", r.soil}, {"polygon", pts(r.polygon)}});
  j["hills"] = Json::array();
  for (const auto& h : s.world.hills) {
    j["hills"].push_back(
        {{"x", h.x}, {"y", h.y}, {"height_m", h.height_m}, {"radius_m", h.radius_m}});
  }
  j["circles"] = Json::array();
  for (const auto& c : s.world.circles) {
    j["circles"].push_back({{"x", c.center.x()}, {"y", c.center.y()}, {"radius_m", c.radius_m}});
  }
  j["polygons"] = Json::array();
  for (const auto& p : s.world.polygons) j["polygons"].push_back(pts(p.polygon));
  j["moving"] = Json::array();
  for (const auto& m : s.world.moving) {
    j["moving"].push_back({{"radius_m", m.radius_m}, {"path", pts(m.path)}, {"loop", m.loop}});
  }
  j["start"] = {s.start.x, s.start.y};
  j["waypoints"] = pts(s.mission.waypoints);
  return j;
}

std::string csv_cell(const Json& v) {
  if (v.is_null()) return "";
  if (v.is_boolean()) return v.get<bool>() ? "true" : "false";
  if (v.is_string()) {
    const std::string s = v.get<std::string>();
    if (s.find_first_of(",\"\n") == std::string::npos) return s;
    std::string q = "\"";
    for (char c : s) {
      if (c == '"') q += '"';
      q += (c == '\n' ? ' ' : c);
    }
    return q + "\"";
  }
  return v.dump();
}

std::optional<double> metric(const Json& row, const std::string& key) {
  if (!row.contains(key)) return std::nullopt;
  const Json& v = row[key];
  if (v.is_boolean()) return v.get<bool>() ? 1.0 : 0.0;
  if (v.is_number()) return v.get<double>();
  return std::nullopt;
}

// Runs the missing runs with up to `jobs` child processes.
void execute(const std::vector<RunSpec>& runs, const TrialOptions& o, const fs::path& out,
             TrialSummary* sum) {
  const std::string exe = o.vcm_binary.empty() ? self_exe() : o.vcm_binary;
  const int jobs = o.jobs > 0 ? o.jobs : std::max(1u, std::thread::hardware_concurrency());
  std::map<pid_t, const RunSpec*> running;
  size_t next = 0, done = 0;
  std::vector<const RunSpec*> todo;
  for (const RunSpec& r : runs) {
    if (fs::exists(out / r.dir / "summary.json")) {
      ++sum->resumed;
    } else {
      todo.push_back(&r);
    }
  }
  auto report_progress = [&](const RunSpec& r, const char* what) {
    if (!o.progress) return;
    std::fprintf(stderr, "vcm trial: [%zu/%zu] %s %s seed %llu: %s\n", done, todo.size(),
                 r.scenario.c_str(), r.label.c_str(), static_cast<unsigned long long>(r.seed),
                 what);
  };
  while (next < todo.size() || !running.empty()) {
    while (next < todo.size() && static_cast<int>(running.size()) < jobs) {
      const RunSpec& r = *todo[next++];
      const fs::path tmp = out / (r.dir + ".tmp");
      fs::remove_all(tmp);
      fs::create_directories(tmp);
      std::vector<std::string> args = {exe,
                                       "sim",
                                       "--quiet",
                                       "--scenario",
                                       fs::absolute(r.scenario_file).string(),
                                       "--controller",
                                       r.controller,
                                       "--seed",
                                       std::to_string(r.seed),
                                       "--map",
                                       o.map,
                                       "--out",
                                       tmp.string()};
      if (r.solver) {
        args.push_back("--solver");
        args.push_back(*r.solver);
      }
      const std::string err_path = (tmp / "error.txt").string();
      const pid_t pid = fork();
      if (pid < 0) throw std::runtime_error(std::string("fork failed: ") + std::strerror(errno));
      if (pid == 0) {
        const int fd = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
        if (fd >= 0) {
          ::dup2(fd, STDERR_FILENO);
          ::dup2(fd, STDOUT_FILENO);
          ::close(fd);
        }
        std::vector<char*> argv;
        for (std::string& a : args) argv.push_back(a.data());
        argv.push_back(nullptr);
        ::execv(exe.c_str(), argv.data());
        std::fprintf(stderr, "exec %s failed: %s\n", exe.c_str(), std::strerror(errno));
        ::_exit(127);
      }
      running[pid] = &r;
    }
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(std::string("waitpid failed: ") + std::strerror(errno));
    }
    auto it = running.find(pid);
    if (it == running.end()) continue;
    const RunSpec& r = *it->second;
    running.erase(it);
    ++done;
    const fs::path tmp = out / (r.dir + ".tmp");
    const fs::path dst = out / r.dir;
    const bool ok =
        WIFEXITED(status) && WEXITSTATUS(status) == 0 && fs::exists(tmp / "summary.json");
    fs::remove_all(dst);
    fs::create_directories(dst.parent_path());
    fs::rename(tmp, dst);
    if (ok) {
      ++sum->ran;
      if (fs::exists(dst / "error.txt") && fs::file_size(dst / "error.txt") == 0) {
        fs::remove(dst / "error.txt");
      }
      report_progress(r, "done");
    } else {
      ++sum->failed;
      std::ofstream(dst / "error.txt", std::ios::app)
          << "\nvcm trial: the run's process "
          << (WIFEXITED(status) ? "exited with code " + std::to_string(WEXITSTATUS(status))
                                : "was killed by signal " + std::to_string(WTERMSIG(status)))
          << "\n";
      report_progress(r, "FAILED");
    }
  }
}

}  // namespace

void TrialOptions::validate() const {
  if (scenarios.empty()) throw ConfigError("--scenarios: at least one scenario file is needed");
  if (controllers.empty()) throw ConfigError("--controllers: at least one controller is needed");
  if (out_dir.empty()) throw ConfigError("--out: the trial folder is needed");
  if (seed_last < seed_first) throw ConfigError("--seeds: the range is empty");
  if (seed_last - seed_first >= 100000) throw ConfigError("--seeds: at most 100000 seeds");
  if (jobs < 0) throw ConfigError("--jobs must be >= 1");
  if (map != "truth" && map != "perceived") {
    throw ConfigError("--map " + map + ": expected truth or perceived");
  }
  if (shard_count < 1 || shard_index < 1 || shard_index > shard_count) {
    throw ConfigError("--shard I/N needs 1 <= I <= N");
  }
}

void parse_seed_range(const std::string& text, uint64_t* first, uint64_t* last) {
  const size_t dash = text.find('-');
  auto num = [&](const std::string& s) {
    if (s.empty() || s.find_first_not_of("0123456789") != std::string::npos || s.size() > 18) {
      throw ConfigError("--seeds " + text + ": expected A-B or N with non-negative integers");
    }
    return static_cast<uint64_t>(std::stoull(s));
  };
  if (dash == std::string::npos) {
    *first = *last = num(text);
  } else {
    *first = num(text.substr(0, dash));
    *last = num(text.substr(dash + 1));
  }
  if (*last < *first) throw ConfigError("--seeds " + text + ": B must be >= A");
}

void parse_shard(const std::string& text, int* index, int* count) {
  const size_t slash = text.find('/');
  try {
    if (slash == std::string::npos) throw std::invalid_argument("no slash");
    size_t used = 0;
    *index = std::stoi(text.substr(0, slash), &used);
    if (used != slash) throw std::invalid_argument("trailing");
    *count = std::stoi(text.substr(slash + 1), &used);
    if (used != text.size() - slash - 1) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    throw ConfigError("--shard " + text + ": expected I/N, for example 2/4");
  }
  if (*count < 1 || *index < 1 || *index > *count) {
    throw ConfigError("--shard " + text + ": needs 1 <= I <= N");
  }
}

std::vector<std::string> expand_controllers(const std::vector<std::string>& names) {
  std::vector<std::string> out;
  for (const std::string& n : names) {
    const size_t colon = n.find(':');
    const std::string ctrl = n.substr(0, colon);
    RunOptions probe;
    probe.controller = ctrl;
    if (colon != std::string::npos) probe.solver = n.substr(colon + 1);
    probe.validate();  // unknown -> ConfigError, not built -> NotBuiltError
    if (ctrl == "mpc" && colon == std::string::npos) {
      for (const char* s : {"ipopt", "nlopt"}) out.push_back(std::string("mpc:") + s);
    } else if (ctrl != "mpc" && colon != std::string::npos) {
      throw ConfigError("--controllers " + n + ": only mpc takes a solver");
    } else {
      out.push_back(n);
    }
  }
  std::vector<std::string> unique;
  for (const std::string& l : out) {
    if (std::find(unique.begin(), unique.end(), l) == unique.end()) unique.push_back(l);
  }
  return unique;
}

std::vector<RunSpec> plan_runs(const TrialOptions& o) {
  o.validate();
  const std::vector<std::string> labels = expand_controllers(o.controllers);
  std::vector<RunSpec> runs;
  std::set<std::string> names;
  for (const std::string& f : o.scenarios) {
    const Scenario sc = load_scenario(f);
    if (!names.insert(sc.name).second) {
      throw ConfigError(f + ": scenario name '" + sc.name + "' is used by another scenario file");
    }
    for (const std::string& label : labels) {
      for (uint64_t seed = o.seed_first; seed <= o.seed_last; ++seed) {
        RunSpec r;
        r.scenario_file = f;
        r.scenario = sc.name;
        r.label = label;
        const size_t colon = label.find(':');
        r.controller = label.substr(0, colon);
        if (colon != std::string::npos) r.solver = label.substr(colon + 1);
        r.seed = seed;
        r.dir =
            "runs/" + safe_name(sc.name) + "/" + safe_name(label) + "/seed-" + std::to_string(seed);
        runs.push_back(std::move(r));
      }
    }
  }
  return runs;
}

std::vector<RunSpec> shard_runs(const std::vector<RunSpec>& all, int index, int count) {
  std::vector<RunSpec> out;
  for (size_t k = 0; k < all.size(); ++k) {
    if (static_cast<int>(k % static_cast<size_t>(count)) + 1 == index) out.push_back(all[k]);
  }
  return out;
}

namespace {

// trial.json: the controllers and the scenarios of the whole plan (so that shards merged in any
// order give the plan's order), and this folder's runs.
Json plan_json(const std::vector<RunSpec>& runs, const std::vector<std::string>& labels,
               const std::vector<RunSpec>& all) {
  Json j;
  j["controllers"] = labels;
  j["scenarios"] = Json::array();
  for (const RunSpec& r : all) {
    if (std::find(j["scenarios"].begin(), j["scenarios"].end(), r.scenario) ==
        j["scenarios"].end()) {
      j["scenarios"].push_back(r.scenario);
    }
  }
  j["runs"] = Json::array();
  for (const RunSpec& r : runs) {
    j["runs"].push_back({{"scenario", r.scenario},
                         {"controller", r.controller},
                         {"solver", r.solver ? Json(*r.solver) : Json(nullptr)},
                         {"label", r.label},
                         {"seed", r.seed},
                         {"dir", r.dir}});
  }
  return j;
}

}  // namespace

TrialSummary run_trial(const TrialOptions& o) {
  const auto t0 = std::chrono::steady_clock::now();
  const std::vector<RunSpec> all = plan_runs(o);
  const std::vector<RunSpec> mine = shard_runs(all, o.shard_index, o.shard_count);
  const fs::path out(o.out_dir);
  fs::create_directories(out / "scenarios");
  std::set<std::string> written;
  for (const RunSpec& r : mine) {
    if (written.insert(r.scenario).second) {
      write_text(out / "scenarios" / (safe_name(r.scenario) + ".json"),
                 scenario_geometry(load_scenario(r.scenario_file)).dump(1) + "\n");
    }
  }
  write_text(out / "trial.json",
             plan_json(mine, expand_controllers(o.controllers), all).dump(1) + "\n");
  for (const std::string& b : o.bench_json) {
    if (!fs::exists(b)) throw ConfigError("--bench-json " + b + ": no such file");
    fs::create_directories(out / "bench");
    fs::copy_file(b, out / "bench" / fs::path(b).filename(), fs::copy_options::overwrite_existing);
  }
  TrialSummary sum;
  sum.total = static_cast<int>(mine.size());
  execute(mine, o, out, &sum);
  write_results(o.out_dir);
  sum.report = o.report ? write_report(o.out_dir) : "not requested";
  sum.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

void write_results(const std::string& dir_s) {
  const fs::path dir(dir_s);
  const Json plan = Json::parse(read_text(dir / "trial.json"));
  std::ostringstream csv;
  for (const std::string& k : summary_keys()) csv << k << ",";
  csv << "run_dir\n";
  // label -> (scenario, seed) -> row
  std::map<std::string, std::map<std::pair<std::string, uint64_t>, Json>> rows;
  for (const Json& r : plan["runs"]) {
    const fs::path run = dir / r["dir"].get<std::string>();
    Json row;
    if (fs::exists(run / "summary.json")) {
      row = Json::parse(read_text(run / "summary.json"));
    } else {
      row["scenario"] = r["scenario"];
      row["controller"] = r["controller"];
      row["solver"] = r["solver"];
      row["seed"] = r["seed"];
      row["completed"] = false;
      std::string err = fs::exists(run / "error.txt") ? read_text(run / "error.txt") : "not run";
      while (!err.empty() && std::isspace(static_cast<unsigned char>(err.back()))) err.pop_back();
      row["reason"] = "run failed: " + err.substr(0, 300);
    }
    for (const std::string& k : summary_keys()) csv << csv_cell(row.value(k, Json(nullptr))) << ",";
    csv << r["dir"].get<std::string>() << "\n";
    rows[r["label"].get<std::string>()]
        [{r["scenario"].get<std::string>(), r["seed"].get<uint64_t>()}] = row;
  }
  write_text(dir / "results.csv", csv.str());

  // Paired comparisons of every controller against the first (the baseline).
  Json stats;
  const std::vector<std::string> labels = plan["controllers"].get<std::vector<std::string>>();
  stats["baseline"] = labels.empty() ? Json(nullptr) : Json(labels.front());
  stats["comparisons"] = Json::array();
  for (size_t c = 1; c < labels.size(); ++c) {
    Json cmp;
    cmp["controller"] = labels[c];
    cmp["metrics"] = Json::object();
    for (const auto& [key, better] : compared_metrics()) {
      std::vector<double> a, b;
      for (const auto& [run_key, row_a] : rows[labels.front()]) {
        auto it = rows[labels[c]].find(run_key);
        if (it == rows[labels[c]].end()) continue;
        const auto va = metric(row_a, key), vb = metric(it->second, key);
        if (va && vb) {
          a.push_back(*va);
          b.push_back(*vb);
        }
      }
      if (a.empty()) continue;
      const PairedComparison p = compare_paired(a, b, better);
      cmp["metrics"][key] = {{"n", p.n},
                             {"better", better == Better::kLower ? "lower" : "higher"},
                             {"mean_baseline", p.mean_a},
                             {"mean", p.mean_b},
                             {"mean_diff", p.mean_diff},
                             {"ci95", {p.ci.lo, p.ci.hi}},
                             {"win_rate", p.win_rate},
                             {"tie_rate", p.tie_rate}};
    }
    stats["comparisons"].push_back(cmp);
  }
  write_text(dir / "stats.json", stats.dump(1) + "\n");
}

TrialSummary merge_trials(const std::vector<std::string>& dirs, const std::string& out_s,
                          bool report) {
  const auto t0 = std::chrono::steady_clock::now();
  if (dirs.empty()) throw ConfigError("vcm trial merge: no trial folders given");
  const fs::path out(out_s);
  fs::create_directories(out / "scenarios");
  std::vector<std::string> labels, scen_order;
  std::vector<Json> runs;
  std::map<std::string, std::string> seen;  // dir -> summary text
  TrialSummary sum;
  for (const std::string& d : dirs) {
    const fs::path src(d);
    if (!fs::exists(src / "trial.json")) {
      throw ConfigError(d + ": not a trial folder (no trial.json)");
    }
    const Json plan = Json::parse(read_text(src / "trial.json"));
    for (const auto& l : plan["controllers"]) {
      if (std::find(labels.begin(), labels.end(), l.get<std::string>()) == labels.end()) {
        labels.push_back(l.get<std::string>());
      }
    }
    if (plan.contains("scenarios")) {
      for (const auto& n : plan["scenarios"]) {
        if (std::find(scen_order.begin(), scen_order.end(), n.get<std::string>()) ==
            scen_order.end()) {
          scen_order.push_back(n.get<std::string>());
        }
      }
    }
    if (fs::exists(src / "scenarios")) {
      for (const auto& e : fs::directory_iterator(src / "scenarios")) {
        fs::copy_file(e.path(), out / "scenarios" / e.path().filename(),
                      fs::copy_options::overwrite_existing);
      }
    }
    for (const Json& r : plan["runs"]) {
      const std::string rd = r["dir"].get<std::string>();
      const fs::path from = src / rd;
      const std::string summary =
          fs::exists(from / "summary.json") ? read_text(from / "summary.json") : "";
      if (auto it = seen.find(rd); it != seen.end()) {
        if (it->second != summary && !summary.empty() && !it->second.empty()) {
          // Identical runs differ only in their timings.
          Json a = Json::parse(it->second), b = Json::parse(summary);
          for (const auto& k : summary_timing_keys()) {
            a.erase(k);
            b.erase(k);
          }
          if (a != b) throw std::runtime_error(rd + ": two trial folders hold different results");
        }
        continue;
      }
      seen[rd] = summary;
      runs.push_back(r);
      if (fs::absolute(src) != fs::absolute(out)) {
        fs::remove_all(out / rd);
        fs::create_directories((out / rd).parent_path());
        fs::copy(from, out / rd, fs::copy_options::recursive);
      }
      ++sum.total;
      if (summary.empty()) ++sum.failed;
    }
  }
  // Plan order: scenario in the plans' order (else as first seen: folders written before
  // trial.json listed its scenarios), then the controllers' order, then seed.
  for (const Json& r : runs) {
    const std::string s = r["scenario"].get<std::string>();
    if (std::find(scen_order.begin(), scen_order.end(), s) == scen_order.end())
      scen_order.push_back(s);
  }
  auto rank = [](const std::vector<std::string>& v, const std::string& x) {
    return std::find(v.begin(), v.end(), x) - v.begin();
  };
  std::stable_sort(runs.begin(), runs.end(), [&](const Json& a, const Json& b) {
    const auto ka = std::make_tuple(rank(scen_order, a["scenario"]), rank(labels, a["label"]),
                                    a["seed"].get<uint64_t>());
    const auto kb = std::make_tuple(rank(scen_order, b["scenario"]), rank(labels, b["label"]),
                                    b["seed"].get<uint64_t>());
    return ka < kb;
  });
  Json plan;
  plan["controllers"] = labels;
  plan["scenarios"] = scen_order;
  plan["runs"] = runs;
  write_text(out / "trial.json", plan.dump(1) + "\n");
  write_results(out_s);
  sum.report = report ? write_report(out_s) : "not requested";
  sum.wall_time_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return sum;
}

std::string write_report(const std::string& dir) {
  const std::string script = scripts_dir() + "/trial_report.py";
  if (!fs::exists(script)) return "not written: " + script + " not found";
  // Debian's python3 (with python3-matplotlib), not whatever python3 comes first on PATH.
  const std::string py =
      std::filesystem::exists("/usr/bin/python3") ? "/usr/bin/python3" : "python3";
  const std::string cmd = py + " '" + script + "' '" + dir + "' > '" + dir + "/report.log' 2>&1";
  const int st = std::system(cmd.c_str());
  if (st != 0) {
    return "not written: the report script failed (see " + dir + "/report.log; it needs python3 " +
           "and python3-matplotlib)";
  }
  return dir + "/report.html";
}

}  // namespace vcm::app
