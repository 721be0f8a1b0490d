// Tests of the `sim` device backend: commands reach the plant only when valid, feedback reports
// the engaged gear, read() appends what arrived since the previous call, encoder constants come
// from the simulator's parameters and GNSS fixes arrive only after their latency.
#include "vcm/drivers/sim_backend.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <memory>
#include <stdexcept>
#include <vector>

#include "vcm/core/units.hpp"

namespace vcm::drivers {
namespace {

constexpr double kGnssLatency = 0.25;  // [s], not the default 0.1, so the test checks the option

std::unique_ptr<sim::Simulator> make_sim() {
  sim::WorldSpec world;
  world.size_m = Vec2(200.0, 200.0);
  world.default_soil = "sandy_loam";  // flat: no hills, no obstacles
  sim::VehicleParams vehicle = sim::vehicle_preset("tracked_15t");
  vehicle.sprocket_radius_m = 0.4;  // not the preset's 0.35
  sim::SimulatorOptions opt;
  opt.seed = 7;
  opt.encoders.rate_hz = 50.0;
  opt.encoders.counts_per_rev = 1024.0;  // not the default 4096
  opt.gnss.rate_hz = 10.0;
  opt.gnss.latency_s = kGnssLatency;
  opt.imu.rate_hz = 100.0;
  return std::make_unique<sim::Simulator>(world, vehicle, opt, Pose2{100.0, 100.0, 0.0});
}

TEST(SimBackend, InvalidCommandsThrowAndDoNotReachThePlant) {
  auto sim = make_sim();
  SimDevices dev = make_sim_devices(*sim);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const DbwCommand bad[] = {
      {nan, 0.0, 0.0, Gear::kForward},       {1.5, 0.0, 0.0, Gear::kForward},
      {-0.1, 0.0, 0.0, Gear::kForward},      {0.8, nan, 0.0, Gear::kForward},
      {0.8, 0.0, 1.01, Gear::kForward},      {0.8, -0.5, 0.0, Gear::kForward},
      {0.8, 0.0, 0.0, static_cast<Gear>(3)},
  };
  for (const DbwCommand& c : bad) {
    EXPECT_THROW(dev.dbw->send(c), std::invalid_argument)
        << c.throttle << " " << c.brake_l << " " << c.brake_r;
  }
  // Had any of them been latched (the plant clamps to [0, 1]), the vehicle would drive off.
  sim->advance(2.0);
  EXPECT_LT(std::hypot(sim->truth().pose.x - 100.0, sim->truth().pose.y - 100.0), 0.01);
  EXPECT_EQ(sim->truth().gear, Gear::kNeutral);
  EXPECT_EQ(dev.dbw->feedback().gear, Gear::kNeutral);
}

TEST(SimBackend, ValidCommandReachesThePlant) {
  auto sim = make_sim();
  SimDevices dev = make_sim_devices(*sim);
  EXPECT_EQ(dev.dbw->feedback().gear, Gear::kNeutral);
  EXPECT_TRUE(dev.dbw->feedback().ok);
  dev.dbw->send(DbwCommand{0.8, 0.0, 0.0, Gear::kForward});
  sim->advance(0.05);
  EXPECT_EQ(dev.dbw->feedback().gear, Gear::kForward);
  sim->advance(5.0);
  const DbwFeedback fb = dev.dbw->feedback();
  EXPECT_DOUBLE_EQ(fb.t, sim->now());
  EXPECT_NEAR(fb.t, 5.05, 1e-9);
  EXPECT_EQ(fb.gear, Gear::kForward);
  // Facing east on flat ground: forward means +x, a few metres in 5 s, without turning.
  EXPECT_GT(sim->truth().pose.x - 100.0, 2.0);
  EXPECT_LT(std::abs(sim->truth().pose.y - 100.0), 0.5);
  EXPECT_GT(sim->truth().vx, 0.5);
  // Moving faster than the shift limit (0.3 m/s): a reverse request is refused, and the
  // feedback reports the gear that is engaged, not the one asked for.
  dev.dbw->send(DbwCommand{0.0, 0.0, 0.0, Gear::kReverse});
  sim->advance(0.05);
  EXPECT_EQ(dev.dbw->feedback().gear, Gear::kForward);
}

TEST(SimBackend, ReverseGearDrivesBackwards) {
  auto sim = make_sim();
  SimDevices dev = make_sim_devices(*sim);
  dev.dbw->send(DbwCommand{0.8, 0.0, 0.0, Gear::kReverse});
  sim->advance(5.0);
  EXPECT_EQ(dev.dbw->feedback().gear, Gear::kReverse);
  EXPECT_LT(sim->truth().pose.x - 100.0, -1.0);
  EXPECT_LT(sim->truth().vx, -0.2);
}

TEST(SimBackend, ReadAppendsWhatArrivedSinceThePreviousCall) {
  auto sim = make_sim();
  SimDevices dev = make_sim_devices(*sim);
  dev.dbw->send(DbwCommand{0.8, 0.0, 0.0, Gear::kForward});
  sim->advance(0.5);
  std::vector<EncoderReading> enc{EncoderReading{-1.0, 0, 0}};  // caller's earlier content
  std::vector<ImuReading> imu{ImuReading{-1.0, 0.0, 0.0, 0.0}};
  dev.encoders->read(&enc);
  dev.imu->read(&imu);
  // Sampled at t = 0 (construction) and every period up to 0.5 s inclusive: 50 Hz -> 26,
  // 100 Hz -> 51, appended after the existing element.
  ASSERT_EQ(enc.size(), 1u + 26u);
  ASSERT_EQ(imu.size(), 1u + 51u);
  EXPECT_EQ(enc.front().t, -1.0);
  EXPECT_EQ(imu.front().t, -1.0);
  EXPECT_NEAR(enc[1].t, 0.0, 1e-9);
  EXPECT_NEAR(enc.back().t, 0.5, 1e-9);
  EXPECT_NEAR(imu.back().t, 0.5, 1e-9);
  for (size_t i = 2; i < enc.size(); ++i) EXPECT_GT(enc[i].t, enc[i - 1].t);
  // A second call at the same time brings nothing new.
  dev.encoders->read(&enc);
  dev.imu->read(&imu);
  EXPECT_EQ(enc.size(), 27u);
  EXPECT_EQ(imu.size(), 52u);
  // 0.1 s later: 5 encoder and 10 IMU samples, all newer than the last ones read.
  sim->advance(0.1);
  std::vector<EncoderReading> enc2;
  std::vector<ImuReading> imu2;
  dev.encoders->read(&enc2);
  dev.imu->read(&imu2);
  ASSERT_EQ(enc2.size(), 5u);
  ASSERT_EQ(imu2.size(), 10u);
  EXPECT_GT(enc2.front().t, enc.back().t);
  EXPECT_GT(imu2.front().t, imu.back().t);
  EXPECT_NEAR(enc2.back().t, 0.6, 1e-9);
}

TEST(SimBackend, EncoderConstantsMatchTheSimulator) {
  auto sim = make_sim();
  SimDevices dev = make_sim_devices(*sim);
  EXPECT_EQ(dev.encoders->counts_per_rev(), 1024.0);
  EXPECT_EQ(dev.encoders->sprocket_radius_m(), 0.4);
  EXPECT_EQ(dev.encoders->counts_per_rev(), sim->encoders().params().counts_per_rev);
  EXPECT_EQ(dev.encoders->sprocket_radius_m(), sim->plant().params().sprocket_radius_m);
  // The constants turn counts into sprocket angle: after a drive, counts * 2 pi / cpr is the
  // simulator's integrated angle to within a count.
  dev.dbw->send(DbwCommand{0.8, 0.0, 0.0, Gear::kForward});
  sim->advance(3.0);
  std::vector<EncoderReading> enc;
  dev.encoders->read(&enc);
  ASSERT_FALSE(enc.empty());
  const double rad_per_count = 2.0 * kPi / dev.encoders->counts_per_rev();
  EXPECT_GT(enc.back().left_counts, 100);
  EXPECT_NEAR(enc.back().left_counts * rad_per_count, sim->encoders().angle_left(),
              1.5 * rad_per_count);
  EXPECT_NEAR(enc.back().right_counts * rad_per_count, sim->encoders().angle_right(),
              1.5 * rad_per_count);
}

TEST(SimBackend, GnssFixesArriveOnlyAfterTheirLatency) {
  auto sim = make_sim();
  SimDevices dev = make_sim_devices(*sim);
  std::vector<GnssFix> fixes;
  // The fix of t = 0 is due at 0.25 s: nothing before.
  sim->advance(0.2);
  dev.gnss->read(&fixes);
  EXPECT_TRUE(fixes.empty());
  sim->advance(0.05);
  dev.gnss->read(&fixes);
  ASSERT_EQ(fixes.size(), 1u);
  EXPECT_NEAR(fixes[0].t, 0.0, 1e-9);
  // Reading every 50 ms for 2 s: each fix is delivered in the first read at or after
  // t + latency, never before.
  size_t total = fixes.size();
  for (int k = 0; k < 40; ++k) {
    sim->advance(0.05);
    std::vector<GnssFix> got;
    dev.gnss->read(&got);
    for (const GnssFix& f : got) {
      EXPECT_LE(f.t + kGnssLatency, sim->now() + 1e-9) << "early: fix " << f.t;
      EXPECT_GT(f.t + kGnssLatency, sim->now() - 0.05 - 1e-9) << "late: fix " << f.t;
      EXPECT_EQ(f.kind, FixKind::kDgps);
      // Standing still at (100, 100): within 5 sigma (0.3 m) of the truth.
      EXPECT_NEAR(f.x, 100.0, 1.5);
      EXPECT_NEAR(f.y, 100.0, 1.5);
    }
    total += got.size();
  }
  // At t = 2.25 s, fixes of t = 0, 0.1, ..., 2.0 have been delivered: 21.
  EXPECT_NEAR(sim->now(), 2.25, 1e-9);
  EXPECT_EQ(total, 21u);
}

}  // namespace
}  // namespace vcm::drivers

namespace vcm::drivers {
namespace {

TEST(SimBackend, VideoFramesArriveAtTheirRateWhenEnabled) {
  sim::WorldSpec world;
  world.size_m = Vec2(200.0, 200.0);
  sim::SimulatorOptions opt;
  opt.video_enabled = true;
  opt.video.rate_hz = 5.0;
  opt.video.width = 160;
  opt.video.height = 120;
  sim::Simulator s(world, sim::vehicle_preset("tracked_15t"), opt, Pose2{100.0, 100.0, 0.0});
  SimDevices dev = make_sim_devices(s);
  ASSERT_TRUE(dev.video);
  EXPECT_FALSE(dev.stereo) << "only what is enabled";
  std::vector<CompressedImage> frames;
  s.advance(1.0);
  dev.video->read(&frames);
  ASSERT_EQ(frames.size(), 6u);  // t = 0, 0.2, ..., 1.0
  for (const CompressedImage& f : frames) {
    EXPECT_EQ(f.format, "jpeg");
    EXPECT_EQ(f.width, 160);
    ASSERT_GT(f.data.size(), 4u);
    EXPECT_EQ(f.data[0], 0xFF);  // SOI marker
    EXPECT_EQ(f.data[1], 0xD8);
  }
  frames.clear();
  dev.video->read(&frames);
  EXPECT_TRUE(frames.empty());
}

}  // namespace
}  // namespace vcm::drivers
