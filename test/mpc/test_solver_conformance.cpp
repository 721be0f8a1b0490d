// Conformance suite of the MPC backends (TEST_P over "ipopt" and "nlopt") on the same OCP
// fixtures: convergence, bounds and rate limits, agreement between the backends, a start far
// from the path, an infeasible obstacle configuration, the time budget, warm starts.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <thread>
#include <vector>

#include "mpc_fixtures.hpp"

namespace vcm::mpc {
namespace {

using testing::fixture_options;
using testing::shipped_model;
using testing::straight_params;

// Agreement tolerance between backends: first input within 0.03 (3 % of the demand range) and
// cost within 2 % (SLSQP stops on a relative tolerance, Ipopt on the KKT error).
constexpr double kInputAgreement = 0.03;
constexpr double kCostAgreement = 0.02;

class SolverConformance : public ::testing::TestWithParam<std::string> {
 protected:
  SolverConformance() : ocp(fixture_options(20), shipped_model()) {
    SolverOptions so;
    so.time_budget_s = 2.0;  // generous: these tests check solutions, not speed
    so.max_iterations = 200;
    solver = make_solver(GetParam(), ocp, so);
  }
  Ocp ocp;
  std::unique_ptr<MpcSolver> solver;

  void expect_feasible(const SolveResult& r, const OcpParameters& p) {
    const OcpOptions& o = ocp.options();
    const double tol = 1e-6;
    ASSERT_EQ(r.solution.inputs.size(), static_cast<size_t>(ocp.horizon()));
    for (int k = 0; k < ocp.horizon(); ++k) {
      const InputVec& u = r.solution.inputs[k];
      const InputVec& ub = k == 0 ? p.u_prev : r.solution.inputs[k - 1];
      for (int j = 0; j < kNu; ++j) {
        EXPECT_GE(u(j), -tol) << k;
        EXPECT_LE(u(j), 1.0 + tol) << k;
        const double lim = (j == 0 ? o.rate_throttle_per_s : o.rate_brake_per_s) * o.step_s;
        EXPECT_LE(std::abs(u(j) - ub(j)), lim + 1e-5) << "rate, stage " << k << " input " << j;
      }
      EXPECT_LE(ocp.forward_speed(r.solution.states[k + 1], p), ocp.speed_limit(k, p) + 1e-4)
          << "speed limit, stage " << k;
    }
    // The states are the rollout of the inputs (multiple shooting closes its gaps).
    std::vector<StateVec> roll;
    ocp.rollout(r.solution.inputs, p, &roll);
    for (int k = 0; k <= ocp.horizon(); ++k) {
      EXPECT_LT((roll[k] - r.solution.states[k]).norm(), 1e-5) << "defect at stage " << k;
    }
  }
};

TEST_P(SolverConformance, ConvergesOnTheNominalFixture) {
  const OcpParameters p = straight_params(ocp, 0.5, 0.05, 3.0, 4.0);
  const SolveResult r = solver->solve(p, nullptr);
  ASSERT_TRUE(converged(r.status)) << r.brief();
  expect_feasible(r, p);
  // The solution turns towards the path (clockwise: the vehicle is left of it, heading away)
  // and keeps the speed near 4 m/s. (Skid steering by braking is slow: over the 2 s horizon the
  // yaw turns, the offset is not yet removed.)
  EXPECT_LT(r.solution.states.back()(2), 0.05 - 0.02);
  EXPECT_GT(r.solution.inputs[0](2), r.solution.inputs[0](1)) << "right track braked";
  EXPECT_NEAR(ocp.forward_speed(r.solution.states.back(), p), 4.0, 0.8);
  EXPECT_GT(r.iterations, 0);
}

TEST_P(SolverConformance, BackendsAgree) {
  SolverOptions so;
  so.time_budget_s = 2.0;
  so.max_iterations = 300;
  so.tolerance = 1e-8;
  auto other = make_solver(GetParam() == "ipopt" ? "nlopt" : "ipopt", ocp, so);
  for (double y0 : {0.5, -1.5}) {
    SCOPED_TRACE(y0);
    OcpParameters p = straight_params(ocp, y0, 0.1, 3.0, 4.5);
    const SolveResult a = solver->solve(p, nullptr), b = other->solve(p, nullptr);
    ASSERT_TRUE(converged(a.status)) << a.brief();
    ASSERT_TRUE(converged(b.status)) << b.brief();
    for (int j = 0; j < kNu; ++j) {
      EXPECT_NEAR(a.solution.inputs[0](j), b.solution.inputs[0](j), kInputAgreement) << j;
    }
    EXPECT_NEAR(a.cost, b.cost, kCostAgreement * std::abs(b.cost))
        << a.brief() << " / " << b.brief();
  }
}

TEST_P(SolverConformance, SolversOnSeveralThreadsGiveTheSolutionsOfOneAlone) {
  // Two controllers' solvers in one process (an A/B rig, a solve ahead): Ipopt's MUMPS is not
  // reentrant, so solve() runs one backend at a time; each still gets its own solution.
  const OcpParameters pa = straight_params(ocp, 0.5, 0.05, 3.0, 4.0);
  const OcpParameters pb = straight_params(ocp, -1.0, -0.1, 2.5, 3.5);
  const SolveResult ra = solver->solve(pa, nullptr), rb = solver->solve(pb, nullptr);
  ASSERT_TRUE(converged(ra.status)) << ra.brief();
  ASSERT_TRUE(converged(rb.status)) << rb.brief();
  SolverOptions so;
  so.time_budget_s = 10.0;  // waiting for the other threads' solves counts against it
  so.max_iterations = 200;
  constexpr int kThreads = 3, kSolves = 4;
  std::vector<std::unique_ptr<MpcSolver>> solvers;
  for (int i = 0; i < kThreads; ++i) solvers.push_back(make_solver(GetParam(), ocp, so));
  std::vector<std::vector<SolveResult>> out(kThreads);
  std::vector<std::thread> threads;
  for (int i = 0; i < kThreads; ++i) {
    threads.emplace_back([&, i] {
      for (int k = 0; k < kSolves; ++k)
        out[i].push_back(solvers[i]->solve(k % 2 ? pb : pa, nullptr));
    });
  }
  for (auto& t : threads) t.join();
  for (int i = 0; i < kThreads; ++i) {
    for (int k = 0; k < kSolves; ++k) {
      const SolveResult& r = out[i][k];
      const SolveResult& ref = k % 2 ? rb : ra;
      ASSERT_TRUE(converged(r.status)) << i << " " << k << " " << r.brief();
      EXPECT_EQ(r.iterations, ref.iterations) << i << " " << k;
      for (int j = 0; j < kNu; ++j) {
        EXPECT_NEAR(r.solution.inputs[0](j), ref.solution.inputs[0](j), 1e-9) << i << " " << k;
      }
    }
  }
}

TEST_P(SolverConformance, AfterResetASolveIsANewSolversBitForBit) {
  // What a backend keeps between solves (Ipopt: MUMPS's analysis of the first) goes with
  // reset(): a controller's reset() must make it act as a new one.
  const OcpParameters pa = straight_params(ocp, 0.5, 0.05, 3.0, 4.0);
  OcpParameters pb = straight_params(ocp, -1.0, -0.1, 2.5, 3.5);
  pb.yaw_slip_gain = 0.3;
  ASSERT_TRUE(converged(solver->solve(pa, nullptr).status));
  solver->reset();
  SolverOptions so;
  so.time_budget_s = 2.0;
  so.max_iterations = 200;
  const SolveResult used = solver->solve(pb, nullptr);
  const SolveResult fresh = make_solver(GetParam(), ocp, so)->solve(pb, nullptr);
  ASSERT_TRUE(converged(fresh.status)) << fresh.brief();
  EXPECT_EQ(used.iterations, fresh.iterations);
  for (int k = 0; k < ocp.horizon(); ++k) {
    for (int j = 0; j < kNu; ++j) {
      EXPECT_EQ(used.solution.inputs[k](j), fresh.solution.inputs[k](j)) << k << " " << j;
    }
  }
}

TEST_P(SolverConformance, StartFarFromThePathConverges) {
  // 8 m left of the path, heading 60 degrees away from it, at rest.
  const OcpParameters p = straight_params(ocp, 8.0, deg_to_rad(60.0), 0.0, 4.0);
  const SolveResult r = solver->solve(p, nullptr);
  ASSERT_TRUE(converged(r.status)) << r.brief();
  expect_feasible(r, p);
  // From rest it must first gain speed to steer (the tracks' differential acts through
  // tanh(V/v_eps)): the plan ends moving.
  EXPECT_GT(ocp.forward_speed(r.solution.states.back(), p), 0.1);
}

TEST_P(SolverConformance, InfeasibleObstacleGivesAStatusNotAnException) {
  // The vehicle is already inside an obstacle's clearance disc and surrounded: the soft
  // constraint cannot be met; the solver returns a status and the slack says by how much.
  OcpParameters p = straight_params(ocp, 0.0, 0.0, 3.0, 4.0);
  for (int k = 0; k < ocp.horizon(); ++k) {
    p.obs_distance[k] = 0.2;                        // within 0.2 m of an obstacle everywhere
    p.obs_gradient[k] = Eigen::Vector2d(0.0, 0.0);  // and no direction that helps
    p.obs_point[k] = p.ref_point[k];
  }
  SolveResult r;
  EXPECT_NO_THROW(r = solver->solve(p, nullptr));
  EXPECT_NE(r.status, SolveStatus::kInvalidInput);
  EXPECT_NEAR(r.max_slack_m, ocp.options().clearance_m - 0.2, 1e-3) << r.brief();
  // Bad numbers are a status too.
  p.obs_distance[3] = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NO_THROW(r = solver->solve(p, nullptr));
  EXPECT_EQ(r.status, SolveStatus::kInvalidInput);
  EXPECT_FALSE(r.message.empty());
}

TEST_P(SolverConformance, ObstacleAheadIsAvoided) {
  OcpParameters p = straight_params(ocp, 0.0, 0.0, 4.0, 4.0);
  testing::add_disc_obstacle(&p, 6.0, -0.8, 1.0);  // just right of the path, 6 m ahead
  const SolveResult r = solver->solve(p, nullptr);
  ASSERT_TRUE(converged(r.status)) << r.brief();
  // It moves left (y > 0) past the obstacle; the remaining slack is small.
  double ymax = 0.0;
  for (const auto& s : r.solution.states) ymax = std::max(ymax, s(1));
  EXPECT_GT(ymax, 0.1);
  const SolveResult free = solver->solve(straight_params(ocp, 0.0, 0.0, 4.0, 4.0), nullptr);
  double ymax_free = 0.0;
  for (const auto& s : free.solution.states) ymax_free = std::max(ymax_free, s(1));
  EXPECT_GT(ymax, ymax_free + 0.1) << "the obstacle term must make the difference";
}

TEST_P(SolverConformance, TimeBudgetIsKept) {
  // Not a timing test (the machine's load decides how far a solve gets): a budget far below a
  // cold solve's time must stop the solver early with a timeout status and a usable (shifted or
  // initial) solution, never an exception or a hang.
  const OcpParameters p = straight_params(ocp, 6.0, 1.0, 0.0, 5.0);
  const SolveResult full = solver->solve(p, nullptr);
  for (double budget : {0.0005, 0.002}) {
    const auto t0 = std::chrono::steady_clock::now();
    const SolveResult r = solver->solve(p, nullptr, budget);
    const double ms =
        std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
    EXPECT_LT(ms, 1e3 * budget + 1000.0) << r.brief();  // catches a budget that is ignored
    if (r.status == SolveStatus::kTimeout) {
      EXPECT_LE(r.iterations, full.iterations) << r.brief() << " / " << full.brief();
    } else {
      // Finished inside the budget as the solver measured it.
      EXPECT_LE(r.solve_time_ms, 1e3 * budget * 2.0) << r.brief();
    }
    ASSERT_EQ(r.solution.inputs.size(), static_cast<size_t>(ocp.horizon()));
  }
}

TEST_P(SolverConformance, WarmStartFromTheShiftedSolutionConvergesInFewerIterations) {
  OcpParameters p = straight_params(ocp, 1.0, 0.1, 3.0, 4.0);
  const SolveResult cold = solver->solve(p, nullptr);
  ASSERT_TRUE(converged(cold.status)) << cold.brief();
  // The next problem: the state one control period (50 ms) later along the solution.
  const WarmStart w = shift_solution(cold, 0.05, ocp.options().step_s);
  p.s0 = w.primal.states[0];
  p.u_prev = cold.solution.inputs[0];
  const SolveResult warm = solver->solve(p, &w);
  const SolveResult again_cold = solver->solve(p, nullptr);
  ASSERT_TRUE(converged(warm.status)) << warm.brief();
  ASSERT_TRUE(converged(again_cold.status)) << again_cold.brief();
  EXPECT_LT(warm.iterations, again_cold.iterations) << warm.brief() << " / " << again_cold.brief();
  for (int j = 0; j < kNu; ++j) {
    EXPECT_NEAR(warm.solution.inputs[0](j), again_cold.solution.inputs[0](j), kInputAgreement);
  }
  std::printf("[ %s ] cold %s\n[ %s ] warm %s\n", GetParam().c_str(), again_cold.brief().c_str(),
              GetParam().c_str(), warm.brief().c_str());
}

TEST_P(SolverConformance, TheViolationIsZeroAtASolutionAndMeasuresAGapOrABoundOtherwise) {
  const OcpParameters p = straight_params(ocp, 0.5, 0.05, 3.0, 4.0);
  const SolveResult r = solver->solve(p, nullptr);
  ASSERT_TRUE(converged(r.status)) << r.brief();
  EXPECT_LT(r.violation, 1e-5) << r.brief();
  EXPECT_DOUBLE_EQ(r.violation, constraint_violation(ocp, p, r.solution));
  // A shooting gap of 0.3 m at stage 5.
  Trajectory gap = r.solution;
  gap.states[5](0) += 0.3;
  EXPECT_NEAR(constraint_violation(ocp, p, gap), 0.3, 1e-3);
  // An input below its bound.
  Trajectory low = r.solution;
  low.inputs[7](1) = -0.2;
  EXPECT_GE(constraint_violation(ocp, p, low), 0.2 - 1e-9);
  Trajectory nan = r.solution;
  nan.states[3](2) = std::nan("");
  EXPECT_TRUE(std::isinf(constraint_violation(ocp, p, nan)));
  Trajectory short_one = r.solution;
  short_one.inputs.pop_back();
  EXPECT_TRUE(std::isinf(constraint_violation(ocp, p, short_one)));
}

TEST_P(SolverConformance, APerCallIterationLimitStopsTheSolveAndItsIterateContinuesToTheSolution) {
  const OcpParameters p = straight_params(ocp, 1.0, 0.1, 3.0, 4.0);
  const SolveResult full = solver->solve(p, nullptr);
  ASSERT_TRUE(converged(full.status)) << full.brief();
  // NLopt counts evaluations: 5 per iteration of the limit.
  const int per_iteration = GetParam() == "nlopt" ? 5 : 1;
  const SolveResult cut = solver->solve(p, nullptr, -1.0, 2);
  ASSERT_EQ(cut.status, SolveStatus::kMaxIterations) << cut.brief() << " / " << full.brief();
  EXPECT_LE(cut.iterations, 2 * per_iteration) << cut.brief();
  // The same problem continued from the stopped iterate (not shifted) reaches the solution.
  const WarmStart w = shift_solution(cut, 0.0, ocp.options().step_s);
  const SolveResult cont = solver->solve(p, &w);
  ASSERT_TRUE(converged(cont.status)) << cont.brief();
  for (int j = 0; j < kNu; ++j) {
    EXPECT_NEAR(cont.solution.inputs[0](j), full.solution.inputs[0](j), kInputAgreement) << j;
  }
  EXPECT_NEAR(cont.cost, full.cost, kCostAgreement * std::abs(full.cost) + 1e-6);
  std::printf("[ %s ] full %s\n[ %s ] cut %s, violation %.3g\n[ %s ] continued %s\n",
              GetParam().c_str(), full.brief().c_str(), GetParam().c_str(), cut.brief().c_str(),
              cut.violation, GetParam().c_str(), cont.brief().c_str());
}

TEST(ShiftSolution, ANegativeShiftHoldsTheFirstStageOfTheMultipliers) {
  // Found by ASan (ControllerConformance.ResetMakesADifference/mpc_ipopt): an input earlier than
  // the last solution read the multipliers before the start of their vector.
  const int n = 6;
  SolveResult r;
  r.solution.resize(n);
  for (int i = 0; i < n * Ocp::kConPerStage; ++i) r.lambda.push_back(i + 1.0);
  for (int i = 0; i < n * Ocp::kBlock; ++i) r.z_lower.push_back(-(i + 1.0));
  r.z_upper = r.z_lower;
  const WarmStart w = shift_solution(r, -0.2, 0.05);  // 4 stages back
  ASSERT_EQ(w.lambda.size(), r.lambda.size());
  ASSERT_EQ(w.z_lower.size(), r.z_lower.size());
  for (int k = 0; k < n; ++k) {
    const int from = std::max(0, k - 4);  // stage k takes stage k - 4, the first held
    for (int j = 0; j < Ocp::kConPerStage; ++j) {
      EXPECT_NEAR(w.lambda[k * Ocp::kConPerStage + j], r.lambda[from * Ocp::kConPerStage + j], 1e-9)
          << k << " " << j;
    }
    for (int j = 0; j < Ocp::kBlock; ++j) {
      EXPECT_NEAR(w.z_lower[k * Ocp::kBlock + j], r.z_lower[from * Ocp::kBlock + j], 1e-9)
          << k << " " << j;
    }
  }
}

INSTANTIATE_TEST_SUITE_P(Backends, SolverConformance, ::testing::ValuesIn(solver_names()),
                         [](const ::testing::TestParamInfo<std::string>& i) { return i.param; });

TEST(MakeSolver, UnknownBackendIsRefusedWithASentence) {
  const Ocp ocp(fixture_options(5), shipped_model());
  try {
    make_solver("snopt", ocp);
    FAIL();
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find("ipopt or nlopt"), std::string::npos);
  }
}

}  // namespace
}  // namespace vcm::mpc
