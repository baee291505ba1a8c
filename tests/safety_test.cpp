// The longitudinal safety controller (Section V.B, Appendix D): the cross-points
// (35)-(36) and (46)-(48) on hand-made lines, and safety_limit on hand-made
// conflicts: stopping short of a stopped obstacle in closed loop, oncoming and
// same-speed vehicles, the yield rule at a crossing, and the D_th(v) vicinity.
#include "lanefree/safety.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "lanefree/collision.hpp"
#include "lanefree/geometry.hpp"
#include "lanefree/math.hpp"
#include "lanefree/parallel.hpp"
#include "lanefree/params.hpp"
#include "lanefree/spatial_grid.hpp"
#include "lanefree/vehicle_model.hpp"

namespace lanefree {
namespace {

constexpr double kOuter = 84.0;  // Etoile R_out

// ---------------------------------------------------------------- (35)-(36)

TEST(SafetyCrossPoint, PerpendicularLines) {
  Vec2 x;
  ASSERT_TRUE(skewed_cross_point({0.0, 0.0}, 0.0, {5.0, -3.0}, 0.5 * kPi, x));
  EXPECT_NEAR(x.x, 5.0, 1e-12);
  EXPECT_NEAR(x.y, 0.0, 1e-12);
  // the order of the two motions does not matter
  ASSERT_TRUE(skewed_cross_point({5.0, -3.0}, 0.5 * kPi, {0.0, 0.0}, 0.0, x));
  EXPECT_NEAR(x.x, 5.0, 1e-12);
  EXPECT_NEAR(x.y, 0.0, 1e-12);
}

TEST(SafetyCrossPoint, FortyFiveDegrees) {
  // y = 0 and y = x - 2 cross at (2, 0)
  Vec2 x;
  ASSERT_TRUE(skewed_cross_point({0.0, 0.0}, 0.0, {0.0, -2.0}, deg2rad(45.0), x));
  EXPECT_NEAR(x.x, 2.0, 1e-12);
  EXPECT_NEAR(x.y, 0.0, 1e-12);
  // y = x (through the origin at 45 deg) and y = -x + 6 (through (6, 0) at 135 deg): (3, 3)
  ASSERT_TRUE(skewed_cross_point({0.0, 0.0}, deg2rad(45.0), {6.0, 0.0}, deg2rad(135.0), x));
  EXPECT_NEAR(x.x, 3.0, 1e-12);
  EXPECT_NEAR(x.y, 3.0, 1e-12);
}

TEST(SafetyCrossPoint, MatchesPrintedFormulaOnGenericLines) {
  // (35)-(36) solved for x_c: tan_i (x_c - x_i) + y_i = tan_j (x_c - x_j) + y_j
  const Vec2 pi{3.0, -1.0}, pj{-2.0, 7.0};
  const double ti = 0.3, tj = -1.1;
  Vec2 x;
  ASSERT_TRUE(skewed_cross_point(pi, ti, pj, tj, x));
  const double xc =
      (pj.y - pi.y + std::tan(ti) * pi.x - std::tan(tj) * pj.x) / (std::tan(ti) - std::tan(tj));
  const double yc = std::tan(ti) * (xc - pi.x) + pi.y;  // (36)
  EXPECT_NEAR(x.x, xc, 1e-9);
  EXPECT_NEAR(x.y, yc, 1e-9);
}

TEST(SafetyCrossPoint, ParallelAndAntiparallelLinesDoNotCross) {
  Vec2 x{123.0, 456.0};
  EXPECT_FALSE(skewed_cross_point({0.0, 0.0}, 0.0, {0.0, 3.0}, 0.0, x));
  EXPECT_FALSE(
      skewed_cross_point({0.0, 0.0}, 0.0, {10.0, 3.0}, kPi, x));  // opposite halves of a branch
  EXPECT_FALSE(skewed_cross_point({0.0, 0.0}, 0.7, {1.0, 5.0}, 0.7 + kTwoPi, x));
  EXPECT_FALSE(
      skewed_cross_point({0.0, 0.0}, 0.5 * kPi, {4.0, 0.0}, 0.5 * kPi, x));  // two vertical lines
}

TEST(SafetyCrossPoint, VerticalLines) {
  // x = 3 (vertical, tan undefined in (35)) and y = 1
  Vec2 x;
  ASSERT_TRUE(skewed_cross_point({3.0, 0.0}, 0.5 * kPi, {0.0, 1.0}, 0.0, x));
  EXPECT_NEAR(x.x, 3.0, 1e-12);
  EXPECT_NEAR(x.y, 1.0, 1e-12);
  // a downward vertical x = -2 and y = x + 1 (45 deg): (-2, -1)
  ASSERT_TRUE(skewed_cross_point({-2.0, 10.0}, -0.5 * kPi, {0.0, 1.0}, deg2rad(45.0), x));
  EXPECT_NEAR(x.x, -2.0, 1e-12);
  EXPECT_NEAR(x.y, -1.0, 1e-12);
}

// ---------------------------------------------------------------- (46)-(48)

TEST(SafetyCircleLine, LineThroughCentreGivesTwoRootsAtRadius) {
  Vec2 out[2];
  ASSERT_EQ(circle_line_crossings(10.0, {-20.0, 0.0}, 0.0, out), 2);
  EXPECT_NEAR(out[0].x, -10.0, 1e-12);
  EXPECT_NEAR(out[0].y, 0.0, 1e-12);
  EXPECT_NEAR(out[1].x, 10.0, 1e-12);
  EXPECT_NEAR(out[1].y, 0.0, 1e-12);
  // the same at 30 deg: roots at -r u and +r u, nearest along the line first
  const Vec2 u = unit(deg2rad(30.0));
  ASSERT_EQ(circle_line_crossings(70.0, -100.0 * u, deg2rad(30.0), out), 2);
  for (int k = 0; k < 2; ++k) EXPECT_NEAR(norm(out[k]), 70.0, 1e-9);
  EXPECT_NEAR(out[0].x, -70.0 * u.x, 1e-9);
  EXPECT_NEAR(out[0].y, -70.0 * u.y, 1e-9);
  EXPECT_NEAR(out[1].x, 70.0 * u.x, 1e-9);
  EXPECT_NEAR(out[1].y, 70.0 * u.y, 1e-9);
}

TEST(SafetyCircleLine, TangentLineGivesOneRoot) {
  Vec2 out[2];
  ASSERT_EQ(circle_line_crossings(10.0, {-20.0, 10.0}, 0.0, out), 1);
  EXPECT_NEAR(out[0].x, 0.0, 1e-12);
  EXPECT_NEAR(out[0].y, 10.0, 1e-12);
  // vertical tangent x = -5 to r = 5
  ASSERT_EQ(circle_line_crossings(5.0, {-5.0, -8.0}, 0.5 * kPi, out), 1);
  EXPECT_NEAR(out[0].x, -5.0, 1e-12);
  EXPECT_NEAR(out[0].y, 0.0, 1e-12);
}

TEST(SafetyCircleLine, LineMissingTheCircleGivesNone) {
  Vec2 out[2];
  EXPECT_EQ(circle_line_crossings(10.0, {-20.0, 10.5}, 0.0, out), 0);
  EXPECT_EQ(circle_line_crossings(46.0, {0.0, 50.0}, deg2rad(5.0), out),
            0);  // y = 50 + x tan 5deg misses r = 46
}

TEST(SafetyCircleLine, RootsMatchPrintedQuadratic) {
  // (47) with r_i = 70, the line through (x_j, y_j) = (90, 10) at theta_d,j = 160 deg
  const double r = 70.0, xj = 90.0, yj = 10.0, th = deg2rad(160.0);
  Vec2 out[2];
  ASSERT_EQ(circle_line_crossings(r, {xj, yj}, th, out), 2);
  // the paper's (47) is printed for a line through the origin offset by y_j with
  // slope tan; written out in full, |(x, tan (x - x_j) + y_j)| = r gives
  const double t = std::tan(th);
  const double a = 1.0 + t * t;
  const double b = 2.0 * t * (yj - t * xj);
  const double c = (yj - t * xj) * (yj - t * xj) - r * r;
  const double disc = b * b - 4.0 * a * c;
  ASSERT_GT(disc, 0.0);
  const double x1 = (-b - std::sqrt(disc)) / (2.0 * a);
  const double x2 = (-b + std::sqrt(disc)) / (2.0 * a);
  std::vector<double> xs{out[0].x, out[1].x};
  std::sort(xs.begin(), xs.end());
  EXPECT_NEAR(xs[0], std::min(x1, x2), 1e-9);
  EXPECT_NEAR(xs[1], std::max(x1, x2), 1e-9);
  for (int k = 0; k < 2; ++k) {
    EXPECT_NEAR(norm(out[k]), r, 1e-9);
    EXPECT_NEAR(out[k].y, t * (out[k].x - xj) + yj, 1e-9);  // on the line (46)
  }
  // the one the line reaches first comes first
  EXPECT_LT(dot(out[0] - Vec2{xj, yj}, unit(th)), dot(out[1] - Vec2{xj, yj}, unit(th)));
}

// ---------------------------------------------------------------- safety_limit

MotionObs straight_obs(int id, Vec2 p, double theta, double v, bool entering = false) {
  MotionObs m;
  m.id = id;
  m.p = p;
  m.front = p + VehicleParams{}.length * unit(theta);
  m.theta = theta;
  m.theta_d = theta;
  m.v = v;
  m.circular = false;
  m.entering = entering;
  return m;
}

// a vehicle on the circle of its rear axle, heading along the tangent
MotionObs circular_obs(int id, double r, double phi, double v, bool entering = false) {
  MotionObs m = straight_obs(id, r * unit(phi), phi + 0.5 * kPi, v, entering);
  m.circular = true;
  return m;
}

SafetyResult limit(const MotionObs& ego, const std::vector<MotionObs>& obs, bool ring,
                   bool rotating_priority = true) {
  return safety_limit(ego, obs, SafetyParams{}, VehicleParams{}, ring, kOuter, rotating_priority);
}

// the same with a leader's D_o from the ego's front (D42 off): the band's geometry alone
SafetyResult limit_front(const MotionObs& ego, const std::vector<MotionObs>& obs, bool ring) {
  SafetyParams sp;
  sp.leader_from_rear_axle = false;
  return safety_limit(ego, obs, sp, VehicleParams{}, ring, kOuter, true);
}

// D42: the gap from the ego's front at which a leader is held, D_s less the ego's
// length (D_s between the ego's rear axle and the leader's nearest part)
double leader_gap() { return SafetyParams{}.D_s - VehicleParams{}.length; }

// ---------------------------------------------------------------- D34 spirals

TEST(SafetyRingCross, CircleAndSpiralMeetWhereTheSpiralReachesTheRadius) {
  // i circular on r = 60 at phi = 0; j at r = 70, phi = 0.05 heading 20 deg inward of
  // its circle: ln r falls by tan(20 deg) per radian, so it reaches r = 60 at
  // phi = 0.05 + ln(70/60) / tan(20 deg)
  const Vec2 fi = 60.0 * unit(0.0);
  const Vec2 fj = 70.0 * unit(0.05);
  const double s = deg2rad(20.0);
  Vec2 x;
  ASSERT_TRUE(ring_cross_point(fi, 0.0, fj, s, x));
  EXPECT_NEAR(norm(x), 60.0, 1e-9);
  EXPECT_NEAR(std::atan2(x.y, x.x), 0.05 + std::log(70.0 / 60.0) / std::tan(s), 1e-12);
  // the same point seen from j
  Vec2 y;
  ASSERT_TRUE(ring_cross_point(fj, s, fi, 0.0, y));
  EXPECT_NEAR(norm(y - x), 0.0, 1e-9);
}

TEST(SafetyRingCross, TheSpiralFindsACrossingTheStraightLineMisses) {
  // dense seed 4, t = 49 s: a vehicle at r = 78.3 cutting 28 deg inward across
  // one circling at r = 67.6. Its straight line never comes closer to the centre
  // than 78.3 cos 28 deg = 69.1 m, yet holding its angle to the circle it reaches
  // r = 67.6 about 16 deg further on
  const Vec2 fj = 78.3 * unit(deg2rad(38.9));
  const double s = deg2rad(28.0);
  Vec2 roots[2];
  EXPECT_EQ(circle_line_crossings(67.6, fj, deg2rad(38.9) + 0.5 * kPi + s, roots), 0);
  Vec2 x;
  ASSERT_TRUE(ring_cross_point(67.6 * unit(deg2rad(29.8)), 0.0, fj, s, x));
  EXPECT_NEAR(norm(x), 67.6, 1e-9);
  EXPECT_NEAR(rad2deg(std::atan2(x.y, x.x)) - 38.9, rad2deg(std::log(78.3 / 67.6) / std::tan(s)),
              1e-9);
  EXPECT_NEAR(rad2deg(std::log(78.3 / 67.6) / std::tan(s)), 15.9, 0.1);
}

TEST(SafetyRingCross, ParallelSpiralsAndCrossingsBehindOrFarAheadDoNotCount) {
  Vec2 x;
  // two circles, and two spirals at the same angle, never meet
  EXPECT_FALSE(ring_cross_point(60.0 * unit(0.0), 0.0, 70.0 * unit(0.1), 0.0, x));
  EXPECT_FALSE(ring_cross_point(60.0 * unit(0.0), 0.3, 70.0 * unit(0.1), 0.3, x));
  // j moving outward away from i's circle: the paths met behind both
  EXPECT_FALSE(ring_cross_point(60.0 * unit(0.0), 0.0, 70.0 * unit(0.1), -0.3, x));
  // a meeting more than half a turn ahead is no conflict of the short-term paths
  EXPECT_FALSE(ring_cross_point(60.0 * unit(0.0), 0.0, 61.0 * unit(0.0), 0.005, x));
  // two spirals: j inside, steeper outward, catches up with i's spiral
  ASSERT_TRUE(ring_cross_point(72.9 * unit(deg2rad(191.2)), deg2rad(-20.0),
                               66.5 * unit(deg2rad(192.1)), deg2rad(-33.0), x));
  EXPECT_NEAR(norm(x),
              72.9 * std::exp(std::tan(deg2rad(20.0)) *
                              (std::atan2(x.y, x.x) - deg2rad(191.2) + 2.0 * kPi)),
              1e-6);
}

// dense seed 4, t = 49 s (D34): a vehicle circling at 67.6 m and one cutting 28
// degrees inward across it from 78.3 m
struct CuttingInward {
  MotionObs ego = circular_obs(1, 67.6 - 4.2, deg2rad(29.8), 8.0);
  MotionObs cut =
      straight_obs(2, 78.3 * unit(deg2rad(38.9)), deg2rad(38.9) + 0.5 * kPi + deg2rad(28.0), 8.0);
  CuttingInward() { ego.on_ring = cut.on_ring = true; }
};

TEST(SafetyLimit, RingVehicleCuttingInwardIsACrossingForTheLaterOne) {
  // the case of the test above through safety_limit: the circling vehicle (ego)
  // would reach the spiral's crossing later and yields; the straight line had
  // found no crossing at all
  const CuttingInward c;
  const MotionObs& ego = c.ego;
  const MotionObs& cut = c.cut;
  const SafetyResult r = limit(ego, {cut}, true);
  EXPECT_EQ(r.kind, ConflictKind::CrossPoint);
  EXPECT_EQ(r.obstacle, 2);
  EXPECT_EQ(limit(cut, {ego}, true).kind, ConflictKind::None);
}

TEST(SafetyLimit, AGiveWayHoldsUntilTheOtherWaitsOnTheOneGivingWay) {
  // a and b cross; a arrives first (b yields by arrival times)
  MotionObs a = straight_obs(1, {0.0, 0.0}, 0.0, 10.0);           // 15.8 m from (20, 0)
  MotionObs b = straight_obs(2, {20.0, -15.0}, 0.5 * kPi, 10.0);  // 10.8 m
  a.v = 20.0;
  ASSERT_EQ(limit(a, {b}, true).kind, ConflictKind::None);
  // a gave way to b in the last step: it goes on giving way though now first
  a.yields_to = 2;
  EXPECT_EQ(limit(a, {b}, true).kind, ConflictKind::CrossPoint);
  // and b, seeing that, does not yield
  EXPECT_EQ(limit(b, {a}, true).kind, ConflictKind::None);
  // unless b itself waits on a (its last conflict): then arrival times decide again
  b.held_by = 1;
  EXPECT_EQ(limit(a, {b}, true).kind, ConflictKind::None);
  EXPECT_EQ(limit(b, {a}, true).kind, ConflictKind::CrossPoint);
}

double gap_to_body(const MotionObs& ego, const MotionObs& ob) {
  const VehicleParams vp;
  Vec2 c[4];
  body_corners({ob.p, ob.theta, vp.length, vp.width}, c);
  return point_polygon_distance(ego.front, c, 4);
}

struct StopRun {
  double final_gap = 0.0;
  double final_v = -1.0;
  double min_gap = 1e9;        // over the whole run
  double first_stop_gap = -1;  // gap when v first reaches 0 (-1: never)
  double lost_gap = -1;  // gap when the obstacle first dropped out of the vicinity after being seen
  double lost_v = -1;
  double min_F_s = 1e9;
};

// closed loop: F = clamp(min(F_s, F_max), F_min, F_max) from v* = 12, (8) with dt 0.1
StopRun stop_before(const MotionObs& obstacle, VehicleState s, bool circular, double seconds) {
  const VehicleParams vp;
  const double dt = 0.1;
  const double delta = circular ? std::atan(vp.length / norm(Vec2{s.x, s.y})) : 0.0;
  StopRun run;
  const std::vector<MotionObs> obs{obstacle};
  bool seen = false;
  for (int k = 0; k < static_cast<int>(std::lround(seconds / dt)); ++k) {
    MotionObs ego = straight_obs(0, {s.x, s.y}, s.theta, s.v);
    if (circular) {
      ego.theta_d = std::atan2(s.y, s.x) + 0.5 * kPi;
      ego.circular = true;
    }
    const SafetyResult r = limit(ego, obs, circular);
    if (r.kind != ConflictKind::None) seen = true;
    if (seen && r.kind == ConflictKind::None && run.lost_gap < 0.0) {
      run.lost_gap = gap_to_body(ego, obstacle);
      run.lost_v = s.v;
    }
    run.min_F_s = std::min(run.min_F_s, r.F_s);
    const double F = std::clamp(std::min(r.F_s, vp.F_max), vp.F_min, vp.F_max);
    s = step_exact(s, {F, delta}, vp.length, dt);
    ego = straight_obs(0, {s.x, s.y}, s.theta, s.v);
    run.min_gap = std::min(run.min_gap, gap_to_body(ego, obstacle));
    if (s.v == 0.0 && run.first_stop_gap < 0.0) run.first_stop_gap = gap_to_body(ego, obstacle);
  }
  const MotionObs ego = straight_obs(0, {s.x, s.y}, s.theta, s.v);
  run.final_gap = gap_to_body(ego, obstacle);
  run.final_v = s.v;
  return run;
}

std::string describe(const StopRun& r) {
  std::ostringstream o;
  o << "final gap " << r.final_gap << " m, final v " << r.final_v << " m/s, min gap " << r.min_gap
    << " m, first stop at gap " << r.first_stop_gap << " m, obstacle lost from the vicinity at gap "
    << r.lost_gap << " m, v " << r.lost_v << " m/s";
  return o.str();
}

TEST(SafetyLimit, StoppedLeaderOnStraightLineIsReachedAtDsFromTheRearAxle) {
  const double gap = leader_gap();  // 2.8 m
  // obstacle's rear edge 100 m ahead of the ego's front
  const MotionObs obstacle = straight_obs(7, {4.2 + 100.0, 0.0}, 0.0, 0.0);
  {
    const MotionObs ego = straight_obs(0, {0.0, 0.0}, 0.0, 12.0);
    const SafetyResult r = limit(ego, {obstacle}, false);
    EXPECT_EQ(r.kind, ConflictKind::Leader);
    EXPECT_EQ(r.obstacle, 7);
    EXPECT_NEAR(r.D_o, 100.0, 1e-9);
    // (38) with K_s = [20, 9] and D_o from the rear axle, 100 + 4.2 m
    EXPECT_NEAR(r.F_s, 20.0 * (100.0 + 4.2 - 7.0) - 9.0 * 12.0, 1e-9);
    // closer: the stopping term -v^2 / (2 (D_o - D_s)) takes over once it is below F_min / 2
    const MotionObs near = straight_obs(0, {104.2 - 4.2 - 20.0, 0.0}, 0.0, 12.0);  // D_o = 20
    const SafetyResult rn = limit(near, {obstacle}, false);
    EXPECT_NEAR(rn.D_o, 20.0, 1e-9);
    EXPECT_NEAR(rn.F_s, -144.0 / (2.0 * (20.0 - gap)), 1e-9);
    EXPECT_LT(rn.F_s, 0.0);
  }
  const StopRun run = stop_before(obstacle, {0.0, 0.0, 0.0, 12.0}, false, 60.0);
  SCOPED_TRACE(describe(run));
  EXPECT_LT(run.min_F_s, 0.0);
  // the approach itself: the first stop is at D_s from the rear axle
  EXPECT_GE(run.first_stop_gap, gap - 0.05);
  EXPECT_LE(run.first_stop_gap, gap + 0.5);
  EXPECT_GE(run.final_gap, gap - 0.05);
  EXPECT_GE(run.min_gap, gap - 0.05);
  EXPECT_LE(run.final_gap, gap + 0.5) << "stops near D_s - sigma, not far away";
  EXPECT_LT(run.final_v, 1e-6) << "at rest";
}

TEST(SafetyLimit, StoppedLeaderOnCircleIsReachedAtDsFromTheRearAxle) {
  const double gap = leader_gap();
  const double r = 70.0;
  // obstacle's rear axle on the same circle, 104.2 m of arc ahead of the ego's rear axle
  const MotionObs obstacle = circular_obs(7, r, 104.2 / r, 0.0);
  const StopRun run = stop_before(obstacle, {r, 0.0, 0.5 * kPi, 12.0}, true, 60.0);
  SCOPED_TRACE(describe(run));
  EXPECT_LT(run.min_F_s, 0.0);
  EXPECT_GE(run.min_gap, 0.0) << "never touches it";
  EXPECT_GE(run.final_gap, gap - 0.05);
  EXPECT_GE(run.min_gap, gap - 0.05);
  EXPECT_LE(run.final_gap, gap + 0.5);
  EXPECT_LT(run.final_v, 1e-6) << "at rest";
}

// an ego standing at its safety distance behind a stopped leader must still be
// held (F_s <= 0), not released: the vicinity is never shorter than D_s + 2 sigma
// + 2 m. Both readings of D_o: from the rear axle (rear axles D_s = 7 m apart) and
// from the front (11.2 m apart)
TEST(SafetyLimit, StandingEgoAtSafetyDistanceIsHeld) {
  const SafetyParams sp;
  for (bool ring : {false, true}) {
    SCOPED_TRACE(ring ? "ring thresholds" : "straight thresholds");
    const MotionObs ego = straight_obs(0, {0.0, 0.0}, 0.0, 0.0);
    const SafetyResult r = limit(ego, {straight_obs(1, {sp.D_s, 0.0}, 0.0, 0.0)}, ring);
    EXPECT_EQ(r.kind, ConflictKind::Leader);
    EXPECT_LE(r.F_s, 1e-9);
    const SafetyResult f = limit_front(ego, {straight_obs(1, {4.2 + sp.D_s, 0.0}, 0.0, 0.0)}, ring);
    EXPECT_EQ(f.kind, ConflictKind::Leader);
    EXPECT_LE(f.F_s, 1e-9);
  }
}

TEST(SafetyLimit, OncomingVehicleInTheOtherHalfDoesNotBrake) {
  const MotionObs ego = straight_obs(0, {0.0, 0.0}, 0.0, 12.0, true);
  for (double side : {3.0, -3.0}) {
    const MotionObs oncoming = straight_obs(1, {30.0, side}, kPi, 12.0);
    const SafetyResult r = limit(ego, {oncoming}, false);
    EXPECT_EQ(r.kind, ConflictKind::None) << "side " << side;
    EXPECT_GE(r.F_s, 1e8) << "side " << side;
  }
}

TEST(SafetyLimit, OncomingVehicleInTheEgosLaneBrakes) {
  const MotionObs ego = straight_obs(0, {0.0, 0.0}, 0.0, 12.0, true);
  const MotionObs oncoming = straight_obs(1, {30.0, 0.5}, kPi, 0.0);
  const SafetyResult r = limit(ego, {oncoming}, false);
  EXPECT_EQ(r.kind, ConflictKind::Leader);
  EXPECT_EQ(r.obstacle, 1);
  // its front (x = 25.8) faces the ego's front (x = 4.2)
  EXPECT_NEAR(r.D_o, 30.0 - 4.2 - 4.2, 1e-9);
  EXPECT_NEAR(r.F_s, -144.0 / (2.0 * (21.6 - 7.0)), 1e-9);  // no speed of its own counted
  EXPECT_LT(r.F_s, 0.0);
  // moving towards the ego it brakes the ego just the same (an oncoming body is a stopped target)
  const SafetyResult rm = limit(ego, {straight_obs(1, {30.0, 0.5}, kPi, 10.0)}, false);
  EXPECT_NEAR(rm.F_s, r.F_s, 1e-12);
}

TEST(SafetyLimit, LeaderAtTheEgosSpeedDoesNotBrakeHard) {
  const MotionObs ego = straight_obs(0, {0.0, 0.0}, 0.0, 12.0);
  const MotionObs leader = straight_obs(1, {4.2 + 30.0, 0.0}, 0.0, 12.0);
  const SafetyResult r = limit(ego, {leader}, false);
  EXPECT_EQ(r.kind, ConflictKind::Leader);
  EXPECT_NEAR(r.D_o, 30.0, 1e-9);
  EXPECT_GT(r.F_s, -0.5);
  EXPECT_NEAR(r.F_s, 20.0 * (30.0 + 4.2 - 7.0) - 9.0 * 12.0, 1e-9);  // D_o from the rear axle
  // the same on the ring: a circular leader 30 m of arc ahead at the same speed
  const MotionObs ego_c = circular_obs(0, 65.0, 0.0, 12.0);
  const MotionObs leader_c = circular_obs(1, 65.0, (30.0 + 4.2) / 65.0, 12.0);
  const SafetyResult rc = limit(ego_c, {leader_c}, true);
  EXPECT_EQ(rc.kind, ConflictKind::Leader);
  EXPECT_GT(rc.F_s, -0.5);
}

// D35: a leader's safety distance can be set apart from D_s; a cross-point keeps D_s
TEST(SafetyLimit, LeaderSafetyDistanceIsSetApartFromTheCrossPointOne) {
  SafetyParams sp;
  const VehicleParams vp;
  const MotionObs ego = straight_obs(0, {0.0, 0.0}, 0.0, 5.0);
  const MotionObs leader = straight_obs(1, {4.2 + 10.0, 0.0}, 0.0, 0.0);  // D_o = 10 m
  const SafetyResult paper =
      safety_limit(ego, std::vector<MotionObs>{leader}, sp, vp, false, kOuter, true);
  ASSERT_EQ(paper.kind, ConflictKind::Leader);
  // 0 means (38) with D_o from the rear axle (D42): 14.2 m, 7.2 m beyond D_s
  EXPECT_NEAR(paper.F_s, 20.0 * (10.0 + 4.2 - 7.0) - 9.0 * 5.0, 1e-9);
  // from the front, D_s: stopping in the 3 m left before 7 m needs more than F_min
  sp.leader_from_rear_axle = false;
  const SafetyResult front =
      safety_limit(ego, std::vector<MotionObs>{leader}, sp, vp, false, kOuter, true);
  EXPECT_NEAR(front.F_s, -25.0 / (2.0 * 3.0), 1e-9);
  sp.leader_from_rear_axle = true;
  sp.D_s_leader = 3.0;  // set, it counts from the front whatever leader_from_rear_axle
  const SafetyResult closer =
      safety_limit(ego, std::vector<MotionObs>{leader}, sp, vp, false, kOuter, true);
  ASSERT_EQ(closer.kind, ConflictKind::Leader);
  EXPECT_NEAR(closer.D_o, 10.0, 1e-9);
  // (38) with D_s_leader; the braking curve (-25 / 14) needs less than F_min / 2
  EXPECT_NEAR(closer.F_s, 20.0 * (10.0 - 3.0) - 9.0 * 5.0, 1e-9);
  // a stopped leader is then reached at D_s_leader, not D_s
  MotionObs e = ego;
  VehicleState st{0.0, 0.0, 0.0, 5.0};
  for (int k = 0; k < 600; ++k) {  // 60 s
    const SafetyResult r =
        safety_limit(e, std::vector<MotionObs>{leader}, sp, vp, false, kOuter, true);
    const double F = std::clamp(std::min(r.F_s, vp.F_max), vp.F_min, vp.F_max);
    st = step_exact(st, {F, 0.0}, vp.length, 0.1);
    e = straight_obs(0, {st.x, st.y}, st.theta, st.v);
  }
  const double gap = 4.2 + 10.0 - (st.x + 4.2);
  EXPECT_GE(gap, 3.0 - 0.05);
  EXPECT_LE(gap, 3.5);
  EXPECT_LT(st.v, 1e-6);
  // the cross-point distance stays D_s: a crossing vehicle that gets to the crossing
  // (12, 0) first (its front 5.8 m from it, the ego's 7.8 m) brakes the ego as before,
  // by (38) with D_s = 7 m: 20 (7.8 - 7) - 9 * 5 = -29 (with D_s_leader's 3 m, +51)
  const MotionObs cross_obs = straight_obs(2, {12.0, -10.0}, 0.5 * kPi, 5.0);
  const SafetyResult rc_paper =
      safety_limit(ego, std::vector<MotionObs>{cross_obs}, SafetyParams{}, vp, false, kOuter, true);
  const SafetyResult rc =
      safety_limit(ego, std::vector<MotionObs>{cross_obs}, sp, vp, false, kOuter, true);
  ASSERT_EQ(rc_paper.kind, ConflictKind::CrossPoint);
  EXPECT_EQ(rc.kind, ConflictKind::CrossPoint);
  EXPECT_NEAR(rc.D_o, 7.8, 1e-9);
  EXPECT_NEAR(rc_paper.F_s, 20.0 * (7.8 - 7.0) - 9.0 * 5.0, 1e-9);
  EXPECT_NEAR(rc.F_s, rc_paper.F_s, 1e-12);
  // an oncoming body in the path keeps D_s: it is no leader to follow closely
  // (an exiting vehicle across the median and an entering one, D35)
  const MotionObs oncoming = straight_obs(3, {4.2 + 10.0 + 4.2, 0.0}, kPi, 0.0);
  const SafetyResult ro_paper =
      safety_limit(ego, std::vector<MotionObs>{oncoming}, SafetyParams{}, vp, false, kOuter, true);
  const SafetyResult ro =
      safety_limit(ego, std::vector<MotionObs>{oncoming}, sp, vp, false, kOuter, true);
  ASSERT_EQ(ro.kind, ConflictKind::Leader);
  EXPECT_NEAR(ro.D_o, 10.0, 1e-9);
  EXPECT_NEAR(ro.F_s, ro_paper.F_s, 1e-12);
  EXPECT_NEAR(ro.F_s, -25.0 / (2.0 * 3.0), 1e-9);
}

// ---- the yield rule at a crossing between a straight entering motion and a
// circular rotating one: entering vehicle on branch 0 (axis at 0 deg) heading
// inbound along y = 3, rotating vehicle on the circle of radius 70 at -20 deg.
struct Crossing {
  MotionObs entering = straight_obs(1, {95.0, 3.0}, kPi, 10.0, true);
  MotionObs rotating = circular_obs(2, 70.0, deg2rad(-20.0), 10.0, false);
  // where the entering line meets the circle of the rotating front
  Vec2 point() const {
    const double rf = norm(rotating.front);
    return {std::sqrt(rf * rf - 9.0), 3.0};
  }
};

TEST(SafetyLimit, EnteringVehicleYieldsToRotatingWithRotatingPriority) {
  const Crossing c;
  const SafetyResult r = limit(c.entering, {c.rotating}, false, true);
  EXPECT_EQ(r.kind, ConflictKind::CrossPoint);
  EXPECT_EQ(r.obstacle, 2);
  const double d = norm(c.point() - c.entering.front);
  EXPECT_NEAR(r.D_o, d, 1e-9);
  EXPECT_NEAR(d, 90.8 - std::sqrt(70.0 * 70.0 + 4.2 * 4.2 - 9.0), 1e-9);
  // (38) is 20 (D_o - 7) - 90 > 0; the stopping term -v^2/(2 (D_o - D_s)) binds
  EXPECT_NEAR(r.F_s, -100.0 / (2.0 * (d - 7.0)), 1e-9);
  EXPECT_LT(r.F_s, 0.0);
  // the rotating one does not yield
  const SafetyResult rr = limit(c.rotating, {c.entering}, true, true);
  EXPECT_EQ(rr.kind, ConflictKind::None);
  EXPECT_GE(rr.F_s, 1e8);
}

TEST(SafetyLimit, RotatingVehicleYieldsToEnteringWithEnteringPriority) {
  const Crossing c;
  const SafetyResult r = limit(c.entering, {c.rotating}, false, false);
  EXPECT_EQ(r.kind, ConflictKind::None);
  EXPECT_GE(r.F_s, 1e8);
  const SafetyResult rr = limit(c.rotating, {c.entering}, true, false);
  EXPECT_EQ(rr.kind, ConflictKind::CrossPoint);
  EXPECT_EQ(rr.obstacle, 1);
  EXPECT_NEAR(rr.D_o, norm(c.point() - c.rotating.front), 1e-9);
  EXPECT_LT(rr.F_s, 1e8);
}

// the switches of the extensions in the safety law (decisions.md D64): each off
// gives the printed rule back
SafetyResult limit_with(const MotionObs& ego, const std::vector<MotionObs>& obs, bool ring,
                        const SafetyParams& sp) {
  return safety_limit(ego, obs, sp, VehicleParams{}, ring, kOuter, true);
}

TEST(SafetySwitches, WithoutCrossingPriorityEveryCrossPointAheadBindsBoth) {
  // D16 off: the rotating vehicle brakes for the entering one too, as printed
  const Crossing c;
  SafetyParams sp;
  ASSERT_EQ(limit_with(c.rotating, {c.entering}, true, sp).kind, ConflictKind::None);
  sp.crossing_priority = false;
  const SafetyResult r = limit_with(c.rotating, {c.entering}, true, sp);
  EXPECT_EQ(r.kind, ConflictKind::CrossPoint);
  EXPECT_EQ(r.obstacle, 1);
  EXPECT_EQ(limit_with(c.entering, {c.rotating}, false, sp).kind, ConflictKind::CrossPoint);
}

// D75: a ring vehicle held for the entering one in the last step (its leader,
// seen over V2V as held_by) waits on it: the entering vehicle does not give way
// to it at the crossing, which would hold both (generator seed 102 at 1.5x
// capacity: an entering vehicle crept at under 0.6 m/s for 12 s across the nose
// of a standing ring vehicle whose leader it was). Off: the class rule alone
TEST(SafetySwitches, AnEnteringVehicleDoesNotGiveWayToARingVehicleWaitingOnIt) {
  Crossing c;
  SafetyParams sp;
  ASSERT_EQ(limit_with(c.entering, {c.rotating}, false, sp).kind, ConflictKind::CrossPoint);
  c.rotating.held_by = 1;
  EXPECT_EQ(limit_with(c.entering, {c.rotating}, false, sp).kind, ConflictKind::None);
  // held for a third vehicle: the class rule
  Crossing other;
  other.rotating.held_by = 7;
  EXPECT_EQ(limit_with(other.entering, {other.rotating}, false, sp).kind, ConflictKind::CrossPoint);
  // the ring vehicle still does not yield
  EXPECT_EQ(limit_with(c.rotating, {c.entering}, true, sp).kind, ConflictKind::None);
  sp.waited_for_goes = false;
  EXPECT_EQ(limit_with(c.entering, {c.rotating}, false, sp).kind, ConflictKind::CrossPoint);
}

TEST(SafetySwitches, WithoutTheBrakingCurve38AloneBrakes) {
  // D15 off: the entering vehicle 10 m/s towards a crossing brakes by (38) alone,
  // K1 (D_o - D_s) - K2 v, here above the stopping curve -v^2 / (2 (D_o - D_s))
  const Crossing c;
  SafetyParams sp;
  const SafetyResult with = limit_with(c.entering, {c.rotating}, false, sp);
  sp.braking_curve = false;
  const SafetyResult without = limit_with(c.entering, {c.rotating}, false, sp);
  ASSERT_EQ(without.kind, ConflictKind::CrossPoint);
  EXPECT_NEAR(without.F_s, sp.K1 * (without.D_o - sp.D_s) - sp.K2 * 10.0, 1e-9);
  EXPECT_NEAR(with.F_s, -100.0 / (2.0 * (with.D_o - sp.D_s)), 1e-9);
  EXPECT_GT(without.F_s, with.F_s);
}

TEST(SafetySwitches, WithoutTheGiveWayHoldArrivalTimesDecideAtEveryStep) {
  // D34's hold off: a gave way to b in the last step but now arrives first, and goes
  MotionObs a = straight_obs(1, {0.0, 0.0}, 0.0, 20.0);
  MotionObs b = straight_obs(2, {20.0, -15.0}, 0.5 * kPi, 10.0);
  a.yields_to = 2;
  SafetyParams sp;
  ASSERT_EQ(limit_with(a, {b}, true, sp).kind, ConflictKind::CrossPoint);
  sp.give_way_hold = false;
  EXPECT_EQ(limit_with(a, {b}, true, sp).kind, ConflictKind::None);
  EXPECT_EQ(limit_with(b, {a}, true, sp).kind, ConflictKind::CrossPoint);
}

TEST(SafetySwitches, WithoutSpiralsTheRingCrossingOfTheCuttingVehicleIsMissed) {
  // D34's spirals off: the case of RingVehicleCuttingInwardIsACrossingForTheLaterOne,
  // where the printed straight line never comes within the circling vehicle's radius
  const CuttingInward c;
  SafetyParams sp;
  ASSERT_EQ(limit_with(c.ego, {c.cut}, true, sp).kind, ConflictKind::CrossPoint);
  sp.ring_spirals = false;
  EXPECT_NE(limit_with(c.ego, {c.cut}, true, sp).kind, ConflictKind::CrossPoint);
}

// safety.max_spiral_deg: the cutting vehicle holds about 25 deg to its circle; with
// spirals only up to 20 deg it keeps the printed line, which misses the crossing
TEST(SafetyLimit, AMotionSteeperThanTheSpiralLimitKeepsThePrintedLine) {
  const CuttingInward c;
  SafetyParams sp;
  ASSERT_EQ(limit_with(c.ego, {c.cut}, true, sp).kind, ConflictKind::CrossPoint);
  sp.max_spiral_deg = 20.0;
  EXPECT_NE(limit_with(c.ego, {c.cut}, true, sp).kind, ConflictKind::CrossPoint);
}

// safety.heading_skew_deg (D34): a ring vehicle heading 40 deg off its desired
// orientation is predicted along its heading; with a 45 deg limit it keeps its
// desired orientation and motion class
TEST(SafetyMotion, ARingVehicleMoreAskewThanTheLimitIsPredictedAlongItsHeading) {
  MotionObs m = circular_obs(1, 70.0, 0.0, 5.0);
  m.on_ring = true;
  m.theta = m.theta_d + deg2rad(40.0);
  SafetyParams sp;
  MotionObs askew = m;
  skew_along_heading_when_askew(askew, sp);
  EXPECT_FALSE(askew.circular);
  EXPECT_DOUBLE_EQ(askew.theta_d, m.theta);
  sp.heading_skew_deg = 45.0;
  MotionObs kept = m;
  skew_along_heading_when_askew(kept, sp);
  EXPECT_TRUE(kept.circular);
  EXPECT_DOUBLE_EQ(kept.theta_d, m.theta_d);
  // without spirals the printed desired orientation stays whatever the heading
  sp.heading_skew_deg = 30.0;
  sp.ring_spirals = false;
  MotionObs printed = m;
  skew_along_heading_when_askew(printed, sp);
  EXPECT_TRUE(printed.circular);
  EXPECT_DOUBLE_EQ(printed.theta_d, m.theta_d);
}

TEST(SafetyLimit, BetweenTwoRotatingVehiclesTheLaterOneYields) {
  // two skewed (non-circular) rotating motions crossing at (20, 0)
  MotionObs a = straight_obs(1, {0.0, 0.0}, 0.0, 10.0);           // front 15.8 m from the crossing
  MotionObs b = straight_obs(2, {20.0, -15.0}, 0.5 * kPi, 10.0);  // front 10.8 m from it
  for (bool prio : {true, false}) {
    // same speed: a arrives later and yields, b does not
    SafetyResult ra = limit(a, {b}, true, prio);
    EXPECT_EQ(ra.kind, ConflictKind::CrossPoint);
    EXPECT_EQ(ra.obstacle, 2);
    EXPECT_NEAR(ra.D_o, 15.8, 1e-9);
    EXPECT_NEAR(ra.F_s, -100.0 / (2.0 * 8.8), 1e-9);
    EXPECT_EQ(limit(b, {a}, true, prio).kind, ConflictKind::None);
    // a twice as fast arrives first (0.79 s against 1.08 s): now b yields
    a.v = 20.0;
    b.v = 10.0;
    EXPECT_EQ(limit(a, {b}, true, prio).kind, ConflictKind::None);
    const SafetyResult rb = limit(b, {a}, true, prio);
    EXPECT_EQ(rb.kind, ConflictKind::CrossPoint);
    EXPECT_EQ(rb.obstacle, 1);
    EXPECT_NEAR(rb.D_o, 10.8, 1e-9);
    a.v = 10.0;
  }
  // a crossing behind one of them is no conflict
  const MotionObs past = straight_obs(3, {20.0, 5.0}, 0.5 * kPi, 10.0);  // already beyond y = 0
  EXPECT_EQ(limit(a, {past}, true).kind, ConflictKind::None);
}

TEST(SafetyLimit, ObstaclesBeyondTheVicinityAreIgnored) {
  const SafetyParams sp;
  // straight: D_th(10) = 10 + 8 * 10 = 90 m between rear axles
  const MotionObs ego = straight_obs(0, {0.0, 0.0}, 0.0, 10.0);
  EXPECT_EQ(limit(ego, {straight_obs(1, {90.5, 0.0}, 0.0, 0.0)}, false).kind, ConflictKind::None);
  EXPECT_EQ(limit(ego, {straight_obs(1, {89.5, 0.0}, 0.0, 0.0)}, false).kind, ConflictKind::Leader);
  // ring: D_th(10) = 5 + 6 * 10 = 65 m
  EXPECT_EQ(limit(ego, {straight_obs(1, {65.5, 0.0}, 0.0, 0.0)}, true).kind, ConflictKind::None);
  EXPECT_EQ(limit(ego, {straight_obs(1, {64.5, 0.0}, 0.0, 0.0)}, true).kind, ConflictKind::Leader);
  // the threshold grows with the ego's speed: at 15 m/s the 90.5 m obstacle is seen (130 m)
  EXPECT_EQ(
      limit(straight_obs(0, {0.0, 0.0}, 0.0, 15.0), {straight_obs(1, {90.5, 0.0}, 0.0, 0.0)}, false)
          .kind,
      ConflictKind::Leader);
  EXPECT_DOUBLE_EQ(sp.D0_straight + sp.D1_straight * 10.0, 90.0);
  // a crossing vehicle beyond the vicinity: no cross-point either
  const MotionObs crossing_far = straight_obs(2, {60.0, -80.0}, 0.5 * kPi, 10.0);  // 100 m away
  EXPECT_EQ(limit(ego, {crossing_far}, false).kind, ConflictKind::None);
  const MotionObs crossing_near =
      straight_obs(2, {60.0, -40.0}, 0.5 * kPi, 10.0);  // 72 m away, arrives first
  EXPECT_EQ(limit(ego, {crossing_near}, false).kind, ConflictKind::CrossPoint);
}

// ---------------------------------------------------------------- the path band (Appendix D.C,
// D15)

TEST(SafetyBand, NeighbourInTheNextLaneIsNoLeader) {
  // bodies 1.5 m apart side to side (centres 3.2 m): outside the band of w + w_th = 3.7 m
  const MotionObs ego = straight_obs(0, {0.0, 0.0}, 0.0, 10.0);
  const SafetyResult r = limit(ego, {straight_obs(1, {12.0, 3.2}, 0.0, 2.0)}, false);
  EXPECT_EQ(r.kind, ConflictKind::None);
}

TEST(SafetyBand, BodyReachingIntoTheBandIsALeaderAtItsNearestPoint) {
  // a body lying across the ego's path whose centre is 2.5 m to the side: its
  // end reaches 0.4 m into the ego's own width; D_o is measured to its nearest edge
  const MotionObs ego = straight_obs(0, {0.0, 0.0}, 0.0, 10.0);
  const MotionObs across =
      straight_obs(1, {20.0, 4.6}, -0.5 * kPi, 0.0);  // body from y = 4.6 down to 0.4
  const SafetyResult r = limit_front(ego, {across}, false);
  EXPECT_EQ(r.kind, ConflictKind::Leader);
  EXPECT_EQ(r.obstacle, 1);
  EXPECT_NEAR(r.D_o, 20.0 - 0.85 - 4.2,
              1e-9);  // its side at x = 19.15, from the ego's front at 4.2
}

TEST(SafetyBand, SideBySideVehiclesDoNotHoldTheOneAhead) {
  // two vehicles with 0.4 m between them, b's front 1 m ahead of a's: b is in a's
  // band (a must drop back), a is wholly behind b's front (b goes on)
  const MotionObs a = straight_obs(0, {0.0, 0.0}, 0.0, 8.0);
  const MotionObs b = straight_obs(1, {1.0, 2.1}, 0.0, 8.0);
  EXPECT_EQ(limit(a, {b}, false).kind, ConflictKind::Leader);
  EXPECT_EQ(limit(b, {a}, false).kind, ConflictKind::None);
}

TEST(SafetyBand, OncomingBodyCountsOnlyInsideTheEgosOwnWidth) {
  const MotionObs ego = straight_obs(0, {0.0, 0.0}, 0.0, 10.0);
  // an oncoming body 2.0 m to the side (0.3 m of side gap) is in the w + w_th band but passes
  EXPECT_EQ(limit(ego, {straight_obs(1, {30.0, 2.0}, kPi, 5.0)}, false).kind, ConflictKind::None);
  // 1.4 m to the side it overlaps the ego's width: a standing target
  const SafetyResult r = limit(ego, {straight_obs(1, {30.0, 1.4}, kPi, 5.0)}, false);
  EXPECT_EQ(r.kind, ConflictKind::Leader);
}

// D40: a leaver at a mouth (axis along +x, exit half y < 0), its heading 19 deg
// off the axis towards the median, and an entering vehicle in the entry half
// 2.2 m beyond the median: along the heading the band reaches it, along the axis
// (where the leaver is taken) it does not. A leader ahead is still found along
// the heading, and the band runs along the heading for vehicles not leaving
TEST(SafetyBand, ALeaverLooksForOncomingBodiesAlongItsExitAxis) {
  MotionObs ego = straight_obs(0, {85.0, -2.0}, deg2rad(19.0), 3.0);
  ego.theta_d = 0.0;
  ego.leaving = true;
  const MotionObs entering = straight_obs(1, {95.0, 2.2}, kPi, 0.1, true);
  EXPECT_EQ(limit(ego, {entering}, false).kind, ConflictKind::None);
  SafetyParams heading;
  heading.leaver_axis_band = false;
  const SafetyResult old = safety_limit(ego, std::vector<MotionObs>{entering}, heading,
                                        VehicleParams{}, false, kOuter, true);
  EXPECT_EQ(old.kind, ConflictKind::Leader);
  EXPECT_EQ(old.obstacle, 1);
  MotionObs not_leaving = ego;
  not_leaving.leaving = false;
  EXPECT_EQ(limit(not_leaving, {entering}, false).kind, ConflictKind::Leader);
  // a body heading the leaver's way on its heading is a leader as before
  const MotionObs ahead =
      straight_obs(2, ego.front + 6.0 * unit(deg2rad(19.0)), deg2rad(19.0), 0.0);
  EXPECT_EQ(limit(ego, {ahead}, false).kind, ConflictKind::Leader);
}

// D44: the leaver's axis band stops at the median. Rush seed 13: a leaver's front
// 0.83 m right of the Iena median and an entering vehicle standing 0.15 m left
// of it, entirely in the entry half: the symmetric band (1 m each side of the
// front) reached 0.02 m into that body and held the leaver for good. Once the
// leaver's front is across the median, the whole band counts again
TEST(SafetyBand, ALeaversAxisBandStopsAtTheMedian) {
  const VehicleParams vp;
  MotionObs ego =
      straight_obs(0, {80.0, -0.83 - 4.2 * std::sin(deg2rad(22.0))}, deg2rad(22.0), 0.5);
  ego.theta_d = 0.0;
  ego.leaving = true;
  ASSERT_NEAR(ego.front.y, -0.83, 1e-9);
  // entering, heading inbound, its body from y = 0.15 to 1.85, 6 m ahead
  const MotionObs entering = straight_obs(1, {ego.front.x + 6.0 + vp.length, 1.0}, kPi, 0.0, true);
  EXPECT_EQ(limit(ego, {entering}, false).kind, ConflictKind::None);
  // reaching 0.1 m into the exit half, it is in the leaver's way
  const MotionObs across = straight_obs(1, {ego.front.x + 6.0 + vp.length, 0.75}, kPi, 0.0, true);
  EXPECT_EQ(limit(ego, {across}, false).kind, ConflictKind::Leader);
  // a leaver whose front is 0.3 m across the median keeps the whole band
  MotionObs over = ego;
  over.p.y += 1.13;
  over.front.y += 1.13;
  EXPECT_EQ(limit(over, {entering}, false).kind, ConflictKind::Leader);
}

// D80: a vehicle leaving the ring, its front 2.8 m inside the outer circle and
// 1.08 m on the exit side of its exit's median (the axis, here the x axis),
// heading 26 deg towards the entry half (traced on a generated roundabout,
// 2026-12-18). An entering body stands in the entry half 6.6 m ahead, beyond the
// median: along the ego's heading it is a leader; with the front in the mouth the
// band runs along the exit axis within the exit half, and it is not
SafetyResult mouth_limit(const MotionObs& ego, const MotionObs& ob, bool rule) {
  SafetyParams sp;
  sp.mouth_axis_band = rule;
  return safety_limit(ego, std::vector<MotionObs>{ob}, sp, VehicleParams{}, true, kOuter, true);
}
TEST(SafetyBand, ALeaverWithItsFrontInItsExitMouthLooksAlongTheExitAxis) {
  const VehicleParams vp;
  const double heading = deg2rad(26.0);
  MotionObs ego = straight_obs(0, Vec2{82.5, -1.08} - vp.length * unit(heading), heading, 0.3);
  ego.at_exit_mouth = true;
  ego.exit_axis = 0.0;
  const MotionObs standing = straight_obs(1, {82.5 + 6.6 + vp.length, 2.29}, kPi, 0.0, true);
  EXPECT_EQ(mouth_limit(ego, standing, false).kind, ConflictKind::Leader);
  EXPECT_EQ(mouth_limit(ego, standing, true).kind, ConflictKind::None);
  // a body reaching across the median into the exit half is in its way either way
  const MotionObs across = straight_obs(1, {82.5 + 6.6 + vp.length, -0.5}, kPi, 0.0, true);
  EXPECT_EQ(mouth_limit(ego, across, true).kind, ConflictKind::Leader);
  // not in the mouth: the band along its heading, as before
  ego.at_exit_mouth = false;
  EXPECT_EQ(mouth_limit(ego, standing, true).kind, ConflictKind::Leader);
}

// D80: an askew leaver (exit-branch phase, exit axis the x axis) whose front is
// 0.36 m on the exit side of the median, heading 6.7 deg towards the exit half:
// its rear axle and its left front corner are across the median. An entering
// body stands 3 m ahead in the entry half, its right side 0.16 m from the median,
// inside the ego's reach: it is the ego's leader; without the rule the band stops
// at the median and it is not
TEST(SafetyBand, AnAskewLeaversBandReachesAsFarAsItsBody) {
  const VehicleParams vp;
  const double heading = deg2rad(-6.7);
  MotionObs ego = straight_obs(0, Vec2{80.0, -0.36} - vp.length * unit(heading), heading, 0.5);
  ego.theta_d = 0.0;
  ego.leaving = true;
  ASSERT_GT(ego.p.y, 0.0);
  const MotionObs entering = straight_obs(1, {80.0 + 3.0 + vp.length, 1.01}, kPi, 0.0, true);
  EXPECT_EQ(mouth_limit(ego, entering, false).kind, ConflictKind::None);
  EXPECT_EQ(mouth_limit(ego, entering, true).kind, ConflictKind::Leader);
  // beyond the ego's reach across the median it is still no leader
  const MotionObs farther = straight_obs(1, {80.0 + 3.0 + vp.length, 2.5}, kPi, 0.0, true);
  EXPECT_EQ(mouth_limit(ego, farther, true).kind, ConflictKind::None);
}

// a standing body 60 deg round the rear-axle circle of radius 15 m about (0, 15),
// on which an ego at the origin heading along +x turns left
MotionObs body_on_the_arc() {
  return straight_obs(1, Vec2{0.0, 15.0} + 15.0 * unit(-0.5 * kPi + deg2rad(60.0)), deg2rad(60.0),
                      0.0);
}

TEST(SafetyBand, TurningEgoSeesTheBodyOnItsArc) {
  // the ego turns left on a rear-axle circle of radius 15 m about (0, 15); a
  // standing body on that arc, 60 deg round it, is off the straight band
  const MotionObs ob = body_on_the_arc();
  MotionObs ego = straight_obs(0, {0.0, 0.0}, 0.0, 6.0);
  EXPECT_EQ(limit(ego, {ob}, false).kind, ConflictKind::None);
  ego.curvature = 1.0 / 15.0;
  const SafetyResult r = limit(ego, {ob}, false);
  EXPECT_EQ(r.kind, ConflictKind::Leader);
  EXPECT_GT(r.D_o, 5.0);
  EXPECT_LT(r.D_o, 15.0 * deg2rad(60.0));
  // standing still, the steering command is no guide: the arc is not used
  ego.v = 0.0;
  EXPECT_EQ(limit(ego, {ob}, false).kind, ConflictKind::None);
}

// safety.turn_band_speed (D15): at 2 m/s the band does not bend onto the arc under
// the default 2.5 m/s, and does once it bends from 1.5 m/s
TEST(SafetyBand, TheBandBendsOntoTheArcAboveTheTurnBandSpeed) {
  MotionObs ego = straight_obs(0, {0.0, 0.0}, 0.0, 2.0);
  ego.curvature = 1.0 / 15.0;
  SafetyParams sp;
  EXPECT_EQ(limit_with(ego, {body_on_the_arc()}, false, sp).kind, ConflictKind::None);
  sp.turn_band_speed = 1.5;
  EXPECT_EQ(limit_with(ego, {body_on_the_arc()}, false, sp).kind, ConflictKind::Leader);
}

// ---------------------------------------------------------------- contact guard (D21)

// a grid over the reference points (it keeps pointers to x and y: they live here)
struct GridOf {
  std::vector<double> x, y;
  SpatialGrid grid{200.0, 20.0};
  explicit GridOf(const std::vector<VehicleState>& s) {
    for (const VehicleState& v : s) {
      x.push_back(v.x);
      y.push_back(v.y);
    }
    grid.build(x, y);
  }
  GridOf(const GridOf&) = delete;
  GridOf& operator=(const GridOf&) = delete;
};

std::vector<int> contacts(const std::vector<VehicleState>& s, const std::vector<Control>& u,
                          double clearance = 0.05) {
  const GridOf g(s);
  return predicted_contacts(s, u, g.grid, VehicleParams{}, 0.1, 5, clearance, {});
}

TEST(ContactGuard, HeadOnVehiclesAreBothFlagged) {
  // fronts 2 m apart, closing at 10 m/s: contact within the 0.5 s horizon
  const std::vector<VehicleState> s{{0.0, 0.0, 0.0, 5.0}, {10.4, 0.0, kPi, 5.0}};
  const std::vector<int> hit = contacts(s, {{0.0, 0.0}, {0.0, 0.0}});
  EXPECT_EQ(hit[0], 1);
  EXPECT_EQ(hit[1], 0);
}

TEST(ContactGuard, FollowerClosingOnAStandingBodyIsFlaggedNotTheOther) {
  // 2 m of gap at 10 m/s; the standing vehicle is never flagged
  const std::vector<VehicleState> s{{0.0, 0.0, 0.0, 10.0}, {6.2, 0.0, 0.0, 0.0}};
  const std::vector<int> hit = contacts(s, {{0.0, 0.0}, {0.0, 0.0}});
  EXPECT_EQ(hit[0], 1);
  EXPECT_EQ(hit[1], -1);
  // braking at F_min it stops in 12.5 m, but the horizon only asks for 0.5 s of motion
  // at the commanded F: with the gap at 6 m the same command is clear
  const std::vector<VehicleState> far{{0.0, 0.0, 0.0, 10.0}, {10.2, 0.0, 0.0, 0.0}};
  EXPECT_EQ(contacts(far, {{-4.0, 0.0}, {0.0, 0.0}})[0], -1);
}

TEST(ContactGuard, ParallelNeighboursAreClear) {
  // side by side 0.3 m apart, same speed and heading
  const std::vector<VehicleState> s{{0.0, 0.0, 0.0, 8.0}, {0.5, 2.0, 0.0, 8.0}};
  const std::vector<int> hit = contacts(s, {{0.0, 0.0}, {0.0, 0.0}});
  EXPECT_EQ(hit[0], -1);
  EXPECT_EQ(hit[1], -1);
}

TEST(ContactGuard, SteeringIntoANeighbourIsFlagged) {
  // the same pair, the lower one steering left into the other at full lock
  const std::vector<VehicleState> s{{0.0, 0.0, 0.0, 8.0}, {0.5, 2.0, 0.0, 8.0}};
  const std::vector<int> hit = contacts(s, {{0.0, deg2rad(50.0)}, {0.0, 0.0}});
  EXPECT_EQ(hit[0], 1);
}

TEST(ContactGuard, ClearanceIsRespected) {
  // a standing body 3 cm ahead of a vehicle creeping at 0.2 m/s: flagged with 5 cm
  // of clearance, not when no clearance is asked and the creep stops short
  const std::vector<VehicleState> s{{0.0, 0.0, 0.0, 0.2}, {4.23, 0.0, 0.0, 0.0}};
  EXPECT_EQ(contacts(s, {{-4.0, 0.0}, {0.0, 0.0}}, 0.05)[0], 1);
  EXPECT_EQ(contacts(s, {{-4.0, 0.0}, {0.0, 0.0}}, 0.0)[0], -1);
}

// ---------------------------------------------------------------- braking-path guard (D36)

struct BrakingGuard {
  std::vector<int> hit;
  std::vector<double> steer;
};

BrakingGuard braking_guard(const std::vector<VehicleState>& s, const std::vector<Control>& u,
                           const std::vector<double>& wheels,
                           const std::function<double(const Body&)>& depth = {}, double slack = 0.0,
                           double lateral_accel = 0.0) {
  const GridOf grid(s);
  BrakingGuard g;
  const std::function<double(size_t, const Body&)> depth_of =
      depth ? std::function<double(size_t, const Body&)>(
                  [&](size_t, const Body& b) { return depth(b); })
            : std::function<double(size_t, const Body&)>{};
  g.hit = braking_path_contacts(s, u, wheels, grid.grid, VehicleParams{}, 0.1, 0.05, {}, depth_of,
                                0.05, slack, &g.steer, lateral_accel);
  return g;
}

// The guard's paths are rolled on demand by whichever worker needs one first,
// into room kept from call to call (D81): the flags and the chosen steerings are
// the same at every thread count, with or without the kept room, on dense
// random scenes of changing size.
TEST(BrakingPathGuard, SameAnswerAtEveryThreadCountAndWithKeptRoom) {
  std::mt19937_64 rng(36);
  std::uniform_real_distribution<double> pos(-40.0, 40.0), ang(-kPi, kPi), speed(0.0, 12.0),
      accel(-4.0, 0.6), steer(-0.6, 0.6);
  BrakingPathScratch kept1, kept2, kept4;
  WorkerPool two(2), four(4);
  const VehicleParams vp;
  int flagged = 0;
  for (int scene = 0; scene < 40; ++scene) {
    const size_t n = 20 + static_cast<size_t>(scene % 7) * 15;
    std::vector<VehicleState> s(n);
    std::vector<Control> u(n);
    std::vector<double> wheels(n);
    for (size_t i = 0; i < n; ++i) {
      s[i] = {pos(rng), pos(rng), ang(rng), speed(rng)};
      u[i] = {accel(rng), steer(rng)};
      wheels[i] = steer(rng);
    }
    const GridOf grid(s);
    const std::function<double(size_t, const Body&)> depth = [](size_t, const Body& b) {
      return std::max(0.0, std::abs(b.p.y) - 45.0);  // a road 90 m wide
    };
    auto guard = [&](WorkerPool* pool, BrakingPathScratch* room, std::vector<double>& steering) {
      return braking_path_contacts(s, u, wheels, grid.grid, vp, 0.1, 0.05, {}, depth, 0.05, 0.1,
                                   &steering, 8.0, pool, room);
    };
    std::vector<double> st0, st1, st2, st4;
    const std::vector<int> h0 = guard(nullptr, nullptr, st0);
    EXPECT_EQ(guard(nullptr, &kept1, st1), h0) << scene;
    EXPECT_EQ(guard(&two, &kept2, st2), h0) << scene;
    EXPECT_EQ(guard(&four, &kept4, st4), h0) << scene;
    EXPECT_EQ(st1, st0) << scene;
    EXPECT_EQ(st2, st0) << scene;
    EXPECT_EQ(st4, st0) << scene;
    flagged += static_cast<int>(std::count_if(h0.begin(), h0.end(), [](int h) { return h >= 0; }));
  }
  EXPECT_GT(flagged, 100) << "the scenes must be dense enough to flag vehicles";
}

TEST(BrakingPathGuard, SeesTheWholeStoppingDistanceNotAHorizon) {
  // 12 m/s behind a standing body: one step at F_max, then F_min to rest takes
  // 1.2 + (12.06)^2 / 8 = 19.4 m. A 15 m gap is flagged, a 25 m gap is not
  // (the 0.5 s roll-out of D21 sees neither)
  const std::vector<Control> go{{0.6, 0.0}, {0.0, 0.0}};
  const std::vector<double> straight{0.0, 0.0};
  const BrakingGuard near =
      braking_guard({{0.0, 0.0, 0.0, 12.0}, {4.2 + 15.0, 0.0, 0.0, 0.0}}, go, straight);
  EXPECT_EQ(near.hit[0], 1);
  EXPECT_EQ(near.hit[1], -1) << "a standing vehicle staying put is never flagged";
  const BrakingGuard far =
      braking_guard({{0.0, 0.0, 0.0, 12.0}, {4.2 + 25.0, 0.0, 0.0, 0.0}}, go, straight);
  EXPECT_EQ(far.hit[0], -1);
  EXPECT_EQ(contacts({{0.0, 0.0, 0.0, 12.0}, {4.2 + 15.0, 0.0, 0.0, 0.0}}, go)[0], -1);
}

TEST(BrakingPathGuard, AFollowerAtTheLeadersSpeedIsClear) {
  // both brake alike, so a 3 m gap at a common 12 m/s stays open; a follower
  // that is faster by 3 m/s is flagged
  const std::vector<double> straight{0.0, 0.0};
  const std::vector<Control> cruise{{0.0, 0.0}, {0.0, 0.0}};
  const BrakingGuard same =
      braking_guard({{0.0, 0.0, 0.0, 12.0}, {4.2 + 3.0, 0.0, 0.0, 12.0}}, cruise, straight);
  EXPECT_EQ(same.hit[0], -1);
  EXPECT_EQ(same.hit[1], -1);
  const BrakingGuard faster =
      braking_guard({{0.0, 0.0, 0.0, 15.0}, {4.2 + 3.0, 0.0, 0.0, 12.0}}, cruise, straight);
  EXPECT_EQ(faster.hit[0], 1);
}

TEST(BrakingPathGuard, AStandingVehicleMayCreepUpToAnother) {
  // 3 cm behind a standing body, at rest, starting: the clearance is 0 at rest and
  // one step at F_max with the stop after it moves it 4.5 mm
  const std::vector<double> straight{0.0, 0.0};
  const BrakingGuard g = braking_guard({{0.0, 0.0, 0.0, 0.0}, {4.2 + 0.03, 0.0, 0.0, 0.0}},
                                       {{0.6, 0.0}, {0.0, 0.0}}, straight);
  EXPECT_EQ(g.hit[0], -1);
  // at 2 m/s the full 5 cm is kept: flagged
  const BrakingGuard moving = braking_guard({{0.0, 0.0, 0.0, 2.0}, {4.2 + 0.6, 0.0, 0.0, 0.0}},
                                            {{0.0, 0.0}, {0.0, 0.0}}, straight);
  EXPECT_EQ(moving.hit[0], 1);
}

// the two bodies braking at F_min with the steerings chosen never touch
bool braking_paths_clear(std::vector<VehicleState> s, const std::vector<double>& steer,
                         int steps = 60) {
  const VehicleParams vp;
  for (int k = 0; k < steps; ++k) {
    for (size_t i = 0; i < s.size(); ++i)
      s[i] = step_exact(s[i], {vp.F_min, steer[i]}, vp.length, 0.1);
    if (bodies_overlap({{s[0].x, s[0].y}, s[0].theta, vp.length, vp.width},
                       {{s[1].x, s[1].y}, s[1].theta, vp.length, vp.width}))
      return false;
  }
  return true;
}

TEST(BrakingPathGuard, AFlaggedVehicleBrakesWithTheFirstClearSteering) {
  // side by side 2 m apart at 8 m/s; the lower one steers left into the other at
  // full lock: flagged, and it brakes with its wheels straight, whose path is clear
  const std::vector<VehicleState> s{{0.0, 0.0, 0.0, 8.0}, {0.5, 2.0, 0.0, 8.0}};
  const BrakingGuard g = braking_guard(s, {{0.0, deg2rad(50.0)}, {0.0, 0.0}}, {0.0, 0.0});
  EXPECT_EQ(g.hit[0], 1);
  EXPECT_EQ(g.hit[1], 0) << "the other's braking path meets the commit path coming at it";
  EXPECT_DOUBLE_EQ(g.steer[0], 0.0);
  EXPECT_TRUE(braking_paths_clear(s, g.steer));
  // a road edge along y = -1.2 (the lower body's right side is at -0.85):
  // straight is on the road
  auto edge = [](double y_edge) {
    return [y_edge](const Body& b) {
      Vec2 c[4];
      body_corners(b, c);
      double d = 0.0;
      for (const Vec2& p : c) d = std::max(d, y_edge - p.y);
      return d;
    };
  };
  const std::vector<double> wheels{deg2rad(10.0), 0.0};
  const BrakingGuard on_road =
      braking_guard(s, {{0.0, deg2rad(50.0)}, {0.0, 0.0}}, wheels, edge(-1.2));
  EXPECT_DOUBLE_EQ(on_road.steer[0], 0.0);
  EXPECT_TRUE(braking_paths_clear(s, on_road.steer));
  // with the edge at y = -0.7 every path of the lower one leaves the road by
  // 0.15 m at first: it has no clear path on the road, so it waits for the
  // upper one (flagged too: the lower one's braking path turns into it), which
  // turns away at full lock left, its first clear path on the road. Against that
  // the lower one's wheels (10 deg left) are clear: taken within 0.3 m of slack,
  // and with none as well, as the clear path is the one that meets nobody
  const BrakingGuard slack =
      braking_guard(s, {{0.0, deg2rad(50.0)}, {0.0, 0.0}}, wheels, edge(-0.7), 0.3);
  EXPECT_EQ(slack.hit[0], 1);
  EXPECT_EQ(slack.hit[1], 0);
  EXPECT_DOUBLE_EQ(slack.steer[1], deg2rad(50.0));
  EXPECT_DOUBLE_EQ(slack.steer[0], deg2rad(10.0))
      << "clear, 0.15 m off the road: preferred to a contact";
  EXPECT_TRUE(braking_paths_clear(s, slack.steer));
  const BrakingGuard strict =
      braking_guard(s, {{0.0, deg2rad(50.0)}, {0.0, 0.0}}, wheels, edge(-0.7), 0.0);
  EXPECT_DOUBLE_EQ(strict.steer[0], deg2rad(10.0));
  EXPECT_TRUE(braking_paths_clear(s, strict.steer));
}

// two flagged vehicles choose their steerings against each other's choice (D36),
// as two vehicles released side by side at a branch end (dense seed 10): 1.2 m
// apart at 11 m/s, the right (lower) one 0.45 m from the road edge and heading
// 2 deg towards it, the left one steering 4 deg right into it. Against the left
// one's wheels the right one has no clear path on the road; its only path on
// the road is full lock left, into the other. Once the left one has chosen
// (its command, clear of the right one's wheels), the right one's only path on
// the road still meets the other at once, so it brakes straight, the path that
// meets the other latest among those within 0.3 m of the road: no swerve into
// the other (the first steps are clear; the next step plans again)
TEST(BrakingPathGuard, TwoFlaggedVehiclesChooseAgainstEachOther) {
  const VehicleParams vp;
  const double gap = 1.2 + vp.width;
  const std::vector<VehicleState> s{{0.0, 0.0, deg2rad(-2.0), 11.0}, {0.0, gap, 0.0, 11.0}};
  const auto depth = [&](const Body& b) {  // road edge along y = -w/2 - 0.45
    Vec2 c[4];
    body_corners(b, c);
    double d = 0.0;
    for (const Vec2& p : c) d = std::max(d, -0.5 * vp.width - 0.45 - p.y);
    return d;
  };
  const std::vector<Control> u{{vp.F_min, deg2rad(-1.0)}, {vp.F_min, deg2rad(-4.0)}};
  const BrakingGuard g = braking_guard(s, u, {deg2rad(-2.0), deg2rad(-4.0)}, depth, 0.05);
  ASSERT_EQ(g.hit[0], 1);
  ASSERT_EQ(g.hit[1], 0);
  EXPECT_DOUBLE_EQ(g.steer[1], deg2rad(-4.0));
  EXPECT_DOUBLE_EQ(g.steer[0], 0.0) << "no swerve at full lock";
  EXPECT_TRUE(braking_paths_clear(s, g.steer, 10));
}

// D41: released side by side at the Champs-Elysees branch end (rush seed 10), both
// braking at 10.4 m/s, 0.9 m apart. The left one (A) is 0.5 m from the road edge
// (y = 13.92 m) heading 6 deg towards it: its braking paths straight and with its
// command or wheels leave the road by 0.6-1.9 m further on, full lock right by
// 7 m; full lock left, the only one on the road, swings its front into B at once.
// It brakes straight instead (the shallowest path that does not meet B at once):
// the next steps are clear, and it plans again at each
TEST(BrakingPathGuard, AnExcursionIsPreferredToAContactAtOnce) {
  const VehicleParams vp;
  const double dmax = deg2rad(vp.delta_max_deg);
  const std::vector<VehicleState> s{{144.531970, 11.755445, 3.0333478, 10.4},
                                    {144.524528, 9.176000, 3.0644399, 10.4}};
  const auto depth = [&](const Body& b) {
    Vec2 c[4];
    body_corners(b, c);
    double d = 0.0;
    for (const Vec2& p : c) d = std::max(d, p.y - 13.92);
    return d;
  };
  const std::vector<Control> u{{vp.F_min, -0.006}, {vp.F_min, -0.0569881}};
  const BrakingGuard g = braking_guard(s, u, {-0.0383787, -0.0684349}, depth, 0.05);
  ASSERT_EQ(g.hit[0], 1);
  EXPECT_NE(g.steer[0], dmax) << "no swerve into the other";
  EXPECT_DOUBLE_EQ(g.steer[0], 0.0);
  EXPECT_TRUE(braking_paths_clear(s, g.steer, 5));
  // the swerve it took before: contact within two steps
  EXPECT_FALSE(braking_paths_clear(s, {dmax, g.steer[1]}, 2));
}

// D43: at 12 m/s, 12 m behind a standing body whose centre is 0.5 m left of the
// ego's centre line, the ego needs a swerve to the right. Full lock turns at
// 12^2 tan(50 deg) / 4.2 = 41 m/s^2; with 8 m/s^2 the swerve is
// atan(8 * 4.2 / 144) = 13.1 deg, and that path is clear too
TEST(BrakingPathGuard, TheSwerveTurnsAtMostAtTheLateralAccelerationGiven) {
  const VehicleParams vp;
  const std::vector<VehicleState> s{{0.0, 0.0, 0.0, 12.0}, {4.2 + 12.0, 0.5, 0.0, 0.0}};
  const std::vector<Control> u{{0.0, 0.0}, {0.0, 0.0}};
  const BrakingGuard full = braking_guard(s, u, {0.0, 0.0});
  ASSERT_EQ(full.hit[0], 1);
  EXPECT_DOUBLE_EQ(full.steer[0], -deg2rad(vp.delta_max_deg));
  const BrakingGuard limited = braking_guard(s, u, {0.0, 0.0}, {}, 0.0, 8.0);
  ASSERT_EQ(limited.hit[0], 1);
  EXPECT_DOUBLE_EQ(limited.steer[0], -std::atan(8.0 * vp.length / 144.0));
  EXPECT_NEAR(rad2deg(-limited.steer[0]), 13.1, 0.05);
  EXPECT_TRUE(braking_paths_clear(s, limited.steer));
}

// D20: a creep must not touch a third vehicle (the guard would stop it at every
// step): a standing vehicle with another 0.6 mm to its right, beside its front
TEST(Creep, TouchesAThirdVehicleOnlyWhenItsFirstStepsMeetIt) {
  const VehicleParams vp;
  const VehicleState s{0.0, 0.0, 0.0, 0.0};
  const std::vector<Body> beside{{{1.0, -(vp.width + 0.0006)}, 0.0, vp.length, vp.width}};
  const double dmax = deg2rad(vp.delta_max_deg);
  // turning right at full lock, the body swings into the other; left and straight do not
  EXPECT_TRUE(creep_touches(s, {vp.F_max, -dmax}, vp, 0.1, beside));
  EXPECT_FALSE(creep_touches(s, {vp.F_max, 0.0}, vp, 0.1, beside));
  EXPECT_FALSE(creep_touches(s, {vp.F_max, dmax}, vp, 0.1, beside));
  // a body it already touches is no reason to stay (the audit has that contact)
  const std::vector<Body> touching{{{1.0, -(vp.width - 0.01)}, 0.0, vp.length, vp.width}};
  EXPECT_FALSE(creep_touches(s, {vp.F_max, -dmax}, vp, 0.1, touching));
  // at 0.9 m/s it brakes to rest over a few steps: a body 0.15 m ahead is reached
  const std::vector<Body> ahead{{{vp.length + 0.15, 0.0}, 0.0, vp.length, vp.width}};
  EXPECT_TRUE(creep_touches({0.0, 0.0, 0.0, 0.9}, {0.0, 0.0}, vp, 0.1, ahead));
  EXPECT_FALSE(
      creep_touches({0.0, 0.0, 0.0, 0.9}, {0.0, 0.0}, vp, 0.1,
                    std::vector<Body>{{{vp.length + 0.3, 0.0}, 0.0, vp.length, vp.width}}));
}

// D20/D38: the creep of a released vehicle, choose_creep
TEST(Creep, ChoosesAPathThatKeepsClearOfItsHolder) {
  const VehicleParams vp;
  const double dt = 0.1, dmax = deg2rad(vp.delta_max_deg);
  const std::vector<double> tries{0.0, -dmax, dmax};
  const auto road = [](const Body&) { return true; };
  const VehicleState s{0.0, 0.0, 0.0, 0.0};
  // holder 1 mm to the left, side by side: only the last rung (0) of the ladder
  // holds now; straight on keeps the gap, so the decided steering is taken
  const Body beside{{0.0, vp.width + 0.001}, 0.0, vp.length, vp.width};
  EXPECT_EQ(choose_creep(s, vp.F_max, tries, beside, {}, road, vp, dt, 2.0, 1.5, 0.2), 0);
  // holder 1 m ahead: the creep (0.6 m/s^2 for 1.5 s, 0.68 m) keeps 0.2 m from it
  const Body far_ahead{{vp.length + 1.0, 0.0}, 0.0, vp.length, vp.width};
  EXPECT_EQ(choose_creep(s, vp.F_max, tries, far_ahead, {}, road, vp, dt, 2.0, 1.5, 0.2), 0);
  // holder 0.4 m ahead and 1.4 m to the left: straight on and full lock to the left
  // reach it, full lock to the right turns away from it
  const Body ahead{{vp.length + 0.4, 1.4}, 0.0, vp.length, vp.width};
  EXPECT_EQ(choose_creep(s, vp.F_max, tries, ahead, {}, road, vp, dt, 2.0, 1.5, 0.2), 1);
  // ... unless that leaves the road, or touches a third vehicle 0.6 mm beside the
  // front on the right: no creep
  const auto no_right = [](const Body& b) { return b.theta > -0.05; };  // a wall on the right
  EXPECT_EQ(choose_creep(s, vp.F_max, tries, ahead, {}, no_right, vp, dt, 2.0, 1.5, 0.2), -1);
  const std::vector<Body> third{{{1.0, -(vp.width + 0.0006)}, 0.0, vp.length, vp.width}};
  EXPECT_EQ(choose_creep(s, vp.F_max, tries, ahead, third, road, vp, dt, 2.0, 1.5, 0.2), -1);
  // a creep the safety law lets accelerate by less than kMinCreepAccel does not move:
  // none (the next vehicle of the cycle is tried)
  EXPECT_EQ(choose_creep(s, 0.0, tries, beside, {}, road, vp, dt, 2.0, 1.5, 0.2), -1);
  EXPECT_EQ(choose_creep(s, 0.5 * kMinCreepAccel, tries, beside, {}, road, vp, dt, 2.0, 1.5, 0.2),
            -1);
  // overlapping its holder already: no rung holds
  const Body overlapping{{1.0, 0.5}, 0.0, vp.length, vp.width};
  EXPECT_EQ(choose_creep(s, vp.F_max, tries, overlapping, {}, road, vp, dt, 2.0, 1.5, 0.2), -1);
}

TEST(SafetyLimit, NoObstaclesNoLimit) {
  const SafetyResult r = limit(straight_obs(0, {0.0, 0.0}, 0.0, 12.0), {}, false);
  EXPECT_EQ(r.kind, ConflictKind::None);
  EXPECT_EQ(r.obstacle, -1);
  EXPECT_GE(r.F_s, 1e8);
}

// ----------------------------------------------- derived motion part (D70)

// with_derived fills what safety_limit computes of a vehicle, and the limit
// has the same bits with the part given (the sense stage) or computed on the spot
TEST(SafetyLimit, DerivedPartGivesTheSameLimit) {
  const VehicleParams vp;
  SafetyParams sp;
  std::mt19937_64 rng(70);
  std::uniform_real_distribution<double> r(45.0, 90.0), phi(-kPi, kPi), dphi(-0.5, 0.5),
      skew(-0.7, 0.7), v(0.0, 14.0), curv(-0.05, 0.05);
  auto random_obs = [&](int id, double around) {
    const double ph = around + dphi(rng);
    MotionObs m =
        straight_obs(id, r(rng) * unit(ph), ph + 0.5 * kPi + skew(rng), v(rng), id % 3 == 0);
    m.circular = id % 2 == 0;
    m.on_ring = id % 5 != 0;
    m.leaving = id % 7 == 0;
    m.theta_d = m.theta + 0.5 * skew(rng);
    m.curvature = curv(rng);
    return m;
  };
  int bound = 0;
  for (int trial = 0; trial < 300; ++trial) {
    sp.ring_spirals = trial % 3 != 0;
    const double around = phi(rng);
    const MotionObs ego = random_obs(1000 + trial, around);
    std::vector<MotionObs> raw, filled;
    for (int k = 0; k < 8; ++k) {
      raw.push_back(random_obs(k, around));
      filled.push_back(with_derived(raw.back(), vp));
    }
    const MotionObs& d = filled.front();
    EXPECT_TRUE(d.derived);
    EXPECT_EQ(d.front_r, norm(raw.front().front));
    EXPECT_EQ(d.front_phi, std::atan2(raw.front().front.y, raw.front().front.x));
    Vec2 c[4];
    body_corners({raw.front().p, raw.front().theta, vp.length, vp.width}, c);
    for (int k = 0; k < 4; ++k) {
      EXPECT_EQ(d.corners[k].x, c[k].x);
      EXPECT_EQ(d.corners[k].y, c[k].y);
    }
    for (const bool ring : {true, false}) {
      const SafetyResult a = safety_limit(ego, raw, sp, vp, ring, kOuter, trial % 2 == 0);
      const SafetyResult b =
          safety_limit(with_derived(ego, vp), filled, sp, vp, ring, kOuter, trial % 2 == 0);
      EXPECT_EQ(a.F_s, b.F_s);
      EXPECT_EQ(a.D_o, b.D_o);
      EXPECT_EQ(a.kind, b.kind);
      EXPECT_EQ(a.obstacle, b.obstacle);
      bound += a.kind != ConflictKind::None;
    }
  }
  EXPECT_GT(bound, 100);  // the comparison covers binding limits, not only free roads
}

}  // namespace
}  // namespace lanefree
