// SpatialGrid: every query returns exactly the brute-force set of points within
// the radius, sorted by index, for random point sets (including points outside
// the grid's extent, clamped into border cells) and radii (including radii that
// exceed the extent). Small disks take the cells' points, large ones (holding
// half the points or more) a scan of every point: both paths are compared.
#include "lanefree/spatial_grid.hpp"

#include <gtest/gtest.h>

#include <random>
#include <vector>

namespace lanefree {
namespace {

std::vector<int> brute(const std::vector<double>& x, const std::vector<double>& y, double px, double py, double r) {
  std::vector<int> out;
  for (size_t i = 0; i < x.size(); ++i) {
    const double dx = x[i] - px;
    const double dy = y[i] - py;
    if (dx * dx + dy * dy <= r * r) out.push_back(static_cast<int>(i));
  }
  return out;  // increasing index order by construction
}

TEST(SpatialGrid, EmptyBeforeBuildAndForNoPoints) {
  SpatialGrid g(100.0, 20.0);
  std::vector<int> out{1, 2, 3};
  g.query(0.0, 0.0, 50.0, out);
  EXPECT_TRUE(out.empty());
  const std::vector<double> x, y;
  g.build(x, y);
  out = {4};
  g.query(0.0, 0.0, 1e3, out);
  EXPECT_TRUE(out.empty());
}

TEST(SpatialGrid, HandCase) {
  SpatialGrid g(50.0, 10.0);
  const std::vector<double> x{0.0, 5.0, 0.0, 30.0, -49.9, 200.0};
  const std::vector<double> y{0.0, 0.0, 10.0, 40.0, -49.9, -300.0};
  g.build(x, y);
  std::vector<int> out;
  g.query(0.0, 0.0, 5.0, out);  // the distance 5 itself is included
  EXPECT_EQ(out, (std::vector<int>{0, 1}));
  g.query(0.0, 0.0, 10.0, out);
  EXPECT_EQ(out, (std::vector<int>{0, 1, 2}));
  g.query(0.0, 0.0, 4.99, out);
  EXPECT_EQ(out, (std::vector<int>{0}));
  g.query(200.0, -300.0, 1.0, out);  // a point far outside, clamped into the corner cell
  EXPECT_EQ(out, (std::vector<int>{5}));
  g.query(0.0, 0.0, 1e4, out);
  EXPECT_EQ(out, (std::vector<int>{0, 1, 2, 3, 4, 5}));
  g.query(-50.0, -50.0, 0.2, out);
  EXPECT_EQ(out, (std::vector<int>{4}));
}

struct Case {
  double half;
  double cell;
  int points;
  double spread;  // points drawn in [-spread, spread]^2 (spread > half: some outside)
};

TEST(SpatialGrid, MatchesBruteForceOnRandomSets) {
  const Case cases[] = {
      {100.0, 20.0, 50, 100.0},   // all inside
      {100.0, 20.0, 300, 250.0},  // many outside the extent
      {170.0, 20.0, 500, 170.0},  // the simulator's layout for the Etoile
      {10.0, 3.0, 200, 40.0},     // cells that do not divide the extent, mostly outside
      {50.0, 200.0, 80, 60.0},    // one cell for everything
      {50.0, 0.7, 150, 55.0},     // many small cells
  };
  std::mt19937_64 rng(2024);
  std::vector<int> got;
  long long total = 0;
  for (const Case& c : cases) {
    SpatialGrid g(c.half, c.cell);
    std::uniform_real_distribution<double> pos(-c.spread, c.spread);
    std::uniform_real_distribution<double> qpos(-1.5 * c.spread, 1.5 * c.spread);
    std::uniform_real_distribution<double> rad(0.0, 3.0 * c.half);
    for (int set = 0; set < 10; ++set) {
      // a different size each time: the grid is rebuilt in place
      const int n = c.points / (1 + set % 3);
      std::vector<double> x(static_cast<size_t>(n)), y(static_cast<size_t>(n));
      for (int i = 0; i < n; ++i) {
        x[static_cast<size_t>(i)] = pos(rng);
        y[static_cast<size_t>(i)] = pos(rng);
      }
      // duplicates and points exactly on cell edges
      if (n > 2) {
        x[1] = x[0];
        y[1] = y[0];
        x[2] = -c.half + c.cell;
        y[2] = c.half;
      }
      g.build(x, y);
      for (int q = 0; q < 60; ++q) {
        double px = qpos(rng), py = qpos(rng);
        if (q % 10 == 0 && n > 0) {  // centred on a point
          px = x[static_cast<size_t>(q % n)];
          py = y[static_cast<size_t>(q % n)];
        }
        double r = rad(rng);
        if (q % 7 == 0) r = 0.0;
        if (q % 11 == 0) r = 10.0 * c.half + 2.0 * c.spread;  // larger than everything
        g.query(px, py, r, got);
        const std::vector<int> want = brute(x, y, px, py, r);
        ASSERT_EQ(got, want) << "half " << c.half << " cell " << c.cell << " set " << set << " query (" << px
                             << ", " << py << ") r " << r;
        total += static_cast<long long>(want.size());
        if (q % 11 == 0) {
          EXPECT_EQ(got.size(), static_cast<size_t>(n));
        }
      }
    }
  }
  EXPECT_GT(total, 10000);  // the queries do return points
}

}  // namespace
}  // namespace lanefree
