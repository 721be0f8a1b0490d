// The `sim` backend: devices backed by an in-process vcm::sim::Simulator. This and sim/ are the
// only code that reads the plant.
#pragma once

#include <memory>

#include "vcm/drivers/devices.hpp"
#include "vcm/sim/simulator.hpp"

namespace vcm::drivers {

struct SimDevices {
  std::unique_ptr<DriveByWire> dbw;
  std::unique_ptr<Encoders> encoders;
  std::unique_ptr<Gnss> gnss;
  std::unique_ptr<Imu> imu;
  std::unique_ptr<Laser> laser;          ///< nullptr unless the simulator has the laser enabled
  std::unique_ptr<StereoCamera> stereo;  ///< nullptr unless it has the stereo camera enabled
  std::unique_ptr<VideoCamera> video;    ///< nullptr unless it has the video camera enabled
  std::unique_ptr<Health> health;
};

/// Devices reading `sim` at its current time. The simulator must outlive them.
SimDevices make_sim_devices(sim::Simulator& sim);

}  // namespace vcm::drivers
