#include "vcm/app/drive.hpp"

#include "stall_log_json.hpp"

#include <pthread.h>
#include <sched.h>
#include <sys/mman.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <exception>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <optional>
#include <thread>
#include <utility>

#include <poll.h>
#include <nlohmann/json.hpp>

#include "vcm/app/controller_selector.hpp"
#include "vcm/app/mission_file.hpp"
#include "vcm/app/vehicle.hpp"
#include "vcm/core/error.hpp"
#include "vcm/core/events.hpp"
#include "vcm/core/units.hpp"
#include "vcm/drivers/nmea_writer.hpp"
#include "vcm/drivers/payload_wire.hpp"
#include "vcm/ocu/server.hpp"
#include "vcm/perception/pipeline.hpp"
#include "vcm/planning/map_io.hpp"

// The calling thread's heap allocations, when the executable counts them (app/src/alloc_count.cpp).
extern "C" long vcm_thread_allocations() __attribute__((weak));

namespace vcm::app {
namespace {

using SteadyClock = std::chrono::steady_clock;

// The log and the terminal lines, written by a thread of their own: the control thread only
// queues them (a file write can block for tens of milliseconds).
class Outbox {
 public:
  Outbox(std::ofstream& log, std::function<void(const std::string&)> say)
      : log_(log), say_(std::move(say)), thread_([this] { run(); }) {}
  ~Outbox() { close(); }
  void line(std::string s) { put(false, std::move(s)); }
  void say(std::string s) {
    if (say_) put(true, std::move(s));
  }
  void close() {
    {
      std::lock_guard<std::mutex> l(m_);
      if (quit_) return;
      quit_ = true;
    }
    cv_.notify_one();
    thread_.join();
  }

 private:
  void put(bool to_say, std::string s) {
    {
      std::lock_guard<std::mutex> l(m_);
      q_.emplace_back(to_say, std::move(s));
    }
    cv_.notify_one();
  }
  void run() {
    std::vector<std::pair<bool, std::string>> batch;
    for (;;) {
      bool quit;
      {
        std::unique_lock<std::mutex> l(m_);
        cv_.wait(l, [&] { return quit_ || !q_.empty(); });
        batch.swap(q_);
        quit = quit_;
      }
      for (auto& [to_say, s] : batch) {
        if (to_say)
          say_(s);
        else
          log_ << s;
      }
      batch.clear();
      if (quit) {
        log_.flush();
        return;
      }
    }
  }
  std::ofstream& log_;
  std::function<void(const std::string&)> say_;
  std::mutex m_;
  std::condition_variable cv_;
  std::vector<std::pair<bool, std::string>> q_;
  bool quit_ = false;
  std::thread thread_;
};

double pct(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const double pos = p / 100.0 * static_cast<double>(v.size() - 1);
  const size_t i = static_cast<size_t>(pos);
  const size_t j = std::min(i + 1, v.size() - 1);
  return v[i] + (pos - static_cast<double>(i)) * (v[j] - v[i]);
}

// The control thread's real-time habits, where the process may have them.
std::string make_realtime() {
  std::string out;
  const unsigned n = std::thread::hardware_concurrency();
  if (n > 1) {
    cpu_set_t set;
    CPU_ZERO(&set);
    CPU_SET(n - 1, &set);
    if (pthread_setaffinity_np(pthread_self(), sizeof set, &set) == 0)
      out += "pinned to CPU " + std::to_string(n - 1);
    else
      out += "not pinned (no permission)";
  } else {
    out += "not pinned (one CPU)";
  }
  sched_param sp{};
  sp.sched_priority = 50;
  if (pthread_setschedparam(pthread_self(), SCHED_FIFO, &sp) == 0)
    out += "; SCHED_FIFO 50";
  else
    out += "; SCHED_FIFO refused (runs SCHED_OTHER: no CAP_SYS_NICE or rtprio limit)";
  if (mlockall(MCL_CURRENT | MCL_FUTURE) == 0)
    out += "; memory locked";
  else
    out += "; mlockall refused (memory may page: no CAP_IPC_LOCK or memlock limit)";
  return out;
}

const char* unit_state(const drivers::WireDevices& dev, double t) {
  const auto& r = dev.last_report();
  if (!r || dev.report_age(t) > dev.options().report_timeout_s) return "no_report";
  if (r->override_active) return "override";
  if (r->fault != drivers::dbw::FaultCode::kNone) return "fault";
  return r->enabled ? "enabled" : "disabled";
}

std::optional<Mode> parse_mode(const std::string& s) {
  for (Mode m : {Mode::kManual, Mode::kTeleop, Mode::kAuto, Mode::kHold, Mode::kEstop}) {
    if (s == to_string(m)) return m;
  }
  return std::nullopt;
}

std::string mission_text(const Mission& m) {
  char buf[160];
  if (m.behavior == Behavior::kTeleguide) {
    const Hint& h = m.hints.back();
    std::snprintf(buf, sizeof buf, "teleguide: heading %.0f deg at %.1f m/s", rad_to_deg(h.heading),
                  std::min(h.speed_mps, m.speed_mps));
  } else {
    std::snprintf(buf, sizeof buf, "%s: %zu waypoint(s) at %.1f m/s", to_string(m.behavior),
                  m.waypoints.size(), m.speed_mps);
  }
  return buf;
}

}  // namespace

void DriveOptions::validate() const {
  require_name("--controller", controller, controller_names(), built_controller_names());
  require_name("--solver", solver, {"ipopt", "nlopt"}, {"ipopt", "nlopt"});
  require_name("--estimator", estimator, {"slip", "noslip"}, {"slip", "noslip"});
  record.validate();
  if (map.empty()) throw ConfigError("--map: expected perceived, none or a map_server YAML");
  // The command is repeated for 1.2 periods: slower than 10 Hz the unit's 100 ms watchdog
  // would trip between steps.
  if (!(std::isfinite(control_rate_hz) && control_rate_hz >= 10.0 && control_rate_hz <= 200.0)) {
    throw ConfigError("control_rate_hz must be in [10, 200] Hz");
  }
  if (!(std::isfinite(enable_timeout_s) && enable_timeout_s > 0.0)) {
    throw ConfigError("enable_timeout_s must be > 0 s");
  }
  if (!ocu.empty()) {
    try {
      drivers::HostPort::parse(ocu);
    } catch (const std::invalid_argument& e) {
      throw ConfigError(std::string("--ocu: ") + e.what());
    }
  }
  if (!wire.gnss_url.empty()) {
    try {
      (void)drivers::parse_gpsd_url(wire.gnss_url);
    } catch (const std::invalid_argument& e) {
      throw ConfigError(std::string("--gnss: ") + e.what());
    }
  }
  try {
    wire.validate();
  } catch (const std::invalid_argument& e) {
    throw ConfigError(e.what());
  }
}

std::string drive_summary_json(const DriveSummary& s, const DriveOptions& o) {
  nlohmann::ordered_json j;
  j["controller"] = o.controller;
  j["solver"] = o.controller == "mpc" ? nlohmann::ordered_json(o.solver) : nullptr;
  j["estimator"] = o.estimator;
  j["map"] = o.map;
  j["mission"] = o.mission_file.empty() ? nlohmann::ordered_json(nullptr)
                                        : nlohmann::ordered_json(o.mission_file);
  j["exit_reason"] = s.exit_reason;
  j["mission_done"] = s.mission_done;
  j["steps"] = s.steps;
  j["control_period_s"] = 1.0 / o.control_rate_hz;
  j["loop_period_ms_p50"] = s.period_ms_p50;
  j["loop_period_ms_p99"] = s.period_ms_p99;
  j["loop_period_ms_max"] = s.period_ms_max;
  j["step_ms_p50"] = s.step_ms_p50;
  j["step_ms_p99"] = s.step_ms_p99;
  j["step_ms_max"] = s.step_ms_max;
  j["loop_period_ms_max_t_s"] = s.period_ms_max_t;
  j["step_ms_max_t_s"] = s.step_ms_max_t;
  j["percentile_steps"] = s.percentile_steps;
  j["clock_origin_s"] = s.clock_origin_s;
  put_stalls(s.stalls, &j);
  j["deadline_misses"] = s.deadline_misses;
  j["fallbacks"] = s.fallbacks;
  j["switches"] = s.switches ? nlohmann::ordered_json(*s.switches) : nullptr;
  j["allocations_per_step_p50"] =
      s.allocations_per_step_p50 ? nlohmann::ordered_json(*s.allocations_per_step_p50) : nullptr;
  j["allocations_per_step_max"] =
      s.allocations_per_step_max ? nlohmann::ordered_json(*s.allocations_per_step_max) : nullptr;
  j["realtime"] = s.realtime;
  auto changes = [](const std::vector<ModeChange>& v) {
    nlohmann::ordered_json a = nlohmann::ordered_json::array();
    for (const ModeChange& m : v) a.push_back({{"t", m.t}, {"mode", m.mode}, {"reason", m.reason}});
    return a;
  };
  j["mode_changes"] = changes(s.mode_changes);
  j["failsafes"] = changes(s.failsafes);
  j["derating_s"] = s.derating_s;
  j["health_stops"] = s.health_stops;
  j["computer_temp"] = s.computer_temp;
  nlohmann::ordered_json he = nlohmann::ordered_json::array();
  for (const ModeChange& m : s.health_events) he.push_back({{"t", m.t}, {"event", m.reason}});
  j["health_events"] = he;
  j["frames_in"] = s.wire.frames_in;
  j["frames_rejected"] = s.wire.frames_rejected;
  j["frames_foreign"] = s.wire.frames_foreign;
  j["commands_sent"] = s.wire.commands_sent;
  j["send_failures"] = s.wire.send_failures;
  j["reports"] = s.wire.reports;
  j["records"] = s.wire.records;
  j["records_rejected"] = s.wire.records_rejected;
  j["gnss_source"] = o.wire.gnss_url.empty()
                         ? "nmea tcp://" + o.wire.vehicle.plus(drivers::kNmeaPortOffset).str()
                         : o.wire.gnss_url;
  j["gnss_fixes"] = s.wire.gnss_fixes;
  j["payload_frames_in"] = s.payloads.frames_in;
  j["payload_frames_rejected"] = s.payloads.rejected;
  j["payload_commands_resent"] = s.payloads.resent;
  j["perception_fused"] = s.perception_fused;
  j["perception_dropped"] = s.perception_dropped;
  j["dropped"] = s.wire.dropped;
  j["governed_steps"] = s.governed_steps;
  j["speed_max_mps"] = s.speed_max_mps;
  if (o.ocu.empty()) {
    j["ocu"] = nullptr;
  } else {
    j["ocu"] = {{"address", o.ocu},
                {"port", s.ocu_port},
                {"handover_ms_p50", s.ocu_ms_p50 ? nlohmann::ordered_json(*s.ocu_ms_p50) : nullptr},
                {"handover_ms_max", s.ocu_ms_max ? nlohmann::ordered_json(*s.ocu_ms_max) : nullptr},
                {"clients", s.ocu_clients},
                {"requests", s.ocu_requests},
                {"refused", s.ocu_refused},
                {"sent", s.ocu_sent},
                {"dropped_slow", s.ocu_dropped_slow},
                {"dropped_link", s.ocu_dropped_link},
                {"handover_skipped", s.ocu_handover_skipped}};
  }
  return j.dump(2) + "\n";
}

DriveSummary run_drive(const DriveOptions& opt) {
  opt.validate();
  MissionFile mf;
  const bool have_mission = !opt.mission_file.empty();
  if (have_mission) {
    mf = load_mission_file(opt.mission_file);
  } else {
    // Waiting for the operator: a mission that only holds (the operator station gives others).
    mf.mission.behavior = Behavior::kTeleguide;
    mf.mission.hints = {{0.0, 0.0, 0.0}};
  }
  VehicleDescription vd;
  if (!opt.vehicle_file.empty()) vd = load_vehicle_description(opt.vehicle_file);

  std::error_code ec;
  std::filesystem::create_directories(opt.out_dir, ec);
  if (ec) throw std::runtime_error(opt.out_dir + ": cannot create folder: " + ec.message());
  std::ofstream log(opt.out_dir + "/log.csv", std::ios::binary);
  if (!log) throw std::runtime_error(opt.out_dir + "/log.csv: cannot write");
  log << "t,est_x,est_y,est_yaw,est_vx,est_wz,est_slip_l,est_slip_r,throttle,brake_l,brake_r,gear,"
         "ref_x,ref_y,cross_track,heading_err,speed_sp,ctrl_ms,mode,dbw_state,step_ms,event\n";

  const auto t0 = SteadyClock::now();
  const double clock_origin_s = std::chrono::duration<double>(t0.time_since_epoch()).count();
  auto clock = [t0] { return std::chrono::duration<double>(SteadyClock::now() - t0).count(); };
  Outbox out(log, opt.say);
  auto say = [&](const std::string& s) { out.say(s); };

  // The receiver's sentences in the mission's local frame: the vehicle's datum (the writer's
  // default unless given), and the receiver's smallest delay.
  drivers::WireOptions wopt = opt.wire;
  wopt.repeat_for_s = 1.2 / opt.control_rate_hz;
  const drivers::NmeaWriterOptions datum;
  if (!wopt.gnss.fixes.datum_lat_deg) wopt.gnss.fixes.datum_lat_deg = datum.datum_lat_deg;
  if (!wopt.gnss.fixes.datum_lon_deg) wopt.gnss.fixes.datum_lon_deg = datum.datum_lon_deg;
  drivers::WireDevices dev(wopt, clock);
  // The payloads (frames 0x080-0x08F) on the same bus.
  drivers::WirePayloads payloads(
      drivers::PayloadWireOptions{},
      [&dev](const drivers::dbw::CanFrame& f) { return dev.send_frame(f); }, clock);
  dev.set_frame_listener(
      [&payloads](const drivers::dbw::CanFrame& f, double t) { return payloads.receive(f, t); });
  const bool perceived = opt.map == "perceived";
  if (perceived && (!dev.laser() || !dev.stereo())) {
    throw ConfigError("--map perceived needs the sensor stream (laser and stereo pair)");
  }
  AutonomyOptions ao;
  ao.controller = opt.controller;
  ao.solver = opt.solver;
  ao.estimator = opt.estimator;
  ao.estimator_config = opt.estimator_config;
  ao.health_config = opt.health_config;
  ao.map = perceived ? MapSource::kPerceived : MapSource::kExternal;
  ao.map_size_m = mf.world_size_m;
  ao.perception_wait = false;
  ao.control_rate_hz = opt.control_rate_hz;
  ao.supervisor.auto_resume = false;
  ao.supervisor.teleop_enabled = !opt.ocu.empty();
  ao.start_mode = have_mission ? Mode::kAuto : Mode::kManual;
  Devices devices{&dev.dbw(),  &dev.encoders(), &dev.gnss(),  &dev.imu(),
                  dev.laser(), dev.stereo(),    &dev.health()};
  std::unique_ptr<StepRecorder> recorder;
  if (!opt.record.path.empty()) {
    RecordOptions ro = opt.record;
    ro.datum_lat_deg = *wopt.gnss.fixes.datum_lat_deg;
    ro.datum_lon_deg = *wopt.gnss.fixes.datum_lon_deg;
    recorder = std::make_unique<StepRecorder>(
        ro, recording_metadata("drive", mf.source, vd, dev.encoders(), mf.mission, mf.start, ao));
    devices = recorder->wrap(devices);
  }
  std::unique_ptr<Autonomy> autonomy;
  try {
    autonomy = std::make_unique<Autonomy>(devices, vd, mf.mission, mf.start, ao);
  } catch (const std::invalid_argument& e) {
    throw ConfigError(mf.source + ": " + e.what());
  }
  if (!perceived) {
    planning::ObstacleSnapshot snap;
    if (opt.map != "none") {
      try {
        auto m = std::make_shared<GridMap>(planning::load_map_server(opt.map));
        m->compute_distance_field();
        snap.map = m;
      } catch (const std::invalid_argument& e) {
        throw ConfigError(opt.map + ": " + e.what());
      }
    }
    autonomy->set_obstacles(snap);
  }

  // The operator station.
  std::unique_ptr<ocu::Server> station;
  if (!opt.ocu.empty()) {
    const drivers::HostPort hp = drivers::HostPort::parse(opt.ocu);
    ocu::ServerOptions so;
    so.host = hp.host;
    so.port = hp.port;
    so.web_dir = opt.ocu_web_dir;
    so.link_loss_s = ao.supervisor.link_loss_s;
    so.parse_mission = [](const std::string& json) { return parse_operator_mission(json); };
    if (mf.station) {
      ocu::LinkModelOptions lo;
      lo.station = mf.station->position;
      lo.video_range_m = mf.station->video_range_m;
      lo.data_range_m = mf.station->data_range_m;
      so.link = lo;
    }
    station = std::make_unique<ocu::Server>(so, clock);
    say("vcm drive: operator station at http://" + hp.host + ":" + std::to_string(station->port()) +
        "/" + (mf.station ? " (a simulated radio link to the station in " + mf.source + ")" : ""));
  }

  DriveSummary sum;
  sum.clock_origin_s = clock_origin_s;
  std::exception_ptr failure;
  // The computer's own temperature, read once a second by a thread of its own (a file read has
  // no place on the control thread), where Linux shows it.
  std::string cpu_why;
  const std::optional<double> cpu_first = read_computer_temp_c(opt.thermal_root, &cpu_why);
  sum.computer_temp = cpu_first ? "read from " + opt.thermal_root : cpu_why;
  std::atomic<double> cpu_temp{cpu_first ? *cpu_first : NAN};
  std::atomic<bool> cpu_stop{false};
  std::thread cpu_poller;
  if (cpu_first) {
    cpu_poller = std::thread([&] {
      while (!cpu_stop.load()) {
        for (int i = 0; i < 20 && !cpu_stop.load(); ++i) {
          std::this_thread::sleep_for(std::chrono::milliseconds(50));
        }
        const std::optional<double> c = read_computer_temp_c(opt.thermal_root);
        cpu_temp.store(c ? *c : NAN);
      }
    });
  }
  // The control thread.
  auto loop = [&] {
    try {
      sum.realtime = opt.realtime ? make_realtime() : "not asked (--no-realtime)";
      say("vcm drive: control thread " + sum.realtime);
      const double period = 1.0 / opt.control_rate_hz;
      sum.stalls = StallLog(1.5e3 * period);
      std::vector<int> fdv;
      std::vector<pollfd> fds;
      fdv.reserve(4);
      fds.reserve(4);
      std::vector<double> periods, step_ms, allocs, ocu_ms;
      periods.reserve(1 << 16);
      step_ms.reserve(1 << 16);
      allocs.reserve(1 << 16);
      if (station) ocu_ms.reserve(1 << 16);
      std::vector<ocu::OperatorRequest> requests;
      std::vector<CompressedImage> frames;
      std::vector<LaserScan> scratch_scans;
      std::vector<StereoFrame> scratch_pairs;
      std::shared_ptr<const GridMap> map_last;
      double next_paths_t = 0.0, next_cpu_t = 0.0;
      bool operator_mission = false;
      ocu::Teleop tp;  // the operator's newest, taken once a step
      Mode last_mode = autonomy->supervisor().mode();
      bool enabling = have_mission;
      double enable_t = clock(), last_enable_try = -1.0;
      double prev_step = -1.0, done_since = -1.0;
      std::string pending_events, last_link;
      std::vector<std::string> payload_events;
      double next_payload_t = 0.0;
      if (opt.clear_fault) {
        dev.dbw().disable();
        pending_events = "clearing the unit's latched fault (asked for): disable";
        say("vcm drive: " + pending_events);
      }
      // The schedule starts now, after the set-up; a step that comes late moves the schedule on
      // (missed periods are counted, never run back to back).
      double due = clock();
      bool stopping = false;
      double stop_t = 0.0;
      for (long k = 0;; ++k) {
        // Between steps: the sockets, until the step is due, waking on input and for each
        // repeat of the command.
        for (;;) {
          dev.pump();
          const double now = clock();
          if (due - now <= 0.0) break;
          const double wake = std::min(due, dev.next_send_due());
          const double left = std::max(0.0, wake - now);
          dev.fds(&fdv);
          fds.clear();
          for (int fd : fdv) fds.push_back({fd, POLLIN, 0});
          timespec ts{static_cast<time_t>(left),
                      static_cast<long>((left - std::floor(left)) * 1e9)};
          ppoll(fds.data(), fds.size(), &ts, nullptr);
        }
        const double t = clock();
        const double late = t - due;
        if (late > period) {
          const long missed = static_cast<long>(late / period);
          sum.deadline_misses += missed;
          due += static_cast<double>(missed) * period;
        }
        due += period;
        if (prev_step >= 0.0) {
          const double ms = 1e3 * (t - prev_step);
          if (periods.size() < periods.capacity()) periods.push_back(ms);
          if (ms > sum.period_ms_max) {
            sum.period_ms_max = ms;
            sum.period_ms_max_t = prev_step;
          }
          sum.stalls.note(prev_step, ms);
        }
        prev_step = t;

        // The enable sequence, retried until the unit reports enabled or the time is up.
        std::string events = std::move(pending_events);
        pending_events.clear();
        // A device stream that went down or came back (gpsd away and reconnected, the sensor
        // stream closed): said and logged once per change.
        if (std::string link = dev.stream_status(); link != last_link) {
          const std::string e = link.empty() ? "device streams up again" : link;
          join_event(&events, e);
          say("vcm drive: " + e);
          last_link = std::move(link);
        }
        const auto& rep = dev.last_report();
        if (enabling && rep && rep->fault != drivers::dbw::FaultCode::kNone && !opt.clear_fault) {
          // A fault latched before this run (a module that died): not cleared without being
          // asked.
          enabling = false;
          const std::string e = std::string("drive-by-wire fault stands (") +
                                drivers::dbw::to_string(rep->fault) +
                                "): not enabling; check the vehicle, then start with "
                                "--clear-dbw-fault: MANUAL";
          autonomy->supervisor().request_mode(Mode::kManual, nullptr, "fault at start");
          join_event(&events, e);
          say("vcm drive: " + e);
        } else if (enabling) {
          if (rep && rep->enabled && dev.report_age(t) < opt.wire.report_timeout_s) {
            enabling = false;
            join_event(&events, "drive-by-wire enabled");
          } else if (t - enable_t >= opt.enable_timeout_s) {
            enabling = false;
            std::string why = "no report from the unit";
            if (rep) {
              why = rep->override_active ? "driver override stands"
                    : rep->fault != drivers::dbw::FaultCode::kNone
                        ? std::string("fault stands: ") + drivers::dbw::to_string(rep->fault)
                        : "the unit stays disabled";
            }
            const std::string e = "enable refused (" + why + "): MANUAL";
            autonomy->supervisor().request_mode(Mode::kManual, nullptr, "enable refused");
            join_event(&events, e);
            say("vcm drive: " + e);
          } else if (t - last_enable_try >= 0.25) {
            dev.dbw().enable();
            last_enable_try = t;
          }
        }

        // The operator's requests, answered; their teleop and link for this step.
        if (station) {
          requests.clear();
          station->take(&requests);
          // ESTOP before anything else asked in the same step.
          std::stable_partition(requests.begin(), requests.end(), [](const auto& q) {
            return q.kind == ocu::OperatorRequest::Kind::kEstop;
          });
          Supervisor& sup = autonomy->supervisor();
          for (const ocu::OperatorRequest& q : requests) {
            ++sum.ocu_requests;
            const std::string who = "client " + std::to_string(q.client);
            std::string why;
            switch (q.kind) {
              case ocu::OperatorRequest::Kind::kEstop:
                sup.estop("from the operator station (" + who + ")");
                station->reply(q.client, ocu::Level::kInfo, "ESTOP latched");
                break;
              case ocu::OperatorRequest::Kind::kClearEstop:
                if (sup.mode() != Mode::kEstop) {
                  station->reply(q.client, ocu::Level::kError, "clear_estop: ESTOP is not latched");
                } else {
                  sup.clear_estop();
                  dev.dbw().disable();
                  station->reply(q.client, ocu::Level::kInfo,
                                 "ESTOP cleared: MANUAL; choose the next mode");
                }
                break;
              case ocu::OperatorRequest::Kind::kMode: {
                const std::optional<Mode> pm = parse_mode(q.mode);
                if (!pm) {
                  station->reply(q.client, ocu::Level::kError, "mode " + q.mode + " unknown");
                  break;
                }
                const Mode m = *pm;
                if (!sup.request_mode(m, &why, "the operator asks (" + who + ")")) {
                  station->reply(q.client, ocu::Level::kError,
                                 "mode " + q.mode + " refused: " + why);
                  break;
                }
                // Driving from MANUAL: the unit is enabled first (the supervisor holds until it
                // applies commands).
                if (drives(m) && !(rep && rep->enabled)) {
                  enabling = true;
                  enable_t = t;
                  last_enable_try = -1.0;
                }
                station->reply(q.client, ocu::Level::kInfo, "mode " + q.mode + " requested");
                break;
              }
              case ocu::OperatorRequest::Kind::kMission:
                try {
                  // The operator's hint times count from now.
                  Mission m = q.mission;
                  for (Hint& h : m.hints) h.t += t;
                  autonomy->set_mission(m);
                  operator_mission = true;
                  const std::string text = mission_text(autonomy->navigator().mission());
                  join_event(&events, "mission from the operator (" + who + "): " + text);
                  station->reply(q.client, ocu::Level::kInfo, "mission accepted: " + text);
                } catch (const std::exception& e) {
                  station->reply(q.client, ocu::Level::kError,
                                 std::string("mission refused: ") + e.what());
                }
                break;
              case ocu::OperatorRequest::Kind::kPanTilt:
              case ocu::OperatorRequest::Kind::kLoad:
              case ocu::OperatorRequest::Kind::kResetFault: {
                // Every mode but ESTOP: the payloads do not move the vehicle, and after an
                // emergency stop nothing is worked until the operator clears it.
                if (sup.mode() == Mode::kEstop) {
                  station->reply(q.client, ocu::Level::kError,
                                 "payload command refused: ESTOP latched");
                  break;
                }
                drivers::PayloadResult pr;
                char what[160];
                if (q.kind == ocu::OperatorRequest::Kind::kPanTilt) {
                  pr = payloads.command_pan_tilt({q.pan, q.tilt, q.rate});
                  std::snprintf(what, sizeof what, "pan-tilt to %.1f / %.1f deg at %.1f deg/s",
                                rad_to_deg(q.pan), rad_to_deg(q.tilt), rad_to_deg(q.rate));
                } else if (q.kind == ocu::OperatorRequest::Kind::kLoad) {
                  pr = payloads.command_load(q.load, q.on);
                  std::snprintf(what, sizeof what, "%s %s", q.load.c_str(), q.on ? "on" : "off");
                } else {
                  pr = payloads.reset_fault(q.load);
                  std::snprintf(what, sizeof what, "%s: reset the fault", q.load.c_str());
                }
                if (!pr.ok()) {
                  station->reply(q.client, ocu::Level::kError,
                                 std::string("payload command refused: ") + pr.message);
                  break;
                }
                join_event(&events, std::string("payload: ") + what + " (" + who + ")");
                station->reply(q.client, ocu::Level::kInfo, std::string("payload: ") + what);
                break;
              }
            }
          }
          tp = station->teleop();
          const ocu::OperatorLink lk = station->link();
          OperatorInput oi;
          oi.drive = tp.drive;
          oi.turn = tp.turn;
          oi.teleop_t = tp.t;
          oi.link_watched = lk.ever;
          oi.heard_t = lk.heard_t;
          autonomy->set_operator(oi);
        }

        if (cpu_first && t >= next_cpu_t) {
          next_cpu_t = t + 1.0;
          HealthReading hr;
          hr.t = t;
          hr[HealthSensor::kComputer] = cpu_temp.load();
          autonomy->add_health(hr);  // NaN when the read failed: the sensor goes stale
        }
        const long a0 = vcm_thread_allocations ? vcm_thread_allocations() : 0;
        if (recorder) recorder->begin_step(t);
        const StepRecord& r = autonomy->step(t);
        const double t_end = clock();
        if (vcm_thread_allocations && allocs.size() < allocs.capacity()) {
          allocs.push_back(static_cast<double>(vcm_thread_allocations() - a0));
        }
        const double took_ms = 1e3 * (t_end - t);
        if (step_ms.size() < step_ms.capacity()) step_ms.push_back(took_ms);
        if (took_ms > sum.step_ms_max) {
          sum.step_ms_max = took_ms;
          sum.step_ms_max_t = t;
        }
        if (t_end > due) ++sum.deadline_misses;  // ran past the next step's time
        ++sum.steps;
        if (r.controller_ran && r.control.status == control::ControlStatus::kFallback) {
          ++sum.fallbacks;
        }
        if (r.governed) ++sum.governed_steps;
        if (r.estimate.valid)
          sum.speed_max_mps = std::max(sum.speed_max_mps, std::abs(r.estimate.vx));
        join_event(&events, r.event);
        if (const std::string& he = autonomy->health().status().event; !he.empty()) {
          sum.health_events.push_back({t, "health", he});
        }
        // The payloads' trips and clears (an over-current fault is a warning on the log).
        payload_events.clear();
        payloads.take_events(&payload_events);
        bool payload_fault = false;
        for (const std::string& e : payload_events) {
          join_event(&events, e);
          payload_fault = payload_fault || e.find("over-current") != std::string::npos;
        }

        // Mode changes: the log, the summary, the terminal; MANUAL releases the unit.
        const Mode mode = r.decision.mode;
        if (mode != last_mode) {
          ModeChange mc{t, to_string(mode), r.decision.event};
          sum.mode_changes.push_back(mc);
          const bool failsafe = (mode == Mode::kHold || mode == Mode::kManual) &&
                                (last_mode == Mode::kAuto || last_mode == Mode::kTeleop);
          if (failsafe) sum.failsafes.push_back(mc);
          say("vcm drive: t=" + std::to_string(t).substr(0, 6) + " s " + r.decision.event);
          if (mode == Mode::kManual) dev.dbw().disable();
          last_mode = mode;
        }
        const bool done = r.nav_ran && r.nav.state == planning::NavState::kDone &&
                          (have_mission || operator_mission);
        if (done && !sum.mission_done) {
          sum.mission_done = true;
          join_event(&events, "mission done");
          say("vcm drive: mission done");
        }
        const bool standing = std::abs(r.estimate.vx) < 0.1;
        if (sum.mission_done && standing) {
          if (done_since < 0.0) done_since = t;
        } else {
          done_since = -1.0;
        }

        // log.csv: the module's own view.
        const VehicleState& e = r.estimate;
        const control::Setpoints& sp = r.guidance.setpoints;
        char buf[512];
        std::snprintf(buf, sizeof buf,
                      "%.3f,%.4f,%.4f,%.5f,%.4f,%.5f,%.5f,%.5f,%.4f,%.4f,%.4f,%d,%.4f,%.4f,%.4f,"
                      "%.5f,%.3f,%.3f,%s,%s,%.3f,",
                      t, e.pose.x, e.pose.y, e.pose.yaw, e.vx, e.wz, e.slip_l, e.slip_r,
                      r.command.throttle, r.command.brake_l, r.command.brake_r,
                      static_cast<int>(r.command.gear), r.guidance.reference.x(),
                      r.guidance.reference.y(), r.guidance.cross_track_m, r.guidance.heading_error,
                      sp.speed_mps, r.control.time_ms, to_string(mode), unit_state(dev, t),
                      1e3 * (t_end - t));
        std::string ev = events;
        for (char& c : ev) {
          if (c == ',' || c == '\n') c = ';';
        }
        out.line(std::string(buf) + ev + "\n");
        if (recorder) recorder->end_step(r, *autonomy, events);

        // The operator station's snapshot (it never waits here).
        if (station) {
          const double h0 = clock();
          ocu::StateSnapshot s;
          s.t = t;
          s.mode = to_string(mode);
          s.reason = r.decision.reason;
          s.dbw_state = unit_state(dev, t);
          s.x = e.pose.x;
          s.y = e.pose.y;
          s.yaw = e.pose.yaw;
          s.speed_mps = e.vx;
          s.yaw_rate = e.wz;
          s.slip_l = e.slip_l;
          s.slip_r = e.slip_r;
          s.est_valid = e.valid;
          const HealthStatus& hs = autonomy->health().status();
          s.speed_limit_mps = (mode == Mode::kTeleop ? ao.teleop_speed_limit_mps
                               : mode == Mode::kAuto ? kSemiAutonomousSpeedLimit
                                                     : 0.0) *
                              hs.speed_factor;
          s.health_reason = health_summary(hs, &s.health);
          if (s.health_reason == "ok") s.health_reason.clear();
          s.speed_factor = hs.speed_factor;
          s.throttle_ceiling = hs.throttle_ceiling;
          for (size_t i = 0; i < kHealthSensorCount; ++i) s.temps_c[i] = hs.sensors[i].temp_c;
          const auto& fix = autonomy->last_fix();
          s.gnss_fix = fix ? to_string(fix->kind) : "none";
          if (fix) s.gnss_age_s = t - fix->t;
          s.command = r.command;
          const planning::Navigator& nav = autonomy->navigator();
          s.behavior = (have_mission || operator_mission) ? to_string(nav.mission().behavior) : "";
          s.mission_state = r.nav_ran ? planning::to_string(r.nav.state) : "no estimate";
          s.estop_latched = mode == Mode::kEstop;
          s.teleop_age_s = t - tp.t;
          s.event = events;
          station->publish_state(s);
          const auto& m = autonomy->obstacles().map;
          if (m && m != map_last) {
            map_last = m;
            station->publish_map(m, t);
          }
          if (t >= next_paths_t) {
            next_paths_t = t + 0.5;
            ocu::PathsSnapshot p;
            p.t = t;
            if (r.nav_ran && r.nav.follow_path) p.planned = nav.reference().points;
            if (have_mission || operator_mission) p.mission = nav.mission().waypoints;
            station->publish_paths(p);
          }
          if (!perceived && dev.laser()) {
            // The stream is open for the video: the scans and pairs nobody fuses are let go.
            scratch_scans.clear();
            scratch_pairs.clear();
            dev.laser()->read(&scratch_scans);
            dev.stereo()->read(&scratch_pairs);
          }
          if (dev.video()) {
            frames.clear();
            dev.video()->read(&frames);
            if (!frames.empty()) station->publish_camera(std::move(frames.back()));
          }
          if (t >= next_payload_t) {
            next_payload_t = t + 0.1;
            const drivers::PayloadState ps = payloads.state();
            ocu::PayloadSnapshot p;
            p.t = t;
            p.pan_tilt = ps.pan_tilt.available;
            p.pan = ps.pan_tilt.pan_rad;
            p.tilt = ps.pan_tilt.tilt_rad;
            p.cmd_pan = ps.pan_tilt.command.pan_rad;
            p.cmd_tilt = ps.pan_tilt.command.tilt_rad;
            p.cmd_rate = ps.pan_tilt.command.rate_rad_s;
            p.moving = ps.pan_tilt.moving;
            for (const drivers::LoadState& l : ps.loads) {
              p.loads.push_back({l.name, l.on, l.current_a, l.limit_a, l.fault, l.fault_current_a});
            }
            station->publish_payload(p);
          }
          if (!events.empty()) {
            const bool warn =
                ((mode == Mode::kHold || mode == Mode::kEstop || mode == Mode::kManual) &&
                 !r.decision.event.empty()) ||
                payload_fault;
            station->log(warn ? 3 : 2, events, t);
          }
          if (ocu_ms.size() < ocu_ms.capacity()) ocu_ms.push_back(1e3 * (clock() - h0));
        } else if (dev.video()) {
          // Nobody watches: the video frames are let go, not queued.
          frames.clear();
          dev.video()->read(&frames);
        }

        // Told to stop: hold until the vehicle stands (or the unit is gone, or 10 s), then go.
        if (opt.stop && opt.stop->load() && !stopping) {
          stopping = true;
          stop_t = t;
          if (drives(mode)) {
            autonomy->supervisor().request_mode(Mode::kHold, nullptr, "stopping (a signal)");
          }
        }
        if (stopping) {
          const bool unit_gone = dev.report_age(t) > 0.5;
          if (standing || unit_gone || t - stop_t > 10.0 || !drives(mode)) {
            sum.exit_reason = "stopped by a signal";
            break;
          }
        }
        if (!station && opt.exit_after_done_s > 0.0 && done_since >= 0.0 &&
            t - done_since >= opt.exit_after_done_s) {
          sum.exit_reason = "mission done";
          break;
        }
      }
      // Leaving: hold the brakes, then release the unit (its parking brake holds).
      dev.dbw().send(DbwCommand::safe_stop(autonomy->last().command.gear));
      dev.pump();
      dev.dbw().disable();
      dev.pump();
      std::sort(periods.begin(), periods.end());
      sum.period_ms_p50 = pct(periods, 50);
      sum.period_ms_p99 = pct(periods, 99);
      sum.step_ms_p50 = pct(step_ms, 50);
      sum.step_ms_p99 = pct(step_ms, 99);
      sum.percentile_steps = static_cast<long>(step_ms.size());
      if (!ocu_ms.empty()) {
        sum.ocu_ms_p50 = pct(ocu_ms, 50);
        sum.ocu_ms_max = *std::max_element(ocu_ms.begin(), ocu_ms.end());
      }
      if (!allocs.empty()) {
        sum.allocations_per_step_p50 = pct(allocs, 50);
        sum.allocations_per_step_max = *std::max_element(allocs.begin(), allocs.end());
      }
    } catch (...) {
      failure = std::current_exception();
    }
  };
  std::thread control(loop);
  control.join();
  cpu_stop.store(true);
  if (cpu_poller.joinable()) cpu_poller.join();
  sum.derating_s = autonomy->health().derating_s();
  sum.health_stops = autonomy->health().stops();
  if (failure) std::rethrow_exception(failure);
  sum.wire = dev.counts();
  sum.payloads = payloads.counts();
  if (station) {
    const ocu::ServerCounts c = station->counts();
    sum.ocu_port = station->port();
    sum.ocu_clients = c.clients_total;
    sum.ocu_refused = c.refused;
    sum.ocu_sent = c.sent;
    sum.ocu_dropped_slow = c.dropped_slow;
    sum.ocu_dropped_link = c.dropped_link;
    sum.ocu_handover_skipped = c.handover_skipped;
  }
  if (const auto* sel = dynamic_cast<const SwitchingController*>(&autonomy->controller())) {
    sum.switches = sel->switches();
  }
  if (autonomy->perception()) {
    sum.perception_dropped = static_cast<long>(autonomy->perception()->dropped());
    sum.perception_fused = static_cast<long>(autonomy->perception()->fused());
  }
  out.close();
  if (recorder) recorder->close();
  log.close();
  if (!log) throw std::runtime_error(opt.out_dir + "/log.csv: write error");
  const std::string p = opt.out_dir + "/drive.json";
  std::ofstream f(p, std::ios::binary);
  f << drive_summary_json(sum, opt);
  if (!f) throw std::runtime_error(p + ": write error");
  return sum;
}

}  // namespace vcm::app
