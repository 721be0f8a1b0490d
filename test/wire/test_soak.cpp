// The soak: `vcm drive` against `vcm vehicle` on a looping mission for VCM_SOAK_S seconds of wall
// time (default 120; scripts/soak.sh runs 1800), link faults injected every 20 s through the
// fault proxy: a 5 s spell of 20 % lost command frames or, every other time, of bursts of 12 lost
// in a row every 300 frames, then a 40 ms blackout; none long enough for the unit's 100 ms
// watchdog. (Both losses at once are not: a burst past the counter's window followed by random
// losses of the frames that resynchronise trips the watchdog now and then; docs/RELIABILITY.md.)
// Resident memory and open descriptors of both processes are sampled every 2 s into soak.csv (in
// VCM_SOAK_OUT when set). Then both are told to stop (SIGTERM) and must end cleanly with their
// outputs written.
#include <dirent.h>
#include <sched.h>

#include <cmath>
#include <cstdlib>
#include <fstream>

#include "wire_fixture.hpp"

namespace vcm::testing {
namespace {

double soak_seconds() {
  const char* e = std::getenv("VCM_SOAK_S");
  const double s = e ? std::atof(e) : 120.0;
  return s >= 70.0 ? s : 120.0;  // at least a minute after the first one
}

long rss_kb(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/status");
  std::string key;
  long v = -1;
  while (f >> key) {
    if (key == "VmRSS:") {
      f >> v;
      break;
    }
    std::string rest;
    std::getline(f, rest);
  }
  return v;
}

long open_fds(pid_t pid) {
  DIR* d = opendir(("/proc/" + std::to_string(pid) + "/fd").c_str());
  if (!d) return -1;
  long n = 0;
  while (dirent* e = readdir(d)) {
    if (e->d_name[0] != '.') ++n;
  }
  closedir(d);
  return n;
}

// A loop of radius 30 m (12 waypoints a lap, about 190 m), enough laps for the soak at 4 m/s.
std::string looping_mission(double seconds) {
  // A stadium: 400 m straights and 30 m half circles, counter-clockwise. The brakes heat in the
  // turns (the inner one brakes) and cool on the straights. In turns alone they do not: on one
  // 30 m circle the inner brake reached 389 deg C in 30 minutes, on a figure eight of 25 m
  // circles both passed 340 deg C in 10, and the health monitor derated the speed (from 250 deg
  // C), as it must. One lap of 150 m straights took the inner brake from 35 to 166 deg C; with
  // 400 m straights (a lap every 250 s, the plant's brake 23 kJ/K and 85 W/K at 4 m/s) it
  // should settle at 150-180 deg C (not yet measured over 30 minutes).
  const double straight = 400.0, r = 30.0;
  const double lap_m = 2.0 * straight + 2.0 * M_PI * r;
  const int laps = static_cast<int>(std::ceil(seconds * 4.0 / lap_m)) + 2;
  std::string wps;
  auto add = [&wps](double x, double y) {
    char buf[48];
    std::snprintf(buf, sizeof buf, "%s[%.2f, %.2f]", wps.empty() ? "" : ", ", x, y);
    wps += buf;
  };
  const double x0 = 45.0, x1 = x0 + straight, yc = 50.0;
  for (int lap = 0; lap < laps; ++lap) {
    for (int k = 1; k <= 6; ++k) add(x0 + straight * k / 6.0, yc - r);
    for (int k = 1; k <= 6; ++k) {
      const double a = -M_PI / 2 + M_PI * k / 6.0;
      add(x1 + r * std::cos(a), yc + r * std::sin(a));
    }
    for (int k = 1; k <= 6; ++k) add(x1 - straight * k / 6.0, yc + r);
    for (int k = 1; k <= 6; ++k) {
      const double a = M_PI / 2 + M_PI * k / 6.0;
      add(x0 + r * std::cos(a), yc + r * std::sin(a));
    }
  }
  return "name: soak_loop\nseed: 5\nduration_s: " + std::to_string(seconds + 120.0) +
         "\nworld:\n  size_m: [500, 100]\n  terrain: {default: gravel, regions: []}\n"
         "  hills: []\n  obstacles: []\nstart: {x: 45, y: 20, yaw_deg: 0}\n"
         "mission:\n  behavior: waypoints\n  waypoints: [" +
         wps + "]\n  speed_mps: 4.0\n  goal_tolerance_m: 3.0\n";
}

TEST_F(WireTest, SoakOnALoopWithLinkFaultsLeaksNothingAndEndsCleanly) {
  const double soak_s = soak_seconds();
  sched_param rt{};
  rt.sched_priority = 20;
  const int old_policy = sched_getscheduler(0);
  sched_param old_param{};
  sched_getparam(0, &old_param);
  const bool realtime = sched_setscheduler(0, SCHED_FIFO, &rt) == 0;
  std::printf("soak harness: %s\n", realtime ? "SCHED_FIFO 20" : "normal priority (not permitted)");
  struct Restore {
    int policy;
    sched_param param;
    ~Restore() { sched_setscheduler(0, policy, &param); }
  } restore{old_policy, old_param};
  write("m.yaml", looping_mission(soak_s));
  FaultProxy proxy(static_cast<uint16_t>(port_ + 3), port_, ProxyFaults{});
  ASSERT_TRUE(proxy.ok());
  Child veh = vehicle("m.yaml");
  Child drv = drive("m.yaml", {"--can", "udp://127.0.0.1:" + std::to_string(port_ + 3)});
  const char* out_env = std::getenv("VCM_SOAK_OUT");
  const std::filesystem::path out = out_env ? std::filesystem::path(out_env) : dir_;
  std::filesystem::create_directories(out);
  std::ofstream csv(out / "soak.csv");
  csv << "t,vehicle_rss_kb,vehicle_fds,drive_rss_kb,drive_fds,fault\n";

  struct Sample {
    double t;
    long vr, vf, dr, df;
  };
  std::vector<Sample> samples;
  int injected = 0;
  const auto t0 = SteadyClock::now();
  auto now = [&] { return std::chrono::duration<double>(SteadyClock::now() - t0).count(); };
  double next_sample = 0.0, next_fault = 20.0;
  bool faulty = false;
  double fault_end = 0.0;
  while (now() < soak_s && veh.running() && drv.running()) {
    const double t = now();
    std::string fault;
    if (!faulty && t >= next_fault) {
      ProxyFaults f;
      if (injected % 2 == 0) {
        f.drop = 0.2;
      } else {
        f.burst_every = 300;
        f.burst_len = 12;
      }
      f.seed = static_cast<uint32_t>(7 + injected);
      proxy.set_faults(f);
      faulty = true;
      fault_end = t + 5.0;
      fault = injected % 2 == 0 ? "loss on (20 %)" : "loss on (bursts)";
    } else if (faulty && t >= fault_end) {
      proxy.set_faults(ProxyFaults{});
      proxy.blackout(true);
      usleep(40000);
      proxy.blackout(false);
      faulty = false;
      ++injected;
      next_fault = t + 15.0;
      fault = "loss off; 40 ms blackout";
    }
    if (t >= next_sample || !fault.empty()) {
      next_sample = t + 2.0;
      const Sample s{t, rss_kb(veh.pid()), open_fds(veh.pid()), rss_kb(drv.pid()),
                     open_fds(drv.pid())};
      samples.push_back(s);
      csv << s.t << "," << s.vr << "," << s.vf << "," << s.dr << "," << s.df << "," << fault
          << "\n";
      csv.flush();
    }
    usleep(50000);
  }
  ASSERT_TRUE(veh.running() && drv.running()) << "a process ended during the soak\n"
                                              << drv.err() << veh.err();
  drv.signal(SIGTERM);
  ASSERT_EQ(drv.wait(30.0), 0) << drv.err();
  veh.signal(SIGTERM);
  ASSERT_EQ(veh.wait(15.0), 0) << veh.err();

  ASSERT_GE(injected, 3);
  const ProxyCounts pc = proxy.counts();
  EXPECT_GT(pc.dropped, 50 * injected);
  EXPECT_GT(pc.burst, 12 * (injected / 2));
  EXPECT_GT(pc.blackout, 0);
  // Memory and descriptors after the first minute.
  size_t base = 0;
  while (base < samples.size() && samples[base].t < 60.0) ++base;
  ASSERT_LT(base + 5, samples.size());
  const Sample& b = samples[base];
  long vr_max = 0, dr_max = 0;
  for (size_t i = base; i < samples.size(); ++i) {
    vr_max = std::max(vr_max, samples[i].vr);
    dr_max = std::max(dr_max, samples[i].dr);
    EXPECT_EQ(samples[i].vf, b.vf) << "vehicle descriptors at t " << samples[i].t;
    EXPECT_EQ(samples[i].df, b.df) << "drive descriptors at t " << samples[i].t;
  }
  EXPECT_LE(static_cast<double>(vr_max), 1.05 * static_cast<double>(b.vr)) << "vehicle RSS";
  EXPECT_LE(static_cast<double>(dr_max), 1.05 * static_cast<double>(b.dr)) << "drive RSS";
  // Outputs written; the injected faults tripped nothing.
  const nlohmann::json vs = read_json(dir_ / "veh/summary.json");
  const nlohmann::json ds = read_json(dir_ / "drv/drive.json");
  ASSERT_TRUE(vs.is_object() && ds.is_object());
  EXPECT_EQ(vs["watchdog_trips"], 0) << vs.dump(2);
  EXPECT_EQ(vs["collisions"], 0);
  // The only hold nobody asked for is the one of the signal at the end.
  for (const auto& f : ds["failsafes"]) {
    EXPECT_NE(f["reason"].get<std::string>().find("stopping (a signal)"), std::string::npos)
        << ds["failsafes"].dump();
  }
  EXPECT_EQ(ds["exit_reason"], "stopped by a signal");
  // Kept driving: at least half the mission speed on average.
  EXPECT_GT(vs["distance_m"].get<double>(), 2.0 * soak_s) << vs.dump(2);
  // A late step is the machine's, not the faults': at most one in a thousand.
  const double steps = ds["steps"].get<double>();
  EXPECT_LE(ds["deadline_misses"].get<double>(), 1e-3 * steps) << ds.dump(2);
  // Both processes' own summaries beside it (the test's folder is removed).
  if (out != dir_) {
    std::filesystem::copy_file(dir_ / "drv/drive.json", out / "drive.json",
                               std::filesystem::copy_options::overwrite_existing);
    std::filesystem::copy_file(dir_ / "veh/summary.json", out / "vehicle_summary.json",
                               std::filesystem::copy_options::overwrite_existing);
  }
  // Each hold, with the stalls of either process in the second before it (on the shared clock,
  // as the module's time), and the stalls of the whole machine: a gap in each process ending at
  // the same instant. (A stall of the machine shorter than the module's threshold shows in the
  // vehicle's list only.)
  const double d0 = ds["clock_origin_s"].get<double>(), v0 = vs["clock_origin_s"].get<double>();
  auto before = [](const nlohmann::json& gaps, double shift, double t) {
    nlohmann::json a = nlohmann::json::array();
    for (const auto& g : gaps) {
      const double gt = g["t_s"].get<double>() + shift;
      if (gt <= t && gt + 1e-3 * g["ms"].get<double>() > t - 1.0) {
        a.push_back({{"t_s", gt}, {"ms", g["ms"]}});
      }
    }
    return a;
  };
  nlohmann::json holds = nlohmann::json::array();
  for (const auto& f : ds["failsafes"]) {
    const double t = f["t"].get<double>();
    holds.push_back({{"t_s", t},
                     {"reason", f["reason"]},
                     {"drive_gaps_before", before(ds["long_gaps"], 0.0, t)},
                     {"vehicle_gaps_before", before(vs["long_gaps"], v0 - d0, t)}});
  }
  nlohmann::json machine = nlohmann::json::array();
  for (const auto& g : ds["long_gaps"]) {
    const double end = g["t_s"].get<double>() + 1e-3 * g["ms"].get<double>();
    for (const auto& h : vs["long_gaps"]) {
      const double hend = h["t_s"].get<double>() + v0 - d0 + 1e-3 * h["ms"].get<double>();
      if (std::abs(end - hend) < 0.005) {
        machine.push_back({{"end_t_s", end}, {"drive_ms", g["ms"]}, {"vehicle_ms", h["ms"]}});
      }
    }
  }
  std::ofstream(out / "soak_summary.json")
      << nlohmann::json{{"soak_s", soak_s},
                        {"injected", injected},
                        {"proxy_dropped", pc.dropped},
                        {"proxy_blackout", pc.blackout},
                        {"vehicle_rss_kb_at_60s", b.vr},
                        {"vehicle_rss_kb_max_after", vr_max},
                        {"drive_rss_kb_at_60s", b.dr},
                        {"drive_rss_kb_max_after", dr_max},
                        {"vehicle_fds", b.vf},
                        {"drive_fds", b.df},
                        {"distance_m", vs["distance_m"]},
                        {"watchdog_trips", vs["watchdog_trips"]},
                        {"resyncs", vs["resyncs"]},
                        {"steps", ds["steps"]},
                        {"deadline_misses", ds["deadline_misses"]},
                        {"loop_period_ms_p99", ds["loop_period_ms_p99"]},
                        {"loop_period_ms_max", ds["loop_period_ms_max"]},
                        {"loop_period_ms_max_t_s", ds["loop_period_ms_max_t_s"]},
                        {"step_ms_max", ds["step_ms_max"]},
                        {"step_ms_max_t_s", ds["step_ms_max_t_s"]},
                        {"drive_clock_origin_s", ds["clock_origin_s"]},
                        {"vehicle_loop_gap_ms_max", vs["loop_gap_ms_max"]},
                        {"vehicle_loop_gap_max_t_s", vs["loop_gap_max_t_s"]},
                        {"vehicle_clock_origin_s", vs["clock_origin_s"]},
                        {"drive_long_gaps_total", ds["long_gaps_total"]},
                        {"vehicle_long_gaps_total", vs["long_gaps_total"]},
                        {"machine_stalls", machine},
                        {"holds", holds},
                        {"exit_reason", ds["exit_reason"]}}
             .dump(2)
      << "\n";
}

}  // namespace
}  // namespace vcm::testing
