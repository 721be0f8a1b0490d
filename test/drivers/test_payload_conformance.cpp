// One suite for every Payloads backend (sim: the simulator's head and loads; wire: the same
// behind PayloadWireServer and WirePayloads, frames carried in memory): the same commands give
// the same behaviour, checked on what state() reports.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <deque>
#include <memory>

#include "vcm/core/units.hpp"
#include "vcm/drivers/payload_wire.hpp"
#include "vcm/drivers/sim_payloads.hpp"

namespace vcm::drivers {
namespace {

sim::Simulator make_sim() {
  sim::SimulatorOptions so;
  so.payloads_enabled = true;
  sim::LoadParams light;
  light.name = "mast_light";
  light.current_a = 2.0;
  light.limit_a = 5.0;
  light.on = true;
  light.faults = {{2.0, 2.4, 8.0}};
  sim::LoadParams winch;
  winch.name = "winch";
  winch.current_a = 10.0;
  winch.limit_a = 30.0;
  so.payloads.loads = {light, winch};
  sim::WorldSpec w;
  w.size_m = Vec2(100.0, 100.0);
  return sim::Simulator(w, sim::vehicle_preset("tracked_15t"), so, Pose2{10.0, 10.0, 0.0});
}

// A backend and the simulator behind it, stepped together.
class Backend {
 public:
  virtual ~Backend() = default;
  virtual Payloads& payloads() = 0;
  virtual void step(double dt) = 0;
  sim::Simulator sim = make_sim();
  /// Steps until `until` is true or `timeout_s` has passed; true when it became true.
  template <class F>
  bool run_until(F until, double timeout_s) {
    for (double t = 0.0; t < timeout_s; t += 0.01) {
      if (until()) return true;
      step(0.01);
    }
    return until();
  }
  void run(double s) {
    for (double t = 0.0; t < s - 1e-9; t += 0.01) step(0.01);
  }
};

class SimBackend final : public Backend {
 public:
  SimBackend() : p_(make_sim_payloads(sim)) {}
  Payloads& payloads() override { return *p_; }
  void step(double dt) override { sim.advance(dt); }

 private:
  std::unique_ptr<Payloads> p_;
};

class WireBackend final : public Backend {
 public:
  WireBackend()
      : dev_(make_sim_payloads(sim)),
        server_(*dev_, PayloadWireOptions{}),
        wire_(
            PayloadWireOptions{},
            [this](const dbw::CanFrame& f) {
              to_vehicle_.push_back(f);
              return true;
            },
            [this] { return sim.now(); }) {
    step(0.0);
    run(1.05);  // the names arrive within name_period_s
  }
  Payloads& payloads() override { return wire_; }
  void step(double dt) override {
    for (const dbw::CanFrame& f : to_vehicle_) server_.receive(f, sim.now());
    to_vehicle_.clear();
    sim.advance(dt);
    out_.clear();
    server_.tick(sim.now(), &out_);
    for (const dbw::CanFrame& f : out_) wire_.receive(f, sim.now());
  }
  PayloadWireServer& server() { return server_; }

 private:
  std::unique_ptr<Payloads> dev_;
  PayloadWireServer server_;
  WirePayloads wire_;
  std::deque<dbw::CanFrame> to_vehicle_;
  std::vector<dbw::CanFrame> out_;
};

class PayloadConformance : public ::testing::TestWithParam<const char*> {
 protected:
  void SetUp() override {
    if (std::string(GetParam()) == "sim") {
      b_ = std::make_unique<SimBackend>();
    } else {
      b_ = std::make_unique<WireBackend>();
    }
  }
  std::unique_ptr<Backend> b_;
};

const LoadState* load(const PayloadState& s, const std::string& name) {
  for (const LoadState& l : s.loads) {
    if (l.name == name) return &l;
  }
  return nullptr;
}

TEST_P(PayloadConformance, ListsTheLoadsAndTheHead) {
  const PayloadState s = b_->payloads().state();
  EXPECT_TRUE(s.pan_tilt.available);
  ASSERT_EQ(s.loads.size(), 2u);
  EXPECT_EQ(s.loads[0].name, "mast_light");
  EXPECT_EQ(s.loads[1].name, "winch");
  EXPECT_TRUE(s.loads[0].on);
  EXPECT_NEAR(s.loads[0].current_a, 2.0, 0.15);
  EXPECT_DOUBLE_EQ(s.loads[0].limit_a, 5.0);
  EXPECT_FALSE(s.loads[1].on);
  EXPECT_EQ(s.loads[1].current_a, 0.0);
  EXPECT_NEAR(rad_to_deg(b_->payloads().limits().pan_max_rad), 170.0, 1e-9);
}

TEST_P(PayloadConformance, APanTiltCommandMovesTheHeadAtItsRateToTheTarget) {
  Payloads& p = b_->payloads();
  const PayloadResult r =
      p.command_pan_tilt({deg_to_rad(30.0), deg_to_rad(10.0), deg_to_rad(40.0)});
  ASSERT_TRUE(r.ok()) << r.message;
  b_->run(0.4);
  // 30 degrees at 40 deg/s take 0.75 s: at 0.4 s it is on its way (16 deg less the lag's 2 at
  // most, less a report period of 50 ms on the wire).
  const PayloadState mid = p.state();
  EXPECT_GT(rad_to_deg(mid.pan_tilt.pan_rad), 11.0);
  EXPECT_LT(rad_to_deg(mid.pan_tilt.pan_rad), 16.1);
  EXPECT_TRUE(mid.pan_tilt.moving);
  EXPECT_NEAR(rad_to_deg(mid.pan_tilt.command.pan_rad), 30.0, 1e-9);
  EXPECT_NEAR(rad_to_deg(mid.pan_tilt.command.rate_rad_s), 40.0, 1e-9);
  b_->run(1.0);
  const PayloadState end = p.state();
  EXPECT_NEAR(rad_to_deg(end.pan_tilt.pan_rad), 30.0, 0.01);  // the wire's 1e-4 rad
  EXPECT_NEAR(rad_to_deg(end.pan_tilt.tilt_rad), 10.0, 0.01);
  EXPECT_FALSE(end.pan_tilt.moving);
}

TEST_P(PayloadConformance, PanTiltCommandsOutsideTheLimitsAreRefusedAndChangeNothing) {
  Payloads& p = b_->payloads();
  ASSERT_TRUE(p.command_pan_tilt({deg_to_rad(-20.0), 0.0, deg_to_rad(60.0)}).ok());
  for (const PanTiltCommand& c :
       {PanTiltCommand{deg_to_rad(171.0), 0.0, 0.5}, PanTiltCommand{0.0, deg_to_rad(-31.0), 0.5},
        PanTiltCommand{0.0, deg_to_rad(61.0), 0.5}, PanTiltCommand{0.0, 0.0, 0.0},
        PanTiltCommand{0.0, 0.0, deg_to_rad(61.0)}, PanTiltCommand{NAN, 0.0, 0.5}}) {
    const PayloadResult r = p.command_pan_tilt(c);
    EXPECT_EQ(r.status, PayloadStatus::kOutOfRange);
    EXPECT_FALSE(r.message.empty());
  }
  EXPECT_EQ(p.command_pan_tilt({deg_to_rad(175.0), 0.0, 0.5}).message,
            "pan 175.0 deg outside [-170.0, 170.0] deg");
  b_->run(1.0);
  const PayloadState s = p.state();
  EXPECT_NEAR(rad_to_deg(s.pan_tilt.pan_rad), -20.0, 0.01);
  EXPECT_NEAR(rad_to_deg(s.pan_tilt.command.pan_rad), -20.0, 1e-9);
  // The travel's ends at the top rate are taken (on the wire within its resolution of them).
  const PanTiltLimits& l = p.limits();
  ASSERT_TRUE(p.command_pan_tilt({l.pan_max_rad, l.tilt_min_rad, l.max_rate_rad_s}).ok());
  b_->run(3.5);
  EXPECT_NEAR(p.state().pan_tilt.pan_rad, l.pan_max_rad, 1e-4);
  EXPECT_NEAR(p.state().pan_tilt.tilt_rad, l.tilt_min_rad, 1e-4);
}

TEST_P(PayloadConformance, AnOverCurrentSwitchesTheLoadOffLatchesAndSaysSo) {
  Payloads& p = b_->payloads();
  std::vector<std::string> events;
  p.take_events(&events);
  events.clear();
  ASSERT_TRUE(b_->run_until([&] { return load(p.state(), "mast_light")->fault; }, 2.5));
  // Over the limit from t = 2 s for trip_s (20 ms), and a report period on the wire.
  EXPECT_GE(b_->sim.now(), 2.02);
  EXPECT_LT(b_->sim.now(), 2.2);
  const PayloadState s = p.state();
  const LoadState* l = load(s, "mast_light");
  EXPECT_FALSE(l->on);
  EXPECT_EQ(l->current_a, 0.0);
  EXPECT_NEAR(l->fault_current_a, 8.0, 0.2);
  p.take_events(&events);
  ASSERT_EQ(events.size(), 1u);
  const std::string head = "mast_light: over-current ";
  ASSERT_EQ(events[0].rfind(head, 0), 0u) << events[0];
  EXPECT_NEAR(std::stod(events[0].substr(head.size())), 8.0, 0.2) << events[0];
  EXPECT_NE(events[0].find("(limit 5.0 A): switched off, latched"), std::string::npos);
  // Latched: "on" refused past the fault's window; the other load unaffected.
  b_->run(0.5);
  const PayloadResult on = p.command_load("mast_light", true);
  EXPECT_EQ(on.status, PayloadStatus::kFaulted);
  EXPECT_EQ(on.message, "mast_light: over-current fault latched (reset it or switch it off)");
  b_->run(0.2);
  EXPECT_FALSE(load(p.state(), "mast_light")->on);
  ASSERT_TRUE(p.command_load("winch", true).ok());
  b_->run(0.2);
  EXPECT_TRUE(load(p.state(), "winch")->on);
  EXPECT_NEAR(load(p.state(), "winch")->current_a, 10.0, 0.15);
  // Reset: the fault clears and the load stays off until switched on.
  ASSERT_TRUE(p.reset_fault("mast_light").ok());
  ASSERT_TRUE(b_->run_until([&] { return !load(p.state(), "mast_light")->fault; }, 0.5));
  b_->run(0.2);
  EXPECT_FALSE(load(p.state(), "mast_light")->on);
  events.clear();
  p.take_events(&events);
  EXPECT_EQ(events, std::vector<std::string>{"mast_light: fault cleared"});
  ASSERT_TRUE(p.command_load("mast_light", true).ok());
  b_->run(0.2);
  EXPECT_TRUE(load(p.state(), "mast_light")->on);
  EXPECT_NEAR(load(p.state(), "mast_light")->current_a, 2.0, 0.15);
}

TEST_P(PayloadConformance, UnknownLoadsAreRefused) {
  const PayloadResult r = b_->payloads().command_load("periscope", true);
  EXPECT_EQ(r.status, PayloadStatus::kUnknownLoad);
  EXPECT_EQ(r.message, "no load named 'periscope'");
  EXPECT_EQ(b_->payloads().reset_fault("").status, PayloadStatus::kUnknownLoad);
}

INSTANTIATE_TEST_SUITE_P(Backends, PayloadConformance, ::testing::Values("sim", "wire"),
                         [](const auto& info) { return std::string(info.param); });

// The wire's own: counters, foreign and corrupted frames, a head that refuses.
TEST(PayloadWire, ReplayedAndCorruptFramesAreRejectedAndNotApplied) {
  sim::Simulator sim = make_sim();
  auto dev = make_sim_payloads(sim);
  PayloadWireServer server(*dev, PayloadWireOptions{});
  namespace pf = payload_frames;
  const dbw::CanFrame a = pf::encode(pf::PanTiltCommand{0.5, 0.0, 1.0, 1});
  EXPECT_TRUE(server.receive(a, 0.0));
  EXPECT_EQ(server.counts().applied, 1);
  EXPECT_TRUE(server.receive(a, 0.01));  // a replay
  EXPECT_EQ(server.counts().applied, 1);
  EXPECT_EQ(server.counts().rejected, 1);
  EXPECT_EQ(server.counts().last_reject, "pan-tilt command: counter did not advance");
  dbw::CanFrame bad = pf::encode(pf::PanTiltCommand{-0.5, 0.0, 1.0, 2});
  bad.data[0] ^= 0x10;
  EXPECT_TRUE(server.receive(bad, 0.02));
  EXPECT_EQ(server.counts().last_reject, "CRC-8 does not match");
  EXPECT_NEAR(dev->state().pan_tilt.command.pan_rad, 0.5, 1e-4);
  // Not ours: left for the drive-by-wire unit.
  EXPECT_FALSE(server.receive(dbw::encode(dbw::Enable{1}), 0.03));
  // A well-formed command the head refuses (the module's limits wider than the head's).
  EXPECT_TRUE(server.receive(pf::encode(pf::PanTiltCommand{3.1, 0.0, 1.0, 3}), 0.04));
  EXPECT_EQ(server.counts().refused, 1);
  std::vector<std::string> why;
  server.take_refusals(&why);
  ASSERT_EQ(why.size(), 1u);
  EXPECT_EQ(why[0], "pan-tilt command refused: pan 177.6 deg outside [-170.0, 170.0] deg");
  std::vector<dbw::CanFrame> out;
  server.tick(0.05, &out);
  ASSERT_FALSE(out.empty());
  const auto rep = std::get<pf::PanTiltReport>(pf::decode_payload(out[0]).message);
  EXPECT_TRUE(rep.refused);
  // After resync_after_s of silence a restarted module's counter is taken.
  EXPECT_TRUE(server.receive(pf::encode(pf::PanTiltCommand{0.2, 0.0, 1.0, 1}), 2.0));
  EXPECT_EQ(server.counts().applied, 2);
}

// The module's commands over a link that loses frames: each is sent again, with the next
// counter, until a report acknowledges it; given up after max_tries, and said so.
TEST(PayloadWire, LostCommandsAreSentAgainUntilAcknowledged) {
  sim::Simulator sim = make_sim();
  auto dev = make_sim_payloads(sim);
  PayloadWireServer server(*dev, PayloadWireOptions{});
  std::deque<dbw::CanFrame> to_vehicle;
  int drop = 0;  // command frames still to lose
  WirePayloads wire(
      PayloadWireOptions{},
      [&](const dbw::CanFrame& f) {
        if (drop > 0) {
          --drop;
        } else {
          to_vehicle.push_back(f);
        }
        return true;
      },
      [&] { return sim.now(); });
  std::vector<dbw::CanFrame> out;
  auto run = [&](double s) {
    for (int i = 0; i < static_cast<int>(std::lround(s / 0.01)); ++i) {
      for (const dbw::CanFrame& f : to_vehicle) server.receive(f, sim.now());
      to_vehicle.clear();
      sim.advance(0.01);
      out.clear();
      server.tick(sim.now(), &out);
      for (const dbw::CanFrame& f : out) wire.receive(f, sim.now());
    }
  };
  run(1.1);  // the names
  drop = 3;
  ASSERT_TRUE(wire.command_pan_tilt({0.5, 0.0, 1.0}).ok());
  run(1.5);
  EXPECT_EQ(wire.counts().resent, 3);
  EXPECT_NEAR(wire.state().pan_tilt.pan_rad, 0.5, 1e-3);
  drop = 2;
  ASSERT_TRUE(wire.command_load("winch", true).ok());
  run(1.0);
  EXPECT_EQ(wire.counts().resent, 5);
  EXPECT_TRUE(load(wire.state(), "winch")->on);
  // Acknowledged at once: nothing sent again.
  ASSERT_TRUE(wire.command_load("winch", false).ok());
  run(1.0);
  EXPECT_EQ(wire.counts().resent, 5);
  EXPECT_FALSE(load(wire.state(), "winch")->on);
  // Nothing gets through.
  drop = 100;
  ASSERT_TRUE(wire.command_pan_tilt({-0.5, 0.0, 1.0}).ok());
  run(1.5);
  EXPECT_EQ(wire.counts().resent, 9);  // five sends in all
  std::vector<std::string> ev;
  wire.take_events(&ev);
  EXPECT_NE(std::find(ev.begin(), ev.end(), "pan-tilt command: not acknowledged after 5 sends"),
            ev.end());
  EXPECT_NEAR(wire.state().pan_tilt.pan_rad, 0.5, 1e-3);  // where the last command taken put it
  // Sent again with new counters: none refused by the vehicle as a replay.
  EXPECT_EQ(server.counts().rejected, 0);
}

TEST(PayloadWire, TheModuleSideRefusesCommandsWithoutAReportingHead) {
  double now = 0.0;
  long sent = 0;
  WirePayloads w(
      PayloadWireOptions{},
      [&](const dbw::CanFrame&) {
        ++sent;
        return true;
      },
      [&] { return now; });
  EXPECT_EQ(w.command_pan_tilt({0.1, 0.0, 0.5}).status, PayloadStatus::kNotAvailable);
  EXPECT_FALSE(w.state().pan_tilt.available);
  EXPECT_TRUE(w.state().loads.empty());
  EXPECT_EQ(sent, 0);
  namespace pf = payload_frames;
  EXPECT_TRUE(w.receive(pf::encode(pf::PanTiltReport{0.0, 0.0, true, false, false, 1}), 0.0));
  EXPECT_TRUE(w.command_pan_tilt({0.1, 0.0, 0.5}).ok());
  EXPECT_EQ(sent, 1);
  now = 0.6;  // the report is older than report_timeout_s
  EXPECT_FALSE(w.state().pan_tilt.available);
  EXPECT_EQ(w.command_pan_tilt({0.1, 0.0, 0.5}).status, PayloadStatus::kNotAvailable);
  // A command frame sent back to the module is rejected.
  EXPECT_TRUE(w.receive(pf::encode(pf::LoadCommand{0, pf::LoadAction::kOn, 1}), 0.6));
  EXPECT_EQ(w.counts().rejected, 1);
  EXPECT_FALSE(w.receive(dbw::encode(dbw::Enable{1}), 0.6));
}

}  // namespace
}  // namespace vcm::drivers
