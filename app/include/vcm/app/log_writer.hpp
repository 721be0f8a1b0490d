// log.csv (DESIGN.md section 3): one row per control step, the contract's columns first, then
// extras. SI units, yaw in rad.
#pragma once

#include <array>
#include <cstdio>
#include <string>

namespace vcm::app {

struct LogRow {
  double t = 0, x = 0, y = 0, yaw = 0, vx = 0, wz = 0, slip_l = 0, slip_r = 0;
  double est_x = 0, est_y = 0, est_yaw = 0, est_slip_l = 0, est_slip_r = 0;
  double throttle = 0, brake_l = 0, brake_r = 0;
  int gear = 0;  ///< commanded: -1 reverse, 0 neutral, 1 forward
  double ref_x = 0, ref_y = 0, cross_track = 0, heading_err = 0, speed_sp = 0, ctrl_ms = 0;
  // Extras beyond the contract.
  double vy = 0, roll = 0, pitch = 0, v_l = 0, v_r = 0, clearance = 0;
  double est_sigma = 0;  ///< the estimate's position 1-sigma [m] (VehicleState::position_sigma_m)
  /// The estimate's pose covariance (VehicleState::pose_cov); written as empty cells when all 0
  /// (not known): est_var_x, est_cov_xy, est_cov_x_yaw, est_var_y, est_cov_y_yaw, est_var_yaw.
  std::array<double, 6> est_pose_cov{};
  int gear_engaged = 0;
  const char* ctrl_status = "";
  const char* mode = "";  ///< the supervisor's mode (MANUAL, TELEOP, AUTO, HOLD, ESTOP)
  double speed_factor = 1.0, throttle_ceiling = 1.0;  ///< the health monitor's derating
  /// The monitor's newest temperatures [deg C] (NaN: none yet): coolant, transmission oil,
  /// brakes, electronics.
  double temp_coolant = 0, temp_trans_oil = 0, temp_brake_l = 0, temp_brake_r = 0,
         temp_electronics = 0;
  std::string event;  ///< reason of a status change, fault or fallback; usually empty
};

class LogWriter {
 public:
  /// Opens (truncates) the file and writes the header. Throws std::runtime_error naming the path.
  explicit LogWriter(const std::string& path);
  ~LogWriter();
  LogWriter(const LogWriter&) = delete;
  LogWriter& operator=(const LogWriter&) = delete;

  void write(const LogRow& r);
  /// Flushes and closes; throws std::runtime_error on a write error.
  void close();

  /// The header line, without newline.
  static const char* header();

 private:
  std::string path_;
  std::FILE* f_ = nullptr;
};

}  // namespace vcm::app
