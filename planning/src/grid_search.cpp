#include "vcm/planning/grid_search.hpp"

#include <cmath>
#include <limits>
#include <queue>
#include <stdexcept>

namespace vcm::planning {
namespace {

constexpr double kSqrt2 = 1.4142135623730951;

double octile(int dc, int dr) {
  const int a = std::abs(dc), b = std::abs(dr);
  return std::max(a, b) + (kSqrt2 - 1.0) * std::min(a, b);
}

}  // namespace

GridSearchResult grid_astar(const GridCollisionChecker& checker, const Vec2& start,
                            const Vec2& goal, const std::function<bool()>& stop) {
  if (!start.allFinite() || !goal.allFinite()) {
    throw std::invalid_argument("grid_astar: start and goal must be finite");
  }
  GridSearchResult res;
  const GridMap& map = checker.map();
  const int w = map.width(), h = map.height();
  int sc, sr, gc, gr;
  if (!map.world_to_cell(start, &sc, &sr) || !map.world_to_cell(goal, &gc, &gr)) return res;
  // With a rectangle the search is a relaxation: moves are the rectangle driving along them,
  // the turns between them are not checked (the planner's validators check them).
  const bool rect = checker.rectangle();
  if (!rect && (!checker.point_free(start) || !checker.point_free(goal))) return res;
  const bool point_robot = checker.robot_radius() <= 0.0;
  auto piece_free = [&](const Vec2& a, const Vec2& b) {
    return (rect && (a - b).norm() < 1e-9) || checker.segment_free(a, b);
  };
  if (point_robot ? checker.blocked(sc, sr) || checker.blocked(gc, gr)
                  : !piece_free(start, map.cell_center(sc, sr)) ||
                        !piece_free(map.cell_center(gc, gr), goal)) {
    return res;
  }
  const size_t n = static_cast<size_t>(w) * h;
  std::vector<double> g(n, std::numeric_limits<double>::infinity());
  std::vector<int> parent(n, -1);
  std::vector<uint8_t> closed(n, 0);
  using Item = std::pair<double, int>;  // (f, index); ties broken towards larger g below
  std::priority_queue<Item, std::vector<Item>, std::greater<Item>> open;
  const int s = sr * w + sc, t = gr * w + gc;
  g[s] = 0.0f;
  open.push({octile(gc - sc, gr - sr) * (1.0 - 1e-9), s});
  static const int kDc[8] = {1, -1, 0, 0, 1, 1, -1, -1};
  static const int kDr[8] = {0, 0, 1, -1, 1, -1, 1, -1};
  bool found = false;
  while (!open.empty()) {
    const int cur = open.top().second;
    open.pop();
    if (closed[cur]) continue;
    closed[cur] = 1;
    ++res.expanded;
    if (cur == t) {
      found = true;
      break;
    }
    if ((res.expanded & 1023) == 0 && stop && stop()) {
      res.stopped = true;
      return res;
    }
    const int c = cur % w, r = cur / w;
    for (int k = 0; k < 8; ++k) {
      const int nc = c + kDc[k], nr = r + kDr[k];
      if (nc < 0 || nr < 0 || nc >= w || nr >= h) continue;
      const int ni = nr * w + nc;
      if (closed[ni]) continue;
      const bool diag = k >= 4;
      if (point_robot) {
        if (checker.blocked(nc, nr)) continue;
        if (diag && (checker.blocked(nc, r) || checker.blocked(c, nr))) continue;
      } else if (!checker.segment_free(map.cell_center(c, r), map.cell_center(nc, nr))) {
        continue;
      }
      const double ng = g[cur] + (diag ? kSqrt2 : 1.0);
      if (ng < g[ni]) {
        g[ni] = ng;
        parent[ni] = cur;
        // Slightly inflated heuristic breaks ties towards the goal without losing optimality
        // beyond float rounding.
        open.push({ng + octile(gc - nc, gr - nr) * (1.0 - 1e-9), ni});
      }
    }
  }
  if (!found) return res;
  std::vector<int> cells;
  for (int i = t; i != -1; i = parent[i]) cells.push_back(i);
  res.path.points.reserve(cells.size() + 2);
  res.path.points.push_back(start);
  auto push = [&](const Vec2& q) {
    if ((q - res.path.points.back()).norm() > 1e-12) res.path.points.push_back(q);
  };
  for (auto it = cells.rbegin(); it != cells.rend(); ++it) push(map.cell_center(*it % w, *it / w));
  push(goal);
  if (res.path.points.size() == 1) res.path.points.push_back(goal);
  res.cost_m = g[t] * map.resolution();
  res.found = true;
  return res;
}

Path shortcut_path(const GridCollisionChecker& checker, const Path& path) {
  if (path.points.size() <= 2) return path;
  Path out;
  const auto& p = path.points;
  size_t i = 0;
  out.points.push_back(p[0]);
  while (i + 1 < p.size()) {
    size_t best = i + 1;
    for (size_t j = i + 2; j < p.size(); ++j) {
      if (!checker.segment_free(p[i], p[j])) break;
      best = j;
    }
    out.points.push_back(p[best]);
    i = best;
  }
  return out;
}

}  // namespace vcm::planning
