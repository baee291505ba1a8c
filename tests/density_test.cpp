// Local density (Appendix C) and the adaptive desired speed (17)-(20): polygon
// and rectangle-overlap areas, the moving rectangle, hand-made densities on the
// Etoile ring, rho_max (18), the speed laws and the entry sector of (20).
#include "lanefree/density.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>
#include <string>
#include <vector>

#include "lanefree/generator.hpp"
#include "lanefree/geometry.hpp"
#include "lanefree/math.hpp"
#include "lanefree/params.hpp"
#include "lanefree/scenario_io.hpp"

namespace lanefree {
namespace {

// ---------------------------------------------------------------- areas

TEST(DensityArea, PolygonAreaOfSquareAndTriangle) {
  const Vec2 sq[4] = {{0, 0}, {1, 0}, {1, 1}, {0, 1}};
  EXPECT_DOUBLE_EQ(polygon_area(sq, 4), 1.0);
  const Vec2 sq_cw[4] = {{0, 0}, {0, 1}, {1, 1}, {1, 0}};
  EXPECT_DOUBLE_EQ(polygon_area(sq_cw, 4), 1.0);  // orientation does not matter
  const Vec2 tri[3] = {{0, 0}, {4, 0}, {0, 3}};
  EXPECT_DOUBLE_EQ(polygon_area(tri, 3), 6.0);
  const Vec2 shifted[3] = {{10, -5}, {14, -5}, {10, -2}};
  EXPECT_NEAR(polygon_area(shifted, 3), 6.0, 1e-12);
}

Body box(Vec2 p, double theta, double length, double width) {
  return Body{p, theta, length, width};
}

// a square of side s centred on c, rotated by theta
Body square(Vec2 c, double theta, double s) { return box(c - 0.5 * s * unit(theta), theta, s, s); }

TEST(DensityArea, RectangleOverlapHandCases) {
  const Body a = box({0.0, 0.0}, 0.0, 4.0, 2.0);  // x in [0, 4], y in [-1, 1]
  EXPECT_NEAR(rectangle_overlap_area(a, a), 8.0, 1e-12);
  EXPECT_NEAR(rectangle_overlap_area(a, box({2.0, 0.0}, 0.0, 4.0, 2.0)), 4.0, 1e-12);  // half along
  EXPECT_NEAR(rectangle_overlap_area(a, box({0.0, 1.0}, 0.0, 4.0, 2.0)), 4.0,
              1e-12);  // half across
  EXPECT_NEAR(rectangle_overlap_area(a, box({1.0, 0.5}, 0.0, 4.0, 2.0)), 4.5, 1e-12);   // 3 x 1.5
  EXPECT_NEAR(rectangle_overlap_area(a, box({10.0, 0.0}, 0.0, 4.0, 2.0)), 0.0, 1e-12);  // disjoint
  EXPECT_NEAR(rectangle_overlap_area(a, box({0.0, 5.0}, 0.3, 4.0, 2.0)), 0.0, 1e-12);
  // reversed heading covers the same footprint from the other end
  EXPECT_NEAR(rectangle_overlap_area(a, box({4.0, 0.0}, kPi, 4.0, 2.0)), 8.0, 1e-9);
  // a square of side 2 and the same square turned by 45 deg about its centre:
  // a regular octagon of apothem 1, area 8 (sqrt 2 - 1)
  const Body s0 = square({0.0, 0.0}, 0.0, 2.0);
  const Body s45 = square({0.0, 0.0}, deg2rad(45.0), 2.0);
  EXPECT_NEAR(rectangle_overlap_area(s0, s45), 8.0 * (std::sqrt(2.0) - 1.0), 1e-9);
  // a unit square turned by 45 deg fits inside (diagonal 1.414 < 2): its whole area
  EXPECT_NEAR(rectangle_overlap_area(s0, square({0.0, 0.0}, deg2rad(45.0), 1.0)), 1.0, 1e-9);
  // the 45 deg square of side 2 centred on the corner (1, 1) of the axis-aligned
  // one: the part inside is the diamond's quadrant, a right triangle of legs sqrt 2, area 1
  EXPECT_NEAR(rectangle_overlap_area(s0, square({1.0, 1.0}, deg2rad(45.0), 2.0)), 1.0, 1e-9);
}

TEST(DensityArea, RectangleOverlapIsSymmetricAndBounded) {
  std::mt19937_64 rng(42);
  std::uniform_real_distribution<double> pos(-6.0, 6.0), ang(-kPi, kPi), len(0.5, 8.0);
  int nonzero = 0;
  for (int k = 0; k < 2000; ++k) {
    const Body a = box({pos(rng), pos(rng)}, ang(rng), len(rng), len(rng));
    const Body b = box({pos(rng), pos(rng)}, ang(rng), len(rng), len(rng));
    const double ab = rectangle_overlap_area(a, b);
    const double ba = rectangle_overlap_area(b, a);
    EXPECT_NEAR(ab, ba, 1e-9 * (1.0 + ab));
    EXPECT_GE(ab, 0.0);
    EXPECT_LE(ab, std::min(a.length * a.width, b.length * b.width) + 1e-9);
    if (ab > 0.0) ++nonzero;
  }
  EXPECT_GT(nonzero, 200);  // the sample does exercise overlapping pairs
}

TEST(DensityArea, RectangleOverlapMatchesMonteCarlo) {
  const Body a = box({-1.0, 0.5}, 0.4, 6.0, 3.0);
  const Body b = box({0.5, 0.5}, -0.9, 5.0, 2.0);
  // share of a's sample points inside b, times a's area
  Vec2 cb[4];
  body_corners(b, cb);
  const Vec2 h = unit(a.theta), n = perp(h);
  const int N = 600;
  int inside = 0;
  for (int i = 0; i < N; ++i)
    for (int j = 0; j < N; ++j) {
      const Vec2 q =
          a.p + ((i + 0.5) * a.length / N) * h + ((j + 0.5) * a.width / N - 0.5 * a.width) * n;
      if (point_polygon_distance(q, cb, 4) == 0.0) ++inside;
    }
  const double mc = a.length * a.width * inside / (static_cast<double>(N) * N);
  EXPECT_GT(mc, 1.0);
  EXPECT_NEAR(rectangle_overlap_area(a, b), mc, 0.02);
}

// ---------------------------------------------------------------- rectangle

TEST(DensityRectangle, EtaOneStartsAtTheEgosFront) {
  const DensityParams dp;
  ASSERT_EQ(dp.eta, 1.0);
  const Body r = density_rectangle({10.0, -2.0}, 0.0, 4.2, dp);
  EXPECT_NEAR(r.p.x, 14.2, 1e-12);
  EXPECT_NEAR(r.p.y, -2.0, 1e-12);
  EXPECT_DOUBLE_EQ(r.theta, 0.0);
  EXPECT_DOUBLE_EQ(r.length, 80.0);
  EXPECT_DOUBLE_EQ(r.width, 10.0);
  const Body up = density_rectangle({0.0, 0.0}, 0.5 * kPi, 4.2, dp);
  EXPECT_NEAR(up.p.x, 0.0, 1e-12);
  EXPECT_NEAR(up.p.y, 4.2, 1e-12);
  // eta = 0.25: a quarter of the rectangle ahead of the front
  DensityParams q = dp;
  q.eta = 0.25;
  const Body rq = density_rectangle({0.0, 0.0}, 0.0, 4.2, q);
  EXPECT_NEAR(rq.p.x, 4.2 - 60.0, 1e-12);
  EXPECT_NEAR(rq.p.x + rq.length - 4.2, 20.0, 1e-12);
}

// ---------------------------------------------------------------- local density on the Etoile

class DensityEtoile : public ::testing::Test {
 protected:
  static const Roundabout& geometry() {
    static const Roundabout g(
        load_scenario(std::string(LANEFREE_SOURCE_DIR) + "/scenarios/etoile.toml").geometry);
    return g;
  }
  const VehicleParams vp;
  const DensityParams dp;
  // the 80 x 10 rectangle x in [55, 65], y in [-40, 40]: inside the ring
  // (nearest point to the centre at 55 > 46, farthest corner at 76.3 < 84)
  Body on_ring() const { return box({60.0, -40.0}, 0.5 * kPi, dp.L, dp.W); }
  Body car(Vec2 p, double theta) const { return box(p, theta, vp.length, vp.width); }
};

TEST_F(DensityEtoile, BodyFullyInsideOnRoad) {
  const std::vector<Body> one{car({58.0, 0.0}, 0.5 * kPi)};
  const double rho = local_density(on_ring(), one, geometry());
  EXPECT_NEAR(rho, vp.length * vp.width / (dp.L * dp.W), 1e-12);  // 7.14 / 800 = 0.008925
  EXPECT_NEAR(rho, 0.008925, 1e-12);
  // two of them: twice as much
  const std::vector<Body> two{car({58.0, 0.0}, 0.5 * kPi), car({58.0, 10.0}, 0.3)};
  EXPECT_NEAR(local_density(on_ring(), two, geometry()), 2.0 * 0.008925, 1e-12);
}

TEST_F(DensityEtoile, BodyHalfInsideCountsHalf) {
  // straddling the rectangle's side x = 65
  const std::vector<Body> side{car({65.0, 0.0}, 0.5 * kPi)};
  EXPECT_NEAR(local_density(on_ring(), side, geometry()), 0.5 * 0.008925, 1e-12);
  // straddling its far end y = 40
  const std::vector<Body> end{car({60.0, 40.0 - 0.5 * vp.length}, 0.5 * kPi)};
  EXPECT_NEAR(local_density(on_ring(), end, geometry()), 0.5 * 0.008925, 1e-12);
  // entirely outside: nothing
  const std::vector<Body> out{car({70.0, 0.0}, 0.5 * kPi)};
  EXPECT_EQ(local_density(on_ring(), out, geometry()), 0.0);
}

TEST_F(DensityEtoile, NoOthersIsZero) {
  EXPECT_EQ(local_density(on_ring(), std::span<const Body>{}, geometry()), 0.0);
}

TEST_F(DensityEtoile, OffRoadPartOfTheRectangleIsNotCounted) {
  // a radial rectangle at 15 deg, between the Champs-Elysees (0 deg, half widths
  // 13.92) and Friedland (30.5 deg, 6.60) mouths: from r = 70 out to r = 150, of
  // which only r <= 84 is road: area of {u in [70, 150], |w| <= 5, u^2 + w^2 <= 84^2}
  // = int_{-5}^{5} (sqrt(84^2 - w^2) - 70) dw = 139.50 m^2
  const double phi = deg2rad(15.0);
  const Vec2 h = unit(phi);
  const Body rect = box(70.0 * h, phi, dp.L, dp.W);
  ASSERT_FALSE(geometry().on_road(100.0 * h));
  ASSERT_TRUE(geometry().on_road(80.0 * h));
  const std::vector<Body> one{car(72.0 * h, phi)};  // r from 72 to 76.2: on the road
  const double rho = local_density(rect, one, geometry());
  const double exact_area = 139.50;
  EXPECT_NEAR(rho, vp.length * vp.width / exact_area, 0.05 * vp.length * vp.width / exact_area);
  EXPECT_NEAR(rho, 0.0512, 0.0025);
  // larger than the same single body counted against a rectangle fully on the road
  EXPECT_GT(rho, 5.0 * local_density(on_ring(), std::vector<Body>{car({58.0, 0.0}, 0.5 * kPi)},
                                     geometry()));
}

TEST_F(DensityEtoile, DensityIsCappedAtOne) {
  // a short rectangle almost entirely off the road, in the gap between two mouths
  const double phi = deg2rad(15.0);
  const Vec2 h = unit(phi);
  Body rect = box(80.0 * h, phi, 12.0, 4.0);
  std::vector<Body> many;
  for (int k = 0; k < 4; ++k) many.push_back(car((80.0 + 3.0 * k) * h, phi));
  // covered 3 * 7.14 + 5.1 = 26.5 m^2 (bodies overlap each other) against 16 m^2 of
  // sampled road (u = 81, 83 of the 2 m cells)
  EXPECT_EQ(local_density(rect, many, geometry()), 1.0);
}

// ---------------------------------------------------------------- (17)-(20)

TEST(DensitySpeed, MaxDensity) {
  const double rho_max = max_density(VehicleParams{}, DensityParams{});
  EXPECT_NEAR(rho_max, 4.2 * 1.7 / ((4.2 + 3.5) * (1.7 + 2.0)), 1e-15);
  EXPECT_NEAR(rho_max, 0.2506, 5e-5);
}

TEST(DensitySpeed, AdaptiveSpeedBranch) {
  const DensityParams dp;
  const double rho_max = max_density(VehicleParams{}, dp);
  const double v_star = 12.0;
  EXPECT_DOUBLE_EQ(adaptive_speed_branch(v_star, 0.0, rho_max, dp), 12.0);
  // small density: 1.3 (1/0.05 - 3.990) = 20.8 > v*
  EXPECT_DOUBLE_EQ(adaptive_speed_branch(v_star, 0.05, rho_max, dp), 12.0);
  // the second term binds: 1.3 (1/0.1 - 1/rho_max) = 7.813
  const double v = adaptive_speed_branch(v_star, 0.1, rho_max, dp);
  EXPECT_NEAR(v, 1.3 * (10.0 - (7.7 * 3.7) / 7.14), 1e-12);
  EXPECT_NEAR(v, 7.813, 5e-4);
  // close to and above rho_max: the floor
  EXPECT_DOUBLE_EQ(adaptive_speed_branch(v_star, 0.25, rho_max, dp), dp.min_desired_speed);
  EXPECT_DOUBLE_EQ(adaptive_speed_branch(v_star, 0.5, rho_max, dp), 0.5);
  // where the two meet: 1/rho = v*/lambda_s + 1/rho_max
  const double rho_knee = 1.0 / (12.0 / 1.3 + 1.0 / rho_max);
  EXPECT_NEAR(adaptive_speed_branch(v_star, rho_knee, rho_max, dp), 12.0, 1e-9);
  EXPECT_LT(adaptive_speed_branch(v_star, rho_knee * 1.01, rho_max, dp), 12.0);
}

TEST(DensitySpeed, AdaptiveSpeedRing) {
  const DensityParams dp;
  const double rho_max = max_density(VehicleParams{}, dp);
  EXPECT_DOUBLE_EQ(adaptive_speed_ring(12.0, 60.0, 0.0, rho_max, dp), 12.0);
  EXPECT_DOUBLE_EQ(adaptive_speed_ring(12.0, 60.0, 0.01, rho_max, dp),
                   12.0);  // 60 * 0.02 * 96 = 115
  // (19) as a speed at r = 50: 50 * 0.02 (1/0.1 - 1/rho_max) = 6.010
  const double v = adaptive_speed_ring(12.0, 50.0, 0.1, rho_max, dp);
  EXPECT_NEAR(v, 50.0 * 0.02 * (10.0 - 1.0 / rho_max), 1e-12);
  EXPECT_NEAR(v, 6.010, 5e-4);
  // the same density binds harder near the island than near the outer circle
  EXPECT_LT(adaptive_speed_ring(12.0, 46.0, 0.1, rho_max, dp),
            adaptive_speed_ring(12.0, 84.0, 0.1, rho_max, dp));
  EXPECT_DOUBLE_EQ(adaptive_speed_ring(12.0, 70.0, 0.25, rho_max, dp), 0.5);
  EXPECT_DOUBLE_EQ(adaptive_speed_ring(12.0, 70.0, 0.9, rho_max, dp), 0.5);
}

TEST(DensitySpeed, SectorSpeed) {
  const DensityParams dp;
  const double rho_max = max_density(VehicleParams{}, dp);
  EXPECT_DOUBLE_EQ(sector_speed(12.0, 0.0, rho_max, dp), 12.0);
  EXPECT_NEAR(sector_speed(12.0, 0.1, rho_max, dp), 12.0 * (1.0 - 0.1 / rho_max), 1e-12);
  EXPECT_NEAR(sector_speed(12.0, 0.1, rho_max, dp), 7.2118, 5e-4);
  EXPECT_NEAR(sector_speed(12.0, 0.5 * rho_max, rho_max, dp), 6.0, 1e-12);
  EXPECT_DOUBLE_EQ(sector_speed(12.0, rho_max, rho_max, dp), 0.5);
  EXPECT_DOUBLE_EQ(sector_speed(12.0, 0.4, rho_max, dp), 0.5);
}

// ---------------------------------------------------------------- entry sector

TEST_F(DensityEtoile, EntrySectorOfTheChampsElysees) {
  const Roundabout& g = geometry();
  const Sector s = entry_sector(g, 0, dp);
  // entry half on the counter-clockwise side: outer corner at asin(13.92 / 84) = 9.54 deg
  EXPECT_NEAR(g.branch(0).entry_corner, std::asin(13.92 / 84.0), 1e-9);
  EXPECT_NEAR(s.from, deg2rad(-20.0), 1e-12);
  EXPECT_NEAR(s.span, std::asin(13.92 / 84.0) + deg2rad(5.0) + deg2rad(20.0), 1e-9);
  EXPECT_NEAR(rad2deg(s.span), 34.538, 1e-3);
  EXPECT_NEAR(s.area, 0.5 * s.span * (84.0 * 84.0 - 46.0 * 46.0), 1e-9);
  EXPECT_NEAR(s.area, 1489.0, 1.0);
  const double ri = 46.0, ro = 84.0;
  auto at = [](double r, double deg) { return r * unit(deg2rad(deg)); };
  EXPECT_TRUE(s.contains(at(70.0, 5.0), ri, ro));  // in front of the entrance
  EXPECT_TRUE(s.contains(at(50.0, 0.0), ri, ro));
  EXPECT_TRUE(
      s.contains(at(80.0, -15.0), ri, ro));  // upstream, where conflicting traffic comes from
  EXPECT_TRUE(s.contains(at(60.0, 14.0), ri, ro));
  EXPECT_FALSE(s.contains(at(60.0, 15.5), ri, ro));   // beyond the mouth + 5 deg
  EXPECT_FALSE(s.contains(at(60.0, -25.0), ri, ro));  // upstream end
  EXPECT_FALSE(s.contains(at(70.0, 180.0), ri, ro));  // behind the island
  EXPECT_FALSE(s.contains(at(40.0, 0.0), ri, ro));    // on the island
  EXPECT_FALSE(s.contains(at(100.0, 0.0), ri, ro));   // far away on the branch
  EXPECT_FALSE(s.contains(at(90.0, 5.0), ri, ro));
}

TEST_F(DensityEtoile, EntrySectorAcrossTheZeroAngle) {
  // Marceau at 328.8 deg: sector from 308.8 deg to its mouth corner + 5 deg
  const Roundabout& g = geometry();
  const Sector s = entry_sector(g, 11, dp);
  const double corner = std::asin(7.33 / 84.0);
  EXPECT_NEAR(s.span, deg2rad(25.0) + corner, 1e-9);
  EXPECT_NEAR(s.area, 0.5 * s.span * (84.0 * 84.0 - 46.0 * 46.0), 1e-9);
  auto at = [](double r, double deg) { return r * unit(deg2rad(deg)); };
  EXPECT_TRUE(s.contains(at(70.0, 330.0), 46.0, 84.0));
  EXPECT_TRUE(s.contains(at(70.0, -40.0), 46.0, 84.0));  // the same angle as 320 deg
  EXPECT_FALSE(s.contains(at(70.0, 300.0), 46.0, 84.0));
  EXPECT_FALSE(s.contains(at(70.0, 0.0), 46.0, 84.0));  // 328.8 + 5 + 5.0 = 338.8 < 360
  // every entrance's sector has the area formula of the ring sector
  for (int k = 0; k < g.branch_count(); ++k) {
    const Sector sk = entry_sector(g, k, dp);
    EXPECT_GT(sk.span, deg2rad(25.0)) << k;
    EXPECT_NEAR(sk.area, 0.5 * sk.span * (84.0 * 84.0 - 46.0 * 46.0), 1e-9) << k;
  }
}

// the others' corners given once (the sense stage, D70) give the same density
TEST_F(DensityEtoile, GivenCornersGiveTheSameDensity) {
  const Roundabout& g = geometry();
  std::mt19937_64 rng(70);
  std::uniform_real_distribution<double> r(30.0, 160.0), phi(-kPi, kPi), th(-kPi, kPi),
      jitter(-12.0, 12.0);
  int dense = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const double a = phi(rng);
    const Body rect = density_rectangle(r(rng) * unit(a), th(rng), vp.length, dp);
    std::vector<Body> others;
    std::vector<Quad> corners;
    for (int k = 0; k < 25; ++k) {
      const Vec2 q = rect.p + 40.0 * unit(rect.theta) + Vec2{jitter(rng), jitter(rng)};
      others.push_back(car(q, th(rng)));
      Quad c;
      body_corners(others.back(), c.c);
      corners.push_back(c);
    }
    const double plain = local_density(rect, others, g);
    EXPECT_EQ(plain, local_density(rect, others, g, 2.0, corners));
    dense += plain > 0.0;
  }
  EXPECT_GT(dense, 50);
}

// ---------------------------------------------------------------- road share, row by row

// local_density counts a row of road samples at once where the row's segment lies
// wholly in the ring annulus, wholly in the island or wholly in one branch strip
// (with a margin); the result must be the one of testing every sample with
// on_road. Checked bit for bit on rectangles drawn across generated roundabouts:
// one body inside the rectangle, so rho = its area / the road area.
TEST(DensityRoadShare, RowShortcutsGiveTheSampleBySampleCount) {
  const DensityParams dp;
  const VehicleParams vp;
  constexpr double kSample = 2.0;  // m, as the driver samples
  std::mt19937_64 rng(20261218);
  std::uniform_real_distribution<double> unit01(0.0, 1.0);
  int rows_on_edge = 0;
  for (std::uint64_t seed = 1; seed <= 12; ++seed) {
    const Roundabout g(generate_roundabout(seed));
    for (int k = 0; k < 200; ++k) {
      // around the ring and out along the branches, any heading
      const double r =
          g.inner_radius() - 20.0 + unit01(rng) * (g.outer_radius() - g.inner_radius() + 80.0);
      const Vec2 p = r * unit(2.0 * kPi * unit01(rng));
      const double theta = 2.0 * kPi * unit01(rng);
      const Body rect = density_rectangle(p, theta, vp.length, dp);
      const Vec2 h = unit(theta);
      // one car in the middle of the rectangle, wholly inside it
      const Body car{rect.p + 0.5 * dp.L * h, theta, vp.length, vp.width};
      const Body others[1] = {car};
      // the reference: every sample point tried on the whole road
      const int nl = std::max(1, static_cast<int>(std::round(rect.length / kSample)));
      const int nw = std::max(1, static_cast<int>(std::round(rect.width / kSample)));
      const Vec2 n = perp(h);
      int on = 0;
      for (int i = 0; i < nl; ++i) {
        const Vec2 along = rect.p + ((i + 0.5) * rect.length / nl) * h;
        int row = 0;
        for (int j = 0; j < nw; ++j)
          row += g.on_road(along + ((j + 0.5) * rect.width / nw - 0.5 * rect.width) * n);
        on += row;
        rows_on_edge += row > 0 && row < nw;
      }
      const double road_area = rect.length * rect.width * on / (nl * nw);
      const double covered = rectangle_overlap_area(rect, car);
      const double expected = road_area <= 0.0 ? 1.0 : std::min(1.0, covered / road_area);
      EXPECT_EQ(local_density(rect, others, g, kSample), expected)
          << "seed " << seed << " sample " << k;
    }
  }
  EXPECT_GT(rows_on_edge, 100) << "the draw must cross road edges row by row";
}

TEST_F(DensityEtoile, SectorHoldsAnAngleAsItContainsThePoint) {
  const Roundabout& g = geometry();
  const Sector s = entry_sector(g, 0, dp);
  for (double deg = -180.0; deg < 180.0; deg += 0.7) {
    const Vec2 p = 70.0 * unit(deg2rad(deg));
    EXPECT_EQ(s.contains(p, 46.0, 84.0), s.holds_angle(std::atan2(p.y, p.x))) << deg;
  }
}

}  // namespace

}  // namespace lanefree
