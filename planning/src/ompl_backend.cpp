// The only translation unit that includes OMPL: state spaces, exact validity and motion checks,
// the grid-guided sampler and planner, simplification, and the ompl::tools::Benchmark runner.
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <limits>
#include <mutex>
#include <stdexcept>

#include <ompl/base/MotionValidator.h>
#include <ompl/base/Planner.h>
#include <ompl/base/ProblemDefinition.h>
#include <ompl/base/ScopedState.h>
#include <ompl/base/SpaceInformation.h>
#include <ompl/base/StateSampler.h>
#include <ompl/base/StateValidityChecker.h>
#include <ompl/base/goals/GoalState.h>
#include <ompl/base/objectives/PathLengthOptimizationObjective.h>
#include <ompl/base/spaces/DubinsStateSpace.h>
#include <ompl/base/spaces/ReedsSheppStateSpace.h>
#include <ompl/base/spaces/SE2StateSpace.h>
#include <ompl/geometric/PathGeometric.h>
#include <ompl/geometric/PathSimplifier.h>
#include <ompl/geometric/SimpleSetup.h>
#include <ompl/geometric/planners/informedtrees/BITstar.h>
#include <ompl/geometric/planners/prm/PRMstar.h>
#include <ompl/geometric/planners/rrt/InformedRRTstar.h>
#include <ompl/geometric/planners/rrt/RRTConnect.h>
#include <ompl/geometric/planners/rrt/RRTstar.h>
#include <ompl/tools/benchmark/Benchmark.h>
#include <ompl/util/Console.h>
#include <ompl/util/RandomNumbers.h>

#include "backends.hpp"
#include "vcm/planning/grid_search.hpp"
#include "vcm/planning/ompl_benchmark.hpp"

namespace vcm::planning {
namespace {

namespace ob = ompl::base;
namespace og = ompl::geometric;
using Clock = std::chrono::steady_clock;

Clock::duration seconds(double s) {
  return std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(s));
}

void init_ompl_once(uint32_t seed) {
  static std::once_flag flag;
  std::call_once(flag, [seed] {
    ompl::msg::setLogLevel(ompl::msg::LOG_WARN);  // warnings go to stderr; stdout stays clean
    if (seed > 0) ompl::RNG::setSeed(seed);
  });
}

Vec2 xy(const ob::State* s) {
  const auto* se2 = s->as<ob::SE2StateSpace::StateType>();
  return {se2->getX(), se2->getY()};
}

// ---------------------------------------------------------------- validity and motions

// While the inner planner runs, every check after this deadline answers "invalid", so that a
// planner busy inside one long step (BIT* in OMPL 1.5 checks its termination condition only
// between iterations) gets no new edges and returns soon. 0 = no deadline.
using Deadline = std::atomic<int64_t>;
bool past(const Deadline* d) {
  const int64_t t = d->load(std::memory_order_relaxed);
  return t != 0 && Clock::now().time_since_epoch().count() > t;
}

class ExactValidityChecker final : public ob::StateValidityChecker {
 public:
  ExactValidityChecker(const ob::SpaceInformationPtr& si, const GridCollisionChecker* checker,
                       const Deadline* deadline)
      : ob::StateValidityChecker(si), checker_(checker), deadline_(deadline) {}
  bool isValid(const ob::State* s) const override {
    return !past(deadline_) && si_->satisfiesBounds(s) && checker_->point_free(xy(s));
  }

 private:
  const GridCollisionChecker* checker_;
  const Deadline* deadline_;
};

// Straight motions (SE2): one exact segment check. Curved motions (Reeds-Shepp, Dubins): chords
// at most `step` long, each checked with the radius grown by twice the chord's sagitta, so that
// both the curve and any later chord of the curve at most `step` long stay clear.
class ExactMotionValidator final : public ob::MotionValidator {
 public:
  ExactMotionValidator(const ob::SpaceInformationPtr& si, const GridCollisionChecker* checker,
                       double turning_radius, double step, const Deadline* deadline)
      : ob::MotionValidator(si),
        checker_(checker),
        radius_(turning_radius),
        step_(step),
        deadline_(deadline) {}

  bool checkMotion(const ob::State* s1, const ob::State* s2) const override {
    checks_.fetch_add(1, std::memory_order_relaxed);
    if (past(deadline_)) return false;
    if (radius_ <= 0.0) {
      const bool ok = checker_->segment_free(xy(s1), xy(s2));
      if (!ok) ++invalid_;
      return ok;
    }
    const bool ok = walk(s1, s2, nullptr);
    if (!ok) ++invalid_;
    return ok;
  }

  bool checkMotion(const ob::State* s1, const ob::State* s2,
                   std::pair<ob::State*, double>& last_valid) const override {
    checks_.fetch_add(1, std::memory_order_relaxed);
    if (past(deadline_)) {
      if (last_valid.first) si_->copyState(last_valid.first, s1);
      last_valid.second = 0.0;
      return false;
    }
    const bool ok = walk(s1, s2, &last_valid);
    if (!ok) ++invalid_;
    return ok;
  }

  long checks() const { return checks_.load(); }

 private:
  bool walk(const ob::State* s1, const ob::State* s2,
            std::pair<ob::State*, double>* last_valid) const {
    const ob::StateSpace* space = si_->getStateSpace().get();
    const double d = space->distance(s1, s2);
    const double step = radius_ > 0.0 ? step_ : 0.25 * checker_->map().resolution();
    if (radius_ <= 0.0 && !last_valid) return checker_->segment_free(xy(s1), xy(s2));
    if (radius_ <= 0.0 && checker_->segment_free(xy(s1), xy(s2))) return true;
    const int n = std::max(1, static_cast<int>(std::ceil(d / step)));
    const double chord = d / n;
    const double extra = radius_ > 0.0 ? 2.0 * chord * chord / (8.0 * radius_) : 0.0;
    ob::State* a = si_->allocState();
    ob::State* b = si_->allocState();
    si_->copyState(a, s1);
    bool ok = true;
    int k = 1;
    for (; k <= n; ++k) {
      space->interpolate(s1, s2, static_cast<double>(k) / n, b);
      if (!si_->satisfiesBounds(b) || !checker_->segment_free(xy(a), xy(b), extra)) {
        ok = false;
        break;
      }
      si_->copyState(a, b);
    }
    if (!ok && last_valid) {
      if (last_valid->first) si_->copyState(last_valid->first, a);
      last_valid->second = static_cast<double>(k - 1) / n;
    }
    si_->freeState(a);
    si_->freeState(b);
    return ok;
  }

  const GridCollisionChecker* checker_;
  double radius_;
  double step_;
  const Deadline* deadline_;
  mutable std::atomic<long> checks_{0};
  mutable std::atomic<long> invalid_{0};
};

// ---------------------------------------------------------------- guided sampling

struct Guide {
  std::vector<Vec2> points;
  std::vector<double> cum;  // cumulative length at each point
  double sigma = 1.0;
  double fraction = 0.0;
};

class GuidedSampler final : public ob::StateSampler {
 public:
  GuidedSampler(const ob::StateSpace* space, std::shared_ptr<const Guide> guide)
      : ob::StateSampler(space),
        base_(space->allocDefaultStateSampler()),
        guide_(std::move(guide)) {
    const auto* se2 = space->as<ob::SE2StateSpace>();
    bounds_ = se2->getBounds();
  }
  void sampleUniform(ob::State* state) override {
    if (guide_->points.size() < 2 || rng_.uniform01() >= guide_->fraction) {
      base_->sampleUniform(state);
      return;
    }
    const double s = rng_.uniformReal(0.0, guide_->cum.back());
    const auto it = std::upper_bound(guide_->cum.begin(), guide_->cum.end(), s);
    const size_t i = std::min<size_t>(std::max<ptrdiff_t>(it - guide_->cum.begin(), 1),
                                      guide_->points.size() - 1);
    const double seg = guide_->cum[i] - guide_->cum[i - 1];
    const double t = seg > 0.0 ? (s - guide_->cum[i - 1]) / seg : 0.0;
    const Vec2 p = guide_->points[i - 1] + t * (guide_->points[i] - guide_->points[i - 1]);
    auto* st = state->as<ob::SE2StateSpace::StateType>();
    st->setX(
        std::clamp(p.x() + rng_.gaussian(0.0, guide_->sigma), bounds_.low[0], bounds_.high[0]));
    st->setY(
        std::clamp(p.y() + rng_.gaussian(0.0, guide_->sigma), bounds_.low[1], bounds_.high[1]));
    st->setYaw(rng_.uniformReal(-M_PI, M_PI));
  }
  void sampleUniformNear(ob::State* state, const ob::State* near, double distance) override {
    base_->sampleUniformNear(state, near, distance);
  }
  void sampleGaussian(ob::State* state, const ob::State* mean, double stdDev) override {
    base_->sampleGaussian(state, mean, stdDev);
  }

 private:
  ob::StateSamplerPtr base_;
  std::shared_ptr<const Guide> guide_;
  ob::RealVectorBounds bounds_{2};
};

// ---------------------------------------------------------------- setup

struct Setup {
  ob::StateSpacePtr space;
  ob::SpaceInformationPtr si;
  std::shared_ptr<ExactMotionValidator> motion;
  std::shared_ptr<Deadline> deadline = std::make_shared<Deadline>(0);
  bool curved = false;
};

Setup make_setup(const GridCollisionChecker& checker, const PlannerOptions& o) {
  Setup su;
  const GridMap& map = checker.map();
  const double res = map.resolution();
  if (o.min_turning_radius_m > 0.0) {
    su.curved = true;
    if (o.allow_reverse) {
      su.space = std::make_shared<ob::ReedsSheppStateSpace>(o.min_turning_radius_m);
    } else {
      su.space = std::make_shared<ob::DubinsStateSpace>(o.min_turning_radius_m);
    }
  } else {
    auto se2 = std::make_shared<ob::SE2StateSpace>();
    se2->setSubspaceWeight(1, 0.0);  // yaw is free: distances and lengths are in the plane
    su.space = se2;
  }
  ob::RealVectorBounds b(2);
  b.setLow(0, map.origin().x());
  b.setLow(1, map.origin().y());
  b.setHigh(0, map.origin().x() + map.width() * res);
  b.setHigh(1, map.origin().y() + map.height() * res);
  su.space->as<ob::SE2StateSpace>()->setBounds(b);
  su.si = std::make_shared<ob::SpaceInformation>(su.space);
  su.si->setStateValidityChecker(
      std::make_shared<ExactValidityChecker>(su.si, &checker, su.deadline.get()));
  su.motion = std::make_shared<ExactMotionValidator>(su.si, &checker, o.min_turning_radius_m,
                                                     0.25 * res, su.deadline.get());
  su.si->setMotionValidator(su.motion);
  su.si->setup();
  return su;
}

ob::PlannerPtr alloc_inner(const std::string& name, const ob::SpaceInformationPtr& si, double range,
                           double cell) {
  if (name == "rrtconnect") {
    auto p = std::make_shared<og::RRTConnect>(si);
    // OMPL's default (a fifth of the map's diagonal) is mostly blocked on cluttered grids; ten
    // cells measured 4 ms instead of 81 ms median on random512-10-0 (docs/PLANNING.md).
    p->setRange(range > 0.0 ? range : 10.0 * cell);
    return p;
  }
  if (name == "rrtstar") {
    auto p = std::make_shared<og::RRTstar>(si);
    if (range > 0.0) p->setRange(range);
    return p;
  }
  if (name == "informedrrtstar") {
    auto p = std::make_shared<og::InformedRRTstar>(si);
    if (range > 0.0) p->setRange(range);
    return p;
  }
  if (name == "bitstar") {
    auto p = std::make_shared<og::BITstar>(si, "kBITstar");
    // OMPL 1.5's pruning removes samples one at a time from a GNAT, and a removal can rebuild the
    // whole GNAT (seen in gdb: ImplicitGraph::pruneSamples -> NearestNeighborsGNAT::remove ->
    // rebuildDataStructure). That single step ignores the termination condition and ran for 30 s
    // of a 1 s budget on 8room_000. Without pruning the budget holds (docs/PLANNING.md).
    p->setPruning(false);
    return p;
  }
  if (name == "prmstar") return std::make_shared<og::PRMstar>(si);
  throw std::invalid_argument("no OMPL planner '" + name + "'");
}

ob::OptimizationObjectivePtr make_objective(const ob::SpaceInformationPtr& si,
                                            const PlannerOptions& o) {
  auto obj = std::make_shared<ob::PathLengthOptimizationObjective>(si);
  obj->setCostThreshold(o.stop_at_first_solution ? ob::Cost(std::numeric_limits<double>::infinity())
                                                 : ob::Cost(0.0));
  return obj;
}

// ---------------------------------------------------------------- the guided planner

// One ob::Planner that runs the whole pipeline: grid search, the named OMPL planner with the
// guided sampler, candidate selection and exact simplification, all within options.time_limit_s.
class GuidedPlanner final : public ob::Planner {
 public:
  GuidedPlanner(const Setup& su, const GridCollisionChecker* checker, PlannerOptions o)
      : ob::Planner(su.si, o.planner), su_(su), checker_(checker), o_(std::move(o)) {
    specs_.approximateSolutions = true;
    specs_.optimizingPaths = o_.planner != "rrtconnect";
  }

  void clear() override {
    ob::Planner::clear();
    inner_.reset();
    source_.clear();
    grid_length_ = 0.0;
    no_path_ = false;
    inner_solved_ = false;
    iterations_ = 0;
    grid_ms_ = ompl_ms_ = simplify_ms_ = 0.0;
  }

  void getPlannerData(ob::PlannerData& data) const override {
    if (inner_) inner_->getPlannerData(data);
  }

  ob::PlannerStatus solve(const ob::PlannerTerminationCondition& ptc) override {
    checkValidity();
    const auto t0 = Clock::now();
    const auto deadline = t0 + seconds(o_.time_limit_s);
    auto inner_deadline =
        t0 + seconds(o_.time_limit_s * (o_.simplify ? 1.0 - o_.simplify_share : 1.0));
    const ob::PlannerTerminationCondition total_ptc(
        [&] { return ptc() || Clock::now() >= deadline; });
    const long checks0 = su_.motion->checks();
    auto ms_since = [](Clock::time_point t) {
      return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
    };

    const ob::State* start = pdef_->getStartState(0);
    const auto* goal_state = pdef_->getGoal()->as<ob::GoalState>();
    const Vec2 s = xy(start), g = xy(goal_state->getState());
    const double res = checker_->map().resolution();

    // 1. Grid search.
    auto guide = std::make_shared<Guide>();
    if (o_.guidance == Guidance::kGrid) {
      const GridSearchResult gs = grid_astar(*checker_, s, g, [&] { return total_ptc(); });
      if (gs.stopped) return ob::PlannerStatus::TIMEOUT;
      if (!gs.found) {
        no_path_ = true;
        return ob::PlannerStatus(ob::PlannerStatus::ABORT);
      }
      guide->points = shortcut_path(*checker_, gs.path).points;
      guide->cum.assign(1, 0.0);
      for (size_t i = 1; i < guide->points.size(); ++i) {
        guide->cum.push_back(guide->cum.back() + (guide->points[i] - guide->points[i - 1]).norm());
      }
      guide->sigma = o_.guide_sigma_m > 0.0 ? o_.guide_sigma_m : 2.0 * res;
      guide->fraction = o_.guide_sample_fraction;
      grid_length_ = guide->cum.back();
      grid_ms_ = ms_since(t0);
      // A feasibility planner already holds a solution: give it a shorter run to find another.
      if (o_.planner == "rrtconnect") {
        inner_deadline = std::min(inner_deadline, Clock::now() + seconds(0.25 * o_.time_limit_s));
      }
    }
    if (!guide->points.empty() && guide->fraction > 0.0) {
      su_.space->setStateSamplerAllocator(
          [guide](const ob::StateSpace* sp) { return std::make_shared<GuidedSampler>(sp, guide); });
    } else {
      su_.space->clearStateSamplerAllocator();
    }

    // 2. The OMPL planner.
    inner_ = alloc_inner(o_.planner, si_, o_.range_m, res);
    inner_->setProblemDefinition(pdef_);
    inner_->setup();
    const ob::PlannerTerminationCondition inner_ptc(
        [&] { return ptc() || Clock::now() >= inner_deadline; });
    const auto t_ompl = Clock::now();
    su_.deadline->store(inner_deadline.time_since_epoch().count());
    const ob::PlannerStatus st = inner_->solve(inner_ptc);
    su_.deadline->store(0);
    ompl_ms_ = ms_since(t_ompl);
    const auto& props = inner_->getPlannerProgressProperties();
    const auto it = props.find("iterations INTEGER");
    iterations_ = it != props.end() ? std::atoi(it->second().c_str())
                                    : static_cast<int>(su_.motion->checks() - checks0);

    // 3. Candidates: the OMPL path and the grid path; simplify, check exactly, keep the shortest.
    std::vector<og::PathGeometric> candidates;
    std::vector<std::string> sources;
    const bool exact = st == ob::PlannerStatus::EXACT_SOLUTION && pdef_->hasExactSolution();
    inner_solved_ = exact;
    if (exact) {
      candidates.push_back(*pdef_->getSolutionPath()->as<og::PathGeometric>());
      sources.push_back("ompl");
    }
    if (!su_.curved && guide->points.size() >= 2) {
      og::PathGeometric gp(si_);
      ob::State* tmp = si_->allocState();
      for (size_t i = 0; i < guide->points.size(); ++i) {
        auto* se2 = tmp->as<ob::SE2StateSpace::StateType>();
        se2->setXY(guide->points[i].x(), guide->points[i].y());
        const size_t j = std::min(i + 1, guide->points.size() - 1);
        const Vec2 d = guide->points[j] - guide->points[j > 0 ? j - 1 : 0];
        se2->setYaw(
            i == 0 ? start->as<ob::SE2StateSpace::StateType>()->getYaw()
                   : (i + 1 == guide->points.size()
                          ? goal_state->getState()->as<ob::SE2StateSpace::StateType>()->getYaw()
                          : std::atan2(d.y(), d.x())));
        si_->enforceBounds(tmp);
        gp.append(tmp);
      }
      si_->freeState(tmp);
      candidates.push_back(gp);
      sources.push_back("grid");
    }
    if (candidates.empty()) {
      if (st == ob::PlannerStatus::APPROXIMATE_SOLUTION && pdef_->hasApproximateSolution()) {
        source_ = "ompl";
        return st;
      }
      return ob::PlannerStatus::TIMEOUT;
    }
    const auto t_simplify = Clock::now();
    int best = -1;
    double best_len = std::numeric_limits<double>::infinity();
    for (size_t i = 0; i < candidates.size(); ++i) {
      og::PathGeometric& p = candidates[i];
      if (o_.simplify) simplify(p, total_ptc);
      if (!p.check()) continue;  // exact motion checks of every segment
      const double len = p.length();
      if (len < best_len) {
        best_len = len;
        best = static_cast<int>(i);
      }
    }
    simplify_ms_ = ms_since(t_simplify);
    if (best < 0) return ob::PlannerStatus::TIMEOUT;  // cannot happen: both were valid
    source_ = sources[static_cast<size_t>(best)];
    pdef_->clearSolutionPaths();
    pdef_->addSolutionPath(
        std::make_shared<og::PathGeometric>(candidates[static_cast<size_t>(best)]), false, 0.0,
        getName());
    return ob::PlannerStatus::EXACT_SOLUTION;
  }

  const std::string& source() const { return source_; }
  double grid_length() const { return grid_length_; }
  bool no_path() const { return no_path_; }
  int iterations() const { return iterations_; }
  bool inner_solved() const { return inner_solved_; }
  /// "grid search 3.1 ms, rrtconnect 10.2 ms, simplification 4.0 ms".
  std::string timing() const {
    char buf[160];
    std::snprintf(buf, sizeof buf, "grid search %.1f ms, %s %.1f ms, simplification %.1f ms",
                  grid_ms_, o_.planner.c_str(), ompl_ms_, simplify_ms_);
    return buf;
  }

 private:
  // OMPL's shortcutting steps with the exact motion validator; never smoothBSpline (it can leave
  // the path in collision).
  void simplify(og::PathGeometric& p, const ob::PlannerTerminationCondition& ptc) const {
    og::PathSimplifier ps(si_);
    for (int round = 0; round < 4; ++round) {
      if (round > 0 && ptc()) break;
      const double before = p.length();
      // (collapseCloseVertices is left out: on a 1500-vertex maze path it ran for minutes.)
      ps.reduceVertices(p);
      if (ptc()) break;
      ps.shortcutPath(p);
      if (p.length() > before - 1e-6 * std::max(1.0, before)) break;
    }
  }

  Setup su_;
  const GridCollisionChecker* checker_;
  PlannerOptions o_;
  ob::PlannerPtr inner_;
  std::string source_;
  double grid_length_ = 0.0;
  bool no_path_ = false;
  bool inner_solved_ = false;
  int iterations_ = 0;
  double grid_ms_ = 0.0, ompl_ms_ = 0.0, simplify_ms_ = 0.0;
};

void set_start_goal(const Setup& su, ob::ProblemDefinition& pdef, const Pose2& start,
                    const Pose2& goal) {
  ob::ScopedState<ob::SE2StateSpace> s(su.space), g(su.space);
  s->setXY(start.x, start.y);
  s->setYaw(start.yaw);
  g->setXY(goal.x, goal.y);
  g->setYaw(goal.yaw);
  su.space->enforceBounds(s.get());  // yaw into [-pi, pi)
  su.space->enforceBounds(g.get());
  pdef.setStartAndGoalStates(s, g);
}

// ---------------------------------------------------------------- PathPlanner backend

class OmplPathPlanner final : public PathPlanner {
 public:
  explicit OmplPathPlanner(std::string name) : name_(std::move(name)) {}
  std::string name() const override { return name_; }

 protected:
  PlanResult do_solve(const GridCollisionChecker& checker, const Pose2& start, const Pose2& goal,
                      const PlannerOptions& options) const override {
    init_ompl_once(options.seed);
    PlannerOptions o = options;
    o.planner = name_;
    const Setup su = make_setup(checker, o);
    auto pdef = std::make_shared<ob::ProblemDefinition>(su.si);
    set_start_goal(su, *pdef, start, goal);
    pdef->setOptimizationObjective(make_objective(su.si, o));
    auto planner = std::make_shared<GuidedPlanner>(su, &checker, o);
    planner->setProblemDefinition(pdef);
    planner->setup();
    const ob::PlannerStatus st = planner->solve(ob::plannerNonTerminatingCondition());

    PlanResult r;
    r.iterations = planner->iterations();
    r.grid_length_m = planner->grid_length();
    if (planner->no_path()) {
      r.status = PlanStatus::kNoPath;
      r.message = checker.robot_radius() > 0.0
                      ? "no path on the lattice of cell centres for this robot radius"
                      : "no path exists (8-connected grid search, no corner cutting)";
      return r;
    }
    if (st == ob::PlannerStatus::EXACT_SOLUTION || st == ob::PlannerStatus::APPROXIMATE_SOLUTION) {
      og::PathGeometric path = *pdef->getSolutionPath()->as<og::PathGeometric>();
      r.source = planner->source();
      r.length_m = path.length();
      if (su.curved) {
        const double step = 0.25 * checker.map().resolution();
        path.interpolate(2 * static_cast<unsigned>(std::ceil(r.length_m / step)) + 2);
        for (size_t i = 0; i < path.getStateCount(); ++i) {
          const auto* s = path.getState(i)->as<ob::SE2StateSpace::StateType>();
          r.poses.push_back({s->getX(), s->getY(), s->getYaw()});
          r.path.points.emplace_back(s->getX(), s->getY());
        }
      } else {
        for (size_t i = 0; i < path.getStateCount(); ++i)
          r.path.points.push_back(xy(path.getState(i)));
        r.poses = detail::poses_from_polyline(r.path, start.yaw, goal.yaw);
        r.length_m = r.path.length();
      }
      if (st == ob::PlannerStatus::EXACT_SOLUTION) {
        r.status = PlanStatus::kSolved;
        r.message = r.source == "ompl" ? name_ + " path"
                    : planner->inner_solved()
                        ? "grid-guided path (shorter than " + name_ + "'s own)"
                        : "grid-guided path (" + name_ + " found none in its share of the budget)";
        r.message += "; " + planner->timing();
      } else {
        r.status = PlanStatus::kApproximate;
        r.message = "approximate: the path ends " + std::to_string(pdef->getSolutionDifference()) +
                    " from the goal (state-space distance)";
      }
      return r;
    }
    r.status = PlanStatus::kTimeout;
    r.message = "no path found within " + std::to_string(options.time_limit_s) + " s";
    return r;
  }

 private:
  std::string name_;
};

}  // namespace

namespace detail {
std::unique_ptr<PathPlanner> make_ompl_planner(const std::string& name) {
  return std::make_unique<OmplPathPlanner>(name);
}
}  // namespace detail

// ---------------------------------------------------------------- benchmark

void OmplBenchmarkOptions::validate() const {
  if (planners.empty()) throw std::invalid_argument("OmplBenchmarkOptions.planners is empty");
  for (const std::string& p : planners) {
    if (p == "astar" ||
        std::find(planner_names().begin(), planner_names().end(), p) == planner_names().end()) {
      throw std::invalid_argument("OmplBenchmarkOptions.planners: '" + p +
                                  "' is not an OMPL planner name");
    }
  }
  if (runs < 1) throw std::invalid_argument("OmplBenchmarkOptions.runs must be >= 1");
  PlannerOptions b = base;
  b.planner = planners.front();
  b.validate();
}

std::vector<BenchmarkRun> run_ompl_benchmark(const GridCollisionChecker& checker,
                                             const std::vector<BenchmarkProblem>& problems,
                                             const OmplBenchmarkOptions& options) {
  options.validate();
  init_ompl_once(options.base.seed);
  if (!options.log_dir.empty()) std::filesystem::create_directories(options.log_dir);
  std::vector<BenchmarkRun> out;
  for (const BenchmarkProblem& pb : problems) {
    const Setup su = make_setup(checker, options.base);
    og::SimpleSetup ss(su.si);
    set_start_goal(su, *ss.getProblemDefinition(), {pb.start.x(), pb.start.y(), 0.0},
                   {pb.goal.x(), pb.goal.y(), 0.0});
    ss.setOptimizationObjective(make_objective(su.si, options.base));
    ompl::tools::Benchmark bench(ss, options.experiment + "_" + std::to_string(pb.id));
    for (const std::string& name : options.planners) {
      PlannerOptions o = options.base;
      o.planner = name;
      bench.addPlanner(std::make_shared<GuidedPlanner>(su, &checker, o));
    }
    Clock::time_point t_run;
    bench.setPreRunEvent([&](const ob::PlannerPtr&) { t_run = Clock::now(); });
    bench.setPostRunEvent([&](const ob::PlannerPtr& p, ompl::tools::Benchmark::RunProperties& run) {
      BenchmarkRun rec;
      // The planner's own solve() wall time as ompl::tools::Benchmark measured it (our pre/post
      // events would add the Benchmark's bookkeeping, e.g. BIT*'s getPlannerData).
      const auto tr = run.find("time REAL");
      rec.time_ms = tr != run.end()
                        ? 1000.0 * std::stod(tr->second)
                        : std::chrono::duration<double, std::milli>(Clock::now() - t_run).count();
      rec.planner = p->getName();
      rec.problem_id = pb.id;
      rec.optimal_length = pb.optimal_length;
      const auto* gp = dynamic_cast<const GuidedPlanner*>(p.get());
      rec.source = gp ? gp->source() : "";
      const auto& pd = ss.getProblemDefinition();
      rec.solved = pd->hasExactSolution();
      if (rec.solved) {
        const auto* path = pd->getSolutionPath()->as<og::PathGeometric>();
        Path poly;
        for (size_t i = 0; i < path->getStateCount(); ++i)
          poly.points.push_back(xy(path->getState(i)));
        rec.valid = su.curved ? path->check() : checker.path_free(poly);
        rec.length_m = path->length();
      }
      run["vcm_valid BOOLEAN"] = rec.valid ? "1" : "0";
      run["vcm_length REAL"] = std::to_string(rec.length_m);
      run["vcm_time_ms REAL"] = std::to_string(rec.time_ms);
      run["vcm_from_grid BOOLEAN"] = rec.source == "grid" ? "1" : "0";
      out.push_back(rec);
    });
    ompl::tools::Benchmark::Request req(options.base.time_limit_s, 4096.0,
                                        static_cast<unsigned>(options.runs), 0.05, false, false,
                                        false);
    bench.benchmark(req);
    if (!options.log_dir.empty()) {
      bench.saveResultsToFile((std::filesystem::path(options.log_dir) /
                               (options.experiment + "_" + std::to_string(pb.id) + ".log"))
                                  .string()
                                  .c_str());
    }
  }
  return out;
}

}  // namespace vcm::planning
