#include "vcm/drivers/sim_backend.hpp"

#include <stdexcept>

namespace vcm::drivers {
namespace {

class SimDbw final : public DriveByWire {
 public:
  explicit SimDbw(sim::Simulator& s) : sim_(s) {}
  void send(const DbwCommand& cmd) override {
    if (!cmd.valid()) {
      throw std::invalid_argument(
          "DriveByWire::send: command out of range (throttle and brakes must be finite in "
          "[0, 1])");
    }
    sim_.command(cmd);
  }
  DbwFeedback feedback() const override {
    DbwFeedback f;
    f.t = sim_.now();
    f.gear = sim_.truth().gear;
    return f;
  }

 private:
  sim::Simulator& sim_;
};

class SimEncoders final : public Encoders {
 public:
  explicit SimEncoders(sim::Simulator& s) : sim_(s) {}
  void read(std::vector<EncoderReading>* out) override { sim_.encoders().drain(sim_.now(), out); }
  double counts_per_rev() const override { return sim_.encoders().params().counts_per_rev; }
  double sprocket_radius_m() const override { return sim_.plant().params().sprocket_radius_m; }

 private:
  sim::Simulator& sim_;
};

class SimGnss final : public Gnss {
 public:
  explicit SimGnss(sim::Simulator& s) : sim_(s) {}
  void read(std::vector<GnssFix>* out) override { sim_.gnss().drain(sim_.now(), out); }

 private:
  sim::Simulator& sim_;
};

class SimImu final : public Imu {
 public:
  explicit SimImu(sim::Simulator& s) : sim_(s) {}
  void read(std::vector<ImuReading>* out) override { sim_.imu().drain(sim_.now(), out); }

 private:
  sim::Simulator& sim_;
};

class SimLaser final : public Laser {
 public:
  explicit SimLaser(sim::Simulator& s) : sim_(s) {}
  void read(std::vector<LaserScan>* out) override { sim_.laser()->drain(sim_.now(), out); }

 private:
  sim::Simulator& sim_;
};

class SimVideoCamera final : public VideoCamera {
 public:
  explicit SimVideoCamera(sim::Simulator& s) : sim_(s) {}
  void read(std::vector<CompressedImage>* out) override { sim_.video()->drain(sim_.now(), out); }

 private:
  sim::Simulator& sim_;
};

class SimStereoCamera final : public StereoCamera {
 public:
  explicit SimStereoCamera(sim::Simulator& s) : sim_(s) {}
  void read(std::vector<StereoFrame>* out) override { sim_.stereo()->drain(sim_.now(), out); }

 private:
  sim::Simulator& sim_;
};

class SimHealth final : public Health {
 public:
  explicit SimHealth(sim::Simulator& s) : sim_(s) {}
  void read(std::vector<HealthReading>* out) override { sim_.health().drain(sim_.now(), out); }

 private:
  sim::Simulator& sim_;
};

}  // namespace

SimDevices make_sim_devices(sim::Simulator& sim) {
  SimDevices d;
  d.dbw = std::make_unique<SimDbw>(sim);
  d.encoders = std::make_unique<SimEncoders>(sim);
  d.gnss = std::make_unique<SimGnss>(sim);
  d.imu = std::make_unique<SimImu>(sim);
  d.health = std::make_unique<SimHealth>(sim);
  if (sim.laser()) d.laser = std::make_unique<SimLaser>(sim);
  if (sim.stereo()) d.stereo = std::make_unique<SimStereoCamera>(sim);
  if (sim.video()) d.video = std::make_unique<SimVideoCamera>(sim);
  return d;
}

}  // namespace vcm::drivers
