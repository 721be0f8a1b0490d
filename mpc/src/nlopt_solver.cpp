// NLopt backend: single shooting over the inputs U = [u_0 .. u_{N-1}] with SLSQP (a dense SQP
// with a BFGS Hessian: the problem is small, 3N variables, and smooth, and SLSQP is NLopt's only
// gradient-based local algorithm that takes general nonlinear inequality constraints directly,
// here the speed limit along the rolled-out trajectory). The obstacle slack is eliminated:
// sigma_k = max(0, d_safe - d_lin(p_k)), which is the optimal slack of the Ipopt formulation, so
// both backends solve the same OCP. Gradients: forward sensitivities P_k = ds_k/dU, exact.
// NLopt returns no multipliers: the warm start is primal only. The wall-time budget: NLopt's
// maxtime as the hard limit, checked only between evaluations, and a predictive stop like the
// Ipopt backend's: at the start of an evaluation that, as long as the longest interval between
// evaluations so far, would end after the deadline, the objective forces the stop; that
// evaluation still completes (NLopt stops when it returns), no further one starts (reported as
// a timeout, as Ipopt's).
#include <nlopt.h>

#include <algorithm>
#include <chrono>
#include <cmath>

#include "backends.hpp"

namespace vcm::mpc {
namespace {

using Clock = std::chrono::steady_clock;

struct Eval {
  const Ocp* ocp = nullptr;
  const OcpParameters* p = nullptr;
  int evals = 0;
  // Predictive stop.
  nlopt_opt opt = nullptr;
  Clock::time_point deadline, last_eval;
  Clock::duration eval_time{};  ///< the longest time between two evaluations of this solve
  bool forced = false;
  // Workspace.
  std::vector<InputVec> u;
  std::vector<StateVec> s;
  std::vector<Eigen::Matrix<double, kNx, Eigen::Dynamic>> sens;  // ds_{k+1}/dU
  std::vector<double> u_cache;
  bool have = false;

  // Rolls out for U and the sensitivities (when `grad`), cached on U.
  void prepare(const double* x, bool grad) {
    const int n = ocp->horizon();
    if (have && std::equal(u_cache.begin(), u_cache.end(), x) && (!grad || !sens.empty())) return;
    u_cache.assign(x, x + kNu * n);
    u.resize(n);
    for (int k = 0; k < n; ++k) u[k] = Eigen::Map<const InputVec>(x + kNu * k);
    s.resize(n + 1);
    s[0] = p->s0;
    sens.clear();
    if (grad) sens.assign(n, Eigen::Matrix<double, kNx, Eigen::Dynamic>::Zero(kNx, kNu * n));
    for (int k = 0; k < n; ++k) {
      StateMat a;
      InputMat b;
      s[k + 1] = ocp->step(s[k], u[k], *p, grad ? &a : nullptr, grad ? &b : nullptr);
      if (grad) {
        if (k > 0) sens[k].leftCols(kNu * k) = a * sens[k - 1].leftCols(kNu * k);
        sens[k].middleCols<kNu>(kNu * k) = b;
      }
    }
    have = true;
  }
};

double objective(unsigned nx, const double* x, double* grad, void* data) {
  Eval& e = *static_cast<Eval*>(data);
  ++e.evals;
  const Clock::time_point now = Clock::now();
  e.eval_time = std::max(e.eval_time, now - e.last_eval);
  e.last_eval = now;
  if (!e.forced && now + e.eval_time > e.deadline) {
    e.forced = true;
    nlopt_force_stop(e.opt);
  }
  e.prepare(x, grad != nullptr);
  const Ocp& ocp = *e.ocp;
  const int n = ocp.horizon();
  double f = 0.0;
  Eigen::Map<Eigen::VectorXd> g(grad, grad ? nx : 0);
  if (grad) g.setZero();
  for (int k = 0; k < n; ++k) {
    StateVec gs = StateVec::Zero();
    f += ocp.state_cost(k, e.s[k + 1], *e.p, grad ? &gs : nullptr, nullptr);
    Eigen::Vector2d gv;
    const double viol = ocp.obstacle_violation(k, e.s[k + 1], *e.p, &gv);
    f += ocp.options().w_obstacle * viol * viol;
    if (grad) {
      gs(0) += 2.0 * ocp.options().w_obstacle * viol * gv.x();
      gs(1) += 2.0 * ocp.options().w_obstacle * viol * gv.y();
      g.head(kNu * (k + 1)) += e.sens[k].leftCols(kNu * (k + 1)).transpose() * gs;
    }
    InputVec gu = InputVec::Zero(), gp = InputVec::Zero();
    f += ocp.input_cost(e.u[k], k == 0 ? e.p->u_prev : e.u[k - 1], &gu, &gp);
    if (grad) {
      g.segment<kNu>(kNu * k) += gu;
      if (k > 0) g.segment<kNu>(kNu * (k - 1)) += gp;
    }
  }
  return f;
}

// Speed limit: V_x(s_{k+1}) - limit_k <= 0, k = 0..N-1.
void speed_constraints(unsigned m, double* result, unsigned nx, const double* x, double* grad,
                       void* data) {
  Eval& e = *static_cast<Eval*>(data);
  e.prepare(x, grad != nullptr);
  const Ocp& ocp = *e.ocp;
  const double al = 0.5 * (1.0 - e.p->slip_l), ar = 0.5 * (1.0 - e.p->slip_r);
  for (unsigned k = 0; k < m; ++k) {
    result[k] = ocp.forward_speed(e.s[k + 1], *e.p) - ocp.speed_limit(static_cast<int>(k), *e.p);
    if (grad) {
      Eigen::Map<Eigen::RowVectorXd> row(grad + k * nx, nx);
      row = al * e.sens[k].row(3) + ar * e.sens[k].row(4);
    }
  }
}

// Rate limits: +-(u_k - u_{k-1}) - r h <= 0 for each channel.
void rate_constraints(unsigned m, double* result, unsigned nx, const double* x, double* grad,
                      void* data) {
  Eval& e = *static_cast<Eval*>(data);
  const OcpOptions& o = e.ocp->options();
  const int n = e.ocp->horizon();
  const double lim[kNu] = {o.rate_throttle_per_s * o.step_s, o.rate_brake_per_s * o.step_s,
                           o.rate_brake_per_s * o.step_s};
  if (grad) std::fill(grad, grad + m * nx, 0.0);
  for (int k = 0; k < n; ++k) {
    for (int j = 0; j < kNu; ++j) {
      const double before = k == 0 ? e.p->u_prev(j) : x[kNu * (k - 1) + j];
      const double du = x[kNu * k + j] - before;
      const int r = 2 * (kNu * k + j);
      result[r] = du - lim[j];
      result[r + 1] = -du - lim[j];
      if (grad) {
        grad[r * nx + kNu * k + j] = 1.0;
        grad[(r + 1) * nx + kNu * k + j] = -1.0;
        if (k > 0) {
          grad[r * nx + kNu * (k - 1) + j] = -1.0;
          grad[(r + 1) * nx + kNu * (k - 1) + j] = 1.0;
        }
      }
    }
  }
}

class NloptSolver final : public MpcSolver {
 public:
  NloptSolver(const Ocp& ocp, const SolverOptions& o) : MpcSolver(ocp, o) {
    const int n = ocp.horizon();
    opt_handle_ = nlopt_create(NLOPT_LD_SLSQP, kNu * n);
    if (!opt_handle_) throw std::runtime_error("NLopt: cannot create SLSQP");
    std::vector<double> lo(kNu * n, 0.0), hi(kNu * n, 1.0);
    nlopt_set_lower_bounds(opt_handle_, lo.data());
    nlopt_set_upper_bounds(opt_handle_, hi.data());
    eval_.ocp = &ocp;
    eval_.opt = opt_handle_;
    nlopt_set_min_objective(opt_handle_, objective, &eval_);
    std::vector<double> tol_s(n, 1e-6), tol_r(2 * kNu * n, 1e-9);
    nlopt_add_inequality_mconstraint(opt_handle_, n, speed_constraints, &eval_, tol_s.data());
    nlopt_add_inequality_mconstraint(opt_handle_, 2 * kNu * n, rate_constraints, &eval_,
                                     tol_r.data());
    nlopt_set_ftol_rel(opt_handle_, o.tolerance);
    nlopt_set_xtol_rel(opt_handle_, std::sqrt(o.tolerance) * 1e-2);
  }
  ~NloptSolver() override { nlopt_destroy(opt_handle_); }
  NloptSolver(const NloptSolver&) = delete;
  NloptSolver& operator=(const NloptSolver&) = delete;
  std::string name() const override { return "nlopt"; }

 protected:
  SolveResult do_solve(const OcpParameters& p, const WarmStart& start, bool, double budget_s,
                       int max_iterations) override {
    const int n = ocp_.horizon();
    eval_.p = &p;
    eval_.evals = 0;
    eval_.have = false;
    std::vector<double> x(kNu * n);
    for (int k = 0; k < n; ++k) {
      for (int j = 0; j < kNu; ++j) x[kNu * k + j] = start.primal.inputs[k](j);
    }
    // The start must satisfy the rate limits for SLSQP to make progress from it: project.
    const OcpOptions& o = ocp_.options();
    const double lim[kNu] = {o.rate_throttle_per_s * o.step_s, o.rate_brake_per_s * o.step_s,
                             o.rate_brake_per_s * o.step_s};
    for (int k = 0; k < n; ++k) {
      for (int j = 0; j < kNu; ++j) {
        const double before = k == 0 ? p.u_prev(j) : x[kNu * (k - 1) + j];
        x[kNu * k + j] = std::clamp(x[kNu * k + j], std::max(0.0, before - lim[j]),
                                    std::min(1.0, before + lim[j]));
      }
    }
    nlopt_set_maxtime(opt_handle_, budget_s);
    nlopt_set_maxeval(opt_handle_, 5 * max_iterations);
    eval_.last_eval = Clock::now();
    eval_.deadline = eval_.last_eval + std::chrono::duration_cast<Clock::duration>(
                                           std::chrono::duration<double>(budget_s));
    eval_.eval_time = Clock::duration::zero();
    eval_.forced = false;
    double f = 0.0;
    const nlopt_result st = nlopt_optimize(opt_handle_, x.data(), &f);
    SolveResult r;
    r.iterations = eval_.evals;
    r.cost = f;
    switch (st) {
      case NLOPT_SUCCESS:
      case NLOPT_FTOL_REACHED:
      case NLOPT_XTOL_REACHED:
      case NLOPT_STOPVAL_REACHED:
        r.status = SolveStatus::kSolved;
        break;
      case NLOPT_ROUNDOFF_LIMITED:
        r.status = SolveStatus::kAcceptable;
        break;
      case NLOPT_MAXEVAL_REACHED:
        r.status = SolveStatus::kMaxIterations;
        break;
      case NLOPT_MAXTIME_REACHED:
        r.status = SolveStatus::kTimeout;
        break;
      case NLOPT_FORCED_STOP:
        r.status = SolveStatus::kTimeout;
        r.message = "stopped: the evaluation in progress would end after the budget";
        break;
      default:
        r.status = SolveStatus::kNumericalError;
        r.message = std::string("NLopt ") + nlopt_result_to_string(st);
        break;
    }
    Trajectory& t = r.solution;
    t.resize(n);
    for (int k = 0; k < n; ++k) t.inputs[k] = Eigen::Map<const InputVec>(x.data() + kNu * k);
    ocp_.rollout(t.inputs, p, &t.states);
    for (int k = 0; k < n; ++k)
      t.slacks[k] = ocp_.obstacle_violation(k, t.states[k + 1], p, nullptr);
    if (!std::isfinite(f)) {
      r.status = SolveStatus::kNumericalError;
      r.message = "non-finite cost";
    }
    return r;
  }

 private:
  nlopt_opt opt_handle_ = nullptr;
  Eval eval_;
};

}  // namespace

std::unique_ptr<MpcSolver> make_nlopt_solver(const Ocp& ocp, const SolverOptions& options) {
  return std::make_unique<NloptSolver>(ocp, options);
}

}  // namespace vcm::mpc
