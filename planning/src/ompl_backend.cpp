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
#include <ompl/base/samplers/InformedStateSampler.h>
#include <ompl/base/samplers/informed/PathLengthDirectInfSampler.h>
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

struct Guide;
void mark_guide(Guide* g, const Vec2& a, const Vec2& b);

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
    if (past(deadline_) || !si_->satisfiesBounds(s)) return false;
    if (!checker_->rectangle()) return checker_->point_free(xy(s));
    const auto* se2 = s->as<ob::SE2StateSpace::StateType>();
    return checker_->pose_free({se2->getX(), se2->getY(), se2->getYaw()});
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
      const bool ok = straight_free(s1, s2);
      if (!ok) ++invalid_;
      if (ok && guide_) mark_guide(guide_, xy(s1), xy(s2));
      return ok;
    }
    const bool ok = walk(s1, s2, nullptr);
    if (!ok) ++invalid_;
    return ok;
  }

  /// While set, every valid straight motion is reported to the guide's progress.
  void set_guide(Guide* g) { guide_ = g; }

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
    if (ok && guide_ && radius_ <= 0.0) mark_guide(guide_, xy(s1), xy(s2));
    return ok;
  }

  long checks() const { return checks_.load(); }

  /// A straight SE2 motion. Rectangle: turn on the spot at s1 from its yaw to the heading of the
  /// segment, drive, turn at s2 to its yaw (a zero-length motion is a turn).
  bool straight_free(const ob::State* s1, const ob::State* s2) const {
    if (!checker_->rectangle()) return checker_->segment_free(xy(s1), xy(s2));
    const Vec2 a = xy(s1), b = xy(s2);
    const double y1 = s1->as<ob::SE2StateSpace::StateType>()->getYaw();
    const double y2 = s2->as<ob::SE2StateSpace::StateType>()->getYaw();
    const Vec2 d = b - a;
    if (!(d.norm() > 0.0)) return checker_->turn_free(a, y1, y2);
    const double h = std::atan2(d.y(), d.x());
    return checker_->turn_free(a, y1, h) && checker_->segment_free(a, b) &&
           checker_->turn_free(b, h, y2);
  }

 private:
  bool walk(const ob::State* s1, const ob::State* s2,
            std::pair<ob::State*, double>* last_valid) const {
    const ob::StateSpace* space = si_->getStateSpace().get();
    const double d = space->distance(s1, s2);
    const double step = radius_ > 0.0 ? step_ : 0.25 * checker_->map().resolution();
    if (radius_ <= 0.0 && !last_valid) return straight_free(s1, s2);
    if (radius_ <= 0.0 && straight_free(s1, s2)) return true;
    if (radius_ <= 0.0 && checker_->rectangle()) {
      if (last_valid->first) si_->copyState(last_valid->first, s1);
      last_valid->second = 0.0;
      return false;
    }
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
  Guide* guide_ = nullptr;
  mutable std::atomic<long> checks_{0};
  mutable std::atomic<long> invalid_{0};
};

// ---------------------------------------------------------------- guided sampling

// The shortcut grid-search path and the planner's progress along it. Guided samples come in two
// kinds, half each:
// - along the whole path: uniform in arc length, spread around it, half of them tightly
//   (sigma_tight, so that they land inside one-cell doors and corridors, where the straight motion
//   from the previous tree node along the guide is free) and half wider (sigma, to let the
//   optimizing planners find shortcuts next to it);
// - at the frontiers: the exact motion validator reports every valid motion; a motion that ends
//   near the guide marks the guide's arc-length bins between its ends as reached. `lo` is the end
//   of the run of reached bins that begins at the start, `hi` the beginning of the run that ends
//   at the goal; frontier samples are drawn tightly within `window` after lo or before hi. So the
//   trees grow along the guide in steps instead of waiting for a uniform sample to land just
//   ahead of them, which on a 3000-cell maze path is the difference between O(n) and O(n^2)
//   samples. The samples are only samples: every edge is still OMPL's, checked exactly.
struct Guide {
  std::vector<Vec2> points;
  std::vector<double> cum;  // cumulative length at each point
  double sigma = 1.0;
  double sigma_tight = 0.25;
  double fraction = 0.0;
  double window = 4.0;
  bool two_sided = true;  // the planner grows a tree from the goal too (RRTConnect, PRM*)
  double frontier_share = 0.5;
  bool align_yaw = false;  // rectangle footprint: tight samples take the guide's heading
  ob::RealVectorBounds bounds{2};
  // Progress.
  Vec2 origin = Vec2::Zero();
  double res = 1.0;
  int w = 0, h = 0;
  std::vector<float> cell_arc;   // arc length of the nearest guide point, per cell; < 0: far
  std::vector<uint8_t> reached;  // per bin of length res
  size_t lo = 0, hi = 0;

  bool usable() const { return points.size() >= 2 && cum.back() > 0.0 && fraction > 0.0; }

  void init_progress(const GridMap& map) {
    origin = map.origin();
    res = map.resolution();
    w = map.width();
    h = map.height();
    cell_arc.assign(static_cast<size_t>(w) * h, -1.0f);
    std::vector<float> best(cell_arc.size(), std::numeric_limits<float>::infinity());
    const double step = 0.25 * res;
    for (size_t i = 1; i < points.size(); ++i) {
      const double seg = cum[i] - cum[i - 1];
      const int n = std::max(1, static_cast<int>(std::ceil(seg / step)));
      for (int k = 0; k <= n; ++k) {
        const double t = static_cast<double>(k) / n;
        const Vec2 p = points[i - 1] + t * (points[i] - points[i - 1]);
        const int c0 = static_cast<int>(std::floor((p.x() - origin.x()) / res));
        const int r0 = static_cast<int>(std::floor((p.y() - origin.y()) / res));
        for (int r = r0 - 1; r <= r0 + 1; ++r) {
          for (int c = c0 - 1; c <= c0 + 1; ++c) {
            if (c < 0 || r < 0 || c >= w || r >= h) continue;
            const size_t idx = static_cast<size_t>(r) * w + c;
            const Vec2 centre = origin + res * Vec2(c + 0.5, r + 0.5);
            const float d = static_cast<float>((centre - p).norm());
            if (d < best[idx]) {
              best[idx] = d;
              cell_arc[idx] = static_cast<float>(cum[i - 1] + t * seg);
            }
          }
        }
      }
    }
    reached.assign(static_cast<size_t>(std::ceil(cum.back() / res)) + 1, 0);
    reached.front() = reached.back() = 1;
    lo = 0;
    hi = reached.size() - 1;
  }

  double arc_at(const Vec2& p) const {
    const int c = static_cast<int>(std::floor((p.x() - origin.x()) / res));
    const int r = static_cast<int>(std::floor((p.y() - origin.y()) / res));
    if (c < 0 || r < 0 || c >= w || r >= h) return -1.0;
    return cell_arc[static_cast<size_t>(r) * w + c];
  }

  /// A valid motion a -> b was found (so b is, or is about to be, in a tree).
  void mark(const Vec2& a, const Vec2& b) {
    if (reached.empty()) return;
    const double sb = arc_at(b);
    if (sb < 0.0) return;
    const double sa = arc_at(a);
    const double s0 = sa < 0.0 ? sb : std::min(sa, sb), s1 = sa < 0.0 ? sb : std::max(sa, sb);
    const size_t last = reached.size() - 1;
    const size_t b0 = std::min(last, static_cast<size_t>(s0 / res));
    const size_t b1 = std::min(last, static_cast<size_t>(std::ceil(s1 / res)));
    for (size_t k = b0; k <= b1; ++k) reached[k] = 1;
    while (lo < last && reached[lo + 1]) ++lo;
    while (hi > 0 && reached[hi - 1]) --hi;
  }

  double heading_at(double s) const {
    s = std::clamp(s, 0.0, cum.back());
    const auto it = std::upper_bound(cum.begin(), cum.end(), s);
    const size_t i = std::min<size_t>(std::max<ptrdiff_t>(it - cum.begin(), 1), points.size() - 1);
    const Vec2 d = points[i] - points[i - 1];
    return std::atan2(d.y(), d.x());
  }

  Vec2 at(double s) const {
    s = std::clamp(s, 0.0, cum.back());
    const auto it = std::upper_bound(cum.begin(), cum.end(), s);
    const size_t i = std::min<size_t>(std::max<ptrdiff_t>(it - cum.begin(), 1), points.size() - 1);
    const double seg = cum[i] - cum[i - 1];
    const double t = seg > 0.0 ? (s - cum[i - 1]) / seg : 0.0;
    return points[i - 1] + t * (points[i] - points[i - 1]);
  }

  void sample(ompl::RNG& rng, ob::State* state) const {
    Vec2 p;
    double sd, s = -1.0;
    if (!reached.empty() && lo + 1 < hi && rng.uniform01() < frontier_share) {
      s = !two_sided || rng.uniform01() < 0.5 ? lo * res + rng.uniformReal(0.0, window)
                                              : hi * res - rng.uniformReal(0.0, window);
      p = at(s);
      sd = sigma_tight;
    } else if (rng.uniform01() < 1.0 / 3.0) {
      // A vertex of the guide (its turns: the places a straight extension cannot reach).
      const size_t i = static_cast<size_t>(rng.uniformInt(0, static_cast<int>(points.size()) - 1));
      p = points[i];
      s = cum[i];
      sd = sigma_tight;
    } else {
      s = rng.uniformReal(0.0, cum.back());
      p = at(s);
      sd = rng.uniform01() < 0.5 ? sigma_tight : sigma;
    }
    auto* st = state->as<ob::SE2StateSpace::StateType>();
    st->setX(std::clamp(p.x() + rng.gaussian(0.0, sd), bounds.low[0], bounds.high[0]));
    st->setY(std::clamp(p.y() + rng.gaussian(0.0, sd), bounds.low[1], bounds.high[1]));
    if (align_yaw && sd <= sigma_tight) {
      st->setYaw(std::remainder(heading_at(s) + rng.gaussian(0.0, 0.05), 2.0 * M_PI));
    } else {
      st->setYaw(rng.uniformReal(-M_PI, M_PI));
    }
  }
};

void mark_guide(Guide* g, const Vec2& a, const Vec2& b) {
  g->mark(a, b);
}

// The space's sampler (RRTConnect, RRT*, PRM* through the uniform valid-state sampler).
class GuidedSampler final : public ob::StateSampler {
 public:
  GuidedSampler(const ob::StateSpace* space, std::shared_ptr<Guide> guide)
      : ob::StateSampler(space),
        base_(space->allocDefaultStateSampler()),
        guide_(std::move(guide)) {}
  void sampleUniform(ob::State* state) override {
    if (!guide_->usable() || rng_.uniform01() >= guide_->fraction) {
      base_->sampleUniform(state);
      return;
    }
    guide_->sample(rng_, state);
  }
  void sampleUniformNear(ob::State* state, const ob::State* near, double distance) override {
    base_->sampleUniformNear(state, near, distance);
  }
  void sampleGaussian(ob::State* state, const ob::State* mean, double stdDev) override {
    base_->sampleGaussian(state, mean, stdDev);
  }

 private:
  ob::StateSamplerPtr base_;
  std::shared_ptr<Guide> guide_;
};

// The informed samplers of InformedRRT* and BIT* bypass the space's sampler: this one draws the
// same guided samples, but only those inside the informed set (heuristic solution cost below the
// current best: before the first solution every guided sample), and otherwise delegates to OMPL's
// direct informed sampler. So the informed planners keep their focusing once a path exists.
class GuidedInformedSampler final : public ob::InformedSampler {
 public:
  GuidedInformedSampler(const ob::ProblemDefinitionPtr& pdef, unsigned int max_calls,
                        std::shared_ptr<Guide> guide)
      : ob::InformedSampler(pdef, max_calls),
        base_(std::make_shared<ob::PathLengthDirectInfSampler>(pdef, max_calls)),
        guide_(std::move(guide)) {}

  bool sampleUniform(ob::State* state, const ob::Cost& max_cost) override {
    if (guided(state, nullptr, max_cost)) return true;
    return base_->sampleUniform(state, max_cost);
  }
  bool sampleUniform(ob::State* state, const ob::Cost& min_cost,
                     const ob::Cost& max_cost) override {
    if (guided(state, &min_cost, max_cost)) return true;
    return base_->sampleUniform(state, min_cost, max_cost);
  }
  bool hasInformedMeasure() const override { return base_->hasInformedMeasure(); }
  double getInformedMeasure(const ob::Cost& c) const override {
    return base_->getInformedMeasure(c);
  }
  double getInformedMeasure(const ob::Cost& lo, const ob::Cost& hi) const override {
    return base_->getInformedMeasure(lo, hi);
  }

 private:
  bool guided(ob::State* state, const ob::Cost* min_cost, const ob::Cost& max_cost) {
    if (!guide_->usable() || rng_.uniform01() >= guide_->fraction) return false;
    for (int attempt = 0; attempt < 4; ++attempt) {
      guide_->sample(rng_, state);
      if (!std::isfinite(max_cost.value())) return true;
      const ob::Cost h = heuristicSolnCost(state);
      if (opt_->isCostBetterThan(h, max_cost) &&
          (!min_cost || !opt_->isCostBetterThan(h, *min_cost)))
        return true;
    }
    return false;
  }

  std::shared_ptr<ob::InformedSampler> base_;
  std::shared_ptr<Guide> guide_;
  ompl::RNG rng_;
};

// Path length, with the guided informed sampler while a guide is set.
class GuidedObjective final : public ob::PathLengthOptimizationObjective {
 public:
  explicit GuidedObjective(const ob::SpaceInformationPtr& si)
      : ob::PathLengthOptimizationObjective(si) {}
  void set_guide(std::shared_ptr<Guide> g) { guide_ = std::move(g); }
  ob::InformedSamplerPtr allocInformedStateSampler(const ob::ProblemDefinitionPtr& pdef,
                                                   unsigned int max_calls) const override {
    if (guide_ && guide_->usable())
      return std::make_shared<GuidedInformedSampler>(pdef, max_calls, guide_);
    return ob::PathLengthOptimizationObjective::allocInformedStateSampler(pdef, max_calls);
  }

 private:
  std::shared_ptr<Guide> guide_;
};

// ---------------------------------------------------------------- setup

// SE2 for the rectangle footprint, whose motion between two states is: turn on the spot to the
// heading of the segment, drive straight, turn to the second state's yaw (what the motion
// validator checks). Interpolation follows that motion, with the turns at the ends (yaw does not
// count in distances): every state strictly between lies on the segment with its heading. So any
// piece of a valid motion is itself a valid motion, which OMPL's steering and shortcutting
// assume. A zero-length motion is a turn on the spot, interpolated as SE2 does.
class DriveTurnSE2StateSpace final : public ob::SE2StateSpace {
 public:
  void interpolate(const ob::State* from, const ob::State* to, double t,
                   ob::State* state) const override {
    if (t <= 0.0) {
      copyState(state, from);
      return;
    }
    if (t >= 1.0) {
      copyState(state, to);
      return;
    }
    const auto* a = from->as<StateType>();
    const auto* b = to->as<StateType>();
    const double dx = b->getX() - a->getX(), dy = b->getY() - a->getY();
    if (!(std::hypot(dx, dy) > 0.0)) {
      ob::SE2StateSpace::interpolate(from, to, t, state);
      return;
    }
    auto* s = state->as<StateType>();
    s->setXY(a->getX() + t * dx, a->getY() + t * dy);
    s->setYaw(std::atan2(dy, dx));
  }
};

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
    if (checker.rectangle()) {
      throw std::invalid_argument(
          "PlannerOptions.min_turning_radius_m > 0 needs the circle footprint (the rectangle is "
          "supported for the turn-on-the-spot SE2 model only)");
    }
    su.curved = true;
    if (o.allow_reverse) {
      su.space = std::make_shared<ob::ReedsSheppStateSpace>(o.min_turning_radius_m);
    } else {
      su.space = std::make_shared<ob::DubinsStateSpace>(o.min_turning_radius_m);
    }
  } else {
    std::shared_ptr<ob::SE2StateSpace> se2 = checker.rectangle()
                                                 ? std::make_shared<DriveTurnSE2StateSpace>()
                                                 : std::make_shared<ob::SE2StateSpace>();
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
    // cells solve them many times faster (docs/PLANNING.md).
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
    // rebuildDataStructure). That single step ignores the termination condition and can overrun
    // the budget many times over (seen on 8room_000). Without pruning the budget holds
    // (docs/PLANNING.md).
    p->setPruning(false);
    return p;
  }
  if (name == "prmstar") return std::make_shared<og::PRMstar>(si);
  throw std::invalid_argument("no OMPL planner '" + name + "'");
}

ob::OptimizationObjectivePtr make_objective(const ob::SpaceInformationPtr& si,
                                            const PlannerOptions& o) {
  auto obj = std::make_shared<GuidedObjective>(si);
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
    ompl_valid_ = false;
    ompl_length_ = 0.0;
    ompl_path_.points.clear();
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
      guide->sigma_tight = std::min(guide->sigma, 0.25 * res);
      guide->fraction = o_.guide_sample_fraction;
      guide->bounds = su_.space->as<ob::SE2StateSpace>()->getBounds();
      // BIT* draws a batch of samples before it checks any edge, so its frontier moves once
      // per batch: a longer window.
      guide->window = (o_.planner == "bitstar" ? 16.0 : 4.0) * res;
      guide->two_sided = o_.planner == "rrtconnect" || o_.planner == "prmstar";
      guide->align_yaw = checker_->rectangle();
      guide->init_progress(checker_->map());
      grid_length_ = guide->cum.back();
      grid_ms_ = ms_since(t0);
      // A feasibility planner already holds a solution (the grid candidate): give it a shorter
      // run to find another.
      if (o_.planner == "rrtconnect" && o_.guide_candidate) {
        inner_deadline = std::min(inner_deadline, Clock::now() + seconds(0.25 * o_.time_limit_s));
      }
    }
    auto* objective = dynamic_cast<GuidedObjective*>(pdef_->getOptimizationObjective().get());
    if (guide->usable()) {
      su_.space->setStateSamplerAllocator(
          [guide](const ob::StateSpace* sp) { return std::make_shared<GuidedSampler>(sp, guide); });
      if (objective) objective->set_guide(guide);
      su_.motion->set_guide(guide.get());
    } else {
      su_.space->clearStateSamplerAllocator();
      if (objective) objective->set_guide(nullptr);
    }

    // 2. The OMPL planner.
    inner_ = alloc_inner(o_.planner, si_, o_.range_m, res);
    if (auto* bit = dynamic_cast<og::BITstar*>(inner_.get()); bit && guide->usable()) {
      // One batch should hold a few guided samples per vertex of the guide.
      bit->setSamplesPerBatch(
          static_cast<unsigned>(std::clamp<size_t>(8 * guide->points.size(), 100, 4000)));
    }
    inner_->setProblemDefinition(pdef_);
    inner_->setup();
    const ob::PlannerTerminationCondition inner_ptc(
        [&] { return ptc() || Clock::now() >= inner_deadline; });
    const auto t_ompl = Clock::now();
    su_.deadline->store(inner_deadline.time_since_epoch().count());
    const ob::PlannerStatus st = inner_->solve(inner_ptc);
    su_.deadline->store(0);
    su_.space->clearStateSamplerAllocator();
    if (objective) objective->set_guide(nullptr);
    su_.motion->set_guide(nullptr);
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
    if (!su_.curved && guide->points.size() >= 2 && o_.guide_candidate) {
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
      if (o_.simplify) {
        // One shortcutting step does not look at the termination condition (on a 1500-vertex
        // maze path it can take tens of ms): after the deadline every check answers "invalid",
        // so that it changes nothing more and returns.
        su_.deadline->store(deadline.time_since_epoch().count());
        simplify(p, total_ptc);
        su_.deadline->store(0);
      }
      const bool ok = p.check();  // exact motion checks of every segment
      if (sources[i] == "ompl") {
        ompl_valid_ = ok;
        ompl_length_ = p.length();
        ompl_path_.points.clear();
        for (size_t k = 0; k < p.getStateCount(); ++k)
          ompl_path_.points.push_back(xy(p.getState(k)));
      }
      if (!ok) continue;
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
  /// The named planner's own exact solution after simplification, whether or not it was returned
  /// (empty when it found none), its validity (exact motion checks) and length.
  const Path& ompl_path() const { return ompl_path_; }
  bool ompl_valid() const { return ompl_valid_; }
  double ompl_length() const { return ompl_length_; }
  /// "grid search <ms> ms, <planner> <ms> ms, simplification <ms> ms" (wall time of each part).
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
  bool ompl_valid_ = false;
  double ompl_length_ = 0.0;
  Path ompl_path_;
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
      r.message = detail::no_path_message(checker);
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
        if (checker.rectangle() && st != ob::PlannerStatus::EXACT_SOLUTION && !r.poses.empty()) {
          // An approximate path ends short of the goal, at its last state's yaw.
          r.poses.back().yaw =
              path.getState(path.getStateCount() - 1)->as<ob::SE2StateSpace::StateType>()->getYaw();
        }
        if (checker.rectangle()) {
          // The validated motion turns at each vertex from the incoming heading to the state's
          // yaw and on to the outgoing heading; where turning directly (the shorter way) is free,
          // the pose takes the outgoing heading, as for the circle; elsewhere it keeps the
          // state's yaw, so that the turn the poses describe is one that was checked.
          for (size_t i = 1; i + 1 < r.poses.size(); ++i) {
            const Vec2 d0 = r.path.points[i] - r.path.points[i - 1];
            if (d0.norm() > 0.0 &&
                checker.turn_free(r.path.points[i], std::atan2(d0.y(), d0.x()), r.poses[i].yaw))
              continue;
            r.poses[i].yaw = path.getState(i)->as<ob::SE2StateSpace::StateType>()->getYaw();
          }
        }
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
      if (gp && gp->inner_solved()) {
        rec.ompl_solved = true;
        rec.ompl_valid = gp->ompl_valid() && checker.path_free(gp->ompl_path());
        rec.ompl_length_m = gp->ompl_length();
        rec.ompl_path = gp->ompl_path();
      }
      const auto& pd = ss.getProblemDefinition();
      rec.solved = pd->hasExactSolution();
      if (rec.solved) {
        const auto* path = pd->getSolutionPath()->as<og::PathGeometric>();
        Path poly;
        for (size_t i = 0; i < path->getStateCount(); ++i)
          poly.points.push_back(xy(path->getState(i)));
        rec.valid = su.curved ? path->check() : checker.path_free(poly);
        rec.length_m = path->length();
        rec.path = std::move(poly);
      }
      run["vcm_valid BOOLEAN"] = rec.valid ? "1" : "0";
      run["vcm_length REAL"] = std::to_string(rec.length_m);
      run["vcm_time_ms REAL"] = std::to_string(rec.time_ms);
      run["vcm_from_grid BOOLEAN"] = rec.source == "grid" ? "1" : "0";
      run["vcm_ompl_solved BOOLEAN"] = rec.ompl_solved && rec.ompl_valid ? "1" : "0";
      run["vcm_ompl_length REAL"] = std::to_string(rec.ompl_length_m);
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
