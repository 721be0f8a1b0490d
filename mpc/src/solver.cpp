#include "vcm/mpc/solver.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
#include <stdexcept>

#include "backends.hpp"
#include "vcm/core/error.hpp"
#include "vcm/core/validate.hpp"

namespace vcm::mpc {

const char* to_string(SolveStatus s) {
  switch (s) {
    case SolveStatus::kSolved:
      return "solved";
    case SolveStatus::kAcceptable:
      return "acceptable";
    case SolveStatus::kMaxIterations:
      return "max_iterations";
    case SolveStatus::kTimeout:
      return "timeout";
    case SolveStatus::kInfeasible:
      return "infeasible";
    case SolveStatus::kNumericalError:
      return "numerical_error";
    case SolveStatus::kInvalidInput:
      return "invalid_input";
  }
  return "?";
}

void SolverOptions::validate() const {
  const check::Fields f("SolverOptions");
  f.require(max_iterations >= 1, "max_iterations", "must be >= 1");
  f.require(check::positive(tolerance), "tolerance", "must be > 0");
  f.require(check::finite(acceptable_tolerance) && acceptable_tolerance >= tolerance,
            "acceptable_tolerance", "must be >= tolerance");
  f.require(check::positive(time_budget_s) && time_budget_s <= 10.0, "time_budget_s",
            "must be in (0, 10] s");
  f.require(print_level >= 0 && print_level <= 12, "print_level", "must be in [0, 12]");
}

std::string SolveResult::brief() const {
  char buf[200];
  std::snprintf(buf, sizeof buf, "%s after %d iterations in %.2f ms, cost %.4g%s%s",
                to_string(status), iterations, solve_time_ms, cost, message.empty() ? "" : ": ",
                message.c_str());
  return buf;
}

namespace {

template <typename V>
V lerp_at(const std::vector<V>& v, double idx) {
  const int n = static_cast<int>(v.size());
  if (idx <= 0.0) return v.front();
  if (idx >= n - 1) return v.back();
  const int i = static_cast<int>(std::floor(idx));
  const double f = idx - i;
  return (1.0 - f) * v[i] + f * v[i + 1];
}

std::vector<double> shift_blocks(const std::vector<double>& m, int per, double shift) {
  if (m.empty()) return {};
  const int n = static_cast<int>(m.size()) / per;
  std::vector<double> out(m.size());
  for (int k = 0; k < n; ++k) {
    // Clamped at both ends: a negative shift (the clock behind the solution's time, as after a
    // controller fed an earlier input) holds the first stage instead of reading before the data.
    const double idx = std::clamp<double>(k + shift, 0.0, n - 1);
    const int i = static_cast<int>(std::floor(idx));
    const double f = idx - i;
    for (int j = 0; j < per; ++j) {
      const double a = m[i * per + j], b = i + 1 < n ? m[(i + 1) * per + j] : a;
      out[k * per + j] = (1.0 - f) * a + f * b;
    }
  }
  return out;
}

}  // namespace

WarmStart shift_solution(const SolveResult& r, double shift_s, double step_s) {
  WarmStart w;
  const double sh = shift_s / step_s;
  const Trajectory& t = r.solution;
  const int n = static_cast<int>(t.inputs.size());
  w.primal.resize(n);
  for (int k = 0; k <= n; ++k) w.primal.states[k] = lerp_at(t.states, k + sh);
  for (int k = 0; k < n; ++k) {
    w.primal.inputs[k] = lerp_at(t.inputs, k + sh);
    w.primal.slacks[k] = lerp_at(t.slacks, k + sh);
  }
  w.lambda = shift_blocks(r.lambda, Ocp::kConPerStage, sh);
  w.z_lower = shift_blocks(r.z_lower, Ocp::kBlock, sh);
  w.z_upper = shift_blocks(r.z_upper, Ocp::kBlock, sh);
  w.mu = r.mu;
  return w;
}

WarmStart cold_start(const Ocp& ocp, const OcpParameters& p) {
  WarmStart w;
  const int n = ocp.horizon();
  w.primal.resize(n);
  const InputVec u0 = p.u_prev.cwiseMax(0.0).cwiseMin(1.0);
  for (int k = 0; k < n; ++k) w.primal.inputs[k] = u0;
  ocp.rollout(w.primal.inputs, p, &w.primal.states);
  for (int k = 0; k < n; ++k) {
    w.primal.slacks[k] = ocp.obstacle_violation(k, w.primal.states[k + 1], p, nullptr);
  }
  return w;
}

MpcSolver::MpcSolver(const Ocp& ocp, SolverOptions opt) : ocp_(ocp), opt_(opt) {
  opt_.validate();
}

double constraint_violation(const Ocp& ocp, const OcpParameters& p, const Trajectory& t) {
  const int n = ocp.horizon();
  if (static_cast<int>(t.inputs.size()) != n || static_cast<int>(t.states.size()) != n + 1 ||
      static_cast<int>(t.slacks.size()) != n) {
    return std::numeric_limits<double>::infinity();
  }
  const Eigen::VectorXd z = ocp.pack(t);
  if (!z.allFinite()) return std::numeric_limits<double>::infinity();
  const Eigen::VectorXd c = ocp.constraints(z, p);
  if (!c.allFinite()) return std::numeric_limits<double>::infinity();
  Eigen::VectorXd lo, hi;
  ocp.constraint_bounds(p, &lo, &hi);
  double v = 0.0;
  for (int i = 0; i < c.size(); ++i) v = std::max({v, lo(i) - c(i), c(i) - hi(i)});
  for (int k = 0; k < n; ++k) {
    v = std::max({v, -t.inputs[k].minCoeff(), t.inputs[k].maxCoeff() - 1.0, -t.slacks[k]});
  }
  return std::isfinite(v) ? v : std::numeric_limits<double>::infinity();
}

namespace {
std::mutex& solve_mutex() {
  static std::mutex m;
  return m;
}
}  // namespace

SolveResult MpcSolver::solve(const OcpParameters& p, const WarmStart* warm, double budget_s,
                             int max_iterations) {
  using Clock = std::chrono::steady_clock;
  const auto t0 = Clock::now();
  const double budget = budget_s > 0.0 ? budget_s : opt_.time_budget_s;
  SolveResult r;
  const std::string why = p.check(ocp_.horizon());
  const int n = ocp_.horizon();
  const bool usable_warm = warm && static_cast<int>(warm->primal.inputs.size()) == n &&
                           static_cast<int>(warm->primal.states.size()) == n + 1 &&
                           static_cast<int>(warm->primal.slacks.size()) == n;
  if (!why.empty()) {
    r.status = SolveStatus::kInvalidInput;
    r.message = why;
  } else {
    WarmStart start = usable_warm ? *warm : cold_start(ocp_, p);
    start.primal.states[0] = p.s0;
    for (auto& u : start.primal.inputs) u = u.cwiseMax(0.0).cwiseMin(1.0);
    for (auto& s : start.primal.slacks) s = std::max(s, 0.0);
    try {
      // One backend run at a time in a process: MUMPS (Ipopt's linear solver) keeps global
      // state and is not thread-safe. A wait here counts against the budget.
      std::lock_guard<std::mutex> one_at_a_time(solve_mutex());
      const double left = budget - std::chrono::duration<double>(Clock::now() - t0).count();
      if (left > 0.0) {
        r = do_solve(p, start, usable_warm, left,
                     max_iterations > 0 ? max_iterations : opt_.max_iterations);
      } else {
        r.status = SolveStatus::kTimeout;
        r.message = "the budget went waiting for another solve";
      }
    } catch (const std::exception& e) {
      r = SolveResult{};
      r.status = SolveStatus::kNumericalError;
      r.message = std::string(name()) + ": " + e.what();
    }
  }
  r.solve_time_ms = std::chrono::duration<double, std::milli>(Clock::now() - t0).count();
  if (r.solve_time_ms > 1e3 * budget && r.status != SolveStatus::kInvalidInput) {
    r.status = SolveStatus::kTimeout;
    if (r.message.empty()) r.message = "over the time budget";
  }
  if (!r.solution.slacks.empty()) {
    r.max_slack_m = *std::max_element(r.solution.slacks.begin(), r.solution.slacks.end());
  }
  r.violation = r.status == SolveStatus::kInvalidInput ? std::numeric_limits<double>::infinity()
                                                       : constraint_violation(ocp_, p, r.solution);
  return r;
}

void MpcSolver::reset() {
  std::lock_guard<std::mutex> one_at_a_time(solve_mutex());
  do_reset();
}

std::vector<std::string> solver_names() {
  return {"ipopt", "nlopt"};
}

std::unique_ptr<MpcSolver> make_solver(const std::string& name, const Ocp& ocp,
                                       const SolverOptions& options) {
  if (name == "ipopt") return make_ipopt_solver(ocp, options);
  if (name == "nlopt") return make_nlopt_solver(ocp, options);
  throw std::invalid_argument("mpc solver '" + name + "': unknown (expected ipopt or nlopt)");
}

}  // namespace vcm::mpc
