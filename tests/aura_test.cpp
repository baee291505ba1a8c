// Appendix B: the transformed polar coordinates (42)-(44) of an ego/neighbour
// pair and the elliptic distance (45) / (15) of the circular NLFC's aura.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>

#include "lanefree/controllers.hpp"
#include "lanefree/math.hpp"

namespace lanefree {
namespace {

double d15(double ri, double phii, double rj, double phij, double p) {
  return std::sqrt(p * (ri - rj) * (ri - rj) + 2.0 * ri * rj * (1.0 - std::cos(phii - phij)));
}

TEST(Aura, ZeroDeviationIsTheRoundaboutFrame) {
  const Vec2 ego{60.0, 10.0}, other{-20.0, 55.0};
  const AuraPolar a = aura_coordinates(ego, other, 0.0);
  EXPECT_FALSE(a.transformed);
  EXPECT_DOUBLE_EQ(a.ri, std::hypot(60.0, 10.0));
  EXPECT_DOUBLE_EQ(a.phii, std::atan2(10.0, 60.0));
  EXPECT_DOUBLE_EQ(a.rj, std::hypot(-20.0, 55.0));
  EXPECT_DOUBLE_EQ(a.phij, std::atan2(55.0, -20.0));
  for (double p : {1.0, 3.0}) {
    EXPECT_NEAR(aura_distance(a, p), d15(a.ri, a.phii, a.rj, a.phij, p), 1e-12);
  }
  // (15) by hand: same angle, radii 50 and 60, p = 3 -> sqrt(3) 10
  const AuraPolar radial = aura_coordinates({50.0, 0.0}, {60.0, 0.0}, 0.0);
  EXPECT_NEAR(aura_distance(radial, 3.0), std::sqrt(3.0) * 10.0, 1e-12);
  // same radius 70, 90 deg apart: sqrt(2 * 70^2) whatever p
  const AuraPolar arc = aura_coordinates({70.0, 0.0}, {0.0, 70.0}, 0.0);
  EXPECT_NEAR(aura_distance(arc, 3.0), 70.0 * std::sqrt(2.0), 1e-9);
  // with p = 1 it is the Euclidean distance (law of cosines)
  EXPECT_NEAR(aura_distance(a, 1.0), std::hypot(80.0, 45.0), 1e-9);
  // angles are compared across the -pi/+pi cut
  const AuraPolar cut = aura_coordinates({-70.0, 1.0}, {-70.0, -1.0}, 0.0);
  EXPECT_NEAR(aura_distance(cut, 3.0), 2.0, 1e-9);
}

// the paper's (43) for the centre of the transformed coordinates
Vec2 centre43(Vec2 ego, Vec2 other, double s_d) {
  const double ri = norm(ego), phii = std::atan2(ego.y, ego.x);
  const double rj = norm(other), phij = std::atan2(other.y, other.x);
  const double ti = std::tan(phii + s_d), tj = std::tan(phij + s_d);
  const double x0 = ri * (std::cos(phii) * ti - std::sin(phii)) / (ti - tj) -
                    rj * (std::cos(phij) * tj - std::sin(phij)) / (ti - tj);
  const double y0 = ti * (x0 - ri * std::cos(phii)) + ri * std::sin(phii);
  return {x0, y0};
}

TEST(Aura, TransformedCentreLiesOnTheLineThroughTheEgoAtPhiPlusSd) {
  const Vec2 ego{60.0, 0.0}, other{55.0, 15.0};
  const double s_d = 0.2;
  const AuraPolar a = aura_coordinates(ego, other, s_d);
  ASSERT_TRUE(a.transformed);
  const Vec2 c = ego - a.ri * unit(a.phii);
  // the same centre seen from the other vehicle
  const Vec2 cj = other - a.rj * unit(a.phij);
  EXPECT_NEAR(c.x, cj.x, 1e-9);
  EXPECT_NEAR(c.y, cj.y, 1e-9);
  // ego - centre is parallel to unit(phi_i + s_d), pointing the same way (centre on the inner side)
  const Vec2 ui = unit(std::atan2(ego.y, ego.x) + s_d);
  EXPECT_NEAR(cross(ego - c, ui), 0.0, 1e-9);
  EXPECT_GT(dot(ego - c, ui), 0.0);
  EXPECT_NEAR(wrap_pi(a.phii - (std::atan2(ego.y, ego.x) + s_d)), 0.0, 1e-12);
  // the other's line at its own phi_j + s_d (42) passes through it too
  const Vec2 uj = unit(std::atan2(other.y, other.x) + s_d);
  EXPECT_NEAR(cross(other - c, uj), 0.0, 1e-9);
  // and it is (43)
  const Vec2 c43 = centre43(ego, other, s_d);
  EXPECT_NEAR(c.x, c43.x, 1e-9);
  EXPECT_NEAR(c.y, c43.y, 1e-9);
  // by hand: t = cross(other - ego, uj) / sin(phi_j - phi_i), c = ego + t ui
  const double t = cross(other - ego, uj) / std::sin(std::atan2(15.0, 55.0));
  EXPECT_NEAR(t, -59.466, 0.001);
  EXPECT_NEAR(a.ri, -t, 1e-9);
  // (45) is (15) in the new frame
  EXPECT_NEAR(aura_distance(a, 3.0), d15(a.ri, a.phii, a.rj, a.phij, 3.0), 1e-12);
}

TEST(Aura, TransformedFrameOnManyConfigurations) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> rad(46.0, 84.0), ang(-kPi, kPi), dang(-0.5, 0.5), sd(-0.8, 0.8);
  int transformed = 0;
  for (int k = 0; k < 3000; ++k) {
    const double phi = ang(rng);
    const Vec2 ego = rad(rng) * unit(phi);
    const Vec2 other = rad(rng) * unit(phi + dang(rng));
    const double s_d = sd(rng);
    const AuraPolar a = aura_coordinates(ego, other, s_d);
    if (!a.transformed) continue;
    ++transformed;
    const Vec2 c = ego - a.ri * unit(a.phii);
    const Vec2 ui = unit(std::atan2(ego.y, ego.x) + s_d);
    EXPECT_NEAR(cross(ego - c, ui) / a.ri, 0.0, 1e-9);
    EXPECT_GT(dot(ego - c, ui), 0.0);
    const Vec2 cj = other - a.rj * unit(a.phij);
    EXPECT_NEAR(norm(c - cj), 0.0, 1e-6 * (1.0 + a.ri));
    EXPECT_GT(dot(ego - c, other - c), 0.0);  // not between the two vehicles
  }
  EXPECT_GT(transformed, 1000);
}

TEST(Aura, FallbackOnTheOuterSide) {
  // other radially outside the ego: the two lines at phi + s_d cross ahead of the
  // ego (t > 0, the outer side), where no roundabout centre can be
  const Vec2 ego{60.0, 0.0}, other{80.0, 1.0};
  const AuraPolar a = aura_coordinates(ego, other, 0.2);
  EXPECT_FALSE(a.transformed);
  const AuraPolar r = aura_coordinates(ego, other, 0.0);
  EXPECT_DOUBLE_EQ(a.ri, r.ri);
  EXPECT_DOUBLE_EQ(a.phii, r.phii);
  EXPECT_DOUBLE_EQ(a.rj, r.rj);
  EXPECT_DOUBLE_EQ(a.phij, r.phij);
  EXPECT_DOUBLE_EQ(aura_distance(a, 3.0), aura_distance(r, 3.0));
}

TEST(Aura, FallbackWhenTheCentreIsBetweenTheVehicles) {
  // the other sits just off the ego's own line, 20 m behind the ego along it:
  // the other's line meets the ego's line between them
  const Vec2 ego{60.0, 0.0};
  const double s_d = 0.3;
  const Vec2 ui = unit(s_d);
  const Vec2 other = ego - 20.0 * ui + 0.5 * perp(ui);
  // check the premise: (43) puts the centre on the ego's line behind the ego, and between the two
  const Vec2 c = centre43(ego, other, s_d);
  ASSERT_LT(dot(c - ego, ui), 0.0);
  ASSERT_LT(dot(ego - c, other - c), 0.0);
  const AuraPolar a = aura_coordinates(ego, other, s_d);
  EXPECT_FALSE(a.transformed);
  EXPECT_DOUBLE_EQ(a.ri, norm(ego));
  EXPECT_DOUBLE_EQ(a.phij, std::atan2(other.y, other.x));
  // the fallback distance is not collapsed: it is at least the Euclidean one
  EXPECT_GE(aura_distance(a, 3.0), norm(ego - other));
}

TEST(Aura, ParallelLinesFallBack) {
  // same polar angle: the two lines at phi + s_d are parallel
  const AuraPolar a = aura_coordinates({50.0, 0.0}, {70.0, 0.0}, 0.4);
  EXPECT_FALSE(a.transformed);
  EXPECT_NEAR(aura_distance(a, 3.0), std::sqrt(3.0) * 20.0, 1e-12);
}

TEST(Aura, SmallDeviationIsContinuousWithTheRoundaboutFrame) {
  const Vec2 ego{60.0, 10.0}, other{50.0, 30.0};
  const AuraPolar r = aura_coordinates(ego, other, 0.0);
  const AuraPolar a = aura_coordinates(ego, other, 1e-6);
  ASSERT_TRUE(a.transformed);
  EXPECT_NEAR(a.ri, r.ri, 1e-3);
  EXPECT_NEAR(a.rj, r.rj, 1e-3);
  EXPECT_NEAR(aura_distance(a, 3.0), aura_distance(r, 3.0), 1e-3);
}

TEST(Aura, NeverShorterThanEuclidean) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> pos(-100.0, 100.0), sd(-1.2, 1.2), pp(1.0, 6.0);
  int transformed = 0;
  for (int k = 0; k < 20000; ++k) {
    const Vec2 ego{pos(rng), pos(rng)};
    const Vec2 other = k % 2 == 0 ? Vec2{pos(rng), pos(rng)} : ego + 0.2 * Vec2{pos(rng), pos(rng)};
    const double s_d = k % 5 == 0 ? 0.0 : sd(rng);
    const double p = k % 3 == 0 ? 1.0 : pp(rng);
    const AuraPolar a = aura_coordinates(ego, other, s_d);
    transformed += a.transformed;
    const double e = norm(ego - other);
    const double d = aura_distance(a, p);
    ASSERT_GE(d, e * (1.0 - 1e-9) - 1e-7) << "ego (" << ego.x << ", " << ego.y << ") other (" << other.x << ", "
                                          << other.y << ") s_d " << s_d << " p " << p;
    if (p == 1.0) {
      EXPECT_NEAR(d, e, 1e-6 * (1.0 + e));
    }
  }
  EXPECT_GT(transformed, 2000);
}

TEST(Aura, NeverShorterThanEuclideanWhenNearlyRadiallyAligned) {
  // two vehicles at almost the same polar angle: the lines of (42) are almost
  // parallel and the centre is very far away (r' up to 1e9 m)
  const Vec2 ego{60.0, 0.0};
  for (double dphi : {1e-3, 1e-4, 1e-5}) {
    for (double s_d : {0.2, -0.2}) {
      const Vec2 other = 70.0 * unit(dphi);
      const AuraPolar a = aura_coordinates(ego, other, s_d);
      EXPECT_GE(aura_distance(a, 1.0), norm(ego - other) * (1.0 - 1e-9)) << dphi << " " << s_d;
      EXPECT_GE(aura_distance(a, 3.0), norm(ego - other)) << dphi << " " << s_d;
    }
  }
  // closer to alignment the transformed distance must stay continuous (p = 3: 17.0910 m at 1e-5)
  const double ref = aura_distance(aura_coordinates(ego, 70.0 * unit(1e-5), -0.2), 3.0);
  EXPECT_NEAR(ref, 17.0910, 1e-3);
  double worst_p1 = 1e9, worst_p3_jump = 0.0;
  for (double dphi : {1e-6, 1e-7, 1e-8, 2e-9, 1.2e-9}) {
    const Vec2 other = 70.0 * unit(dphi);
    const AuraPolar a = aura_coordinates(ego, other, -0.2);
    const double r1 = aura_distance(a, 1.0) / norm(ego - other);
    worst_p1 = std::min(worst_p1, r1);
    worst_p3_jump = std::max(worst_p3_jump, std::abs(aura_distance(a, 3.0) - ref));
  }
  EXPECT_GE(worst_p1, 1.0 - 1e-9);
  EXPECT_LE(worst_p3_jump, 1e-3);
}

}  // namespace
}  // namespace lanefree
