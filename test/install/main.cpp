// Uses the installed vcm: the kinematic model and one mission. Exit code 0 when both work.
#include <cmath>
#include <iostream>

#include <vcm/app/runtime.hpp>
#include <vcm/core/kinematic_model.hpp>

int main() {
  const vcm::SkidSteerKinematics k(2.5);
  vcm::KinematicInput u;
  u.v_l = 4.0;
  u.v_r = 6.0;
  const double wz = k.body_velocity(u).wz;  // (6 - 4) / 2.5 = 0.8 rad/s
  vcm::app::RunOptions o;
  o.controller = "pid";
  o.estimator = "truth";
  const vcm::app::Summary s = vcm::app::run_mission(vcm::app::default_scenario(), o);
  std::cout << "wz " << wz << " completed " << s.completed << "\n";
  return std::abs(wz - 0.8) < 1e-12 && s.completed ? 0 : 1;
}
