// The OCP alone: each cost term's value and gradient, the dynamics' Jacobians and the Hessian of
// the Lagrangian against central finite differences.
#include <gtest/gtest.h>

#include "mpc_fixtures.hpp"
#include "vcm/core/error.hpp"

namespace vcm::mpc {
namespace {

using testing::fixture_options;
using testing::shipped_model;
using testing::straight_params;
using testing::test_trajectory;

// Relative-or-absolute closeness: |a - b| <= tol * max(1, |b|).
::testing::AssertionResult close(double a, double b, double tol) {
  if (std::abs(a - b) <= tol * std::max(1.0, std::abs(b))) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << a << " vs " << b << " (tol " << tol << ")";
}

class OcpTest : public ::testing::Test {
 protected:
  static OcpOptions options() {
    OcpOptions o = fixture_options(12);
    o.w_turn_limit = 50.0;  // the corner terms are off by default
    o.w_speed_floor = 5.0;
    return o;
  }
  OcpTest() : ocp(options(), shipped_model()) {
    p = straight_params(ocp, 0.8, 0.2, 3.0, 4.0);
    p.turn_rate_rest = 0.0;  // every yaw rate is beyond the limit
    p.turn_curvature = 0.0;
    p.speed_floor = 3.5;
    p.k_d_scale = 3.5;  // adapted track model: the derivatives must carry the scales
    p.c_d_scale = 0.6;
    p.cross_track_scale = 0.7;  // and a discounted cross-track weight
    p.yaw_slip_gain = 0.3;      // and the turn's own slip difference
    testing::add_disc_obstacle(&p, 6.0, 2.0, 1.0);
    p.corner_on[6] = 1.0;  // a corner vertex beside stage 6's reference
    p.corner_point[6] = p.ref_point[6] + Eigen::Vector2d(0.3, 0.5);
    z = ocp.pack(test_trajectory(ocp, p));
  }
  Ocp ocp;
  OcpParameters p;
  Eigen::VectorXd z;
};

TEST_F(OcpTest, EveryCostTermGradientMatchesFiniteDifferences) {
  for (CostTerm t : kAllCostTerms) {
    SCOPED_TRACE(to_string(t));
    Eigen::VectorXd g;
    const double f = ocp.cost_term(t, z, p, &g);
    EXPECT_GT(f, 0.0) << "the fixture must exercise the term";
    const double eps = 1e-6;
    for (int i = 0; i < z.size(); ++i) {
      Eigen::VectorXd zp = z, zm = z;
      zp(i) += eps;
      zm(i) -= eps;
      const double fd =
          (ocp.cost_term(t, zp, p, nullptr) - ocp.cost_term(t, zm, p, nullptr)) / (2 * eps);
      ASSERT_TRUE(close(g(i), fd, 1e-6)) << "variable " << i;
    }
  }
}

TEST_F(OcpTest, CostTermValuesByHand) {
  // One state, known numbers: cross-track = w (n.(p - r))^2 summed; here only the stage-0 state
  // differs from the reference by construction.
  OcpOptions o = fixture_options(2);
  const Ocp small(o, shipped_model());
  OcpParameters q = straight_params(small, 0.0, 0.0, 2.0, 3.0);
  Trajectory t;
  t.resize(2);
  t.states[1] << 1.0, 0.5, 0.1, 2.0, 2.0;  // y = 0.5 off, yaw 0.1 off
  t.states[2] << 2.0, -0.2, -0.05, 3.0, 3.0;
  t.inputs[0] << 0.5, 0.1, 0.0;
  t.inputs[1] << 0.6, 0.0, 0.2;
  t.slacks = {0.3, 0.0};
  const Eigen::VectorXd zz = small.pack(t);
  const double vx1 = 0.5 * (0.94 * 2.0 + 0.96 * 2.0), vx2 = 0.5 * (0.94 * 3 + 0.96 * 3);
  EXPECT_NEAR(small.cost_term(CostTerm::kCrossTrack, zz, q, nullptr),
              o.w_cross_track * (0.25 + 0.04), 1e-12);
  EXPECT_NEAR(small.cost_term(CostTerm::kHeading, zz, q, nullptr), o.w_heading * (0.01 + 0.0025),
              1e-12);
  EXPECT_NEAR(small.cost_term(CostTerm::kSpeed, zz, q, nullptr),
              o.w_speed * ((vx1 - 3) * (vx1 - 3) + (vx2 - 3) * (vx2 - 3)), 1e-12);
  EXPECT_NEAR(small.cost_term(CostTerm::kTerminal, zz, q, nullptr),
              o.w_terminal_cross_track * 0.04 + o.w_terminal_heading * 0.0025 +
                  o.w_terminal_speed * (vx2 - 3) * (vx2 - 3),
              1e-12);
  EXPECT_NEAR(small.cost_term(CostTerm::kEffort, zz, q, nullptr),
              o.w_throttle * (0.25 + 0.36) + o.w_brake * (0.01 + 0.04), 1e-12);
  // Smoothness against u_prev = (0.3, 0, 0).
  EXPECT_NEAR(small.cost_term(CostTerm::kSmoothness, zz, q, nullptr),
              o.w_dthrottle * (0.04 + 0.01) + o.w_dbrake * (0.01 + 0.01 + 0.04), 1e-12);
  EXPECT_NEAR(small.cost_term(CostTerm::kObstacle, zz, q, nullptr), o.w_obstacle * 0.09, 1e-12);
}

TEST_F(OcpTest, TurnLimitAndSpeedFloorByHand) {
  OcpOptions o = fixture_options(2);
  o.w_turn_limit = 30.0;
  o.w_speed_floor = 7.0;
  const Ocp small(o, shipped_model());
  OcpParameters q = straight_params(small, 0.0, 0.0, 2.0, 3.0);  // slips 0.06 / 0.04
  q.turn_rate_rest = 0.1;
  q.turn_curvature = 0.05;
  q.speed_floor = 3.0;
  Trajectory t;
  t.resize(2);
  t.states[1] << 1.0, 0.0, 0.0, 2.0, 3.0;  // turning left
  t.states[2] << 2.0, 0.0, 0.0, 4.0, 4.0;  // almost straight, above the floor
  const Eigen::VectorXd zz = small.pack(t);
  const double c = std::cos(q.roll) / std::cos(q.pitch);
  const double w1 = c * (0.96 * 3.0 - 0.94 * 2.0) / 2.5, v1 = 0.5 * (0.94 * 2.0 + 0.96 * 3.0);
  const double w2 = c * (0.96 * 4.0 - 0.94 * 4.0) / 2.5, v2 = 0.5 * (0.94 * 4.0 + 0.96 * 4.0);
  EXPECT_NEAR(small.yaw_rate(t.states[1], q), w1, 1e-12);
  const double e1 = w1 - 0.1 - 0.05 * v1;
  ASSERT_GT(e1, 0.0);
  ASSERT_LT(w2 - 0.1 - 0.05 * v2, 0.0);  // within the limit: no cost
  EXPECT_NEAR(small.cost_term(CostTerm::kTurnLimit, zz, q, nullptr), 30.0 * e1 * e1, 1e-12);
  // The same turn to the right costs the same.
  Trajectory r = t;
  r.states[1] << 1.0, 0.0, 0.0, 3.0 * 0.96 / 0.94, 2.0 * 0.94 / 0.96;
  EXPECT_NEAR(small.yaw_rate(r.states[1], q), -w1, 1e-12);
  const double vr = small.forward_speed(r.states[1], q);
  const double er = w1 - 0.1 - 0.05 * vr;
  EXPECT_NEAR(small.cost_term(CostTerm::kTurnLimit, small.pack(r), q, nullptr), 30.0 * er * er,
              1e-12);
  EXPECT_NEAR(small.cost_term(CostTerm::kSpeedFloor, zz, q, nullptr), 7.0 * (3.0 - v1) * (3.0 - v1),
              1e-12);
  // A floor of 0 is off.
  q.speed_floor = 0.0;
  EXPECT_EQ(small.cost_term(CostTerm::kSpeedFloor, zz, q, nullptr), 0.0);
  q.turn_curvature = -1.0;
  EXPECT_NE(q.check(2).find("turn_curvature"), std::string::npos);
}

TEST_F(OcpTest, DynamicsJacobiansMatchFiniteDifferences) {
  const Trajectory t = test_trajectory(ocp, p);
  for (int k : {0, 3, 7}) {
    const StateVec s = t.states[k];
    const InputVec u = t.inputs[k];
    StateMat a;
    InputMat b;
    ocp.step(s, u, p, &a, &b);
    const double eps = 1e-6;
    for (int j = 0; j < kNx; ++j) {
      StateVec sp = s, sm = s;
      sp(j) += eps;
      sm(j) -= eps;
      const StateVec fd = (ocp.step(sp, u, p) - ocp.step(sm, u, p)) / (2 * eps);
      for (int i = 0; i < kNx; ++i) ASSERT_TRUE(close(a(i, j), fd(i), 1e-7)) << i << "," << j;
    }
    for (int j = 0; j < kNu; ++j) {
      InputVec up = u, um = u;
      up(j) += eps;
      um(j) -= eps;
      const StateVec fd = (ocp.step(s, up, p) - ocp.step(s, um, p)) / (2 * eps);
      for (int i = 0; i < kNx; ++i) ASSERT_TRUE(close(b(i, j), fd(i), 1e-7)) << i << "," << j;
    }
  }
}

TEST_F(OcpTest, DynamicsHessianMatchesFiniteDifferencesOfTheJacobian) {
  const Trajectory t = test_trajectory(ocp, p);
  // Near standstill too, where tanh(V/v_eps) bends most.
  for (double vscale : {1.0, 0.1}) {
    StateVec s = t.states[4];
    s(3) *= vscale;
    s(4) *= vscale * 1.3;
    const InputVec u = t.inputs[4];
    const StateVec lam(0.7, -1.3, 0.4, 2.1, -0.9);
    const Eigen::Matrix<double, 8, 8> h = ocp.step_hessian(s, u, p, lam);
    EXPECT_LT((h - h.transpose()).norm(), 1e-14);
    const double eps = 1e-6;
    auto grad = [&](const StateVec& ss, const InputVec& uu) {
      StateMat a;
      InputMat b;
      ocp.step(ss, uu, p, &a, &b);
      Eigen::Matrix<double, 8, 1> g;
      g.head<5>() = a.transpose() * lam;
      g.tail<3>() = b.transpose() * lam;
      return g;
    };
    for (int j = 0; j < 8; ++j) {
      StateVec sp = s, sm = s;
      InputVec up = u, um = u;
      if (j < 5) {
        sp(j) += eps;
        sm(j) -= eps;
      } else {
        up(j - 5) += eps;
        um(j - 5) -= eps;
      }
      const Eigen::Matrix<double, 8, 1> fd = (grad(sp, up) - grad(sm, um)) / (2 * eps);
      for (int i = 0; i < 8; ++i) {
        ASSERT_TRUE(close(h(i, j), fd(i), 1e-6)) << "v x" << vscale << " " << i << "," << j;
      }
    }
  }
}

TEST_F(OcpTest, StateCostHessianMatchesFiniteDifferences) {
  const Trajectory t = test_trajectory(ocp, p);
  for (int k : {2, ocp.horizon() - 1}) {  // an inner stage and the terminal one
    const StateVec s = t.states[k + 1];
    StateMat h = StateMat::Zero();
    StateVec g0 = StateVec::Zero();
    ocp.state_cost(k, s, p, &g0, &h);
    const double eps = 1e-6;
    for (int j = 0; j < kNx; ++j) {
      StateVec sp = s, sm = s, gp = StateVec::Zero(), gm = StateVec::Zero();
      sp(j) += eps;
      sm(j) -= eps;
      ocp.state_cost(k, sp, p, &gp, nullptr);
      ocp.state_cost(k, sm, p, &gm, nullptr);
      const StateVec fd = (gp - gm) / (2 * eps);
      for (int i = 0; i < kNx; ++i) ASSERT_TRUE(close(h(i, j), fd(i), 1e-6)) << i << "," << j;
    }
  }
}

TEST_F(OcpTest, ConstraintsAreZeroOnARollout) {
  Trajectory t = test_trajectory(ocp, p);
  ocp.rollout(t.inputs, p, &t.states);
  const Eigen::VectorXd c = ocp.constraints(ocp.pack(t), p);
  for (int k = 0; k < ocp.horizon(); ++k) {
    EXPECT_LT(c.segment<kNx>(Ocp::kConPerStage * k).norm(), 1e-12) << k;
  }
}

TEST_F(OcpTest, TheTurnsSlipDifferenceGoesWithTheTrackSpeedDifference) {
  // Slips i_L = 0.06, i_R = 0.04 held; with g the yaw rate is c ((a_R - g) V_R - (a_L - g) V_L)/b:
  // each m/s of V_R - V_L turns the vehicle by (1 - g) of the held-slip model's gain, and equal
  // track speeds give the held slips' turn alone.
  OcpParameters q = p;
  const double c = std::cos(q.roll) / std::cos(q.pitch), b = 2.5;
  StateVec s;
  s << 0, 0, 0, 3.0, 3.5;
  q.yaw_slip_gain = 0.0;
  const double w0 = ocp.yaw_rate(s, q);
  EXPECT_NEAR(w0, c * (0.96 * 3.5 - 0.94 * 3.0) / b, 1e-12);
  q.yaw_slip_gain = 0.25;
  EXPECT_NEAR(ocp.yaw_rate(s, q), c * (0.71 * 3.5 - 0.69 * 3.0) / b, 1e-12);
  EXPECT_NEAR(ocp.yaw_rate(s, q), w0 - c * 0.25 * 0.5 / b, 1e-12);
  StateVec eq = s;
  eq(4) = eq(3);
  EXPECT_NEAR(ocp.yaw_rate(eq, q), c * 0.02 * 3.0 / b, 1e-12);  // independent of g
  // The dynamics integrate the same yaw rate; the forward speed does not depend on g.
  EXPECT_NEAR(ocp.step(s, InputVec(0.3, 0, 0), q)(2), ocp.options().step_s * ocp.yaw_rate(s, q),
              1e-12);
  EXPECT_EQ(ocp.forward_speed(s, q), ocp.forward_speed(s, p));
  q.yaw_slip_gain = 0.94;  // would reverse the left track's yaw coefficient
  EXPECT_NE(q.check(ocp.horizon()).find("yaw_slip_gain"), std::string::npos);
  q.yaw_slip_gain = -0.1;
  EXPECT_NE(q.check(ocp.horizon()).find("yaw_slip_gain"), std::string::npos);
}

TEST_F(OcpTest, ModelTurnsCounterClockwiseWhenBrakingTheLeftTrack) {
  // REP-103: braking the left track (open differential) speeds the right one up: yaw grows.
  StateVec s;
  s << 0, 0, 0, 4, 4;
  StateVec s1 = s;
  for (int k = 0; k < 20; ++k) s1 = ocp.step(s1, InputVec(0.4, 0.6, 0.0), p);
  EXPECT_GT(s1(4) - s1(3), 0.1);
  EXPECT_GT(s1(2), 0.05);
  // Throttle alone accelerates, brakes decelerate.
  StateVec a = s, b = s;
  for (int k = 0; k < 10; ++k) {
    a = ocp.step(a, InputVec(1.0, 0, 0), p);
    b = ocp.step(b, InputVec(0.0, 0.8, 0.8), p);
  }
  EXPECT_GT(a(3), 4.5);
  EXPECT_LT(b(3), 1.5);
}

TEST_F(OcpTest, TrackModelScalesActOnTheDifferenceModelOnly) {
  StateVec s;
  s << 0, 0, 0, 3.0, 3.6;  // D = 0.6 m/s
  const InputVec u(0.5, 0.4, 0.1);
  const TrackModel& m = ocp.model();
  const double sg = std::tanh(3.3 / m.v_eps);
  const Eigen::Vector2d f1 = ocp.track_model_rates(s, u);
  const Eigen::Vector2d f2 = ocp.track_model_rates(s, u, 3.0, 0.5);
  EXPECT_DOUBLE_EQ(f1(0), f2(0));  // the mean-speed model is not scaled
  EXPECT_NEAR(f1(1), m.k_d * 0.3 * sg - m.c_d * 0.6, 1e-12);
  EXPECT_NEAR(f2(1), 3.0 * m.k_d * 0.3 * sg - 0.5 * m.c_d * 0.6, 1e-12);
  // step() uses them: the D increment over one stage is the scaled rate.
  OcpParameters q = p;
  q.k_d_scale = 3.0;
  q.c_d_scale = 0.5;
  const StateVec n = ocp.step(s, u, q);
  EXPECT_NEAR((n(4) - n(3)) - (s(4) - s(3)), ocp.options().step_s * f2(1), 1e-12);
  q.k_d_scale = 0.0;
  EXPECT_NE(q.check(ocp.horizon()).find("k_d_scale"), std::string::npos);
  q.k_d_scale = 1.0;
  q.c_d_scale = std::nan("");
  EXPECT_NE(q.check(ocp.horizon()).find("c_d_scale"), std::string::npos);
}

TEST_F(OcpTest, CrossTrackScaleScalesTheCrossTrackTermsOnly) {
  OcpParameters q = p;
  q.cross_track_scale = 0.4;
  const double ct = ocp.cost_term(CostTerm::kCrossTrack, z, p, nullptr);
  ASSERT_GT(ct, 1e-3);
  EXPECT_NEAR(ocp.cost_term(CostTerm::kCrossTrack, z, q, nullptr), 0.4 / 0.7 * ct, 1e-12 * ct);
  EXPECT_DOUBLE_EQ(ocp.cost_term(CostTerm::kHeading, z, q, nullptr),
                   ocp.cost_term(CostTerm::kHeading, z, p, nullptr));
  q.cross_track_scale = 1.5;
  EXPECT_NE(q.check(ocp.horizon()).find("cross_track_scale"), std::string::npos);
}

TEST(OcpOptions, BadFieldsAreNamed) {
  OcpOptions o;
  o.horizon = 1;
  try {
    o.validate();
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("horizon"), std::string::npos);
  }
  TrackModel m;
  m.k_b = -1;
  EXPECT_THROW(m.validate(), std::invalid_argument);
  EXPECT_THROW(load_track_model(std::string(VCM_SOURCE_DIR) + "/config/controllers/rule.yaml"),
               ConfigError);
}

}  // namespace
}  // namespace vcm::mpc
