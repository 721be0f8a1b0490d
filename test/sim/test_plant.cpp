// The tracked-vehicle plant: drivetrain, actuators, terramechanics, integration.
#include <cmath>
#include <memory>
#include <random>
#include <stdexcept>
#include <string>

#include <gtest/gtest.h>

#include "vcm/core/units.hpp"
#include "vcm/sim/plant.hpp"

namespace vcm::sim {
namespace {

constexpr double kDt = 1e-3;

/// A world and a plant on it (the world must outlive the plant).
struct Rig {
  explicit Rig(WorldSpec spec, const VehicleParams& p = VehicleParams{})
      : world(std::move(spec)), plant(p, world) {}
  World world;
  TrackedVehiclePlant plant;

  void run(double seconds, double dt = kDt) {
    const int n = static_cast<int>(std::lround(seconds / dt));
    for (int i = 0; i < n; ++i) plant.step(dt);
  }
};

WorldSpec flat(const std::string& soil) {
  WorldSpec s;
  s.size_m = Vec2(5000.0, 5000.0);
  s.default_soil = soil;
  return s;
}

/// Asphalt with a hill of 30 m height and 150 m radius at (500, 500): steepest at r = 75 m,
/// slope 30 pi / 300 = 0.314 (17.4 degrees).
WorldSpec steep_hill(const std::string& soil = "asphalt", double height_m = 30.0) {
  WorldSpec s = flat(soil);
  s.hills.push_back({500.0, 500.0, height_m, 150.0});
  return s;
}

DbwCommand drive(double throttle, double brake_l = 0.0, double brake_r = 0.0,
                 Gear gear = Gear::kForward) {
  return {throttle, brake_l, brake_r, gear};
}

bool all_finite(const PlantState& s) {
  for (double v : {s.t,
                   s.pose.x,
                   s.pose.y,
                   s.pose.yaw,
                   s.z,
                   s.vx,
                   s.vy,
                   s.wz,
                   s.roll,
                   s.pitch,
                   s.omega_l,
                   s.omega_r,
                   s.v_l,
                   s.v_r,
                   s.v_ground_l,
                   s.v_ground_r,
                   s.slip_l,
                   s.slip_r,
                   s.slip_s,
                   s.thrust_l,
                   s.thrust_r,
                   s.drive_torque,
                   s.brake_torque_l,
                   s.brake_torque_r,
                   s.brake_cmd_l,
                   s.brake_cmd_r,
                   s.turn_moment,
                   s.lateral_force}) {
    if (!std::isfinite(v)) return false;
  }
  return true;
}

/// Steady sprocket speed where the drive torque balances drag and rolling resistance on flat
/// ground (no slip, tanh saturated): theta min(Tmax, P/w) gov(r w) = 2 d w + r f_r W.
double predicted_steady_omega(const VehicleParams& p, const Soil& soil, double throttle) {
  const double theta = (throttle - p.throttle_deadband) / (1.0 - p.throttle_deadband);
  const double w_total = p.mass_kg * kGravity;
  auto excess = [&](double w) {
    const double gov =
        std::clamp((p.top_speed_mps - p.sprocket_radius_m * w) / (0.1 * p.top_speed_mps), 0.0, 1.0);
    const double t = theta * std::min(p.max_drive_torque_nm, p.engine_power_w / w) * gov;
    return t - 2.0 * p.driveline_drag_nm_per_radps * w -
           p.sprocket_radius_m * soil.rolling_coeff * w_total;
  };
  double lo = 1.0, hi = p.top_speed_mps / p.sprocket_radius_m;
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    (excess(mid) > 0.0 ? lo : hi) = mid;
  }
  return 0.5 * (lo + hi);
}

TEST(Plant, RejectsBadParamsAndSteps) {
  const World w(flat("asphalt"));
  VehicleParams bad;
  bad.mass_kg = -1.0;
  EXPECT_THROW(TrackedVehiclePlant(bad, w), std::invalid_argument);
  TrackedVehiclePlant plant(VehicleParams{}, w);
  EXPECT_THROW(plant.step(0.0), std::invalid_argument);
  EXPECT_THROW(plant.step(0.02), std::invalid_argument);
  EXPECT_THROW(plant.step(std::nan("")), std::invalid_argument);
  EXPECT_NO_THROW(plant.step(0.01));
}

TEST(Plant, ResetPlacesTheVehicleAtRestOnTheTerrain) {
  Rig rig(steep_hill());
  rig.plant.reset({425.0, 500.0, 0.0}, Gear::kForward, 12.5);
  const PlantState& s = rig.plant.state();
  EXPECT_EQ(s.t, 12.5);
  EXPECT_EQ(s.gear, Gear::kForward);
  EXPECT_NEAR(s.z, 15.0, 1e-9);                        // half way up
  EXPECT_NEAR(s.pitch, -std::atan(0.1 * kPi), 1e-12);  // facing uphill: nose up
  EXPECT_EQ(s.vx, 0.0);
  EXPECT_EQ(s.brake_cmd_l, 1.0);  // parked with the brakes on
}

TEST(Plant, StaysExactlyAtRestOnFlatGroundWithoutBrakes) {
  Rig rig(flat("sandy_loam"));
  rig.plant.reset({100.0, 100.0, 0.3}, Gear::kNeutral);
  rig.plant.command(drive(0.0, 0.0, 0.0, Gear::kNeutral));
  rig.run(10.0);
  const PlantState& s = rig.plant.state();
  EXPECT_EQ(s.vx, 0.0);
  EXPECT_EQ(s.wz, 0.0);
  EXPECT_EQ(s.pose.x, 100.0);
  EXPECT_EQ(s.rolling_l, 0.0);  // no push at rest
}

TEST(Plant, ConstantThrottleOnAsphaltSettlesAtTheBalanceSpeed) {
  for (double throttle : {0.6, 1.0}) {
    SCOPED_TRACE(throttle);
    Rig rig(flat("asphalt"));
    const VehicleParams& p = rig.plant.params();
    rig.plant.reset({100.0, 2500.0, 0.0}, Gear::kForward);
    rig.plant.command(drive(throttle));
    rig.run(60.0);
    const double v60 = rig.plant.state().vx;
    rig.run(10.0);
    const PlantState& s = rig.plant.state();
    EXPECT_NEAR(s.vx, v60, 1e-4);  // settled
    EXPECT_NEAR(s.ax, 0.0, 1e-4);
    EXPECT_LT(s.vx, p.top_speed_mps);        // governed below the top speed
    EXPECT_GT(s.vx, 0.9 * p.top_speed_mps);  // on asphalt the governor, not the power, limits
    const double w_pred = predicted_steady_omega(p, soil_by_name("asphalt"), throttle);
    EXPECT_NEAR(s.omega_l, w_pred, 1e-3 * w_pred);
    EXPECT_NEAR(s.vx, p.sprocket_radius_m * w_pred, 2e-3 * s.vx);
    EXPECT_NEAR(s.thrust_l + s.thrust_r, s.rolling_l + s.rolling_r, 1.0);  // force balance [N]
    EXPECT_LT(s.slip_l, 1e-3);                                             // asphalt hardly slips
    EXPECT_GT(s.slip_l, 0.0);
    EXPECT_NEAR(s.pose.y, 2500.0, 1e-9);  // straight
  }
}

TEST(Plant, MudSlipsMoreAndIsSlowerThanAsphalt) {
  Rig asphalt(flat("asphalt"));
  Rig mud(flat("mud"));
  for (Rig* r : {&asphalt, &mud}) {
    r->plant.reset({100.0, 2500.0, 0.0}, Gear::kForward);
    r->plant.command(drive(1.0));
  }
  // Same command, early in the acceleration: far more slip on mud.
  asphalt.run(3.0);
  mud.run(3.0);
  EXPECT_GT(mud.plant.state().slip_l, 0.1);
  EXPECT_GT(mud.plant.state().slip_l, 50.0 * asphalt.plant.state().slip_l);
  asphalt.run(147.0);
  mud.run(147.0);
  const PlantState& a = asphalt.plant.state();
  const PlantState& m = mud.plant.state();
  EXPECT_NEAR(m.ax, 0.0, 1e-3);
  EXPECT_LT(m.vx, a.vx - 3.0);
  EXPECT_GT(m.slip_l, 20.0 * a.slip_l);
  EXPECT_GT(m.slip_l, 0.02);
  // On mud the engine's power is the limit: T w_mean = P at full throttle below the governor.
  const VehicleParams& p = mud.plant.params();
  const double omega_mean = 0.5 * (m.omega_l + m.omega_r);
  EXPECT_LT(p.sprocket_radius_m * omega_mean, 0.9 * p.top_speed_mps);
  EXPECT_NEAR(m.drive_torque * omega_mean, p.engine_power_w, 1e-3 * p.engine_power_w);
  // And the sprockets are in balance: T/2 = d w + r F.
  EXPECT_NEAR(0.5 * m.drive_torque,
              p.driveline_drag_nm_per_radps * m.omega_l + p.sprocket_radius_m * m.thrust_l,
              1e-3 * m.drive_torque);
  // The thrust follows the slip law at the reported slip.
  const Soil& soil = soil_by_name("mud");
  EXPECT_NEAR(m.thrust_l,
              track_thrust(soil, m.slip_l, m.normal_load_l, p.track_width_m * p.contact_length_m,
                           p.contact_length_m),
              2e-3 * m.thrust_l);
}

TEST(Plant, AHillSlowsTheClimb) {
  for (const std::string soil : {"asphalt", "mud"}) {
    SCOPED_TRACE(soil);
    WorldSpec hill = flat(soil);
    hill.hills.push_back({300.0, 2500.0, 10.0, 100.0});  // steepest 9 deg at x = 250
    Rig up(hill);
    Rig level(flat(soil));
    double v_up = 0.0, v_level = 0.0, pitch_up = 0.0;
    for (Rig* r : {&up, &level}) {
      r->plant.reset({100.0, 2500.0, 0.0}, Gear::kForward);
      r->plant.command(drive(1.0));
      while (r->plant.state().pose.x < 250.0 && r->plant.state().t < 200.0) r->plant.step(kDt);
    }
    v_up = up.plant.state().vx;
    v_level = level.plant.state().vx;
    pitch_up = up.plant.state().pitch;
    EXPECT_NEAR(pitch_up, -std::atan(10.0 * kPi / 200.0), 1e-3);  // nose up on the climb
    EXPECT_LT(v_up, v_level - 1.0);
    EXPECT_GT(up.plant.state().t, level.plant.state().t);
  }
}

TEST(Plant, BrakingOneTrackTurnsTowardsIt) {
  auto turn = [](double brake_l, double brake_r) {
    auto rig = std::make_unique<Rig>(flat("asphalt"));
    rig->plant.reset({100.0, 2500.0, 0.0}, Gear::kForward);
    rig->plant.command(drive(0.6));
    rig->run(10.0);
    rig->plant.command(drive(0.6, brake_l, brake_r));
    rig->run(5.0);
    return rig;
  };
  const auto straight = turn(0.0, 0.0);
  const auto left = turn(0.4, 0.0);
  const auto right = turn(0.0, 0.4);
  const auto harder = turn(0.6, 0.0);
  EXPECT_NEAR(straight->plant.state().pose.yaw, 0.0, 1e-12);
  EXPECT_GT(left->plant.state().wz, 0.1);  // counter-clockwise, to the left
  EXPECT_GT(left->plant.state().pose.yaw, 0.5);
  EXPECT_GT(left->plant.state().pose.y, 2500.0 + 5.0);
  EXPECT_LT(left->plant.state().vx, straight->plant.state().vx - 2.0);              // and slower
  EXPECT_NEAR(right->plant.state().pose.yaw, -left->plant.state().pose.yaw, 1e-9);  // mirror
  EXPECT_NEAR(right->plant.state().pose.y - 2500.0, -(left->plant.state().pose.y - 2500.0), 1e-6);
  // A tighter turn costs more forward speed (the lateral resistance moment).
  EXPECT_GT(harder->plant.state().wz, left->plant.state().wz);
  EXPECT_LT(harder->plant.state().vx, left->plant.state().vx);
  EXPECT_GT(left->plant.state().turn_moment, 0.0);  // opposes the positive yaw rate
  // The braked track is pulled by the ground (negative thrust), the other one pushes.
  EXPECT_LT(left->plant.state().thrust_l, 0.0);
  EXPECT_GT(left->plant.state().thrust_r, 0.0);
}

TEST(Plant, ReportedSlipIsTheSeedDefinition) {
  Rig rig(flat("mud"));
  const VehicleParams& p = rig.plant.params();
  rig.plant.reset({100.0, 2500.0, 0.0}, Gear::kForward);
  rig.plant.command(drive(1.0, 0.15, 0.0));
  int checked = 0, braking_checked = 0;
  for (int i = 0; i < 20000; ++i) {
    if (i == 12000) rig.plant.command(drive(0.0, 1.0, 0.6));
    rig.plant.step(kDt);
    const PlantState& s = rig.plant.state();
    ASSERT_NEAR(s.v_l, p.sprocket_radius_m * s.omega_l, 1e-12);
    ASSERT_NEAR(s.v_ground_l, s.vx - s.wz * 0.5 * p.track_gauge_m, 1e-12);
    ASSERT_NEAR(s.v_ground_r, s.vx + s.wz * 0.5 * p.track_gauge_m, 1e-12);
    if (std::fabs(s.v_l) >= 0.1 && std::fabs(s.v_r) >= 0.1 && std::fabs(s.vx) >= 0.1) {
      ASSERT_NEAR(s.slip_l, std::clamp((s.v_l - s.v_ground_l) / s.v_l, -1.0, 1.0), 1e-12);
      ASSERT_NEAR(s.slip_r, std::clamp((s.v_r - s.v_ground_r) / s.v_r, -1.0, 1.0), 1e-12);
      ASSERT_NEAR(s.slip_s, s.vy / s.vx, 1e-12);
      ++checked;
      if (i > 12500) {             // after the brake lag
        ASSERT_LT(s.slip_l, 0.0);  // braking: the track is slower than the ground
        ++braking_checked;
      } else if (i > 500 && i < 12000) {
        ASSERT_GT(s.slip_r, 0.0);  // driving
      }
    }
    if (std::fabs(s.v_l) < 0.1) {
      ASSERT_EQ(s.slip_l, 0.0);
    }
  }
  EXPECT_GT(checked, 10000);
  EXPECT_GT(braking_checked, 100);
}

TEST(Plant, GearChangeOnlyNearStandstill) {
  Rig rig(flat("asphalt"));
  rig.plant.reset({100.0, 2500.0, 0.0}, Gear::kNeutral);
  rig.plant.command(drive(0.5, 0.0, 0.0, Gear::kForward));
  EXPECT_EQ(rig.plant.state().gear, Gear::kForward);  // at rest: accepted at once
  rig.run(5.0);
  ASSERT_GT(rig.plant.state().vx, 3.0);
  rig.plant.command(drive(0.5, 0.0, 0.0, Gear::kReverse));
  EXPECT_EQ(rig.plant.state().gear, Gear::kForward);  // refused at speed
  rig.run(1.0);
  EXPECT_EQ(rig.plant.state().gear, Gear::kForward);
  EXPECT_GT(rig.plant.state().drive_torque, 0.0);
  // Braking with the reverse request held: it engages once below shift_max_speed_mps.
  rig.plant.command(drive(0.0, 1.0, 1.0, Gear::kReverse));
  double vx_at_engage = -1.0;
  for (int i = 0; i < 20000 && rig.plant.state().gear != Gear::kReverse; ++i) {
    rig.plant.step(kDt);
    vx_at_engage = rig.plant.state().vx;
  }
  EXPECT_EQ(rig.plant.state().gear, Gear::kReverse);
  EXPECT_LT(std::fabs(vx_at_engage), rig.plant.params().shift_max_speed_mps);
}

TEST(Plant, NeutralGivesNoDriveAndReverseDrivesBackwards) {
  Rig n(flat("asphalt"));
  n.plant.reset({100.0, 2500.0, 0.0}, Gear::kNeutral);
  n.plant.command(drive(1.0, 0.0, 0.0, Gear::kNeutral));
  n.run(10.0);
  EXPECT_EQ(n.plant.state().drive_torque, 0.0);
  EXPECT_EQ(n.plant.state().vx, 0.0);

  Rig r(flat("asphalt"));
  const VehicleParams& p = r.plant.params();
  r.plant.reset({100.0, 2500.0, 0.0}, Gear::kReverse);
  r.plant.command(drive(1.0, 0.0, 0.0, Gear::kReverse));
  r.run(30.0);
  const PlantState& s = r.plant.state();
  EXPECT_LT(s.drive_torque, 0.0);
  EXPECT_LT(s.vx, -0.9 * p.reverse_speed_mps);  // governed at the reverse speed
  EXPECT_GT(s.vx, -p.reverse_speed_mps);
  EXPECT_LT(s.pose.x, 100.0 - 50.0);
  EXPECT_NEAR(s.pose.yaw, 0.0, 1e-12);
}

TEST(Plant, ThrottleDeadBandAndLag) {
  Rig rig(flat("asphalt"));
  const VehicleParams& p = rig.plant.params();
  rig.plant.reset({100.0, 2500.0, 0.0}, Gear::kForward);
  rig.plant.command(drive(0.9 * p.throttle_deadband));
  rig.run(2.0);
  EXPECT_EQ(rig.plant.state().drive_torque, 0.0);
  EXPECT_EQ(rig.plant.state().vx, 0.0);
  // Full throttle from idle: after one time constant the torque is at 1 - 1/e of its maximum
  // (still torque-limited at low speed).
  rig.plant.command(drive(1.0));
  rig.run(p.throttle_lag_s);
  EXPECT_NEAR(rig.plant.state().drive_torque, (1.0 - std::exp(-1.0)) * p.max_drive_torque_nm,
              1e-3 * p.max_drive_torque_nm);
}

TEST(Plant, BrakeDeadBandBacklashAndLag) {
  Rig rig(flat("asphalt"));
  const VehicleParams& p = rig.plant.params();
  rig.plant.reset({100.0, 2500.0, 0.0}, Gear::kForward);
  const double db = p.brake_deadband, h = 0.5 * p.brake_hysteresis;
  auto after_db = [&](double u) { return (u - db) / (1.0 - db); };
  rig.plant.command(drive(0.0, 0.9 * db, 0.0));
  rig.plant.step(kDt);
  EXPECT_EQ(rig.plant.state().brake_cmd_l, 0.0);  // dead-band
  rig.plant.command(drive(0.0, 0.6, 0.0));
  rig.plant.step(kDt);
  const double up = after_db(0.6) - h;  // rising: lags by half the band
  EXPECT_NEAR(rig.plant.state().brake_cmd_l, up, 1e-12);
  rig.plant.command(drive(0.0, 0.59, 0.0));  // back by less than the band: no change
  rig.plant.step(kDt);
  EXPECT_NEAR(rig.plant.state().brake_cmd_l, up, 1e-12);
  rig.plant.command(drive(0.0, 0.57, 0.0));  // further: follows from above
  rig.plant.step(kDt);
  EXPECT_NEAR(rig.plant.state().brake_cmd_l, after_db(0.57) + h, 1e-12);
  rig.plant.command(drive(0.0, 1.0, 0.0));  // the end stop takes up the play
  rig.plant.step(kDt);
  EXPECT_EQ(rig.plant.state().brake_cmd_l, 1.0);
  // Lag: release fully, then apply fully; after one time constant 1 - 1/e of the capacity.
  rig.plant.command(drive(0.0, 0.0, 0.0));
  rig.run(3.0);
  EXPECT_LT(rig.plant.state().brake_torque_l, 1e-3 * p.max_brake_torque_nm);
  rig.plant.command(drive(0.0, 1.0, 0.0));
  rig.run(p.brake_lag_s);
  EXPECT_NEAR(rig.plant.state().brake_torque_l, (1.0 - std::exp(-1.0)) * p.max_brake_torque_nm,
              3e-3 * p.max_brake_torque_nm);
  EXPECT_LT(rig.plant.state().brake_torque_r, 1e-3 * p.max_brake_torque_nm);
}

TEST(Plant, NanCommandMeansIdleAndFullBrakes) {
  Rig rig(flat("asphalt"));
  rig.plant.reset({100.0, 2500.0, 0.0}, Gear::kForward);
  rig.plant.command(drive(1.0));
  rig.run(5.0);
  ASSERT_GT(rig.plant.state().vx, 3.0);
  const double nan = std::nan("");
  rig.plant.command({nan, nan, nan, Gear::kForward});
  rig.run(10.0);
  const PlantState& s = rig.plant.state();
  EXPECT_EQ(s.brake_cmd_l, 1.0);
  EXPECT_EQ(s.brake_cmd_r, 1.0);
  EXPECT_LT(std::fabs(s.drive_torque), 1e-6 * rig.plant.params().max_drive_torque_nm);
  EXPECT_LT(std::fabs(s.vx), 0.01);
  EXPECT_TRUE(all_finite(s));
}

TEST(Plant, GradeAndInertiaWhenRollingBackFreely) {
  Rig rig(steep_hill());
  const VehicleParams& p = rig.plant.params();
  rig.plant.reset({425.0, 500.0, 0.0}, Gear::kNeutral);  // facing uphill on a 17 deg slope
  rig.plant.command(drive(0.0, 0.0, 0.0, Gear::kNeutral));
  rig.run(1.0);
  const double pitch = rig.plant.state().pitch;
  rig.plant.step(kDt);
  const PlantState& s = rig.plant.state();
  EXPECT_LT(s.vx, -1.0);  // rolls back down
  // Rolling without slip: a (m + 2J/r^2) = m g sin(pitch) - R_l - R_r - 2 d v / r^2.
  const double r = p.sprocket_radius_m;
  const double m_eff = p.mass_kg + 2.0 * p.sprocket_inertia / (r * r);
  const double expected = (p.mass_kg * kGravity * std::sin(pitch) - s.rolling_l - s.rolling_r -
                           2.0 * p.driveline_drag_nm_per_radps * s.vx / (r * r)) /
                          m_eff;
  EXPECT_NEAR(s.ax, expected, 0.01 * std::fabs(expected));
  EXPECT_LT(s.ax, -1.5);
}

TEST(Plant, SideSlopeShiftsLoadAndPushesDownhill) {
  Rig rig(steep_hill());
  const VehicleParams& p = rig.plant.params();
  rig.plant.reset({425.0, 500.0, 0.5 * kPi}, Gear::kNeutral);  // facing north: hill on the right
  rig.run(1.0);
  const PlantState& s = rig.plant.state();
  EXPECT_LT(s.roll, -0.25);  // right side up
  const double mg = p.mass_kg * kGravity;
  EXPECT_NEAR(s.normal_load_l - s.normal_load_r,
              -2.0 * mg * p.cg_height_m * std::sin(s.roll) / p.track_gauge_m, 1.0);
  EXPECT_NEAR(s.normal_load_l + s.normal_load_r, mg * std::cos(s.roll) * std::cos(s.pitch), 1.0);
  EXPECT_GT(s.vy, 0.0);  // creeps to the left, which is downhill
  EXPECT_LT(s.vy, 0.02);
}

class StandstillOnSlope : public ::testing::TestWithParam<double> {};

TEST_P(StandstillOnSlope, FullBrakesHoldWithSmallBoundedCreep) {
  // 17.4 deg slopes, except mud: its lateral resistance mu_t = 0.3 cannot hold a vehicle
  // across a slope steeper than atan(0.3) = 16.7 deg (see SlidesOffASideSlopeSteeperThanMuT);
  // 20 m gives 11.8 deg.
  for (const std::string soil : {"asphalt", "sandy_loam", "mud", "heavy_clay"}) {
    SCOPED_TRACE(soil);
    Rig rig(steep_hill(soil, soil == "mud" ? 20.0 : 30.0));
    rig.plant.reset({425.0, 500.0, GetParam()}, Gear::kForward);
    // Parked in gear: idle throttle, full brakes (the safe command).
    rig.plant.command(DbwCommand::safe_stop(Gear::kForward));
    double vmax = 0.0, vmin_late = 1e9, vmax_late = -1e9;
    for (int i = 0; i < 60000; ++i) {
      rig.plant.step(kDt);
      const PlantState& s = rig.plant.state();
      ASSERT_TRUE(all_finite(s)) << "step " << i;
      const double speed = std::hypot(s.vx, s.vy);
      if (i > 1000) vmax = std::max(vmax, speed);
      if (i > 50000) {
        vmin_late = std::min(vmin_late, s.vx);
        vmax_late = std::max(vmax_late, s.vx);
      }
    }
    const PlantState& s = rig.plant.state();
    // Creep of the regularised brake (along the slope, ~1-3 mm/s) and of the regularised
    // lateral friction (across it, ~4-9 mm/s): small and bounded.
    const bool along_slope = std::fabs(std::sin(GetParam())) < 1e-6;
    EXPECT_LT(vmax, along_slope ? 0.003 : 0.01);
    EXPECT_LT(std::fabs(s.omega_l), 0.01);
    EXPECT_LT(std::hypot(s.pose.x - 425.0, s.pose.y - 500.0), along_slope ? 0.2 : 0.6);
    EXPECT_LT(vmax_late - vmin_late, 1e-4);  // no oscillation
  }
}

TEST(Plant, SlidesOffASideSlopeSteeperThanMuT) {
  Rig rig(steep_hill("mud"));  // tan(17.4 deg) = 0.31 > mu_t = 0.3
  rig.plant.reset({425.0, 500.0, 0.5 * kPi}, Gear::kForward);
  rig.run(10.0);
  EXPECT_GT(rig.plant.state().vy, 0.1);  // sliding sideways, downhill (to the left)
  EXPECT_TRUE(all_finite(rig.plant.state()));
}

TEST(Plant, LockedTracksHoldAgainstTheEngine) {
  // Full throttle against full brakes: T/2 = 18 kN m per sprocket < 25 kN m of brake capacity,
  // on flat ground and facing up a gentle slope.
  WorldSpec gentle = flat("sandy_loam");
  gentle.hills.push_back({500.0, 500.0, 10.0, 200.0});  // 4.5 deg at r = 100 m
  for (const Pose2& start : {Pose2{100.0, 100.0, 0.0}, Pose2{400.0, 500.0, 0.0}}) {
    Rig rig(gentle);
    rig.plant.reset(start, Gear::kForward);
    rig.plant.command(drive(1.0, 1.0, 1.0));
    double vmax = 0.0;
    for (int i = 0; i < 30000; ++i) {
      rig.plant.step(kDt);
      ASSERT_TRUE(all_finite(rig.plant.state()));
      vmax = std::max(vmax, std::fabs(rig.plant.state().vx));
    }
    const PlantState& s = rig.plant.state();
    EXPECT_NEAR(s.drive_torque, rig.plant.params().max_drive_torque_nm, 1.0);
    EXPECT_LT(vmax, 0.01);
    EXPECT_LT(std::hypot(s.pose.x - start.x, s.pose.y - start.y), 0.3);
  }
  // One track locked, the other driven: the vehicle pivots or creeps, but stays finite.
  Rig pivot(flat("asphalt"));
  pivot.plant.reset({100.0, 100.0, 0.0}, Gear::kForward);
  pivot.plant.command(drive(1.0, 1.0, 0.0));
  for (int i = 0; i < 20000; ++i) {
    pivot.plant.step(kDt);
    ASSERT_TRUE(all_finite(pivot.plant.state()));
  }
  EXPECT_LT(std::fabs(pivot.plant.state().omega_l), 0.05);  // the braked sprocket holds
}

INSTANTIATE_TEST_SUITE_P(Headings, StandstillOnSlope, ::testing::Values(0.0, kPi, 0.5 * kPi, 0.8));

TEST(Plant, StepSizeConvergence) {
  // The same manoeuvre at 1 ms and at 0.1 ms: a first-order scheme agrees to O(dt).
  auto run = [](double dt) {
    auto rig = std::make_unique<Rig>(steep_hill("mud"));
    rig->plant.reset({400.0, 460.0, 0.3}, Gear::kForward);
    rig->plant.command(drive(1.0, 0.3, 0.0));
    rig->run(6.0, dt);
    rig->plant.command(drive(0.3, 0.0, 0.8));
    rig->run(6.0, dt);
    return rig->plant.state();
  };
  const PlantState a = run(1e-3), b = run(1e-4);
  EXPECT_NEAR(a.pose.x, b.pose.x, 0.05);
  EXPECT_NEAR(a.pose.y, b.pose.y, 0.05);
  EXPECT_NEAR(a.pose.yaw, b.pose.yaw, 2e-3);
  EXPECT_NEAR(a.vx, b.vx, 0.01);
  EXPECT_NEAR(a.slip_l, b.slip_l, 2e-3);
}

TEST(Plant, LongRandomCommandRunStaysFiniteAndBounded) {
  WorldSpec spec = flat("sandy_loam");
  spec.size_m = Vec2(600.0, 600.0);
  spec.hills.push_back({300.0, 300.0, 15.0, 120.0});
  spec.hills.push_back({200.0, 380.0, -6.0, 50.0});
  spec.regions.push_back({"mud", {Vec2(250, 250), Vec2(350, 250), Vec2(350, 350)}});
  spec.regions.push_back({"asphalt", {Vec2(0, 280), Vec2(600, 280), Vec2(600, 320), Vec2(0, 320)}});
  spec.regions.push_back({"dry_sand", {Vec2(150, 150), Vec2(300, 150), Vec2(300, 300)}});
  Rig rig(spec);
  const VehicleParams& p = rig.plant.params();
  rig.plant.reset({300.0, 200.0, 1.0}, Gear::kForward);
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> u(0.0, 1.0);
  const Gear gears[] = {Gear::kReverse, Gear::kNeutral, Gear::kForward, Gear::kForward};
  double max_speed = 0.0, max_wz = 0.0;
  for (int i = 0; i < 300000; ++i) {
    if (i % 200 == 0) {
      DbwCommand c{u(rng), u(rng) < 0.6 ? 0.0 : u(rng), u(rng) < 0.6 ? 0.0 : u(rng),
                   gears[static_cast<int>(u(rng) * 3.999)]};
      if (u(rng) < 0.01) c.throttle = std::nan("");
      rig.plant.command(c);
    }
    rig.plant.step(i % 7 == 0 ? 0.0005 : kDt);  // uneven steps too
    const PlantState& s = rig.plant.state();
    ASSERT_TRUE(all_finite(s)) << "step " << i;
    ASSERT_LE(std::fabs(s.slip_l), 1.0);
    ASSERT_LE(std::fabs(s.slip_r), 1.0);
    ASSERT_GE(s.normal_load_l, 0.0);
    ASSERT_GE(s.normal_load_r, 0.0);
    max_speed = std::max(max_speed, std::fabs(s.vx));
    max_wz = std::max(max_wz, std::fabs(s.wz));
    // Keep the vehicle in the arena.
    if (!rig.world.contains(Vec2(s.pose.x, s.pose.y))) {
      rig.plant.reset({300.0, 200.0, s.pose.yaw + kPi}, Gear::kForward, s.t);
    }
  }
  EXPECT_LT(max_speed, 1.05 * p.top_speed_mps);
  EXPECT_LT(max_wz, 2.0);
  EXPECT_GT(max_speed, 3.0);  // it did move
}

}  // namespace
}  // namespace vcm::sim
