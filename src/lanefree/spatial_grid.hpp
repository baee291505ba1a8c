// Uniform bucket grid over the plane, rebuilt every step: neighbour queries cost
// about (vehicles in the query disk), not (all vehicles).
#pragma once

#include <cstdint>
#include <vector>

namespace lanefree {

class SpatialGrid {
 public:
  // cells of `cell` metres over the square [-half_extent, half_extent]^2; points
  // outside are clamped into the border cells (queries stay correct, only slower)
  SpatialGrid(double half_extent, double cell);

  void build(const std::vector<double>& x, const std::vector<double>& y);
  // indices of all points within `radius` of (px, py), in increasing index order
  // (the order makes every caller's sums independent of the grid layout)
  void query(double px, double py, double radius, std::vector<int>& out) const;

 private:
  int cell_of(double v) const;
  double half_;
  double cell_;
  int n_;
  std::vector<int> start_;  // CSR layout: start_[c]..start_[c+1] in items_
  std::vector<int> items_;
  const std::vector<double>* x_ = nullptr;
  const std::vector<double>* y_ = nullptr;
};

}  // namespace lanefree
