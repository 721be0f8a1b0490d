// Tests of GridMap: cell geometry with a non-zero origin, bounds checks, rasterising disks and
// polygons, and the distance field against a brute-force search on random maps.
#include "vcm/core/grid_map.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <random>
#include <stdexcept>
#include <vector>

namespace vcm {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

TEST(GridMap, RejectsBadSizeAndResolution) {
  EXPECT_THROW(GridMap(0, 5, 0.1), std::invalid_argument);
  EXPECT_THROW(GridMap(5, -1, 0.1), std::invalid_argument);
  EXPECT_THROW(GridMap(5, 5, 0.0), std::invalid_argument);
  EXPECT_THROW(GridMap(5, 5, -0.1), std::invalid_argument);
  EXPECT_THROW(GridMap(5, 5, std::numeric_limits<double>::quiet_NaN()), std::invalid_argument);
  const GridMap m(7, 3, 0.5, Vec2(1, 2), GridMap::kUnknown);
  EXPECT_EQ(m.width(), 7);
  EXPECT_EQ(m.height(), 3);
  EXPECT_EQ(m.cells().size(), 21u);
  EXPECT_EQ(m.at(6, 2), GridMap::kUnknown);
  EXPECT_TRUE(GridMap().empty());
  EXPECT_FALSE(m.empty());
}

TEST(GridMap, CellGeometryWithNonZeroOrigin) {
  // 30 x 20 cells of 0.4 m from (-12.5, 7.25): cell (0,0) covers [-12.5,-12.1) x [7.25,7.65).
  const GridMap m(30, 20, 0.4, Vec2(-12.5, 7.25));
  const Vec2 c00 = m.cell_center(0, 0);
  EXPECT_NEAR(c00.x(), -12.3, 1e-12);
  EXPECT_NEAR(c00.y(), 7.45, 1e-12);
  const Vec2 c = m.cell_center(29, 19);  // -12.5 + 29.5 * 0.4 = -0.7, 7.25 + 19.5 * 0.4 = 15.05
  EXPECT_NEAR(c.x(), -0.7, 1e-12);
  EXPECT_NEAR(c.y(), 15.05, 1e-12);
  for (int r = 0; r < m.height(); ++r) {
    for (int col = 0; col < m.width(); ++col) {
      int cc = -1, rr = -1;
      ASSERT_TRUE(m.world_to_cell(m.cell_center(col, r), &cc, &rr));
      EXPECT_EQ(cc, col);
      EXPECT_EQ(rr, r);
    }
  }
  int col = -1, row = -1;
  // x = -12.5 + 3 * 0.4 + 0.01 -> col 3; y = 7.25 + 5 * 0.4 + 0.39 -> row 5 (row grows with y).
  ASSERT_TRUE(m.world_to_cell(Vec2(-11.29, 9.64), &col, &row));
  EXPECT_EQ(col, 3);
  EXPECT_EQ(row, 5);
  ASSERT_TRUE(m.world_to_cell(Vec2(-12.5, 7.25), &col, &row));  // lower-left corner: inside
  EXPECT_EQ(col, 0);
  EXPECT_EQ(row, 0);
  col = row = 42;
  EXPECT_FALSE(m.world_to_cell(Vec2(-12.5 - 1e-9, 8.0), &col, &row));
  EXPECT_FALSE(m.world_to_cell(Vec2(-12.0, 7.25 - 1e-9), &col, &row));
  EXPECT_FALSE(m.world_to_cell(Vec2(-0.5, 8.0), &col, &row));    // x = -12.5 + 12: right edge
  EXPECT_FALSE(m.world_to_cell(Vec2(-5.0, 15.25), &col, &row));  // y = 7.25 + 8: top edge
  EXPECT_FALSE(m.world_to_cell(Vec2(std::numeric_limits<double>::quiet_NaN(), 8.0), &col, &row));
  EXPECT_EQ(col, 42);  // untouched on failure
  EXPECT_EQ(row, 42);
}

TEST(GridMap, AccessOutsideThrowsOutOfRange) {
  GridMap m(4, 3, 1.0);
  EXPECT_THROW(m.at(-1, 0), std::out_of_range);
  EXPECT_THROW(m.at(4, 0), std::out_of_range);
  EXPECT_THROW(m.at(0, 3), std::out_of_range);
  EXPECT_THROW(m.at(0, -1), std::out_of_range);
  EXPECT_THROW(m.set(4, 2, GridMap::kOccupied), std::out_of_range);
  EXPECT_THROW(m.occupied(0, 3), std::out_of_range);
  EXPECT_FALSE(m.in_bounds(4, 0));
  EXPECT_TRUE(m.in_bounds(3, 2));
  m.set(3, 2, 77);
  EXPECT_EQ(m.at(3, 2), 77);
  EXPECT_EQ(m.cells()[2 * 4 + 3], 77);  // row-major, row grows with y
}

TEST(GridMap, OccupiedThresholdAndUnknown) {
  GridMap m(3, 1, 1.0);
  m.set(0, 0, 49);
  m.set(1, 0, 50);
  m.set(2, 0, GridMap::kUnknown);
  EXPECT_FALSE(m.occupied(0, 0));
  EXPECT_TRUE(m.occupied(1, 0));
  EXPECT_TRUE(m.occupied(2, 0));
  EXPECT_FALSE(m.occupied(2, 0, 50, false));
  EXPECT_TRUE(m.occupied(0, 0, 40));
  EXPECT_FALSE(m.occupied(1, 0, 51));
}

TEST(GridMap, FillDiskMarksCentresWithinTheRadius) {
  GridMap m(20, 20, 1.0, Vec2(-10, -10));
  const Vec2 center(0.3, -0.2);
  m.fill_disk(center, 2.6);
  int expected = 0, marked = 0;
  for (int r = 0; r < 20; ++r) {
    for (int c = 0; c < 20; ++c) {
      const bool in = (m.cell_center(c, r) - center).norm() <= 2.6;
      expected += in;
      marked += m.at(c, r) == GridMap::kOccupied;
      EXPECT_EQ(m.at(c, r), in ? GridMap::kOccupied : GridMap::kFree) << c << "," << r;
    }
  }
  EXPECT_EQ(marked, expected);
  EXPECT_GT(expected, 15);
  // A disk smaller than a cell still marks the cell containing its centre.
  GridMap s(10, 10, 1.0);
  s.fill_disk(Vec2(3.2, 4.7), 0.1, 60);
  EXPECT_EQ(s.at(3, 4), 60);
  EXPECT_EQ(std::count(s.cells().begin(), s.cells().end(), 60), 1);
  // Partly outside the map: no throw, only inside cells marked.
  GridMap e(5, 5, 1.0);
  EXPECT_NO_THROW(e.fill_disk(Vec2(-1.0, 2.5), 1.6));
  EXPECT_EQ(e.at(0, 2), GridMap::kOccupied);  // centre (0.5, 2.5) at 1.5
  EXPECT_EQ(e.at(1, 2), GridMap::kFree);      // centre (1.5, 2.5) at 2.5
  EXPECT_NO_THROW(e.fill_disk(Vec2(100.0, 100.0), 1.0));
}

// Even-odd point-in-polygon, written independently of the implementation (crossing number).
bool inside(const std::vector<Vec2>& poly, const Vec2& q) {
  bool in = false;
  for (size_t i = 0; i < poly.size(); ++i) {
    const Vec2& a = poly[i];
    const Vec2& b = poly[(i + 1) % poly.size()];
    if ((a.y() <= q.y() && b.y() > q.y()) || (b.y() <= q.y() && a.y() > q.y())) {
      const double x = a.x() + (q.y() - a.y()) / (b.y() - a.y()) * (b.x() - a.x());
      if (q.x() < x) in = !in;
    }
  }
  return in;
}

TEST(GridMap, FillPolygonRectangle) {
  // Rectangle [2, 6] x [2, 5] on a 1 m grid: centres 2.5..5.5 by 2.5..4.5 -> 4 x 3 = 12 cells.
  GridMap m(10, 10, 1.0);
  m.fill_polygon({Vec2(2, 2), Vec2(6, 2), Vec2(6, 5), Vec2(2, 5)});
  EXPECT_EQ(std::count(m.cells().begin(), m.cells().end(), GridMap::kOccupied), 12);
  EXPECT_EQ(m.at(2, 2), GridMap::kOccupied);
  EXPECT_EQ(m.at(5, 4), GridMap::kOccupied);
  EXPECT_EQ(m.at(6, 4), GridMap::kFree);
  EXPECT_EQ(m.at(5, 5), GridMap::kFree);
}

TEST(GridMap, FillPolygonConcaveAndEitherOrientation) {
  // An L shape (concave), clockwise, on a 0.5 m grid with an origin off zero.
  const std::vector<Vec2> ell = {Vec2(1, 1), Vec2(1, 7), Vec2(3, 7),
                                 Vec2(3, 3), Vec2(8, 3), Vec2(8, 1)};
  GridMap m(24, 20, 0.5, Vec2(-1.0, -0.5));
  m.fill_polygon(ell, 90);
  int count = 0;
  for (int r = 0; r < m.height(); ++r) {
    for (int c = 0; c < m.width(); ++c) {
      const bool in = inside(ell, m.cell_center(c, r));
      count += in;
      EXPECT_EQ(m.at(c, r), in ? 90 : GridMap::kFree) << c << "," << r;
    }
  }
  // Area 2*6 + 5*2 = 22 m^2 = 88 cells of 0.25 m^2 (no centre lies on an edge here).
  EXPECT_EQ(count, 88);
  std::vector<Vec2> ccw(ell.rbegin(), ell.rend());
  GridMap m2(24, 20, 0.5, Vec2(-1.0, -0.5));
  m2.fill_polygon(ccw, 90);
  EXPECT_EQ(m2.cells(), m.cells());
}

// Brute force: distance from each cell centre to the nearest occupied centre (and, when the
// outside is occupied, to the ring of cells just outside the map).
std::vector<double> brute_force(const GridMap& m, int8_t threshold, bool unknown_occ,
                                bool outside_occ) {
  std::vector<Vec2> occ;
  for (int r = 0; r < m.height(); ++r) {
    for (int c = 0; c < m.width(); ++c) {
      if (m.occupied(c, r, threshold, unknown_occ)) occ.push_back(m.cell_center(c, r));
    }
  }
  std::vector<double> d(static_cast<size_t>(m.width()) * m.height(), kInf);
  for (int r = 0; r < m.height(); ++r) {
    for (int c = 0; c < m.width(); ++c) {
      const Vec2 p = m.cell_center(c, r);
      double best = kInf;
      for (const Vec2& q : occ) best = std::min(best, (p - q).norm());
      if (outside_occ) {
        const int edge = std::min({c + 1, m.width() - c, r + 1, m.height() - r});
        best = std::min(best, edge * m.resolution());
      }
      d[static_cast<size_t>(r) * m.width() + c] = best;
    }
  }
  return d;
}

GridMap random_map(int w, int h, double res, Vec2 origin, unsigned seed) {
  GridMap m(w, h, res, origin);
  std::mt19937 gen(seed);
  std::uniform_int_distribution<int> pct(0, 99);
  for (int r = 0; r < h; ++r) {
    for (int c = 0; c < w; ++c) {
      const int p = pct(gen);
      if (p < 3)
        m.set(c, r, GridMap::kOccupied);
      else if (p < 5)
        m.set(c, r, GridMap::kUnknown);
      else if (p < 7)
        m.set(c, r, 40);  // below the default threshold
    }
  }
  return m;
}

void expect_field_matches(const GridMap& m, const std::vector<double>& bf) {
  // The field is stored as float: relative error <= 2^-24 after the sqrt in double.
  for (int r = 0; r < m.height(); ++r) {
    for (int c = 0; c < m.width(); ++c) {
      const double want = bf[static_cast<size_t>(r) * m.width() + c];
      const double got = m.distance_at(c, r);
      if (std::isinf(want)) {
        EXPECT_TRUE(std::isinf(got) && got > 0) << c << "," << r;
      } else {
        ASSERT_NEAR(got, want, 1.2e-7 * want + 1e-12) << c << "," << r;
      }
    }
  }
}

TEST(GridMap, DistanceFieldIsExactAgainstBruteForce) {
  for (unsigned seed : {1u, 2u, 3u}) {
    GridMap m = random_map(41, 29, 0.25, Vec2(3.0, -2.0), seed);
    m.compute_distance_field();
    ASSERT_TRUE(m.has_distance_field());
    expect_field_matches(m, brute_force(m, 50, true, false));
  }
}

TEST(GridMap, DistanceFieldOptions) {
  GridMap m = random_map(33, 40, 0.5, Vec2(-4.0, 1.0), 9);
  m.compute_distance_field(50, false, false);  // unknown is free
  expect_field_matches(m, brute_force(m, 50, false, false));
  m.compute_distance_field(30, true, false);  // the 40s count as obstacles
  expect_field_matches(m, brute_force(m, 30, true, false));
  m.compute_distance_field(50, true, true);  // the outside is a wall
  expect_field_matches(m, brute_force(m, 50, true, true));
}

TEST(GridMap, DistanceFieldSparseMapLongDistances) {
  // Two far-apart obstacles on a large map: exercises the lower envelope over long spans.
  GridMap m(200, 150, 0.1, Vec2(5.0, 5.0));
  m.set(3, 140, GridMap::kOccupied);
  m.set(190, 7, GridMap::kOccupied);
  m.compute_distance_field();
  expect_field_matches(m, brute_force(m, 50, true, false));
  EXPECT_EQ(m.distance_at(3, 140), 0.0);
  EXPECT_NEAR(m.distance_at(0, 0), 0.1 * std::hypot(3.0, 140.0), 1e-6);
}

TEST(GridMap, DistanceFieldWithoutObstaclesIsInfinite) {
  GridMap m(10, 8, 1.0);
  m.compute_distance_field();
  EXPECT_TRUE(std::isinf(m.distance_at(4, 4)));
  EXPECT_TRUE(std::isinf(m.distance(Vec2(4.2, 3.3))));
  m.compute_distance_field(50, true, true);  // but a walled map has finite distances
  EXPECT_NEAR(m.distance_at(0, 0), 1.0, 1e-7);
  EXPECT_NEAR(m.distance_at(4, 4), 4.0, 1e-7);  // min(5, 6, 5, 4) cells to the outside ring
}

TEST(GridMap, DistanceRequiresComputeFirst) {
  GridMap m(5, 5, 1.0);
  EXPECT_FALSE(m.has_distance_field());
  EXPECT_THROW(m.distance_at(1, 1), std::logic_error);
  EXPECT_THROW(m.distance(Vec2(1.0, 1.0)), std::logic_error);
  m.set(2, 2, GridMap::kOccupied);
  m.compute_distance_field();
  EXPECT_THROW(m.distance_at(5, 0), std::out_of_range);
  EXPECT_THROW(m.distance_at(0, -1), std::out_of_range);
}

TEST(GridMap, DistanceInterpolatesBilinearly) {
  GridMap m(12, 10, 0.5, Vec2(1.0, -2.0));
  m.set(3, 4, GridMap::kOccupied);
  m.set(9, 7, GridMap::kOccupied);
  m.compute_distance_field();
  // At cell centres the interpolant equals the field.
  for (int r = 0; r < 10; ++r) {
    for (int c = 0; c < 12; ++c) {
      EXPECT_NEAR(m.distance(m.cell_center(c, r)), m.distance_at(c, r), 1e-6);
    }
  }
  // Between four centres: the bilinear blend with weights from the offsets.
  const Vec2 c00 = m.cell_center(5, 2);
  const double tx = 0.3, ty = 0.8;
  const Vec2 p = c00 + 0.5 * Vec2(tx, ty);
  const double want = (1 - tx) * (1 - ty) * m.distance_at(5, 2) +
                      tx * (1 - ty) * m.distance_at(6, 2) + (1 - tx) * ty * m.distance_at(5, 3) +
                      tx * ty * m.distance_at(6, 3);
  EXPECT_NEAR(m.distance(p), want, 1e-6);
  // Midway between the obstacle's centre and its neighbour's: (0 + 0.5)/2 = 0.25.
  EXPECT_NEAR(m.distance(m.cell_center(3, 4) + Vec2(0.25, 0.0)), 0.25, 1e-6);
  // Outside the grid with a free outside: the nearest cell's value.
  const Vec2 left_of_row6(-5.0, m.cell_center(0, 6).y());
  EXPECT_NEAR(m.distance(left_of_row6), m.distance_at(0, 6), 1e-6);
  const Vec2 above_col4(m.cell_center(4, 0).x(), 100.0);
  EXPECT_NEAR(m.distance(above_col4), m.distance_at(4, 9), 1e-6);
  // With an occupied outside: 0 outside.
  m.compute_distance_field(50, true, true);
  EXPECT_EQ(m.distance(left_of_row6), 0.0);
  EXPECT_EQ(m.distance(Vec2(1.0 + 6.0 + 0.01, 0.0)), 0.0);  // just right of x = 1 + 12 * 0.5
  EXPECT_GT(m.distance(m.cell_center(6, 5)), 0.0);
}

}  // namespace
}  // namespace vcm

namespace vcm {
namespace {

TEST(GridMapDistanceReuse, CopiesOnlyWhenTheOccupiedCellsAndArgumentsMatch) {
  GridMap a(40, 30, 0.5);
  a.fill_disk({5, 5}, 1.0);
  a.set(30, 20, GridMap::kUnknown);
  a.compute_distance_field(50, false, false);
  // Same occupied cells (a free cell changed to another free value): the same field.
  GridMap b = a;
  b.set(10, 10, 20);
  b.compute_distance_field(&a, 50, false, false);
  GridMap fresh = b;
  fresh.compute_distance_field(50, false, false);
  for (int r = 0; r < 30; ++r) {
    for (int c = 0; c < 40; ++c) ASSERT_EQ(b.distance_at(c, r), fresh.distance_at(c, r));
  }
  // A new obstacle: computed anew, not copied.
  GridMap d = a;
  d.set(35, 25, GridMap::kOccupied);
  d.compute_distance_field(&a, 50, false, false);
  EXPECT_EQ(d.distance_at(35, 25), 0.0);
  EXPECT_GT(a.distance_at(35, 25), 0.0);
  // Other arguments (unknown counted as occupied): computed anew.
  GridMap e = a;
  e.compute_distance_field(&a, 50, true, false);
  EXPECT_EQ(e.distance_at(30, 20), 0.0);
  EXPECT_GT(a.distance_at(30, 20), 0.0);
}

}  // namespace
}  // namespace vcm
