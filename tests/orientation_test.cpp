// Desired orientations on the ring (Section IV.B): visibility threshold (22)-(23),
// shortest path (24)-(25), minimum deviation (26) and their combination (27), on the
// Etoile (R_in = 46 m, R_out = 84 m). s > 0 means toward the centre.
#include "lanefree/orientation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "lanefree/math.hpp"
#include "lanefree/params.hpp"

namespace lanefree {
namespace {

constexpr double kRin = 46.0;
constexpr double kRout = 84.0;
// acos(46/84) = 0.99128030 rad = 56.796 deg
const double kVisIn = std::acos(kRin / kRout);

double sp(double r, double remaining, double phi = 0.0) {
  return shortest_path_deviation(r, phi, remaining, kRin, kRout);
}

TEST(OrientationVisibility, ThresholdAtHandPoints) {
  EXPECT_NEAR(kVisIn, 0.9912803, 1e-7);
  // (22)-(23) at r = R_in: acos(1) = 0, so the threshold is (23) itself
  EXPECT_NEAR(visibility_threshold(kRin, kRin, kRout), kVisIn, 1e-12);
  // at r = R_out: acos(46/84) + acos(46/84) = 1.9825606 rad (113.59 deg). (The
  // brief said acos(46/84) here; that is (23), the value at r = R_in. From the
  // outer circle the exit point on the outer circle is visible as long as the
  // chord clears the island, i.e. for a half-angle <= acos(46/84): the full angle
  // is twice that, which is what (22) gives.)
  EXPECT_NEAR(visibility_threshold(kRout, kRin, kRout), 2.0 * kVisIn, 1e-12);
  EXPECT_NEAR(visibility_threshold(kRout, kRin, kRout), 1.9825606, 1e-7);
  // chord check: R_out cos(threshold / 2) = R_in
  EXPECT_NEAR(kRout * std::cos(0.5 * visibility_threshold(kRout, kRin, kRout)), kRin, 1e-9);
  // r = 65: acos(46/65) = acos(0.7076923) = 0.7845698 rad (44.953 deg), plus
  // 0.9912803 = 1.7758501 rad (101.749 deg)
  EXPECT_NEAR(visibility_threshold(65.0, kRin, kRout), 1.7758501, 1e-7);
  // increasing in r; clamped outside [R_in, R_out]
  double prev = -1.0;
  for (double r = kRin; r <= kRout; r += 0.5) {
    const double t = visibility_threshold(r, kRin, kRout);
    EXPECT_GT(t, prev);
    prev = t;
  }
  EXPECT_NEAR(visibility_threshold(40.0, kRin, kRout), kVisIn, 1e-12);
  EXPECT_NEAR(visibility_threshold(90.0, kRin, kRout), 2.0 * kVisIn, 1e-12);
}

TEST(OrientationVisibility, ThresholdIsWhereTheLineTouchesTheIsland) {
  // (21): at the threshold the segment from (r, 0) to the exit point (R_out, dphi)
  // is tangent to the island: its distance from the centre is exactly R_in
  for (double r = 47.0; r <= kRout; r += 3.0) {
    const double t = visibility_threshold(r, kRin, kRout);
    const Vec2 p{r, 0.0};
    const Vec2 e = kRout * unit(t);
    const Vec2 d = e - p;
    const double dist = std::abs(cross(d, -1.0 * p)) / norm(d);
    EXPECT_NEAR(dist, kRin, 1e-9) << r;
    // and the foot of the perpendicular lies between the two points
    const double u = dot(-1.0 * p, d) / dot(d, d);
    EXPECT_GT(u, 0.0);
    EXPECT_LT(u, 1.0);
  }
}

TEST(OrientationShortestPath, VisibleChord) {
  // on the outer circle the chord to a point 60 deg ahead makes half of 60 deg
  // with the tangent, inward: s = +30 deg
  EXPECT_NEAR(sp(kRout, deg2rad(60.0)), deg2rad(30.0), 1e-12);
  EXPECT_NEAR(sp(kRout, deg2rad(60.0), 2.0), deg2rad(30.0), 1e-12);  // independent of phi
  EXPECT_NEAR(sp(kRout, deg2rad(60.0), -2.5), deg2rad(30.0), 1e-12);
  for (double deg = 5.0; deg <= 110.0; deg += 5.0) {
    EXPECT_NEAR(sp(kRout, deg2rad(deg), 0.7), deg2rad(0.5 * deg), 1e-12) << deg;
  }
  // r = 65, 30 deg ahead: E - P = (84 cos 30 - 65, 84 sin 30) = (7.7461, 42);
  // atan2(42, 7.7461) = 79.5503 deg, so s = -10.4497 deg (outward)
  EXPECT_NEAR(sp(65.0, deg2rad(30.0)), deg2rad(-10.449735), 1e-8);
  // r = 65, 1 rad ahead from phi = 0.3: s = +0.2706879 rad
  EXPECT_NEAR(sp(65.0, 1.0, 0.3), 0.2706879, 1e-7);
  // the exit point right ahead at the same radius: along the tangent (s -> 0+)
  EXPECT_NEAR(sp(kRout, 1e-6), 0.5e-6, 1e-9);
}

TEST(OrientationShortestPath, InvisibleTangent) {
  // (24)-(25): along the tangent to the island. The tangent from (r, phi) touches
  // at phi + acos(R_in/r); the angle at the vehicle between the radius to the centre
  // and the tangent is asin(R_in/r), so s = pi/2 - asin(R_in/r) = acos(R_in/r).
  // At r = 84: acos(46/84) = 0.9912803 rad
  EXPECT_NEAR(sp(kRout, deg2rad(150.0)), kVisIn, 1e-12);
  EXPECT_NEAR(sp(kRout, deg2rad(150.0)), 0.9912803, 1e-7);
  EXPECT_NEAR(sp(kRout, deg2rad(300.0), 1.1), kVisIn, 1e-12);  // independent of remaining / phi
  // r = 65: acos(46/65) = 0.7845698 rad
  EXPECT_NEAR(sp(65.0, deg2rad(150.0)), 0.7845698, 1e-7);
  for (double r = 46.5; r <= kRout; r += 2.5) {
    EXPECT_NEAR(sp(r, 5.5, 0.4), std::acos(kRin / r), 1e-9) << r;
  }
  // on the inner circle (invisible): follow it, s = 0
  EXPECT_NEAR(sp(kRin, deg2rad(150.0)), 0.0, 1e-12);
  EXPECT_NEAR(sp(kRin, 3.0, -1.0), 0.0, 1e-12);
  // inside the island r is clamped to R_in
  EXPECT_NEAR(sp(45.0, 3.0), 0.0, 1e-12);
}

TEST(OrientationShortestPath, ContinuousAcrossTheVisibilityThreshold) {
  // At the threshold the line to the exit point is the island tangent (see the
  // test above), i.e. the same line as (24)-(25)'s third case: (25) is
  // continuous there and both sides equal acos(R_in/r).
  for (double r = kRin; r <= kRout; r += 2.0) {
    const double t = visibility_threshold(r, kRin, kRout);
    const double before = sp(r, t - 1e-9, 0.2);
    const double after = sp(r, t + 1e-9, 0.2);
    EXPECT_NEAR(before, after, 1e-7) << r;
    EXPECT_NEAR(before, std::acos(kRin / r), 1e-7) << r;
    // and a bit further away the visible side is smaller (the chord steepens
    // toward the tangent), the invisible side constant
    EXPECT_LT(sp(r, t - 0.05, 0.2), before + 1e-12) << r;
    EXPECT_NEAR(sp(r, t + 0.05, 0.2), after, 1e-9) << r;
  }
  // the inner circle case (second case of (25)) joins the third continuously
  EXPECT_NEAR(sp(kRin * (1.0 + 1e-10), 3.0), 0.0, 1e-4);
}

TEST(OrientationMinDeviation, Eq26) {
  // at r = R_out: ln 84 - ln 84 = 0, s = 0
  EXPECT_NEAR(min_deviation(kRout, 1.0, kRout), 0.0, 1e-15);
  EXPECT_NEAR(min_deviation(kRout, 0.0, kRout), 0.0, 1e-15);
  // r = 65, 1 rad: ln 84 - ln 65 = 0.2564295, atan(-0.2564295) = -0.2510208
  EXPECT_NEAR(min_deviation(65.0, 1.0, kRout), std::atan(-(std::log(84.0) - std::log(65.0)) / 1.0),
              1e-12);
  EXPECT_NEAR(min_deviation(65.0, 1.0, kRout), -0.2510208, 1e-7);
  EXPECT_NEAR(min_deviation(65.0, 2.0, kRout), std::atan(-0.2564295 / 2.0), 1e-7);
  // remaining -> 0 with r < R_out: -> -pi/2 (straight outward)
  EXPECT_NEAR(min_deviation(65.0, 1e-6, kRout), -0.5 * kPi + 1e-6 / 0.2564295, 1e-9);
  EXPECT_NEAR(min_deviation(65.0, 1e-12, kRout), -0.5 * kPi, 1e-11);
  EXPECT_DOUBLE_EQ(min_deviation(65.0, 0.0, kRout), -0.5 * kPi);
  // outside the outer circle r is clamped to R_out
  EXPECT_NEAR(min_deviation(90.0, 1.0, kRout), 0.0, 1e-15);
  // always outward or zero on the ring
  for (double r = kRin; r <= kRout; r += 4.0) {
    EXPECT_LE(min_deviation(r, 2.0, kRout), 0.0);
  }
}

TEST(OrientationDesired, ConvexCombinationEq27) {
  struct Case {
    double r, phi, remaining;
  };
  const Case cases[] = {
      {65.0, 0.3, 1.0}, {84.0, 1.0, deg2rad(60.0)}, {55.0, -2.0, 4.0}, {46.0, 0.0, 3.0}};
  for (const Case& c : cases) {
    const double s_sp = shortest_path_deviation(c.r, c.phi, c.remaining, kRin, kRout);
    const double s_md = min_deviation(c.r, c.remaining, kRout);
    for (double alpha : {0.0, 0.2, 0.55, 1.0}) {
      EXPECT_NEAR(desired_deviation(alpha, c.r, c.phi, c.remaining, kRin, kRout),
                  alpha * s_sp + (1.0 - alpha) * s_md, 1e-12)
          << c.r << " " << alpha;
    }
  }
  // by hand at r = 65, phi = 0.3, 1 rad ahead: s_SP = 0.2706879, s_MD = -0.2510208
  EXPECT_NEAR(desired_deviation(0.0, 65.0, 0.3, 1.0, kRin, kRout), -0.2510208, 1e-7);
  EXPECT_NEAR(desired_deviation(0.2, 65.0, 0.3, 1.0, kRin, kRout),
              0.2 * 0.2706879 + 0.8 * -0.2510208, 1e-7);
  EXPECT_NEAR(desired_deviation(0.55, 65.0, 0.3, 1.0, kRin, kRout),
              0.55 * 0.2706879 + 0.45 * -0.2510208, 1e-7);
  EXPECT_NEAR(desired_deviation(1.0, 65.0, 0.3, 1.0, kRin, kRout), 0.2706879, 1e-7);
  // on the outer circle, 60 deg ahead: s_MD = 0, so s_d = alpha * 30 deg
  EXPECT_NEAR(desired_deviation(0.55, kRout, 0.0, deg2rad(60.0), kRin, kRout), 0.55 * deg2rad(30.0),
              1e-12);
}

}  // namespace
}  // namespace lanefree

namespace lanefree {
namespace {

// decisions.md D33: the exit arc through p that touches the axis-parallel line at m
TEST(ExitArc, ChordTangentPropertyGivesTheHeadingAndRadius) {
  const double axis = 0.3;  // rad, any axis direction
  const Vec2 a = unit(axis), n = perp(a);
  const Vec2 m{10.0, -4.0};
  const double rho = 8.0;
  // on the line behind m: straight along the axis, infinite radius
  EXPECT_NEAR(wrap_pi(exit_arc_heading(m - 5.0 * a, m, axis) - axis), 0.0, 1e-12);
  EXPECT_GT(exit_arc_radius(m - 5.0 * a, m, axis), 1e9);
  // the start of the quarter circle: heading across the axis, radius rho
  const Vec2 s = m - rho * a - rho * n;
  EXPECT_NEAR(wrap_pi(exit_arc_heading(s, m, axis) - (axis + 0.5 * kPi)), 0.0, 1e-12);
  EXPECT_NEAR(exit_arc_radius(s, m, axis), rho, 1e-9);
  // any point: integrating the arc's own field from p arrives at m along the axis
  Vec2 p = m - 6.0 * a - 3.0 * n;
  const double r0 = exit_arc_radius(p, m, axis);
  double worst_drift = 0.0;
  for (int k = 0; k < 100000 && norm(m - p) > 0.05; ++k) {  // midpoint rule, 1 mm steps
    const Vec2 mid = p + 5e-4 * unit(exit_arc_heading(p, m, axis));
    p = p + 1e-3 * unit(exit_arc_heading(mid, m, axis));
    worst_drift = std::max(worst_drift, std::abs(exit_arc_radius(p, m, axis) - r0));
  }
  EXPECT_LT(worst_drift, 1e-3);
  EXPECT_LT(norm(m - p), 0.06);
  EXPECT_NEAR(wrap_pi(exit_arc_heading(p, m, axis) - axis), 0.0, 0.02);
}

// an exit along +x whose mouth point lies on the 84 m outer circle, 2.2 m clockwise of the axis
ExitApproach etoile_like_exit() {
  ExitApproach ea;
  ea.theta_axis = 0.0;
  ea.a = {1.0, 0.0};
  ea.n = {0.0, 1.0};
  ea.mouth = {std::sqrt(84.0 * 84.0 - 2.2 * 2.2), -2.2};
  ea.max_chord = deg2rad(CorridorParams{}.exit_arc_max_chord_deg);
  return ea;
}

TEST(ExitArc, SampleZoneWeightAndSteepChords) {
  ExitApproach ea = etoile_like_exit();
  const Vec2 m = ea.mouth;
  ea.far = 20.0;
  ea.near = 11.0;
  // beyond `far`, past the mouth along the axis, or on its counter-clockwise side: not in the zone
  EXPECT_FALSE(exit_arc_sample(m - Vec2{15.0, 15.0}, ea).in_zone);
  EXPECT_FALSE(exit_arc_sample(m + Vec2{0.5, -3.0}, ea).in_zone);
  EXPECT_FALSE(exit_arc_sample(m + Vec2{-3.0, 0.5}, ea).in_zone);
  // inside `near`: weight 1, heading of the arc; half way: weight 1/2
  const ExitArcSample in = exit_arc_sample(m - Vec2{7.0, 7.0}, ea);
  EXPECT_TRUE(in.in_zone);
  EXPECT_DOUBLE_EQ(in.weight, 1.0);
  EXPECT_NEAR(in.heading, 0.5 * kPi, 1e-12);
  EXPECT_NEAR(in.radius, 7.0, 1e-9);
  const double d_half = 15.5 / std::sqrt(2.0);
  EXPECT_NEAR(exit_arc_sample(m - Vec2{d_half, d_half}, ea).weight, 0.5, 1e-9);
  // near the outer circle well upstream the chord is steeper than 45 deg: the heading
  // stays across the axis (the ring's tangent there) instead of looping inward
  const ExitArcSample steep = exit_arc_sample(m - Vec2{1.5, 9.0}, ea);
  EXPECT_TRUE(steep.in_zone);
  EXPECT_NEAR(steep.heading, 0.5 * kPi, 1e-12);
}

// corridor.exit_arc_max_chord_deg: a chord steeper than the limit is held at it, and
// the arc's heading (axis + 2 chord) with it; a higher limit follows steeper chords
TEST(ExitArc, AChordSteeperThanTheLimitIsHeldAtIt) {
  ExitApproach ea = etoile_like_exit();
  const Vec2 p = ea.mouth - Vec2{1.5, 9.0};  // the chord 80.5 deg against the axis
  EXPECT_NEAR(exit_arc_sample(p, ea).heading, 0.5 * kPi, 1e-12);  // 45 deg, the default
  ea.max_chord = deg2rad(60.0);
  EXPECT_NEAR(exit_arc_sample(p, ea).heading, deg2rad(120.0), 1e-12);
  // no limit: the heading of the circle through p, which loops inward
  ea.max_chord = 0.5 * kPi;
  EXPECT_NEAR(exit_arc_sample(p, ea).heading, exit_arc_heading(p, ea.mouth, ea.theta_axis), 1e-12);
  EXPECT_GT(exit_arc_sample(p, ea).heading, deg2rad(160.0));
}

// decisions.md D37: the exit loop of a next-branch OD, any chord
TEST(ExitLoop, LoopsInwardFromTheOuterCircleAndArrivesAlongTheAxis) {
  ExitApproach ea = etoile_like_exit();
  const Vec2 m = ea.mouth;
  // on its counter-clockwise side: none
  EXPECT_FALSE(exit_loop_sample(m + Vec2{-3.0, 0.5}, ea).valid);
  // beyond the mouth along the axis but clockwise of it, where the rear axle of a
  // vehicle entering right beside its exit still is (D47): the circle loops back
  // round by more than a half turn, so it starts heading inbound
  const ExitLoopSample beyond = exit_loop_sample(m + Vec2{0.5, -3.0}, ea);
  ASSERT_TRUE(beyond.valid);
  EXPECT_GT(std::abs(wrap_pi(beyond.heading - ea.theta_axis)), 0.5 * kPi);
  // on the outer circle 25 deg upstream (an entry of the branch before): the arc
  // would hold the steep chord at 45 deg (heading along the ring's tangent), the
  // loop heads into the ring, more than 90 deg from the axis
  const Vec2 p = 84.0 * unit(deg2rad(-25.0));
  const ExitLoopSample ls = exit_loop_sample(p, ea);
  ASSERT_TRUE(ls.valid);
  EXPECT_GT(std::abs(wrap_pi(ls.heading - ea.theta_axis)), 0.5 * kPi);
  EXPECT_NEAR(ls.heading, exit_arc_heading(p, m, ea.theta_axis), 1e-12);
  EXPECT_NEAR(ls.radius, exit_arc_radius(p, m, ea.theta_axis), 1e-12);
  // following the field from p: the loop keeps its radius, reaches m along the axis,
  // and its innermost point is exit_loop_inner_radius
  Vec2 q = p;
  double deepest = norm(q);
  for (int k = 0; k < 200000 && norm(m - q) > 0.05; ++k) {  // midpoint rule, 1 mm steps
    const Vec2 mid = q + 5e-4 * unit(exit_loop_sample(q, ea).heading);
    q = q + 1e-3 * unit(exit_loop_sample(mid, ea).heading);
    deepest = std::min(deepest, norm(q));
  }
  EXPECT_LT(norm(m - q), 0.06);
  EXPECT_NEAR(wrap_pi(exit_arc_heading(q, m, ea.theta_axis) - ea.theta_axis), 0.0, 0.02);
  EXPECT_NEAR(exit_loop_inner_radius(p, m, ea.theta_axis), deepest, 0.01);
  EXPECT_LT(deepest, 84.0 - 10.0);
}

}  // namespace
}  // namespace lanefree
