#include "lanefree/spatial_grid.hpp"

#include <algorithm>
#include <cmath>

namespace lanefree {

SpatialGrid::SpatialGrid(double half_extent, double cell)
    : half_(half_extent), cell_(cell), n_(std::max(1, static_cast<int>(std::ceil(2.0 * half_extent / cell)))) {
  start_.assign(static_cast<size_t>(n_ * n_ + 1), 0);
}

int SpatialGrid::cell_of(double v) const {
  const int c = static_cast<int>(std::floor((v + half_) / cell_));
  return std::clamp(c, 0, n_ - 1);
}

void SpatialGrid::build(const std::vector<double>& x, const std::vector<double>& y) {
  x_ = &x;
  y_ = &y;
  std::fill(start_.begin(), start_.end(), 0);
  const size_t m = x.size();
  std::vector<int> cell_index(m);
  for (size_t i = 0; i < m; ++i) {
    const int c = cell_of(y[i]) * n_ + cell_of(x[i]);
    cell_index[i] = c;
    ++start_[static_cast<size_t>(c) + 1];
  }
  for (size_t c = 1; c < start_.size(); ++c) start_[c] += start_[c - 1];
  items_.assign(m, 0);
  std::vector<int> fill(start_.begin(), start_.end() - 1);
  for (size_t i = 0; i < m; ++i) items_[static_cast<size_t>(fill[static_cast<size_t>(cell_index[i])]++)] = static_cast<int>(i);
}

void SpatialGrid::query(double px, double py, double radius, std::vector<int>& out) const {
  out.clear();
  if (!x_) return;
  const int cx0 = cell_of(px - radius), cx1 = cell_of(px + radius);
  const int cy0 = cell_of(py - radius), cy1 = cell_of(py + radius);
  const double r2 = radius * radius;
  const double* xs = x_->data();
  const double* ys = y_->data();
  const size_t n = x_->size();
  auto within = [&](size_t i) {
    const double dx = xs[i] - px;
    const double dy = ys[i] - py;
    return dx * dx + dy * dy <= r2;
  };
  // written through a pointer into room for every point, then cut to the count
  out.resize(n);
  int* found = out.data();
  size_t count = 0;
  // the cells of one grid row from cx0 to cx1 are consecutive in the CSR layout:
  // their points are one range of items_
  size_t candidates = 0;
  for (int cy = cy0; cy <= cy1; ++cy)
    candidates += static_cast<size_t>(start_[static_cast<size_t>(cy * n_ + cx1 + 1)] -
                                      start_[static_cast<size_t>(cy * n_ + cx0)]);
  // a disk that holds most points: every point in index order, the same set
  // already sorted (no per-cell walk, no sort)
  if (2 * candidates >= n) {
    for (size_t i = 0; i < n; ++i)
      if (within(i)) found[count++] = static_cast<int>(i);
    out.resize(count);
    return;
  }
  for (int cy = cy0; cy <= cy1; ++cy) {
    const int end = start_[static_cast<size_t>(cy * n_ + cx1 + 1)];
    for (int k = start_[static_cast<size_t>(cy * n_ + cx0)]; k < end; ++k) {
      const int i = items_[static_cast<size_t>(k)];
      if (within(static_cast<size_t>(i))) found[count++] = i;
    }
  }
  out.resize(count);
  std::sort(out.begin(), out.end());
}

}  // namespace lanefree
