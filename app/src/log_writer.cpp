#include "vcm/app/log_writer.hpp"

#include <cerrno>
#include <cstring>
#include <stdexcept>

namespace vcm::app {

const char* LogWriter::header() {
  return "t,x,y,yaw,vx,wz,slip_l,slip_r,est_x,est_y,est_yaw,est_slip_l,est_slip_r,throttle,"
         "brake_l,brake_r,gear,ref_x,ref_y,cross_track,heading_err,speed_sp,ctrl_ms,"
         "vy,roll,pitch,v_l,v_r,clearance,est_sigma,gear_engaged,ctrl_status,mode,"
         "speed_factor,throttle_ceiling,temp_coolant,temp_trans_oil,temp_brake_l,temp_brake_r,"
         "temp_electronics,est_var_x,est_cov_xy,est_cov_x_yaw,est_var_y,est_cov_y_yaw,est_var_yaw,"
         "event";
}

LogWriter::LogWriter(const std::string& path) : path_(path) {
  f_ = std::fopen(path.c_str(), "w");
  if (!f_) {
    throw std::runtime_error(path + ": cannot open for writing: " + std::strerror(errno));
  }
  std::fprintf(f_, "%s\n", header());
}

LogWriter::~LogWriter() {
  if (f_) std::fclose(f_);
}

void LogWriter::write(const LogRow& r) {
  std::string ev;
  if (!r.event.empty()) {  // CSV-quote
    ev.reserve(r.event.size() + 2);
    ev += '"';
    for (char c : r.event) {
      if (c == '"') ev += '"';
      ev += (c == '\n' ? ' ' : c);
    }
    ev += '"';
  }
  char cov[160] = ",,,,,";
  bool known = false;
  for (double v : r.est_pose_cov) known = known || v != 0.0;
  if (known) {
    const auto& c = r.est_pose_cov;
    std::snprintf(cov, sizeof cov, "%.6g,%.6g,%.6g,%.6g,%.6g,%.6g", c[0], c[1], c[2], c[3], c[4],
                  c[5]);
  }
  std::fprintf(
      f_,
      "%.3f,%.4f,%.4f,%.6f,%.4f,%.6f,%.6f,%.6f,%.4f,%.4f,%.6f,%.6f,%.6f,%.4f,%.4f,%.4f,"
      "%d,%.4f,%.4f,%.4f,%.6f,%.4f,%.4f,%.4f,%.6f,%.6f,%.4f,%.4f,%.3f,%.4f,%d,%s,%s,%.3f,%.3f,"
      "%.1f,%.1f,%.1f,%.1f,%.1f,%s,%s\n",
      r.t, r.x, r.y, r.yaw, r.vx, r.wz, r.slip_l, r.slip_r, r.est_x, r.est_y, r.est_yaw,
      r.est_slip_l, r.est_slip_r, r.throttle, r.brake_l, r.brake_r, r.gear, r.ref_x, r.ref_y,
      r.cross_track, r.heading_err, r.speed_sp, r.ctrl_ms, r.vy, r.roll, r.pitch, r.v_l, r.v_r,
      r.clearance, r.est_sigma, r.gear_engaged, r.ctrl_status, r.mode, r.speed_factor,
      r.throttle_ceiling, r.temp_coolant, r.temp_trans_oil, r.temp_brake_l, r.temp_brake_r,
      r.temp_electronics, cov, ev.c_str());
}

void LogWriter::close() {
  if (!f_) return;
  const bool bad = std::ferror(f_) != 0;
  const bool close_failed = std::fclose(f_) != 0;
  f_ = nullptr;
  if (bad || close_failed) throw std::runtime_error(path_ + ": write error");
}

}  // namespace vcm::app
