// Device interfaces: what the runtime, estimators and controllers see of the vehicle. Backends:
// `sim` (in-process simulator, vcm/drivers/sim_backend.hpp); an NMEA 0183 receiver for Gnss
// (vcm/drivers/nmea_gnss.hpp); `wire` (vcm/drivers/wire_devices.hpp): every device over the
// vehicle's network. read() calls
// append the messages that arrived since the previous call (caller-owned vectors, so the control
// loop does not allocate), in arrival order.
#pragma once

#include <string>
#include <vector>

#include "vcm/core/sensor_messages.hpp"
#include "vcm/core/types.hpp"

namespace vcm::drivers {

/// What the drive-by-wire unit reports back.
struct DbwFeedback {
  double t = 0.0;
  Gear gear = Gear::kNeutral;  ///< engaged gear (may lag the command)
  bool ok = true;
  std::string fault;             ///< reason when !ok
  bool enabled = true;           ///< the unit applies the module's commands
  bool override_active = false;  ///< the driver has taken over (hand back: MANUAL)
};

class DriveByWire {
 public:
  virtual ~DriveByWire() = default;
  /// Sends one command. Throws std::invalid_argument on a command that is not valid().
  virtual void send(const DbwCommand& cmd) = 0;
  virtual DbwFeedback feedback() const = 0;
  /// Asks the unit to take the module's commands (a unit that is always on ignores it).
  virtual void enable() {}
  /// Releases the actuators.
  virtual void disable() {}
};

class Encoders {
 public:
  virtual ~Encoders() = default;
  virtual void read(std::vector<EncoderReading>* out) = 0;
  /// Counts per sprocket revolution and sprocket radius [m], to turn counts into track travel.
  virtual double counts_per_rev() const = 0;
  virtual double sprocket_radius_m() const = 0;
};

class Gnss {
 public:
  virtual ~Gnss() = default;
  virtual void read(std::vector<GnssFix>* out) = 0;
};

class Imu {
 public:
  virtual ~Imu() = default;
  virtual void read(std::vector<ImuReading>* out) = 0;
};

/// A multi-beam laser scanner on the stabilised mount (frames: vcm::LaserScan).
class Laser {
 public:
  virtual ~Laser() = default;
  virtual void read(std::vector<LaserScan>* out) = 0;
};

/// The stereo camera pair behind its frame grabber: both images of a pair with one timestamp
/// (frames and rectification: vcm::StereoFrame).
class StereoCamera {
 public:
  virtual ~StereoCamera() = default;
  virtual void read(std::vector<StereoFrame>* out) = 0;
};

/// The operator's video camera: compressed frames (JPEG) as the camera delivers them.
class VideoCamera {
 public:
  virtual ~VideoCamera() = default;
  virtual void read(std::vector<CompressedImage>* out) = 0;
};

/// The vehicle's temperature sensors (engine, transmission, brakes, electronics), as its
/// controllers report them; each reading carries the temperatures it has (NaN for the others).
class Health {
 public:
  virtual ~Health() = default;
  virtual void read(std::vector<HealthReading>* out) = 0;
};

}  // namespace vcm::drivers
