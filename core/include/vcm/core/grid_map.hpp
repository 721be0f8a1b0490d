// Occupancy grid on a regular lattice, with a Euclidean distance field.
// Cell (col, row) covers [ox + col*res, ox + (col+1)*res) x [oy + row*res, oy + (row+1)*res) in the
// map frame, origin (ox, oy) at the lower-left corner of cell (0, 0); row grows with y.
// (Readers of image formats whose rows grow downwards flip rows at the edge.)
// Units: metres. Throws std::invalid_argument on a bad size or resolution and std::out_of_range
// on cell access outside the grid.
#pragma once

#include <cmath>
#include <cstdint>
#include <vector>

#include "vcm/core/types.hpp"

namespace vcm {

class GridMap {
 public:
  static constexpr int8_t kFree = 0;
  static constexpr int8_t kOccupied = 100;
  static constexpr int8_t kUnknown = -1;

  GridMap() = default;
  /// width x height cells of `resolution` metres, all `fill`.
  GridMap(int width, int height, double resolution, Vec2 origin = Vec2::Zero(),
          int8_t fill = kFree);

  int width() const { return width_; }
  int height() const { return height_; }
  double resolution() const { return resolution_; }
  const Vec2& origin() const { return origin_; }
  bool empty() const { return cells_.empty(); }

  bool in_bounds(int col, int row) const {
    return col >= 0 && row >= 0 && col < width_ && row < height_;
  }
  /// Occupancy value (0 free .. 100 occupied, -1 unknown). Throws std::out_of_range.
  int8_t at(int col, int row) const { return cells_[static_cast<size_t>(index(col, row))]; }
  /// Changing cells (set, fill_disk, fill_polygon) discards a computed distance field.
  void set(int col, int row, int8_t value);
  /// Occupied when value >= threshold; unknown counts as occupied when unknown_is_occupied.
  bool occupied(int col, int row, int8_t threshold = 50, bool unknown_is_occupied = true) const {
    const int8_t v = at(col, row);
    return v < 0 ? unknown_is_occupied : v >= threshold;
  }

  /// Cell containing world point p; false when outside the grid.
  bool world_to_cell(const Vec2& p, int* col, int* row) const {
    const double fc = std::floor((p.x() - origin_.x()) / resolution_);
    const double fr = std::floor((p.y() - origin_.y()) / resolution_);
    if (!(fc >= 0.0 && fr >= 0.0 && fc < width_ && fr < height_)) return false;
    *col = static_cast<int>(fc);
    *row = static_cast<int>(fr);
    return true;
  }
  /// Centre of a cell in world coordinates.
  Vec2 cell_center(int col, int row) const;

  /// Marks every cell whose centre lies within `radius` of `center` (and the cell containing it).
  void fill_disk(const Vec2& center, double radius, int8_t value = kOccupied);
  /// Marks every cell whose centre lies inside the polygon (even-odd rule).
  void fill_polygon(const std::vector<Vec2>& polygon, int8_t value = kOccupied);

  /// Computes the exact Euclidean distance transform (Felzenszwalb-Huttenlocher) from the
  /// centres of free cells to the centre of the nearest occupied cell, in metres. Cells outside
  /// the map count as occupied when `outside_is_occupied`. O(width*height).
  void compute_distance_field(int8_t threshold = 50, bool unknown_is_occupied = true,
                              bool outside_is_occupied = false);
  /// The same, but copies `previous`'s field when it was computed with the same arguments over
  /// the same geometry and the same occupied cells (the field would come out the same).
  void compute_distance_field(const GridMap* previous, int8_t threshold, bool unknown_is_occupied,
                              bool outside_is_occupied);
  bool has_distance_field() const { return !distance_.empty(); }
  /// Distance [m] of a cell centre to the nearest occupied cell centre (0 in an occupied cell;
  /// +inf with no obstacle). Throws std::logic_error before compute_distance_field().
  double distance_at(int col, int row) const;
  /// Bilinear interpolation of the distance field at a world point; 0 outside the grid when
  /// outside was occupied, else the nearest cell's value.
  double distance(const Vec2& p) const;

  const std::vector<int8_t>& cells() const { return cells_; }

 private:
  int index(int col, int row) const {
    if (!in_bounds(col, row)) out_of_range(col, row);
    return row * width_ + col;
  }
  [[noreturn]] void out_of_range(int col, int row) const;
  int width_ = 0;
  int height_ = 0;
  double resolution_ = 1.0;
  Vec2 origin_ = Vec2::Zero();
  bool outside_occupied_ = false;
  int8_t df_threshold_ = 50;  ///< arguments of the distance field's computation
  bool df_unknown_occupied_ = true;
  std::vector<int8_t> cells_;
  std::vector<float> distance_;
};

}  // namespace vcm
