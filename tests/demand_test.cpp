// Generated demand (demand.hpp): the largest-remainder counts, the profile
// intervals, the exact total, release windows, OD weights and determinism.
#include "lanefree/demand.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <numeric>
#include <vector>

namespace lanefree {
namespace {

GeometryDef three_branches() {
  GeometryDef g;
  g.inner_radius = 20.0;
  g.outer_radius = 35.0;
  g.branches = {
      {"a", 0.0, 4.0, 2.0, 50.0}, {"b", 120.0, 6.0, 3.0, 50.0}, {"c", 240.0, 5.0, 5.0, 50.0}};
  return g;
}

TEST(Demand, ProfileIntervalsCoverTheWindowAndCutTheLast) {
  const auto iv = profile_intervals(150.0, 60.0);
  ASSERT_EQ(iv.size(), 3U);
  EXPECT_DOUBLE_EQ(iv[0].start, 0.0);
  EXPECT_DOUBLE_EQ(iv[1].start, 60.0);
  EXPECT_DOUBLE_EQ(iv[2].length, 30.0);
  // a whole number of intervals, also through rounding (26 x 60 s)
  EXPECT_EQ(profile_intervals(1560.0, 60.0).size(), 26U);
  EXPECT_EQ(profile_intervals(0.3, 0.1).size(), 3U);
  EXPECT_EQ(profile_intervals(10.0, 60.0).size(), 1U);
  EXPECT_DOUBLE_EQ(profile_intervals(10.0, 60.0)[0].length, 10.0);
}

TEST(Demand, LargestRemainderIsExactAndProportional) {
  const std::vector<double> w = {1.0, 1.0, 1.0};
  EXPECT_EQ(largest_remainder(10, w),
            (std::vector<std::int64_t>{4, 3, 3}));  // ties to the lower index
  const std::vector<double> w2 = {0.4, 0.6, 0.0, 1.0};
  const auto c2 = largest_remainder(7, w2);
  EXPECT_EQ(c2, (std::vector<std::int64_t>{1, 2, 0, 4}));  // quotas 1.4, 2.1, 0, 3.5
  EXPECT_EQ(std::accumulate(c2.begin(), c2.end(), std::int64_t{0}), 7);
  // zero weights get nothing even when the remainder is large
  const std::vector<double> w3 = {0.0, 1e-9, 0.0};
  EXPECT_EQ(largest_remainder(5, w3), (std::vector<std::int64_t>{0, 5, 0}));
  // many intervals: the sum is always exact
  std::vector<double> w4;
  for (int k = 0; k < 26; ++k) w4.push_back(0.35 + 0.05 * (k % 7));
  for (std::int64_t total : {1, 13, 1600, 99991}) {
    const auto c = largest_remainder(total, w4);
    EXPECT_EQ(std::accumulate(c.begin(), c.end(), std::int64_t{0}), total);
    const double sum = std::accumulate(w4.begin(), w4.end(), 0.0);
    for (std::size_t k = 0; k < c.size(); ++k)
      EXPECT_LT(std::abs(static_cast<double>(c[k]) - static_cast<double>(total) * w4[k] / sum),
                1.0);
  }
}

TEST(Demand, WidthProductWeights) {
  const GeometryDef g = three_branches();
  const auto w = od_weights(DemandGenerate{}, g);
  ASSERT_EQ(w.size(), 3U);
  EXPECT_DOUBLE_EQ(w[0][0], 4.0 * 2.0);  // U-turn included
  EXPECT_DOUBLE_EQ(w[1][2], 6.0 * 5.0);
  EXPECT_DOUBLE_EQ(w[2][1], 5.0 * 3.0);
  DemandGenerate m;
  m.matrix = {{0, 1, 0}, {0, 0, 2}, {3, 0, 0}};
  EXPECT_EQ(od_weights(m, g), m.matrix);
}

TEST(Demand, ExactTotalPerIntervalSortedAndInsideTheWindow) {
  const GeometryDef g = three_branches();
  DemandGenerate gen;
  gen.total = 101;
  gen.duration = 150.0;
  gen.interval = 60.0;
  gen.profile = {0.5, 1.0, 2.0};  // shares 30, 60, 60 -> counts 20.2, 40.4, 40.4 -> 20, 41, 40
  const auto v = generate_demand(gen, g, 7);
  ASSERT_EQ(v.size(), 101U);
  int per[3] = {0, 0, 0};
  for (std::size_t i = 0; i < v.size(); ++i) {
    EXPECT_GE(v[i].release_time, 0.0);
    EXPECT_LT(v[i].release_time, 150.0);
    if (i > 0) {
      EXPECT_LE(v[i - 1].release_time, v[i].release_time);
    }
    ++per[std::min(2, static_cast<int>(v[i].release_time / 60.0))];
    EXPECT_TRUE(v[i].origin >= 0 && v[i].origin < 3 && v[i].destination >= 0 &&
                v[i].destination < 3);
    EXPECT_FALSE(v[i].lateral.has_value());
    EXPECT_FALSE(v[i].speed.has_value());
  }
  EXPECT_EQ(per[0], 20);
  EXPECT_EQ(per[1], 41);
  EXPECT_EQ(per[2], 40);
  // a zero multiplier leaves its interval empty
  gen.profile = {1.0, 0.0, 1.0};
  for (const auto& x : generate_demand(gen, g, 7))
    EXPECT_FALSE(x.release_time >= 60.0 && x.release_time < 120.0);
}

TEST(Demand, OdFrequenciesFollowTheWeightsAndZerosAreNeverDrawn) {
  const GeometryDef g = three_branches();
  DemandGenerate gen;
  gen.total = 30000;
  gen.duration = 100.0;
  gen.matrix = {{0, 1, 0}, {0, 0, 2}, {1, 0, 0}};
  const auto v = generate_demand(gen, g, 3);
  int count[3][3] = {};
  for (const auto& x : v) ++count[x.origin][x.destination];
  EXPECT_EQ(count[0][0] + count[0][2] + count[1][0] + count[1][1] + count[2][1] + count[2][2], 0);
  // shares 1/4, 1/2, 1/4 within 1% (the standard error is 0.25%)
  EXPECT_NEAR(count[0][1] / 30000.0, 0.25, 0.01);
  EXPECT_NEAR(count[1][2] / 30000.0, 0.50, 0.01);
  EXPECT_NEAR(count[2][0] / 30000.0, 0.25, 0.01);
}

TEST(Demand, DeterministicInTheSeed) {
  const GeometryDef g = three_branches();
  DemandGenerate gen;
  gen.total = 50;
  gen.duration = 60.0;
  const auto a = generate_demand(gen, g, 1);
  const auto b = generate_demand(gen, g, 1);
  const auto c = generate_demand(gen, g, 2);
  ASSERT_EQ(a.size(), b.size());
  bool differs = false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].release_time, b[i].release_time);
    EXPECT_EQ(a[i].origin, b[i].origin);
    EXPECT_EQ(a[i].destination, b[i].destination);
    differs = differs || a[i].release_time != c[i].release_time;
  }
  EXPECT_TRUE(differs);
}

}  // namespace
}  // namespace lanefree
