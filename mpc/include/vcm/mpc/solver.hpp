// Solver backends of the MPC behind one interface (the Drake pattern): MpcSolver::solve() is
// non-virtual; it checks the parameters, merges the per-call time budget into the options, times
// the run and calls the backend's do_solve(), one at a time in a process (MUMPS is not
// thread-safe; a solve waiting for another counts the wait against its budget). Backends ("ipopt":
// multiple shooting, exact sparse Jacobian and Hessian; "nlopt": single shooting with SLSQP) live
// in mpc/src/*.cpp; no Ipopt or NLopt header is visible here.
//
// Expected outcomes (no convergence, timeout, bad numbers) are statuses in SolveResult;
// make_solver() throws std::invalid_argument on an unknown backend or bad options and
// vcm::NotBuiltError for a backend that is not built in.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "vcm/mpc/ocp.hpp"

namespace vcm::mpc {

enum class SolveStatus {
  kSolved,         ///< converged to the tolerance
  kAcceptable,     ///< converged to the acceptable tolerance
  kMaxIterations,  ///< iteration limit, not converged
  kTimeout,        ///< the wall-time budget ran out
  kInfeasible,     ///< the backend reports (local) infeasibility
  kNumericalError,
  kInvalidInput  ///< the parameters did not pass OcpParameters::check
};
const char* to_string(SolveStatus s);
/// kSolved or kAcceptable.
inline bool converged(SolveStatus s) {
  return s == SolveStatus::kSolved || s == SolveStatus::kAcceptable;
}

struct SolverOptions {
  int max_iterations = 100;
  double tolerance = 1e-6;             ///< Ipopt `tol`; NLopt relative f and x tolerance
  double acceptable_tolerance = 1e-4;  ///< Ipopt `acceptable_tol`
  double time_budget_s = 0.025;        ///< wall time per solve (default: half of 50 ms)
  bool warm_start_multipliers = true;  ///< Ipopt: warm_start_init_point with multipliers
  int print_level = 0;
  /// Throws std::invalid_argument naming the bad field.
  void validate() const;
};

/// A warm start: a primal trajectory and, for backends that use them, the multipliers in the
/// multiple-shooting layout (lambda: 10 per stage; z_lower, z_upper: 9 per stage). Empty
/// multiplier vectors: primal only.
struct WarmStart {
  Trajectory primal;
  std::vector<double> lambda, z_lower, z_upper;
  /// Interior-point barrier parameter the multipliers belong to (0: a converged solution's).
  double mu = 0.0;
};

struct SolveResult {
  SolveStatus status = SolveStatus::kInvalidInput;
  std::string message;
  int iterations = 0;
  double solve_time_ms = 0.0;  ///< wall time of solve() [ms]
  double cost = 0.0;
  double max_slack_m = 0.0;  ///< largest obstacle slack [m]
  /// Largest violation of the OCP's constraints by `solution` (shooting gaps, rate and speed
  /// limits, input bounds, the clearance with its slack; in their own units), computed by
  /// solve() alike for every backend: a small value says an unconverged iterate is a trajectory
  /// the model can follow within its limits.
  double violation = 0.0;
  double mu = 0.0;      ///< interior-point barrier parameter at the iterate (0: not applicable)
  Trajectory solution;  ///< the last iterate (the solution when converged)
  std::vector<double> lambda, z_lower, z_upper;  ///< multipliers (Ipopt), layout of WarmStart
  /// Short one-line report: status, iterations, time, cost.
  std::string brief() const;
};

/// Shifts a solution forward by `shift_s` (fractional stages interpolate linearly; the end is
/// held), for the next solve's warm start. states[0] becomes the interpolated state at shift_s.
WarmStart shift_solution(const SolveResult& r, double shift_s, double step_s);

class MpcSolver {
 public:
  virtual ~MpcSolver() = default;
  virtual std::string name() const = 0;
  /// Solves the OCP for `p` from `warm` (null: cold start, a rollout of u_prev). budget_s > 0
  /// overrides options().time_budget_s and max_iterations > 0 options().max_iterations for this
  /// call. Never throws on bad parameters: returns kInvalidInput.
  SolveResult solve(const OcpParameters& p, const WarmStart* warm, double budget_s = -1.0,
                    int max_iterations = -1);
  const Ocp& ocp() const { return ocp_; }
  const SolverOptions& options() const { return opt_; }
  /// Forgets what the backend keeps between solves (Ipopt: its algorithm objects and MUMPS's
  /// analysis, which later solves reuse), so that the next solve is a new solver's. Waits for a
  /// solve in progress on another thread.
  void reset();

 protected:
  MpcSolver(const Ocp& ocp, SolverOptions opt);
  /// The backend: solve before `budget_s` of wall time has elapsed, in at most
  /// `max_iterations` iterations (NLopt: 5 evaluations per iteration).
  virtual SolveResult do_solve(const OcpParameters& p, const WarmStart& start, bool warm,
                               double budget_s, int max_iterations) = 0;
  virtual void do_reset() {}
  const Ocp& ocp_;
  SolverOptions opt_;
};

/// Names of the backends built in ("ipopt", "nlopt").
std::vector<std::string> solver_names();
/// A backend for `ocp` (which must outlive it). Throws as in the file comment.
std::unique_ptr<MpcSolver> make_solver(const std::string& name, const Ocp& ocp,
                                       const SolverOptions& options = {});

/// The cold-start guess: u_k = u_prev, states by rollout, slacks from the violation.
WarmStart cold_start(const Ocp& ocp, const OcpParameters& p);

/// The largest violation of the OCP's constraints and bounds by `t` (SolveResult::violation);
/// infinity for a trajectory of the wrong size or with non-finite values.
double constraint_violation(const Ocp& ocp, const OcpParameters& p, const Trajectory& t);

}  // namespace vcm::mpc
