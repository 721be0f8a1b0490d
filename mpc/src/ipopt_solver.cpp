// Ipopt backend: multiple shooting over z = [u_k, s_{k+1}, sigma_{k+1}]_k, exact sparse
// Jacobian and exact Hessian of the Lagrangian (hand-derived, Ocp::step_hessian). The sparsity
// structure and the per-stage index tables are computed once in the constructor; the
// evaluations write into them by position, without searching.
#include <IpIpoptApplication.hpp>
#include <IpIpoptData.hpp>
#include <IpTNLP.hpp>

#include <malloc.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <map>
#include <utility>

#include "backends.hpp"

namespace vcm::mpc {
namespace {

using Clock = std::chrono::steady_clock;
using Ipopt::Index;
using Ipopt::Number;

inline int u_idx(int k) {
  return Ocp::kBlock * k;
}
inline int s_idx(int k) {
  return Ocp::kBlock * k + kNu;
}
inline int sl_idx(int k) {
  return Ocp::kBlock * k + kNu + kNx;
}

class MpcTnlp : public Ipopt::TNLP {
 public:
  explicit MpcTnlp(const Ocp& ocp) : ocp_(ocp), n_(ocp.horizon()) { build_structure(); }

  // Per-solve inputs.
  const OcpParameters* p = nullptr;
  const WarmStart* start = nullptr;
  bool use_multipliers = false;
  Clock::time_point deadline;
  double acceptable_tolerance = 1e-4;
  Clock::time_point last_iterate;    ///< when the previous iterate (or the solve) began
  Clock::duration iteration_time{};  ///< the longest iteration of this solve so far
  // Outputs.
  SolveResult result;
  int iterations = 0;
  double last_mu = 0.0;
  bool timed_out = false;

  bool get_nlp_info(Index& n, Index& m, Index& nnz_jac, Index& nnz_h,
                    IndexStyleEnum& style) override {
    n = ocp_.num_vars();
    m = ocp_.num_constraints();
    nnz_jac = static_cast<Index>(jrow_.size());
    nnz_h = static_cast<Index>(hrow_.size());
    style = C_STYLE;
    return true;
  }

  bool get_bounds_info(Index n, Number* xl, Number* xu, Index m, Number* gl, Number* gu) override {
    for (int i = 0; i < n; ++i) {
      xl[i] = -Ocp::kInf;
      xu[i] = Ocp::kInf;
    }
    for (int k = 0; k < n_; ++k) {
      for (int j = 0; j < kNu; ++j) {
        xl[u_idx(k) + j] = 0.0;
        xu[u_idx(k) + j] = 1.0;
      }
      xl[sl_idx(k)] = 0.0;
    }
    ocp_.constraint_bounds(*p, &lo_, &hi_);
    for (int i = 0; i < m; ++i) {
      gl[i] = lo_(i);
      gu[i] = hi_(i);
    }
    return true;
  }

  bool get_starting_point(Index n, bool init_x, Number* x, bool init_z, Number* zl, Number* zu,
                          Index m, bool init_lambda, Number* lambda) override {
    if (init_x) {
      const Eigen::VectorXd z = ocp_.pack(start->primal);
      std::copy(z.data(), z.data() + n, x);
    }
    const bool have = use_multipliers && static_cast<int>(start->lambda.size()) == m &&
                      static_cast<int>(start->z_lower.size()) == n &&
                      static_cast<int>(start->z_upper.size()) == n;
    if ((init_z || init_lambda) && !have) return false;
    if (init_z) {
      std::copy(start->z_lower.begin(), start->z_lower.end(), zl);
      std::copy(start->z_upper.begin(), start->z_upper.end(), zu);
    }
    if (init_lambda) std::copy(start->lambda.begin(), start->lambda.end(), lambda);
    return true;
  }

  bool eval_f(Index, const Number* x, bool, Number& f) override {
    f = 0.0;
    for (int k = 0; k < n_; ++k) {
      const StateVec s = Eigen::Map<const StateVec>(x + s_idx(k));
      const InputVec u = Eigen::Map<const InputVec>(x + u_idx(k));
      const InputVec ub =
          k == 0 ? p->u_prev : InputVec(Eigen::Map<const InputVec>(x + u_idx(k - 1)));
      f += ocp_.state_cost(k, s, *p, nullptr, nullptr);
      f += ocp_.input_cost(u, ub, nullptr, nullptr);
      f += ocp_.options().w_obstacle * x[sl_idx(k)] * x[sl_idx(k)];
    }
    return true;
  }

  bool eval_grad_f(Index n, const Number* x, bool, Number* g) override {
    std::fill(g, g + n, 0.0);
    for (int k = 0; k < n_; ++k) {
      const StateVec s = Eigen::Map<const StateVec>(x + s_idx(k));
      const InputVec u = Eigen::Map<const InputVec>(x + u_idx(k));
      const InputVec ub =
          k == 0 ? p->u_prev : InputVec(Eigen::Map<const InputVec>(x + u_idx(k - 1)));
      StateVec gs = StateVec::Zero();
      ocp_.state_cost(k, s, *p, &gs, nullptr);
      Eigen::Map<StateVec>(g + s_idx(k)) += gs;
      InputVec gu = InputVec::Zero(), gp = InputVec::Zero();
      ocp_.input_cost(u, ub, &gu, &gp);
      Eigen::Map<InputVec>(g + u_idx(k)) += gu;
      if (k > 0) Eigen::Map<InputVec>(g + u_idx(k - 1)) += gp;
      g[sl_idx(k)] += 2.0 * ocp_.options().w_obstacle * x[sl_idx(k)];
    }
    return true;
  }

  bool eval_g(Index, const Number* x, bool, Index m, Number* g) override {
    const Eigen::Map<const Eigen::VectorXd> z(x, ocp_.num_vars());
    const Eigen::VectorXd c = ocp_.constraints(z, *p);
    std::copy(c.data(), c.data() + m, g);
    return true;
  }

  bool eval_jac_g(Index, const Number* x, bool, Index, Index nele, Index* irow, Index* jcol,
                  Number* values) override {
    if (!values) {
      std::copy(jrow_.begin(), jrow_.end(), irow);
      std::copy(jcol_.begin(), jcol_.end(), jcol);
      return true;
    }
    int e = 0;
    const double al = 0.5 * (1.0 - p->slip_l), ar = 0.5 * (1.0 - p->slip_r);
    for (int k = 0; k < n_; ++k) {
      const StateVec sk = k == 0 ? p->s0 : StateVec(Eigen::Map<const StateVec>(x + s_idx(k - 1)));
      const InputVec uk = Eigen::Map<const InputVec>(x + u_idx(k));
      StateMat a;
      InputMat b;
      ocp_.step(sk, uk, *p, &a, &b);
      for (int i = 0; i < kNx; ++i) {
        values[e++] = 1.0;
        if (k > 0) {
          for (int j = 0; j < kNx; ++j) values[e++] = -a(i, j);
        }
        for (int j = 0; j < kNu; ++j) values[e++] = -b(i, j);
      }
      for (int j = 0; j < kNu; ++j) {
        values[e++] = 1.0;
        if (k > 0) values[e++] = -1.0;
      }
      values[e++] = al;
      values[e++] = ar;
      values[e++] = p->obs_gradient[k].x();
      values[e++] = p->obs_gradient[k].y();
      values[e++] = 1.0;
    }
    (void)nele;
    return true;
  }

  bool eval_h(Index, const Number* x, bool, Number obj_factor, Index, const Number* lambda, bool,
              Index, Index* irow, Index* jcol, Number* values) override {
    if (!values) {
      std::copy(hrow_.begin(), hrow_.end(), irow);
      std::copy(hcol_.begin(), hcol_.end(), jcol);
      return true;
    }
    std::fill(values, values + hrow_.size(), 0.0);
    const InputVec he = ocp_.effort_hessian(), hm = ocp_.smooth_hessian();
    for (int k = 0; k < n_; ++k) {
      const auto& tab = stage_[k];
      // Dynamics of stage k: -lambda . F(s_k, u_k).
      const StateVec sk = k == 0 ? p->s0 : StateVec(Eigen::Map<const StateVec>(x + s_idx(k - 1)));
      const InputVec uk = Eigen::Map<const InputVec>(x + u_idx(k));
      const StateVec lam = -Eigen::Map<const StateVec>(lambda + Ocp::kConPerStage * k);
      const Eigen::Matrix<double, 8, 8> hd = ocp_.step_hessian(sk, uk, *p, lam);
      for (int i = 0; i < 8; ++i) {
        for (int j = 0; j <= i; ++j) {
          if (tab[i][j] >= 0) values[tab[i][j]] += hd(i, j);
        }
      }
      // State cost of s_k (in this stage's table) for k >= 1.
      if (k > 0) {
        StateMat hs = StateMat::Zero();
        const StateVec s = Eigen::Map<const StateVec>(x + s_idx(k - 1));
        ocp_.state_cost(k - 1, s, *p, nullptr, &hs);
        for (int i = 0; i < kNx; ++i) {
          for (int j = 0; j <= i; ++j) values[tab[i][j]] += obj_factor * hs(i, j);
        }
      }
      // Input cost on u_k (and the cross term with u_{k-1}).
      for (int j = 0; j < kNu; ++j) {
        double d = he(j) + hm(j) + (k + 1 < n_ ? hm(j) : 0.0);
        values[tab[kNx + j][kNx + j]] += obj_factor * d;
        if (k > 0) values[cross_[k][j]] += -obj_factor * hm(j);
      }
      values[slack_[k]] += obj_factor * 2.0 * ocp_.options().w_obstacle;
    }
    // State cost of s_N.
    StateMat hs = StateMat::Zero();
    const StateVec s = Eigen::Map<const StateVec>(x + s_idx(n_ - 1));
    ocp_.state_cost(n_ - 1, s, *p, nullptr, &hs);
    for (int i = 0; i < kNx; ++i) {
      for (int j = 0; j <= i; ++j) values[last_[i][j]] += obj_factor * hs(i, j);
    }
    return true;
  }

  bool intermediate_callback(Ipopt::AlgorithmMode, Index iter, Number, Number inf_pr, Number inf_du,
                             Number mu, Number, Number, Number, Number, Index,
                             const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    iterations = iter;
    last_mu = mu;
    // Stop when the next iteration, as long as the longest so far, would overrun the budget:
    // the budget bounds the solve time, not only the start of the last iteration. (Ipopt calls
    // this before its convergence test: an iterate that may pass it is let through.)
    const Clock::time_point now = Clock::now();
    iteration_time = std::max(iteration_time, now - last_iterate);
    last_iterate = now;
    const bool may_pass = std::max({inf_pr, inf_du, mu}) <= acceptable_tolerance;
    if (now > deadline || (!may_pass && now + iteration_time > deadline)) {
      timed_out = true;
      return false;
    }
    return true;
  }

  void finalize_solution(Ipopt::SolverReturn, Index n, const Number* x, const Number* zl,
                         const Number* zu, Index m, const Number* g, const Number*, Number obj,
                         const Ipopt::IpoptData*, Ipopt::IpoptCalculatedQuantities*) override {
    (void)g;
    const Eigen::Map<const Eigen::VectorXd> z(x, n);
    result.solution = ocp_.unpack(z, *p);
    result.cost = obj;
    result.z_lower.assign(zl, zl + n);
    result.z_upper.assign(zu, zu + n);
    (void)m;
  }
  // Ipopt passes the multipliers of the constraints through finalize_solution's lambda.
  void set_lambda(const Number* l, Index m) { result.lambda.assign(l, l + m); }

 private:
  void build_structure() {
    // Jacobian, in the order eval_jac_g writes the values.
    for (int k = 0; k < n_; ++k) {
      const int r = Ocp::kConPerStage * k;
      for (int i = 0; i < kNx; ++i) {
        add_j(r + i, s_idx(k) + i);
        if (k > 0) {
          for (int j = 0; j < kNx; ++j) add_j(r + i, s_idx(k - 1) + j);
        }
        for (int j = 0; j < kNu; ++j) add_j(r + i, u_idx(k) + j);
      }
      for (int j = 0; j < kNu; ++j) {
        add_j(r + 5 + j, u_idx(k) + j);
        if (k > 0) add_j(r + 5 + j, u_idx(k - 1) + j);
      }
      add_j(r + 8, s_idx(k) + 3);
      add_j(r + 8, s_idx(k) + 4);
      add_j(r + 9, s_idx(k) + 0);
      add_j(r + 9, s_idx(k) + 1);
      add_j(r + 9, sl_idx(k));
    }
    // Hessian (lower triangle): per stage the dense 8x8 block over [s_k, u_k], the 5x5 block of
    // s_N, the diagonal coupling u_k / u_{k-1}, the slack diagonal.
    std::map<std::pair<int, int>, int> at;
    auto reg = [&](int a, int b) {
      const std::pair<int, int> key(std::max(a, b), std::min(a, b));
      auto it = at.find(key);
      if (it != at.end()) return it->second;
      const int idx = static_cast<int>(hrow_.size());
      at.emplace(key, idx);
      hrow_.push_back(key.first);
      hcol_.push_back(key.second);
      return idx;
    };
    stage_.resize(n_);
    cross_.resize(n_);
    slack_.resize(n_);
    for (int k = 0; k < n_; ++k) {
      std::array<int, 8> var{};
      for (int i = 0; i < kNx; ++i) var[i] = k > 0 ? s_idx(k - 1) + i : -1;
      for (int j = 0; j < kNu; ++j) var[kNx + j] = u_idx(k) + j;
      for (auto& row : stage_[k]) row.fill(-1);
      for (int i = 0; i < 8; ++i) {
        for (int j = 0; j <= i; ++j) {
          if (var[i] >= 0 && var[j] >= 0) stage_[k][i][j] = reg(var[i], var[j]);
        }
      }
      for (int j = 0; j < kNu; ++j) cross_[k][j] = k > 0 ? reg(u_idx(k) + j, u_idx(k - 1) + j) : -1;
      slack_[k] = reg(sl_idx(k), sl_idx(k));
    }
    for (int i = 0; i < kNx; ++i) {
      for (int j = 0; j <= i; ++j) last_[i][j] = reg(s_idx(n_ - 1) + i, s_idx(n_ - 1) + j);
    }
  }
  void add_j(int r, int c) {
    jrow_.push_back(r);
    jcol_.push_back(c);
  }

  const Ocp& ocp_;
  const int n_;
  std::vector<Index> jrow_, jcol_, hrow_, hcol_;
  std::vector<std::array<std::array<int, 8>, 8>> stage_;
  std::vector<std::array<int, kNu>> cross_;
  std::vector<int> slack_;
  std::array<std::array<int, kNx>, kNx> last_{};
  Eigen::VectorXd lo_, hi_;
};

// finalize_solution's lambda argument is the constraint multipliers; capture it by wrapping.
class MpcTnlpWithLambda final : public MpcTnlp {
 public:
  using MpcTnlp::MpcTnlp;
  void finalize_solution(Ipopt::SolverReturn st, Index n, const Number* x, const Number* zl,
                         const Number* zu, Index m, const Number* g, const Number* lambda,
                         Number obj, const Ipopt::IpoptData* d,
                         Ipopt::IpoptCalculatedQuantities* q) override {
    MpcTnlp::finalize_solution(st, n, x, zl, zu, m, g, lambda, obj, d, q);
    set_lambda(lambda, m);
  }
};

class IpoptSolver final : public MpcSolver {
 public:
  IpoptSolver(const Ocp& ocp, const SolverOptions& o)
      : MpcSolver(ocp, o),
        tnlp_(new MpcTnlpWithLambda(ocp)),
        base_(Ipopt::GetRawPtr(tnlp_)),
        app_(make_application(o)) {}
  std::string name() const override { return "ipopt"; }
  // The next solve is OptimizeTNLP, not ReOptimizeTNLP: new algorithm objects and a new MUMPS
  // analysis, so nothing of the solves before carries over (the TNLP keeps only the last
  // solve's outputs; SolverConformance checks the next solve bit for bit).
  void do_reset() override { first_ = true; }

 private:
  static Ipopt::SmartPtr<Ipopt::IpoptApplication> make_application(const SolverOptions& o) {
    Ipopt::SmartPtr<Ipopt::IpoptApplication> app = IpoptApplicationFactory();
    // MUMPS allocates and frees its work arrays on every factorisation; keep glibc from
    // returning them to the kernel each time (the page faults were a large share of a solve).
    static const bool malloc_tuned = [] {
      mallopt(M_TRIM_THRESHOLD, 64 << 20);
      mallopt(M_MMAP_THRESHOLD, 16 << 20);
      return true;
    }();
    (void)malloc_tuned;
    auto opt = app->Options();
    opt->SetStringValue("sb", "yes");
    opt->SetIntegerValue("print_level", o.print_level);
    opt->SetStringValue("hessian_approximation", "exact");
    opt->SetNumericValue("tol", o.tolerance);
    opt->SetNumericValue("acceptable_tol", o.acceptable_tolerance);
    opt->SetIntegerValue("acceptable_iter", 3);
    opt->SetIntegerValue("max_iter", o.max_iterations);
    opt->SetStringValue("linear_solver", "mumps");
    opt->SetIntegerValue("mumps_permuting_scaling", 0);
    opt->SetIntegerValue("mumps_scaling", 0);
    opt->SetStringValue("mu_strategy", "monotone");
    opt->SetStringValue("nlp_scaling_method", "none");
    // Warm start: the shifted solution is close to the new one; keep it nearly where it is.
    opt->SetNumericValue("warm_start_bound_push", 1e-6);
    opt->SetNumericValue("warm_start_bound_frac", 1e-6);
    opt->SetNumericValue("warm_start_slack_bound_push", 1e-6);
    opt->SetNumericValue("warm_start_slack_bound_frac", 1e-6);
    opt->SetNumericValue("warm_start_mult_bound_push", 1e-6);
    if (app->Initialize() != Ipopt::Solve_Succeeded) {
      throw std::runtime_error("Ipopt: initialisation failed");
    }
    return app;
  }

 protected:
  SolveResult do_solve(const OcpParameters& p, const WarmStart& start, bool warm, double budget_s,
                       int max_iterations) override {
    MpcTnlp& t = *tnlp_;
    t.p = &p;
    t.start = &start;
    const bool mult = warm && opt_.warm_start_multipliers && !start.lambda.empty();
    t.use_multipliers = mult;
    t.deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                    std::chrono::duration<double>(budget_s));
    t.result = SolveResult{};
    t.iterations = 0;
    t.timed_out = false;
    t.last_mu = 0.0;
    t.acceptable_tolerance = opt_.acceptable_tolerance;
    t.last_iterate = Clock::now();
    t.iteration_time = Clock::duration::zero();
    auto opt = app_->Options();
    opt->SetStringValue("warm_start_init_point", mult ? "yes" : "no");
    // From an unconverged iterate the barrier continues where it stopped.
    opt->SetNumericValue("mu_init", mult ? std::max(1e-4, start.mu) : 0.1);
    opt->SetIntegerValue("max_iter", max_iterations);
    // Ipopt 3.11 measures max_cpu_time from the application's first solve, not per call (with
    // ReOptimizeTNLP every later solve "ran out"): the wall-time budget is enforced by
    // intermediate_callback alone; max_cpu_time is only a backstop.
    opt->SetNumericValue("max_cpu_time", 1e6);
    // The structure never changes: after the first solve, ReOptimizeTNLP keeps Ipopt's
    // algorithm objects and MUMPS's symbolic analysis.
    const Ipopt::ApplicationReturnStatus st =
        first_ ? app_->OptimizeTNLP(base_) : app_->ReOptimizeTNLP(base_);
    first_ = false;
    SolveResult r = std::move(t.result);
    r.iterations = t.iterations;
    switch (st) {
      case Ipopt::Solve_Succeeded:
        r.status = SolveStatus::kSolved;
        break;
      case Ipopt::Solved_To_Acceptable_Level:
        r.status = SolveStatus::kAcceptable;
        break;
      case Ipopt::Maximum_Iterations_Exceeded:
        r.status = SolveStatus::kMaxIterations;
        break;
      case Ipopt::Maximum_CpuTime_Exceeded:
        r.status = SolveStatus::kTimeout;
        break;
      case Ipopt::User_Requested_Stop:
        r.status = t.timed_out ? SolveStatus::kTimeout : SolveStatus::kNumericalError;
        break;
      case Ipopt::Infeasible_Problem_Detected:
        r.status = SolveStatus::kInfeasible;
        break;
      default:
        r.status = SolveStatus::kNumericalError;
        r.message = "Ipopt status " + std::to_string(static_cast<int>(st));
        break;
    }
    // A converged solution's warm start starts the barrier at mu_init as before; an unconverged
    // iterate's continues where it stopped.
    if (!converged(r.status)) r.mu = t.last_mu;
    if (r.solution.inputs.empty()) {
      r.solution = start.primal;
      if (r.message.empty()) r.message = "no iterate returned";
    }
    return r;
  }

 private:
  Ipopt::SmartPtr<MpcTnlpWithLambda> tnlp_;
  Ipopt::SmartPtr<Ipopt::TNLP> base_;
  Ipopt::SmartPtr<Ipopt::IpoptApplication> app_;
  bool first_ = true;
};

}  // namespace

std::unique_ptr<MpcSolver> make_ipopt_solver(const Ocp& ocp, const SolverOptions& options) {
  return std::make_unique<IpoptSolver>(ocp, options);
}

}  // namespace vcm::mpc
