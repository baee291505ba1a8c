// The controllers as pure functions: the potential pieces (11), (12), (16), the
// lateral boundary controllers of Section V in their front-point, path-length
// form (docs/decisions.md D6, D7, D10) and the straight and
// circular NLFCs (9), (13) as lanefree writes them (D3, D4, D9).
#include "lanefree/controllers.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <complex>
#include <cstdio>
#include <functional>
#include <random>
#include <vector>

#include "lanefree/corridor.hpp"
#include "lanefree/geometry.hpp"
#include "lanefree/math.hpp"
#include "lanefree/params.hpp"
#include "lanefree/vehicle_model.hpp"

namespace lanefree {
namespace {

constexpr double kDt = 0.1;

VehicleParams vehicle() { return VehicleParams{}; }

// offsets as the simulator builds them for the Appendix E ring (R_in 46, R_out 84)
BodyOffsets offsets() {
  GeometryDef gd;
  gd.inner_radius = 46.0;
  gd.outer_radius = 84.0;
  return body_offsets(Roundabout(gd), vehicle(), BoundaryParams{});
}

Body body_of(const VehicleState& s, const VehicleParams& vp) {
  return Body{Vec2{s.x, s.y}, s.theta, vp.length, vp.width};
}

Vec2 front_of(const VehicleState& s, double sigma) {
  return Vec2{s.x, s.y} + sigma * unit(s.theta);
}

EgoObs obs_of(const VehicleState& s) { return EgoObs{s.x, s.y, s.theta, s.v}; }

// The simulator's input chain (simulation.cpp decide + step): curvature clamped to
// the boundary interval, then |delta| <= delta_max; F clamped to [F_min, F_max]
// and to (v_max - v)/T.
Control limited(double tan_delta, double F, const CurvatureBounds& cb, double v, const VehicleParams& vp) {
  const double c = std::clamp(tan_delta / vp.length, cb.lo, cb.hi);
  const double dmax = deg2rad(vp.delta_max_deg);
  const double delta = std::clamp(std::atan(c * vp.length), -dmax, dmax);
  double f = std::clamp(F, vp.F_min, vp.F_max);
  f = std::min(f, (vp.v_max - v) / kDt);
  return Control{f, delta};
}

// ---------------------------------------------------------------------------
// (11), (12), (16)

TEST(Controllers, PotentialDerivativeValues) {
  const double g1 = 13.22, g2 = 4.0, g3 = 9.0;
  // d = 0: gamma1 (1/(1+e^gamma3) - 1)
  EXPECT_NEAR(potential_derivative(0.0, g1, g2, g3), -g1 * (1.0 - 1.0 / (1.0 + std::exp(g3))), 1e-12);
  EXPECT_NEAR(potential_derivative(0.0, g1, g2, g3), -13.218368, 1e-6);
  // half strength at d = gamma2 gamma3 (the logistic's midpoint)
  EXPECT_NEAR(potential_derivative(g2 * g3, g1, g2, g3), -0.5 * g1, 1e-12);
  // vanishes far away
  EXPECT_NEAR(potential_derivative(200.0, g1, g2, g3), 0.0, 1e-12);
  EXPECT_LT(std::abs(potential_derivative(80.0, g1, g2, g3)), 1e-3);
  // never positive (pure repulsion) and monotone increasing in d
  double prev = potential_derivative(0.0, g1, g2, g3);
  for (double d = 0.05; d <= 150.0; d += 0.05) {
    const double cur = potential_derivative(d, g1, g2, g3);
    EXPECT_LE(cur, 0.0) << d;
    EXPECT_GE(cur, prev) << d;
    prev = cur;
  }
  // linear in gamma1
  EXPECT_NEAR(potential_derivative(10.0, 2.0 * g1, g2, g3), 2.0 * potential_derivative(10.0, g1, g2, g3),
              1e-12);
}

TEST(Controllers, SmoothRampBranches) {
  const double eps = 0.1;
  // x <= -eps: 0
  EXPECT_EQ(smooth_ramp(-1.0, eps), 0.0);
  EXPECT_EQ(smooth_ramp(-eps, eps), 0.0);
  // -eps < x < 0: (x + eps)^2 / (2 eps)
  EXPECT_NEAR(smooth_ramp(-0.05, eps), 0.05 * 0.05 / 0.2, 1e-15);
  EXPECT_NEAR(smooth_ramp(-0.02, eps), 0.08 * 0.08 / 0.2, 1e-15);
  // x >= 0: (eps^2 + 2 eps x) / (2 eps) = eps/2 + x
  EXPECT_NEAR(smooth_ramp(0.0, eps), 0.05, 1e-15);
  EXPECT_NEAR(smooth_ramp(3.0, eps), 3.05, 1e-12);
  // continuity and continuity of the derivative at -eps and 0
  const double h = 1e-7;
  for (double x0 : {-eps, 0.0}) {
    EXPECT_NEAR(smooth_ramp(x0 - h, eps), smooth_ramp(x0 + h, eps), 3e-6) << x0;
    const double left = (smooth_ramp(x0 - h, eps) - smooth_ramp(x0 - 2 * h, eps)) / h;
    const double right = (smooth_ramp(x0 + 2 * h, eps) - smooth_ramp(x0 + h, eps)) / h;
    EXPECT_NEAR(left, right, 1e-5) << x0;
  }
  EXPECT_NEAR((smooth_ramp(h, eps) - smooth_ramp(-h, eps)) / (2 * h), 1.0, 1e-6);
  EXPECT_NEAR((smooth_ramp(-eps + h, eps) - smooth_ramp(-eps - h, eps)) / (2 * h), 0.0, 1e-6);
  // f(x) >= max(x, 0): what the v <= v_max argument of D4 uses
  for (double x = -1.0; x <= 1.0; x += 0.01) {
    EXPECT_GE(smooth_ramp(x, eps), std::max(x, 0.0)) << x;
  }
}

TEST(Controllers, ViscousKernel) {
  const double q = 0.02, lam = 25.0;
  EXPECT_NEAR(viscous_kernel(0.0, q, lam), q * lam * lam, 1e-12);  // 12.5
  EXPECT_NEAR(viscous_kernel(10.0, q, lam), 0.02 * 225.0, 1e-12);
  EXPECT_NEAR(viscous_kernel(24.0, q, lam), 0.02, 1e-12);
  EXPECT_EQ(viscous_kernel(25.0, q, lam), 0.0);
  EXPECT_EQ(viscous_kernel(40.0, q, lam), 0.0);
  // continuous at lambda
  EXPECT_LT(viscous_kernel(25.0 - 1e-6, q, lam), 1e-12);
}

// ---------------------------------------------------------------------------
// Linearised boundary controller (decisions D6)

struct Roots {
  double disc;
  std::complex<double> l1, l2;
};

// roots of lambda^2 + k2 lambda + k1 v
Roots char_roots(double k1, double k2, double v) {
  const double disc = k2 * k2 - 4.0 * k1 * v;
  const std::complex<double> sq = std::sqrt(std::complex<double>(disc, 0.0));
  return {disc, (-k2 + sq) / 2.0, (-k2 - sq) / 2.0};
}

TEST(Controllers, LinearisedBoundaryGainsGiveRealNegativeEigenvalues) {
  const double kappa = BoundaryParams{}.kappa;
  const double sigma = vehicle().length;
  for (double v : {1.0, 5.0, 12.0, 25.0}) {
    const double k1 = kappa * v / sigma;
    const double k2 = kappa * v + v / sigma;
    const Roots r = char_roots(k1, k2, v);
    EXPECT_GE(r.disc, 0.0) << v;
    EXPECT_EQ(r.l1.imag(), 0.0) << v;
    EXPECT_LT(r.l1.real(), 0.0) << v;
    EXPECT_LT(r.l2.real(), 0.0) << v;
    // exactly -kappa v and -v/sigma
    const double a = std::max(r.l1.real(), r.l2.real());
    const double b = std::min(r.l1.real(), r.l2.real());
    EXPECT_NEAR(a, -std::min(kappa * v, v / sigma), 1e-12) << v;
    EXPECT_NEAR(b, -std::max(kappa * v, v / sigma), 1e-12) << v;
  }
}

TEST(Controllers, PaperBoundaryGainsAreUnderdamped) {
  // D6: the printed K = [1.5, 1.9] at v* = 12 is underdamped
  const double k1 = 1.5, k2 = 1.9, v = 12.0;
  const Roots r = char_roots(k1, k2, v);
  EXPECT_NEAR(r.disc, 1.9 * 1.9 - 72.0, 1e-12);
  EXPECT_LT(r.disc, 0.0);
  EXPECT_GT(std::abs(r.l1.imag()), 4.0);
  const double zeta = k2 / (2.0 * std::sqrt(k1 * v));
  EXPECT_NEAR(zeta, 0.2239, 1e-4);
}

// The code's bound, linearised about the offset line, is the feedback (29) with
// K(v) above: u = v c_lo = -k1 (y - y0) - k2 theta.
TEST(Controllers, BoundaryBoundLinearisesToScheduledGain) {
  const VehicleParams vp = vehicle();
  const BoundaryParams bp;
  const BodyOffsets off = offsets();
  const double y0 = off.line;
  BoundarySet set;
  set.add(single(half_plane({0.0, y0}, {0.0, 1.0}), true));
  for (double v : {1.0, 5.0, 12.0, 25.0}) {
    const double k1 = bp.kappa * v / vp.length;
    const double k2 = bp.kappa * v + v / vp.length;
    for (double dy : {-1e-4, 0.0, 2e-4}) {
      for (double th : {-1e-4, 0.0, 1e-4}) {
        // rear axle at y0 + dy: the front is at y0 + dy + sigma sin(th)
        const EgoObs ego{3.0, y0 + dy, th, v};
        const CurvatureBounds cb = boundary_bounds(ego, set, bp, off);
        EXPECT_FALSE(cb.crossed_hard);
        EXPECT_EQ(cb.hi, 1e9);
        EXPECT_NEAR(v * cb.lo, -k1 * dy - k2 * th, 1e-8 * v) << v << " " << dy << " " << th;
      }
    }
  }
}

// ---------------------------------------------------------------------------
// Closed loop: a vehicle steered at full lock toward a boundary (D6)

struct LoopStats {
  double min_corner_clearance = 1e9;  // body against the real (un-offset) boundary
  double min_front_clearance = 1e9;   // front point against the offset boundary
  double front_clearance_at_30s = 1e9;
  double max_front_clearance_after_30s = -1e9;
  double max_abs_orientation_after_30s = 0.0;
};

// Drives a lone vehicle at constant speed for `duration` with a nominal
// tan(delta), the boundary bounds of `set` applied each step.
// `front_g` is the offset clearance of the front point, `body_g` the clearance of
// the body against the real boundary, `orient` the orientation error to drive to 0.
LoopStats run_boundary_loop(const BoundarySet& set, VehicleState s, double nominal_tan_delta, double duration,
                            const std::function<double(Vec2)>& front_g,
                            const std::function<double(const Body&)>& body_g,
                            const std::function<double(const VehicleState&)>& orient) {
  const VehicleParams vp = vehicle();
  const BoundaryParams bp;
  const BodyOffsets off = offsets();
  LoopStats st;
  const int n = static_cast<int>(std::lround(duration / kDt));
  for (int k = 0; k <= n; ++k) {
    const double t = k * kDt;
    const double gf = front_g(front_of(s, vp.length));
    st.min_front_clearance = std::min(st.min_front_clearance, gf);
    st.min_corner_clearance = std::min(st.min_corner_clearance, body_g(body_of(s, vp)));
    if (k == static_cast<int>(std::lround(30.0 / kDt))) st.front_clearance_at_30s = gf;
    if (t >= 30.0 - 1e-9) {
      st.max_front_clearance_after_30s = std::max(st.max_front_clearance_after_30s, gf);
      st.max_abs_orientation_after_30s = std::max(st.max_abs_orientation_after_30s, std::abs(orient(s)));
    }
    if (k == n) break;
    const CurvatureBounds cb = boundary_bounds(obs_of(s), set, bp, off);
    EXPECT_FALSE(cb.crossed_hard || cb.crossed_soft) << "t=" << t;
    Control c = limited(nominal_tan_delta, 0.0, cb, s.v, vp);
    c.F = 0.0;  // constant speed
    s = step_exact(s, c, vp.length, kDt);
  }
  return st;
}

// The front point must come to the offset boundary from the allowed side, never
// crossing it: allowed slack for the piecewise-constant curvature (sampled data)
constexpr double kFrontSlack = 1e-6;  // m

struct StraightCase {
  double v;
  double heading_deg;
};

class BoundaryStraightEdge : public ::testing::TestWithParam<StraightCase> {};

TEST_P(BoundaryStraightEdge, FullLockTowardEdgeReachesItWithoutCrossing) {
  const StraightCase pc = GetParam();
  const VehicleParams vp = vehicle();
  const BodyOffsets off = offsets();
  ASSERT_NEAR(off.line, 0.5 * vp.width + BoundaryParams{}.margin, 1e-12);
  // right road edge y = 0; the front of the body axis keeps y >= w/2 + margin
  BoundarySet set;
  set.add(single(half_plane({0.0, off.line}, {0.0, 1.0}), true));
  const VehicleState s0{0.0, 8.0, -deg2rad(pc.heading_deg), pc.v};
  const double full_right = -std::tan(deg2rad(vp.delta_max_deg));
  const LoopStats st = run_boundary_loop(
      set, s0, full_right, 60.0, [&](Vec2 f) { return f.y - off.line; },
      [](const Body& b) {
        Vec2 c[4];
        body_corners(b, c);
        return std::min({c[0].y, c[1].y, c[2].y, c[3].y});
      },
      [](const VehicleState& s) { return wrap_pi(s.theta); });
  EXPECT_GE(st.min_corner_clearance, 0.0);
  EXPECT_GE(st.min_front_clearance, -kFrontSlack);
  EXPECT_LT(st.front_clearance_at_30s, 0.05);
  EXPECT_LT(st.max_front_clearance_after_30s, 0.05);
  EXPECT_LT(st.max_abs_orientation_after_30s, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(Boundary, BoundaryStraightEdge,
                         ::testing::Values(StraightCase{12.0, 30.0}, StraightCase{3.0, 30.0},
                                           StraightCase{25.0, 30.0}, StraightCase{12.0, 10.0},
                                           StraightCase{12.0, 45.0}, StraightCase{12.0, 60.0},
                                           StraightCase{3.0, 10.0}, StraightCase{3.0, 60.0},
                                           StraightCase{25.0, 10.0}, StraightCase{25.0, 60.0}),
                         [](const ::testing::TestParamInfo<StraightCase>& i) {
                           char buf[64];
                           std::snprintf(buf, sizeof buf, "v%d_h%d", static_cast<int>(i.param.v),
                                         static_cast<int>(i.param.heading_deg));
                           return std::string(buf);
                         });

// Heading straight at the edge (along -grad g) the curvature has no first-order
// effect on dg/dl, so the bound (-kappa g - grad.h)/B has B -> 0 and the bound
// goes to +-infinity (at 1e-3 rad off the normal: lo = 136 1/m, i.e. full lock).
// boundary_bounds drops a constraint with |B| < 1e-6 instead, so a vehicle aimed
// exactly at the edge with a straight-ahead nominal gets no bound at all.
TEST(Boundary, HeadOnApproachIsStillBounded) {
  const VehicleParams vp = vehicle();
  const BodyOffsets off = offsets();
  BoundarySet set;
  set.add(single(half_plane({0.0, off.line}, {0.0, 1.0}), true));
  const VehicleState s0{0.0, 8.0, -0.5 * kPi, 12.0};
  const CurvatureBounds cb0 = boundary_bounds(obs_of(s0), set, BoundaryParams{}, off);
  const LoopStats st = run_boundary_loop(
      set, s0, 0.0, 3.0, [&](Vec2 f) { return f.y - off.line; },
      [](const Body& b) {
        Vec2 c[4];
        body_corners(b, c);
        return std::min({c[0].y, c[1].y, c[2].y, c[3].y});
      },
      [](const VehicleState& s) { return wrap_pi(s.theta); });
  // a heading 1 mrad off gives a full-lock bound too: no discontinuity at B = 0
  const CurvatureBounds cb_near =
      boundary_bounds(obs_of(VehicleState{0.0, 8.0, -0.5 * kPi + 1e-3, 12.0}), set, BoundaryParams{}, off);
  EXPECT_TRUE(cb_near.lo > 0.2 || cb_near.hi < -0.2) << cb_near.lo << " " << cb_near.hi;
  EXPECT_GE(st.min_corner_clearance, 0.0);
  // asks for (at least) full lock to one side
  const double c_max = std::tan(deg2rad(vp.delta_max_deg)) / vp.length;
  EXPECT_TRUE(cb0.lo > c_max || cb0.hi < -c_max) << cb0.lo << " " << cb0.hi;
}

// D72: a front heading at a ring circle within 15 deg of head-on leaves it the
// counter-clockwise way: inward at an inner circle (the island, an inner arc) by
// turning right, outward at the outer circle by turning left, whichever side of
// the radial the heading lies. Beyond 15 deg the sign of B decides, as printed:
// 30 deg towards clockwise travel (inward heading turned +30 deg, outward -30 deg)
// it is the clockwise turn
TEST(Boundary, ARingCircleApproachedHeadOnIsLeftTheCounterClockwiseWay) {
  const BodyOffsets off = offsets();
  const double phi = 0.4;  // polar angle of the front
  const Vec2 rad = unit(phi);
  for (double tilt_deg : {-0.5, 0.5, -10.0, 10.0, 30.0}) {
    SCOPED_TRACE(tilt_deg);
    const double tilt = deg2rad(tilt_deg);  // > 0: rotated counter-clockwise
    // an inner circle of 60 m, the front 2 m outside it, heading inward
    BoundarySet inner;
    inner.add(single(circle(Constraint::Kind::OutsideCircle, 60.0), true));
    const double th_in = phi + kPi + tilt;
    const Vec2 f_in = 62.0 * rad;
    const CurvatureBounds ci =
        boundary_bounds(obs_of(VehicleState{f_in.x - off.length * std::cos(th_in),
                                            f_in.y - off.length * std::sin(th_in), th_in, 8.0}),
                        inner, BoundaryParams{}, off);
    // the outer circle of 80 m, the front 2 m inside it, heading outward
    BoundarySet outer;
    outer.add(single(circle(Constraint::Kind::InsideCircle, 80.0), true));
    const double th_out = phi - tilt;
    const Vec2 f_out = 78.0 * rad;
    const CurvatureBounds co =
        boundary_bounds(obs_of(VehicleState{f_out.x - off.length * std::cos(th_out),
                                            f_out.y - off.length * std::sin(th_out), th_out, 8.0}),
                        outer, BoundaryParams{}, off);
    if (std::abs(tilt_deg) < 15.0) {
      EXPECT_LT(ci.hi, 0.0);  // a right turn at the island
      EXPECT_GT(co.lo, 0.0);  // a left turn at the outer circle
    } else {
      // 30 deg towards clockwise travel: the printed rule's shorter, clockwise turn
      EXPECT_GT(ci.lo, 0.0);
      EXPECT_LT(co.hi, 0.0);
    }
  }
}

// D74: a hard straight edge approached within 15 deg of head-on is left by the
// turn towards the desired orientation (BoundarySet::preferred_turn), whichever
// side of the edge's normal the heading lies; without a preference, or beyond
// 15 deg, the sign of B decides as printed. A soft edge keeps the sign of B
TEST(Boundary, AStraightRoadEdgeApproachedHeadOnIsLeftTowardsTheDesiredOrientation) {
  const BodyOffsets off = offsets();
  // the edge y <= 10, the front 3 m below it
  for (bool hard : {true, false}) {
    for (double tilt_deg : {-0.5, 0.5, -10.0, 10.0, 30.0, -30.0}) {
      for (int pref : {-1, 0, 1}) {
        SCOPED_TRACE(testing::Message() << hard << " " << tilt_deg << " " << pref);
        BoundarySet set;
        set.add(single(half_plane(Vec2{0.0, 10.0}, Vec2{0.0, -1.0}), hard));
        set.preferred_turn = pref;
        const double th = 0.5 * kPi + deg2rad(tilt_deg);  // > 0: tilted to the left
        const Vec2 f{0.0, 7.0};
        const CurvatureBounds cb = boundary_bounds(
            obs_of(VehicleState{f.x - off.length * std::cos(th), f.y - off.length * std::sin(th), th, 8.0}),
            set, BoundaryParams{}, off);
        const bool printed_left = tilt_deg > 0.0;  // the sign of B: turn away on the tilted side
        const bool left = hard && pref != 0 && std::abs(tilt_deg) < 15.0 ? pref > 0 : printed_left;
        if (left) {
          EXPECT_GT(cb.lo, 0.0);
        } else {
          EXPECT_LT(cb.hi, 0.0);
        }
      }
    }
  }
}

// D76: a gated group (a short OD's entry side: the origin's entry edge, here far
// behind, united with the offset outer circle, gated by the exit half's offset
// edge and median lines) whose bound at the front asks for more than the
// steering lock is waived while the front, past the offset circle, has the body
// within the exit half and heads out; a bound the lock can meet, a front beside
// the half, or one heading back in keep it
TEST(Boundary, AFrontPastTheOuterCircleInsideTheExitMouthLeavesThroughIt) {
  const BodyOffsets off = offsets();
  const double R = 85.3, W = 3.9;  // outer radius, exit half width (m)
  const Vec2 a{1.0, 0.0}, n{0.0, 1.0};  // the exit axis (outward) and its left normal
  ConstraintGroup side;
  side.member[0] = half_plane(Vec2{0.0, -30.0}, Vec2{0.0, -1.0});  // clearance about -30 m
  side.member[1] = circle(Constraint::Kind::InsideCircle, R - off.outer);
  side.count = 2;
  side.hard = true;
  side.gated = true;
  side.gate = {half_plane((-W + off.line) * n, n), half_plane(-off.line * n, -1.0 * n)};
  BoundarySet set;
  set.add(side);
  // the front `past` m beyond the offset circle at `lateral`, heading `heading` off the axis
  auto bounds = [&](double past, double lateral, double heading) {
    const double x = std::sqrt(std::pow(R - off.outer + past, 2) - lateral * lateral);
    const Vec2 f = x * a + lateral * n;
    return boundary_bounds(obs_of(VehicleState{f.x - off.length * std::cos(heading),
                                               f.y - off.length * std::sin(heading), heading, 1.0}),
                           set, BoundaryParams{}, off);
  };
  auto free = [](const CurvatureBounds& cb) { return cb.lo < -1e8 && cb.hi > 1e8; };
  ASSERT_GT(off.max_curvature, 0.0);
  // 0.8 m past, 2 cm on the median's side of the band (the body inside the half),
  // 0.5 rad or 0.2 rad towards the median, or 0.2 rad towards the edge: the circle
  // asks for more than the lock, and is waived
  EXPECT_TRUE(free(bounds(0.8, -off.line + 0.02, 0.5)));
  EXPECT_TRUE(free(bounds(0.8, -off.line + 0.02, 0.2)));
  EXPECT_TRUE(free(bounds(0.8, -W / 2, -0.2)));
  // 1 cm past, nearly along the ring (1.3 rad off the axis): the lock meets the bound
  const CurvatureBounds along = bounds(0.01, -off.line + 0.02, 1.3);
  EXPECT_GT(along.lo, 0.0);
  EXPECT_LT(along.lo, off.max_curvature);
  // the body's side over the median line by 0.2 m: bound
  EXPECT_FALSE(free(bounds(0.8, -0.5 * off.width + 0.2, 0.5)));
  // heading back into the ring: bound
  EXPECT_FALSE(free(bounds(0.8, -off.line + 0.02, 0.5 + kPi)));
}

TEST(Boundary, RoadCornerAheadOfTheFrontBoundsATurnTowardsIt) {
  // a road corner (an exit edge meeting the outer circle) 1.5 m ahead of the front
  // and 0.3 m outside the right side: a right turn is bounded before the corner is
  // beside the body (at 7 m/s the body covers 0.7 m a step; decisions.md D7)
  const VehicleParams vp = vehicle();
  const BodyOffsets off = offsets();
  BoundarySet set;
  const double side = 0.5 * vp.width + off.margin;
  set.add_corner({{vp.length + 1.5, -(side + 0.3)}, true});
  const CurvatureBounds cb =
      boundary_bounds(obs_of(VehicleState{0.0, 0.0, 0.0, 7.0}), set, BoundaryParams{}, off);
  EXPECT_NEAR(cb.lo, -BoundaryParams{}.kappa * 0.3 / (vp.length + 1.5), 1e-12);
  EXPECT_GT(cb.hi, 1e8);
  // beyond 2 m ahead of the front it is left to later steps
  BoundarySet far;
  far.add_corner({{vp.length + 2.5, -(side + 0.3)}, true});
  EXPECT_LT(
      boundary_bounds(obs_of(VehicleState{0.0, 0.0, 0.0, 7.0}), far, BoundaryParams{}, off).lo,
      -1e8);
  // D55: at 12 m/s the front covers 3.6 m in corner_ahead_time = 0.3 s, and the
  // same corner bounds the turn already; with 0 s the window is D7's 2 m
  EXPECT_NEAR(boundary_bounds(obs_of(VehicleState{0.0, 0.0, 0.0, 12.0}), far, BoundaryParams{}, off).lo,
              -BoundaryParams{}.kappa * 0.3 / (vp.length + 2.5), 1e-12);
  BoundaryParams d7;
  d7.corner_ahead_time = 0.0;
  EXPECT_LT(boundary_bounds(obs_of(VehicleState{0.0, 0.0, 0.0, 12.0}), far, d7, off).lo, -1e8);
}

TEST(Boundary, EntryCornerBesideTheBodyAllowsTheTurnWhoseSweptCircleClearsIt) {
  // an entry mouth's corner beside the front, 1.1 m outside the right side: the
  // first-order rate would hold a right turn to kappa g / l (a 25 m radius); a
  // body turning about a centre that keeps the corner inside the circle its side
  // sweeps never meets it, which allows 2 g / (l^2 + e^2 - side^2) (D53)
  const VehicleParams vp = vehicle();
  const BodyOffsets off = offsets();
  const double side = 0.5 * vp.width + off.margin;
  const double l = vp.length;
  const double g = 1.1;
  const double e = -(side + g);
  const VehicleState at{0.0, 0.0, 0.0, 11.0};
  BoundarySet first_order;
  first_order.add_corner({{l, e}, true, false});
  EXPECT_NEAR(boundary_bounds(obs_of(at), first_order, BoundaryParams{}, off).lo, -BoundaryParams{}.kappa * g / l,
              1e-12);
  BoundarySet swept;
  swept.add_corner({{l, e}, true, true});
  const double c_max = 2.0 * g / (l * l + e * e - side * side);
  EXPECT_NEAR(boundary_bounds(obs_of(at), swept, BoundaryParams{}, off).lo, -c_max, 1e-12);
  // at that curvature the corner is exactly on the circle the right side sweeps
  const Vec2 centre{0.0, -1.0 / c_max};
  EXPECT_NEAR(norm(Vec2{l, e} - centre), 1.0 / c_max - side, 1e-9);
  // and the right side, sampled along a quarter turn about that centre, keeps outside that circle
  for (int k = 0; k <= 90; ++k) {
    const double a = deg2rad(k);
    const Vec2 rear = centre + (1.0 / c_max) * Vec2{std::sin(a), std::cos(a)};
    const Vec2 h{std::cos(-a), std::sin(-a)};
    const Vec2 right = rear - side * perp(h);
    for (int j = 0; j <= 20; ++j) {
      const Vec2 q = right + (vp.length * j / 20.0) * h;
      EXPECT_GE(norm(q - centre), 1.0 / c_max - side - 1e-9);
    }
  }
}

struct CircleCase {
  double v;
  double s_deg;  // initial deviation from the counter-clockwise circular angle
};

std::string circle_case_name(const ::testing::TestParamInfo<CircleCase>& i) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "v%d_s%s%d", static_cast<int>(i.param.v), i.param.s_deg < 0 ? "m" : "",
                static_cast<int>(std::abs(i.param.s_deg)));
  return std::string(buf);
}

// deviation s of (4) of the rear axle, for counter-clockwise motion
double deviation(const VehicleState& s) { return to_polar(s.x, s.y, s.theta).s; }

class BoundaryOuterCircle : public ::testing::TestWithParam<CircleCase> {};

TEST_P(BoundaryOuterCircle, FullLockOutwardReachesCircleWithoutCrossing) {
  const CircleCase pc = GetParam();
  const VehicleParams vp = vehicle();
  const BodyOffsets off = offsets();
  const double R = 84.0;
  const double Rf = R - off.outer;
  BoundarySet set;
  set.add(single(circle(Constraint::Kind::InsideCircle, Rf), true));
  // counter-clockwise at radius 70, heading turned outward by -s
  const VehicleState s0{70.0, 0.0, 0.5 * kPi + deg2rad(pc.s_deg), pc.v};
  const double full_right = -std::tan(deg2rad(vp.delta_max_deg));  // outward for ccw motion
  const LoopStats st = run_boundary_loop(
      set, s0, full_right, 60.0, [&](Vec2 f) { return Rf - norm(f); },
      [&](const Body& b) {
        Vec2 c[4];
        body_corners(b, c);
        return R - std::max({norm(c[0]), norm(c[1]), norm(c[2]), norm(c[3])});
      },
      deviation);
  EXPECT_GE(st.min_corner_clearance, 0.0);
  EXPECT_GE(st.min_front_clearance, -kFrontSlack);
  EXPECT_LT(st.front_clearance_at_30s, 0.05);
  EXPECT_LT(st.max_front_clearance_after_30s, 0.05);
  // steady circular motion: the rear axle's heading is tangent (s -> 0), ccw
  EXPECT_LT(st.max_abs_orientation_after_30s, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(Boundary, BoundaryOuterCircle,
                         ::testing::Values(CircleCase{12.0, 0.0}, CircleCase{3.0, 0.0}, CircleCase{25.0, 0.0},
                                           CircleCase{12.0, -30.0}, CircleCase{25.0, -45.0},
                                           CircleCase{3.0, -60.0}),
                         circle_case_name);

class BoundaryIsland : public ::testing::TestWithParam<CircleCase> {};

TEST_P(BoundaryIsland, FullLockInwardReachesIslandWithoutTouchingIt) {
  const CircleCase pc = GetParam();
  const VehicleParams vp = vehicle();
  const BodyOffsets off = offsets();
  const double Rin = 46.0;
  const double rho = outside_circle_front_radius(Rin, off);
  ASSERT_NEAR(rho, off.inner_radius, 1e-12);
  ASSERT_NEAR(rho, 47.19, 0.01);  // decisions.md D7 on the Etoile
  BoundarySet set;
  set.add(single(circle(Constraint::Kind::OutsideCircle, rho), true));
  const VehicleState s0{60.0, 0.0, 0.5 * kPi + deg2rad(pc.s_deg), pc.v};
  const double full_left = std::tan(deg2rad(vp.delta_max_deg));  // inward for ccw motion
  const LoopStats st = run_boundary_loop(
      set, s0, full_left, 60.0, [&](Vec2 f) { return norm(f) - rho; },
      [&](const Body& b) {
        Vec2 c[4];
        body_corners(b, c);
        return point_polygon_distance({0.0, 0.0}, c, 4) - Rin;
      },
      deviation);
  EXPECT_GE(st.min_corner_clearance, 0.0);
  EXPECT_GE(st.min_front_clearance, -kFrontSlack);
  EXPECT_LT(st.front_clearance_at_30s, 0.05);
  EXPECT_LT(st.max_front_clearance_after_30s, 0.05);
  EXPECT_LT(st.max_abs_orientation_after_30s, 1e-3);
}

INSTANTIATE_TEST_SUITE_P(Boundary, BoundaryIsland,
                         ::testing::Values(CircleCase{12.0, 0.0}, CircleCase{3.0, 0.0}, CircleCase{25.0, 0.0},
                                           CircleCase{12.0, 30.0}, CircleCase{25.0, 45.0},
                                           CircleCase{3.0, 60.0}),
                         circle_case_name);

// ---------------------------------------------------------------------------
// Crossing bounds (D10)

// (29) in path length on a horizontal line: the bound that makes dg/dl = -kappa g
double lower_bound_y_ge(double g, double theta, double kappa, double sigma) {
  return (-kappa * g - std::sin(theta)) / (sigma * std::cos(theta));
}
double upper_bound_y_le(double g, double theta, double kappa, double sigma) {
  return (kappa * g - std::sin(theta)) / (sigma * std::cos(theta));
}

// a 1.0 m road: edges y = 0 (right) and y = 1 (left); after the body offsets
// (0.95 m each) no front position satisfies both
BoundarySet narrow_road(bool right_hard, bool left_hard, const BodyOffsets& off) {
  BoundarySet set;
  set.add(single(half_plane({0.0, off.line}, {0.0, 1.0}), right_hard));
  set.add(single(half_plane({0.0, 1.0 - off.line}, {0.0, -1.0}), left_hard));
  return set;
}

TEST(Boundary, CrossingHardBoundsNearerBoundaryWins) {
  const VehicleParams vp = vehicle();
  const BoundaryParams bp;
  const BodyOffsets off = offsets();
  const BoundarySet set = narrow_road(true, true, off);
  for (double th : {0.0, 0.1, -0.1}) {
    // front 0.4 m from the right edge, 0.6 m from the left: right edge is nearer
    {
      const double yf = 0.4;
      const EgoObs ego{0.0, yf - vp.length * std::sin(th), th, 12.0};
      const CurvatureBounds cb = boundary_bounds(ego, set, bp, off);
      const double g_right = yf - off.line;          // -0.55
      const double g_left = (1.0 - off.line) - yf;   // -0.35
      const double lo_right = lower_bound_y_ge(g_right, th, bp.kappa, vp.length);
      const double hi_left = upper_bound_y_le(g_left, th, bp.kappa, vp.length);
      ASSERT_GT(lo_right, hi_left);  // they cross
      EXPECT_TRUE(cb.crossed_hard);
      EXPECT_NEAR(cb.lo, lo_right, 1e-12) << th;
      EXPECT_NEAR(cb.hi, lo_right, 1e-12) << th;
    }
    // front 0.7 m from the right edge, 0.3 m from the left: left edge is nearer
    {
      const double yf = 0.7;
      const EgoObs ego{0.0, yf - vp.length * std::sin(th), th, 12.0};
      const CurvatureBounds cb = boundary_bounds(ego, set, bp, off);
      const double g_right = yf - off.line;
      const double g_left = (1.0 - off.line) - yf;
      const double lo_right = lower_bound_y_ge(g_right, th, bp.kappa, vp.length);
      const double hi_left = upper_bound_y_le(g_left, th, bp.kappa, vp.length);
      ASSERT_GT(lo_right, hi_left);
      EXPECT_TRUE(cb.crossed_hard);
      EXPECT_NEAR(cb.lo, hi_left, 1e-12) << th;
      EXPECT_NEAR(cb.hi, hi_left, 1e-12) << th;
      // the winner moves the front away from the nearer (left) edge at rate -kappa g_left > 0:
      // dg_left/dl = -sin(th) - sigma c cos(th)
      EXPECT_NEAR(-std::sin(th) - vp.length * cb.hi * std::cos(th), -bp.kappa * g_left, 1e-12);
    }
  }
}

TEST(Boundary, CrossingSoftBoundsNearerBoundaryWins) {
  const VehicleParams vp = vehicle();
  const BoundaryParams bp;  // crossed_blend 0 (default): the nearer boundary alone
  const BodyOffsets off = offsets();
  const BoundarySet set = narrow_road(false, false, off);
  const double yf = 0.4;
  const EgoObs ego{0.0, yf, 0.0, 12.0};
  const CurvatureBounds cb = boundary_bounds(ego, set, bp, off);
  const double lo_right = lower_bound_y_ge(yf - off.line, 0.0, bp.kappa, vp.length);
  EXPECT_FALSE(cb.crossed_hard);
  EXPECT_TRUE(cb.crossed_soft);
  EXPECT_NEAR(cb.lo, lo_right, 1e-12);
  EXPECT_NEAR(cb.hi, lo_right, 1e-12);
}

TEST(Boundary, CrossingSoftBoundsAreBlendedByTheirClearances) {
  // D46: the two crossed corridor bounds weighted by exp(-g / crossed_blend)
  const VehicleParams vp = vehicle();
  BoundaryParams bp;
  bp.crossed_blend = 0.5;  // m
  const BodyOffsets off = offsets();
  const BoundarySet set = narrow_road(false, false, off);
  const double yf = 0.4;
  const CurvatureBounds cb = boundary_bounds(EgoObs{0.0, yf, 0.0, 12.0}, set, bp, off);
  const double g_right = yf - off.line;         // -0.55: the nearer boundary
  const double g_left = (1.0 - off.line) - yf;  // -0.35
  const double lo_right = lower_bound_y_ge(g_right, 0.0, bp.kappa, vp.length);
  const double hi_left = upper_bound_y_le(g_left, 0.0, bp.kappa, vp.length);
  const double w = std::exp(-(g_left - g_right) / bp.crossed_blend);
  EXPECT_TRUE(cb.crossed_soft);
  EXPECT_NEAR(cb.lo, (lo_right + w * hi_left) / (1.0 + w), 1e-12);
  EXPECT_NEAR(cb.hi, cb.lo, 0.0);
  // between the two requests, nearer the nearer boundary's
  EXPECT_GT(cb.lo, hi_left);
  EXPECT_LT(cb.lo, lo_right);
  EXPECT_LT(lo_right - cb.lo, cb.lo - hi_left);
}

TEST(Boundary, CrossedCorridorCurvatureIsContinuousWhereTheNearerBoundarySwitches) {
  // two violated corridor bounds asking for opposite turns, their clearances
  // crossing: the command moves by little, where the nearer one alone flips it
  const double lo = 0.10, hi = -0.13;  // 1/m, as measured on rush seed 1 (D46)
  for (double dg : {-0.02, -0.005, 0.005, 0.02}) {
    const double g_lo = -0.5 + dg, g_hi = -0.5 - dg;
    const double blended = crossed_bound_curvature(lo, g_lo, hi, g_hi, 0.5);
    const double at_equal = crossed_bound_curvature(lo, -0.5, hi, -0.5, 0.5);
    EXPECT_NEAR(at_equal, 0.5 * (lo + hi), 1e-15);
    EXPECT_LT(std::abs(blended - at_equal), 0.25 * (lo - hi) * 4.0 * std::abs(dg) / 0.5 + 1e-12)
        << dg;
    EXPECT_EQ(crossed_bound_curvature(lo, g_lo, hi, g_hi, 0.0), dg < 0.0 ? lo : hi) << dg;
  }
  // 3 m apart (six blend lengths), the nearer boundary wins but for exp(-6) = 0.25 %
  EXPECT_NEAR(crossed_bound_curvature(lo, -2.0, hi, 1.0, 0.5), lo, 3e-3 * (lo - hi));
  EXPECT_NEAR(crossed_bound_curvature(lo, 1.0, hi, -2.0, 0.5), hi, 3e-3 * (lo - hi));
}

TEST(Boundary, CrossingHardAndSoftHardIntervalIsRespected) {
  const VehicleParams vp = vehicle();
  const BoundaryParams bp;
  const BodyOffsets off = offsets();
  // hard: right road edge y = 0 (front keeps y >= 0.95); soft: a corridor line
  // y <= 0.5 + margin that the front (at y = 3) is well beyond
  for (double th : {0.0, 0.2, -0.2}) {
    BoundarySet set;
    set.add(single(half_plane({0.0, off.line}, {0.0, 1.0}), true));
    set.add(single(half_plane({0.0, 0.5}, {0.0, -1.0}), false));
    const double yf = 3.0;
    const EgoObs ego{0.0, yf - vp.length * std::sin(th), th, 12.0};
    const CurvatureBounds cb = boundary_bounds(ego, set, bp, off);
    const double lo_hard = lower_bound_y_ge(yf - off.line, th, bp.kappa, vp.length);
    const double hi_soft = upper_bound_y_le(0.5 - yf, th, bp.kappa, vp.length);
    ASSERT_LT(hi_soft, lo_hard);  // the corridor asks for more than the road edge allows
    EXPECT_FALSE(cb.crossed_hard);
    EXPECT_TRUE(cb.crossed_soft);
    // inside the hard interval [lo_hard, +inf), as close to the soft request as allowed
    EXPECT_GE(cb.lo, lo_hard - 1e-12);
    EXPECT_GE(cb.hi, lo_hard - 1e-12);
    EXPECT_LE(cb.lo, cb.hi);
    EXPECT_NEAR(cb.lo, lo_hard, 1e-12);
    EXPECT_NEAR(cb.hi, lo_hard, 1e-12);
  }
  // a soft bound that does not conflict is kept as it is
  {
    BoundarySet set;
    set.add(single(half_plane({0.0, off.line}, {0.0, 1.0}), true));
    set.add(single(half_plane({0.0, 6.0}, {0.0, -1.0}), false));
    const EgoObs ego{0.0, 3.0, 0.0, 12.0};
    const CurvatureBounds cb = boundary_bounds(ego, set, bp, off);
    EXPECT_FALSE(cb.crossed_hard || cb.crossed_soft);
    EXPECT_NEAR(cb.lo, lower_bound_y_ge(3.0 - off.line, 0.0, bp.kappa, vp.length), 1e-12);
    EXPECT_NEAR(cb.hi, upper_bound_y_le(6.0 - 3.0, 0.0, bp.kappa, vp.length), 1e-12);
  }
}

// ---------------------------------------------------------------------------
// Straight NLFC (9), lone vehicle unless stated

constexpr double kVStar = 12.0;

// lone-vehicle speed gain of (9) as written (D4): mu2 + c_max f(0), f(0) = eps/2
double straight_lone_gain(const StraightNlfcParams& p, const StraightPhaseGains& g, const VehicleParams& vp) {
  return g.mu2 + vp.v_max / (kVStar * (vp.v_max - kVStar)) * smooth_ramp(0.0, p.epsilon);
}

TEST(StraightNlfc, EquilibriumAndSpeedSign) {
  const StraightNlfcParams p;
  const VehicleParams vp = vehicle();
  for (double th_d : {0.0, 0.4, -2.0}) {
    for (const StraightPhaseGains& g : {p.entering, p.exiting}) {
      const EgoObs eq{10.0, -3.0, th_d, kVStar};
      const NlfcOutput o = straight_nlfc(eq, th_d, kVStar, {}, p, g, vp);
      EXPECT_EQ(o.F, 0.0);
      EXPECT_EQ(o.tan_delta, 0.0);
      const double K = straight_lone_gain(p, g, vp);
      const NlfcOutput slow = straight_nlfc(EgoObs{10.0, -3.0, th_d, 8.0}, th_d, kVStar, {}, p, g, vp);
      EXPECT_GT(slow.F, 0.0);
      EXPECT_NEAR(slow.F, K * 4.0, 1e-12);
      const NlfcOutput fast = straight_nlfc(EgoObs{10.0, -3.0, th_d, 20.0}, th_d, kVStar, {}, p, g, vp);
      EXPECT_LT(fast.F, 0.0);
      EXPECT_NEAR(fast.F, -K * 8.0, 1e-12);
      // speed tracked along the heading (D4): F does not depend on the orientation error
      const NlfcOutput tilted = straight_nlfc(EgoObs{10.0, -3.0, th_d + 0.1, 8.0}, th_d, kVStar, {}, p, g, vp);
      EXPECT_NEAR(tilted.F, slow.F, 1e-12);
      // steering turns back toward theta_d
      EXPECT_LT(tilted.tan_delta, 0.0);
    }
  }
}

TEST(StraightNlfc, LoneVehicleSpeedConvergesAndStaysBelowVmax) {
  const StraightNlfcParams p;
  const VehicleParams vp = vehicle();
  for (const StraightPhaseGains& g : {p.entering, p.exiting}) {
    VehicleState s{0.0, 0.0, 0.0, 5.0};
    double vmax_seen = 0.0;
    for (int k = 0; k < 600; ++k) {
      const NlfcOutput o = straight_nlfc(obs_of(s), 0.0, kVStar, {}, p, g, vp);
      s = step_exact(s, limited(o.tan_delta, o.F, CurvatureBounds{}, s.v, vp), vp.length, kDt);
      vmax_seen = std::max(vmax_seen, s.v);
      EXPECT_GE(s.v, 0.0);
    }
    EXPECT_NEAR(s.v, kVStar, 0.05) << g.mu2;
    EXPECT_LE(vmax_seen, vp.v_max);
    EXPECT_LE(vmax_seen, kVStar + 1e-9) << "no overshoot from below";
  }
}

// time for |xi| to fall below `frac` of its initial value, lone vehicle at v*
double straight_orientation_time(const StraightPhaseGains& g, double xi0_deg, double frac, bool* monotone) {
  const StraightNlfcParams p;
  const VehicleParams vp = vehicle();
  VehicleState s{0.0, 0.0, deg2rad(xi0_deg), kVStar};
  const double xi0 = std::abs(s.theta);
  double prev = xi0;
  *monotone = true;
  for (int k = 1; k <= 3000; ++k) {
    const NlfcOutput o = straight_nlfc(obs_of(s), 0.0, kVStar, {}, p, g, vp);
    s = step_exact(s, limited(o.tan_delta, o.F, CurvatureBounds{}, s.v, vp), vp.length, kDt);
    const double xi = std::abs(wrap_pi(s.theta));
    if (xi > prev + 1e-12) *monotone = false;
    prev = xi;
    if (xi < frac * xi0) return k * kDt;
  }
  return 1e9;
}

TEST(StraightNlfc, OrientationErrorShrinksFasterWithExitingGains) {
  const StraightNlfcParams p;
  bool mono_enter = false, mono_exit = false;
  const double t_enter = straight_orientation_time(p.entering, 8.0, 0.5, &mono_enter);
  const double t_exit = straight_orientation_time(p.exiting, 8.0, 0.5, &mono_exit);
  EXPECT_TRUE(mono_enter);
  EXPECT_TRUE(mono_exit);
  EXPECT_LT(t_enter, 300.0);  // it does converge with entering gains, slowly
  EXPECT_LT(t_exit, 1.0);     // mu1 = 3 1/s
  EXPECT_LT(5.0 * t_exit, t_enter);
  // and goes on to vanish
  bool mono = false;
  EXPECT_LT(straight_orientation_time(p.exiting, 8.0, 1e-3, &mono), 10.0);
}

// (9): the orientation barrier A/(v (cos xi - cos Theta)^2) grows without bound
// as |xi| -> Theta, so no interaction term can push |xi| past Theta. lanefree
// floors (cos xi - cos Theta) at 0.02 (1 - cos Theta) (kBarrierFloor, relative to
// Theta), so the barrier engages for the entering Theta = 10 deg as well: the
// steering gain at 9.5 deg is under a tenth of the one at 2 deg.
TEST(StraightNlfc, EnteringOrientationBarrierEngagesNearTheta) {
  const StraightNlfcParams p;
  const VehicleParams vp = vehicle();
  const StraightPhaseGains& g = p.entering;
  // steering per unit sin(xi) of a lone vehicle at v*: (mu1 v) / (v* + A/(v gap^2)) sigma / v
  auto gain_at = [&](double xi_deg) {
    const double xi = deg2rad(xi_deg);
    const NlfcOutput o = straight_nlfc(EgoObs{0.0, 0.0, xi, kVStar}, 0.0, kVStar, {}, p, g, vp);
    return -o.tan_delta / std::sin(xi);
  };
  const double g2 = gain_at(2.0);
  const double g95 = gain_at(9.5);
  // a neighbour alongside (front axle level with the ego's, 2.5 m to its left,
  // driving straight at v*) pushes the ego to the right for 10 s
  VehicleState s{0.0, 0.0, 0.0, kVStar};
  Vec2 nbf{vp.length, 2.5};
  double max_xi = 0.0;
  for (int k = 0; k < 100; ++k) {
    const NeighborObs nb[] = {NeighborObs{nbf.x, nbf.y, 0.0, kVStar, 1.0}};
    const NlfcOutput o = straight_nlfc(obs_of(s), 0.0, kVStar, nb, p, g, vp);
    s = step_exact(s, limited(o.tan_delta, o.F, CurvatureBounds{}, s.v, vp), vp.length, kDt);
    nbf.x += kVStar * kDt;
    max_xi = std::max(max_xi, std::abs(wrap_pi(s.theta)));
  }
  EXPECT_LT(g95, 0.1 * g2);
  EXPECT_LE(max_xi, deg2rad(g.Theta_deg));
}

// the same barrier with the exiting Theta = 80 deg does engage
TEST(StraightNlfc, ExitingOrientationBarrierEngagesNearTheta) {
  const StraightNlfcParams p;
  const VehicleParams vp = vehicle();
  auto gain_at = [&](double xi_deg) {
    const double xi = deg2rad(xi_deg);
    const NlfcOutput o = straight_nlfc(EgoObs{0.0, 0.0, xi, kVStar}, 0.0, kVStar, {}, p, p.exiting, vp);
    return -o.tan_delta / std::sin(xi);
  };
  // denominators v* + A/(v* gap^2): 12.06 at 10 deg, 47.4 at 78 deg, and the floored
  // 116 beyond 78.8 deg (cos xi - cos 80 deg < 0.02)
  EXPECT_LT(gain_at(78.0), 0.3 * gain_at(10.0));
  EXPECT_LT(gain_at(79.5), 0.15 * gain_at(10.0));
  EXPECT_LT(gain_at(79.5), gain_at(78.0));
}

// a neighbour with its front axle 10 m ahead / behind on the axis, same direction
NeighborObs neighbour_on_axis(const EgoObs& ego, double theta_d, double ahead, double sigma) {
  const Vec2 f = Vec2{ego.x, ego.y} + sigma * unit(ego.theta) + ahead * unit(theta_d);
  return NeighborObs{f.x, f.y, theta_d, kVStar, 1.0};
}

TEST(StraightNlfc, NeighbourAheadRepelsBehindNudges) {
  const StraightNlfcParams p;
  const VehicleParams vp = vehicle();
  for (double th_d : {0.0, 0.7}) {
    for (double v : {kVStar, 10.0, 14.0}) {
      const EgoObs ego{5.0, 2.0, th_d, v};
      const NlfcOutput alone = straight_nlfc(ego, th_d, kVStar, {}, p, p.entering, vp);
      const NeighborObs front[] = {neighbour_on_axis(ego, th_d, 10.0, vp.length)};
      const NeighborObs back[] = {neighbour_on_axis(ego, th_d, -10.0, vp.length)};
      const NlfcOutput with_front = straight_nlfc(ego, th_d, kVStar, front, p, p.entering, vp);
      const NlfcOutput with_back = straight_nlfc(ego, th_d, kVStar, back, p, p.entering, vp);
      EXPECT_LT(with_front.F, alone.F - 1.0) << th_d << " " << v;
      EXPECT_GT(with_back.F, alone.F + 1.0) << th_d << " " << v;
      // on the axis: no lateral push
      EXPECT_NEAR(with_front.tan_delta, 0.0, 1e-9);
      EXPECT_NEAR(with_back.tan_delta, 0.0, 1e-9);
    }
  }
  // at v = v* the force is exactly -/+ V'(10) ... with gamma1 = 0.02 + 1.1 v*
  const EgoObs ego{0.0, 0.0, 0.0, kVStar};
  const NeighborObs front[] = {neighbour_on_axis(ego, 0.0, 10.0, vp.length)};
  const double vd = potential_derivative(10.0, p.gamma1_0 + p.gamma1_v * kVStar, p.gamma2, p.gamma3);
  EXPECT_NEAR(straight_nlfc(ego, 0.0, kVStar, front, p, p.entering, vp).F, vd, 1e-9);  // -13.2
  // weight amplifies the potential
  NeighborObs heavy = front[0];
  heavy.weight = 2.0;
  const NeighborObs hv[] = {heavy};
  EXPECT_NEAR(straight_nlfc(ego, 0.0, kVStar, hv, p, p.entering, vp).F, 2.0 * vd, 1e-9);
}

TEST(StraightNlfc, LateralNeighbourPushesAway) {
  const StraightNlfcParams p;
  const VehicleParams vp = vehicle();
  const EgoObs ego{0.0, 0.0, 0.0, kVStar};
  // neighbour 3 m to the left of the ego's front axle
  const NeighborObs left[] = {NeighborObs{vp.length, 3.0, 0.0, kVStar, 1.0}};
  const NeighborObs right[] = {NeighborObs{vp.length, -3.0, 0.0, kVStar, 1.0}};
  EXPECT_LT(straight_nlfc(ego, 0.0, kVStar, left, p, p.exiting, vp).tan_delta, 0.0);
  EXPECT_GT(straight_nlfc(ego, 0.0, kVStar, right, p, p.exiting, vp).tan_delta, 0.0);
}

// the skewed-frame NLFC is invariant under a rigid rotation of the whole scene
TEST(StraightNlfc, SkewedFrameIsRotationInvariant) {
  const StraightNlfcParams p;
  const VehicleParams vp = vehicle();
  const EgoObs ego{3.0, 1.0, 0.05, 11.0};
  const NeighborObs nb[] = {NeighborObs{15.0, 2.5, -0.1, 13.0, 1.0}, NeighborObs{-2.0, -1.5, 0.2, 10.0, 1.0}};
  const NlfcOutput ref = straight_nlfc(ego, 0.0, kVStar, nb, p, p.exiting, vp);
  for (double rot : {0.5, 2.0, -2.5}) {
    auto R = [&](double x, double y) { return Vec2{x * std::cos(rot) - y * std::sin(rot), x * std::sin(rot) + y * std::cos(rot)}; };
    const Vec2 pe = R(ego.x, ego.y);
    const EgoObs er{pe.x, pe.y, ego.theta + rot, ego.v};
    NeighborObs nr[2];
    for (int i = 0; i < 2; ++i) {
      const Vec2 q = R(nb[i].xf, nb[i].yf);
      nr[i] = NeighborObs{q.x, q.y, nb[i].theta + rot, nb[i].v, 1.0};
    }
    const NlfcOutput o = straight_nlfc(er, rot, kVStar, nr, p, p.exiting, vp);
    EXPECT_NEAR(o.F, ref.F, 1e-9) << rot;
    EXPECT_NEAR(o.tan_delta, ref.tan_delta, 1e-9) << rot;
  }
}

// ---------------------------------------------------------------------------
// Circular NLFC (13), lone vehicle on the Appendix E ring

constexpr double kOmegaStar = 0.143;

EgoObs on_ring(double r, double phi, double s, double v) {
  return EgoObs{r * std::cos(phi), r * std::sin(phi), phi + 0.5 * kPi + s, v};
}

// the code's steering law (13) for a lone vehicle (D9), independent re-derivation
double lone_circular_tan_delta(double r, double s, double s_d, double v, double F, const CircularNlfcParams& p,
                               const CircularPhaseGains& g, double sigma) {
  const double e = s - s_d;
  const double Lambda = (v * std::cos(s) / r - kOmegaStar) * v * std::cos(s) / (r * r);
  const double gap = std::max(std::cos(e) - std::cos(deg2rad(g.Theta_deg)), 0.02);
  const double a = (p.b - 1.0 / (r * r)) * v * v * std::max(std::cos(e), 0.0) + kOmegaStar * v / r +
                   p.A / (gap * gap);
  const double u = v * std::cos(s) / r - (g.mu2 * std::sin(e) + (p.b * F * std::sin(e) + Lambda) * v) / a;
  return sigma * u / v;
}

TEST(CircularNlfc, TheYawRateCapStopsACorrectionAtTheDesiredDeviationWithinAStep) {
  // D9: at 1 m/s with e = -0.2 rad the feedback yaw rate of (13) would turn the
  // heading past s_d within one step; capped it turns by e in one step, uncapped more
  CircularNlfcParams p;
  p.desired_rate_feedforward = false;
  const VehicleParams vp = vehicle();
  const double r = 65.0;
  const double v = 1.0;
  const double dt = 0.1;
  const EgoObs ego = on_ring(r, 0.3, -0.2, v);
  const double u_ff = v * std::cos(-0.2) / r;  // the circular-motion feed-forward
  const NlfcOutput capped = circular_nlfc(ego, 0.0, 0.0, kVStar, kOmegaStar, {}, p, p.rotating, vp, dt);
  p.yaw_rate_cap = false;
  const NlfcOutput free = circular_nlfc(ego, 0.0, 0.0, kVStar, kOmegaStar, {}, p, p.rotating, vp, dt);
  const double u_capped = v * capped.tan_delta / vp.length - u_ff;
  const double u_free = v * free.tan_delta / vp.length - u_ff;
  EXPECT_NEAR(u_capped * dt, 0.2, 1e-9);
  EXPECT_GT(u_free * dt, 0.2 + 1e-3);
}

// D69: standing on the ring 0.05 rad outward of its desired orientation, beside
// five neighbours heading 1.2 rad outward, a vehicle's wheels point to s_d (as
// with no neighbour at all); as printed, (13)'s viscous term over a -> A / gap^2
// turns them towards the neighbours. Above the steering speed floor the
// neighbours act as printed either way
TEST(CircularNlfc, AStandingVehiclesWheelsPointToItsDesiredOrientation) {
  CircularNlfcParams p;
  const VehicleParams vp = vehicle();
  const double r = 65.0;
  const double phi = 0.3;
  std::vector<NeighborObs> nbs;
  for (int k = 0; k < 5; ++k) {
    const double ph = phi + (k - 2) * 0.06;
    const double rr = r + (k % 2 == 0 ? 3.0 : -3.0);
    nbs.push_back(NeighborObs{rr * std::cos(ph), rr * std::sin(ph), ph + 0.5 * kPi - 1.2, 0.0, 1.0});
  }
  const EgoObs standing = on_ring(r, phi, -0.05, 0.0);
  const NlfcOutput alone = circular_nlfc(standing, 0.0, 0.0, kVStar, kOmegaStar, {}, p, p.rotating, vp, 0.1);
  const NlfcOutput among = circular_nlfc(standing, 0.0, 0.0, kVStar, kOmegaStar, nbs, p, p.rotating, vp, 0.1);
  EXPECT_GT(alone.tan_delta, 0.0);  // towards s_d: inward, to the left
  EXPECT_DOUBLE_EQ(among.tan_delta, alone.tan_delta);
  CircularNlfcParams printed = p;
  printed.standstill_orientation = false;
  const NlfcOutput as_printed =
      circular_nlfc(standing, 0.0, 0.0, kVStar, kOmegaStar, nbs, printed, printed.rotating, vp, 0.1);
  EXPECT_LT(as_printed.tan_delta, 0.0);  // towards the neighbours' orientation
  // moving at 1 m/s the neighbours' terms act with the rule on or off
  const EgoObs moving = on_ring(r, phi, -0.05, 1.0);
  const double on = circular_nlfc(moving, 0.0, 0.0, kVStar, kOmegaStar, nbs, p, p.rotating, vp, 0.1).tan_delta;
  EXPECT_DOUBLE_EQ(
      on, circular_nlfc(moving, 0.0, 0.0, kVStar, kOmegaStar, nbs, printed, printed.rotating, vp, 0.1).tan_delta);
  EXPECT_NE(on, circular_nlfc(moving, 0.0, 0.0, kVStar, kOmegaStar, {}, p, p.rotating, vp, 0.1).tan_delta);
}

TEST(CircularNlfc, CircularMotionAtDesiredSpeed) {
  const CircularNlfcParams p;
  const VehicleParams vp = vehicle();
  for (double phi : {0.0, 1.3, -2.9}) {
    const double r = 65.0;
    const NlfcOutput o = circular_nlfc(on_ring(r, phi, 0.0, kVStar), 0.0, 0.0, kVStar, kOmegaStar, {}, p,
                                       p.rotating, vp);
    EXPECT_NEAR(o.F, 0.0, 1e-12);
    EXPECT_NEAR(o.tan_delta, lone_circular_tan_delta(r, 0.0, 0.0, kVStar, 0.0, p, p.rotating, vp.length),
                1e-12);
    // the circular-motion value, up to Lambda's omega* term (v*/r = 0.185 != omega* = 0.143)
    EXPECT_NEAR(std::atan(o.tan_delta), std::atan(vp.length / r), 1e-5);
    // where v*/r = omega*, Lambda vanishes and the steering is exactly atan(sigma/r)
    const double r0 = kVStar / kOmegaStar;
    const NlfcOutput o0 = circular_nlfc(on_ring(r0, phi, 0.0, kVStar), 0.0, 0.0, kVStar, kOmegaStar, {}, p,
                                        p.rotating, vp);
    EXPECT_NEAR(o0.F, 0.0, 1e-12);
    EXPECT_NEAR(std::atan(o0.tan_delta), std::atan(vp.length / r0), 1e-12);
  }
}

TEST(CircularNlfc, SpeedGainIsMu1AndTracksVNotVOverCos) {
  const CircularNlfcParams p;
  const VehicleParams vp = vehicle();
  const double K = p.mu1 + smooth_ramp(0.0, p.epsilon);  // lone vehicle, Phi = 0
  for (const CircularPhaseGains* g : {&p.entering, &p.rotating, &p.exiting}) {
    // v - v*, whatever the orientation error (D4): at e = 0.5 rad, F = 0 at v = v*
    EXPECT_NEAR(circular_nlfc(on_ring(65, 0.3, 0.5, kVStar), 0.0, 0.0, kVStar, kOmegaStar, {}, p, *g, vp).F, 0.0,
                1e-12);
    EXPECT_NEAR(circular_nlfc(on_ring(65, 0.3, 0.5, 11.0), 0.0, 0.0, kVStar, kOmegaStar, {}, p, *g, vp).F, K,
                1e-12);
    EXPECT_NEAR(circular_nlfc(on_ring(65, 0.3, 0.0, 13.0), 0.2, 0.0, kVStar, kOmegaStar, {}, p, *g, vp).F, -K,
                1e-12);
  }
  // the phase's mu2 is the orientation gain (D3): same F, larger steering correction
  const EgoObs ego = on_ring(65.0, 0.0, 0.3, kVStar);
  const NlfcOutput rot = circular_nlfc(ego, 0.0, 0.0, kVStar, kOmegaStar, {}, p, p.rotating, vp);
  CircularPhaseGains rot80 = p.rotating;
  rot80.mu2 = 80.0;
  const NlfcOutput strong = circular_nlfc(ego, 0.0, 0.0, kVStar, kOmegaStar, {}, p, rot80, vp);
  EXPECT_EQ(rot.F, strong.F);
  const double ff = vp.length * std::cos(0.3) / 65.0;  // circular-motion part
  EXPECT_LT(rot.tan_delta, ff);
  EXPECT_LT(strong.tan_delta - ff, 1.9 * (rot.tan_delta - ff));
  EXPECT_NEAR(rot.tan_delta, lone_circular_tan_delta(65.0, 0.3, 0.0, kVStar, 0.0, p, p.rotating, vp.length),
              1e-12);
  // feed-forward of the rate of s_d (D8) adds sigma s_d_rate / v
  const NlfcOutput ffw = circular_nlfc(ego, 0.0, 0.05, kVStar, kOmegaStar, {}, p, p.rotating, vp);
  EXPECT_NEAR(ffw.tan_delta - rot.tan_delta, vp.length * 0.05 / kVStar, 1e-12);
  CircularNlfcParams off = p;
  off.desired_rate_feedforward = false;
  EXPECT_EQ(circular_nlfc(ego, 0.0, 0.05, kVStar, kOmegaStar, {}, off, p.rotating, vp).tan_delta, rot.tan_delta);
}

struct RingRun {
  std::vector<double> err;  // |s - s_d| at every sample, from t = 0
  std::vector<double> v;
  std::vector<double> r;
};

RingRun run_ring(double r0, double s0, double s_d, double v0, const CircularPhaseGains& g, double duration,
                 bool limits = true) {
  const CircularNlfcParams p;
  const VehicleParams vp = vehicle();
  const EgoObs e0 = on_ring(r0, 0.0, s0, v0);
  VehicleState s{e0.x, e0.y, e0.theta, e0.v};
  RingRun out;
  const int n = static_cast<int>(std::lround(duration / kDt));
  for (int k = 0; k <= n; ++k) {
    out.err.push_back(std::abs(wrap_pi(deviation(s) - s_d)));
    out.v.push_back(s.v);
    out.r.push_back(std::hypot(s.x, s.y));
    if (k == n) break;
    const NlfcOutput o = circular_nlfc(obs_of(s), s_d, 0.0, kVStar, kOmegaStar, {}, p, g, vp);
    Control c = limited(o.tan_delta, o.F, CurvatureBounds{}, s.v, vp);
    if (!limits) c.F = o.F;
    s = step_exact(s, c, vp.length, kDt);
  }
  return out;
}

TEST(CircularNlfc, ConstantDesiredDeviationIsTracked) {
  const CircularNlfcParams p;
  const VehicleParams vp = vehicle();
  for (double s_d : {0.2, -0.2}) {
    const RingRun run = run_ring(65.0, 0.0, s_d, kVStar, p.rotating, 20.0);
    EXPECT_LT(run.err.back(), 0.05) << s_d;
    for (size_t k = 0; k < run.v.size(); ++k) {
      EXPECT_GE(run.v[k], 0.0);
      EXPECT_LE(run.v[k], vp.v_max);
    }
    // |s - s_d| does not grow on the way
    for (size_t k = 1; k < run.err.size(); ++k) EXPECT_LE(run.err[k], run.err[k - 1] + 1e-3) << s_d << " " << k;
    // the vehicle actually spirals (in for s_d > 0), away from any singular radius
    EXPECT_GT(run.r.back(), 5.0);
    if (s_d > 0) {
      EXPECT_LT(run.r.back(), run.r.front() - 20.0);
    }
  }
}

TEST(CircularNlfc, LargeErrorWithEnteringGainsShrinks) {
  const CircularNlfcParams p;
  const VehicleParams vp = vehicle();
  ASSERT_EQ(p.entering.Theta_deg, 80.0);
  // e = s - s_d = +1.2 rad (heading 69 deg inward) and -1.2 rad (desired 69 deg outward)
  struct Case {
    double s0, s_d;
  };
  // (6 s: a constant s_d = 1.2 rad inward spirals into the centre, r = 16.5 m at 6 s)
  for (const Case c : {Case{1.2, 0.0}, Case{0.0, 1.2}, Case{-1.2, 0.0}, Case{0.0, -1.2}}) {
    const RingRun run = run_ring(70.0, c.s0, c.s_d, kVStar, p.entering, 6.0);
    ASSERT_NEAR(run.err.front(), 1.2, 1e-9);
    double worst_rise = 0.0;
    for (size_t k = 1; k < run.err.size(); ++k) worst_rise = std::max(worst_rise, run.err[k] - run.err[k - 1]);
    EXPECT_LT(worst_rise, 1e-3) << c.s0 << " " << c.s_d;
    // rate about mu2 / (b v*^2) = 0.46 1/s: halved within 1.5 s, 0.22 at 3 s, 0.06 at 6 s
    EXPECT_LT(run.err[static_cast<size_t>(15)], 0.6) << c.s0 << " " << c.s_d;
    EXPECT_LT(run.err[static_cast<size_t>(30)], 0.25) << c.s0 << " " << c.s_d;
    EXPECT_LT(run.err.back(), 0.07) << c.s0 << " " << c.s_d;
    for (double v : run.v) {
      EXPECT_GE(v, 0.0);
      EXPECT_LE(v, vp.v_max);
    }
    EXPECT_GT(*std::min_element(run.r.begin(), run.r.end()), 10.0);
  }
}

TEST(CircularNlfc, SpeedLoopWithMu1TenIsStableAtDt) {
  const CircularNlfcParams p;
  for (bool limits : {true, false}) {
    for (double v0 : {kVStar - 3.0, kVStar + 3.0, kVStar + 0.01}) {
      const RingRun run = run_ring(65.0, 0.0, 0.0, v0, p.rotating, 20.0, limits);
      for (size_t k = 1; k < run.v.size(); ++k) {
        const double e1 = std::abs(run.v[k] - kVStar);
        const double e0 = std::abs(run.v[k - 1] - kVStar);
        EXPECT_LE(e1, e0 + 1e-12) << limits << " " << v0 << " " << k;
      }
      EXPECT_LT(std::abs(run.v.back() - kVStar), 1e-6) << limits << " " << v0;
    }
  }
  // without input limits the discrete loop factor is 1 - K T = 1 - (mu1 + eps/2) T = -0.005
  const RingRun run = run_ring(65.0, 0.0, 0.0, kVStar + 1.0, p.rotating, 0.1, false);
  EXPECT_NEAR(run.v[1] - kVStar, 1.0 - (p.mu1 + 0.5 * p.epsilon) * kDt, 1e-12);
}

// ------------------------------------------------- neighbours' polar part (D70)

// with_polar fills what circular_nlfc would compute for the neighbour, and the
// NLFC gives the same bits with the part given or computed on the spot
TEST(CircularNlfc, NeighboursPolarPartGivesTheSameCommand) {
  const CircularNlfcParams p;
  const VehicleParams vp;
  std::mt19937_64 rng(70);
  std::uniform_real_distribution<double> r(50.0, 80.0), phi(-kPi, kPi), s(-0.6, 0.6),
      v(0.0, 15.0);
  int compared = 0;
  for (int trial = 0; trial < 200; ++trial) {
    const EgoObs ego = on_ring(r(rng), phi(rng), s(rng), v(rng));
    std::vector<NeighborObs> raw, filled;
    for (int k = 0; k < 6; ++k) {
      const Vec2 f = r(rng) * unit(phi(rng));
      const NeighborObs nb{f.x, f.y, phi(rng), v(rng), k == 0 ? 2.0 : 1.0};
      const NeighborObs w = with_polar(nb);
      ASSERT_TRUE(w.polar);
      EXPECT_EQ(w.rf, norm(f));
      EXPECT_EQ(w.phif, std::atan2(f.y, f.x));
      EXPECT_EQ(w.sin_s, std::sin(wrap_pi(nb.theta - (w.phif + 0.5 * kPi))));
      raw.push_back(nb);
      filled.push_back(w);
    }
    const double s_d = trial % 4 == 0 ? 0.0 : s(rng);  // the roundabout frame and the aura's
    const NlfcOutput a =
        circular_nlfc(ego, s_d, 0.01, kVStar, kOmegaStar, raw, p, p.rotating, vp, kDt);
    const NlfcOutput b =
        circular_nlfc(ego, s_d, 0.01, kVStar, kOmegaStar, filled, p, p.rotating, vp, kDt);
    EXPECT_EQ(a.F, b.F);
    EXPECT_EQ(a.tan_delta, b.tan_delta);
    ++compared;
  }
  EXPECT_EQ(compared, 200);
}

// the straight NLFC's neighbour terms, rotated into the skewed frame with
// theta_d's cosine and sine taken once: the command depends only on where the
// neighbour is in that frame, so turning the whole scene round the origin
// (ego, neighbour and theta_d together) leaves it unchanged
TEST(StraightNlfc, NeighbourTermsTurnWithTheSkewedFrame) {
  const StraightNlfcParams p;
  const VehicleParams vp;
  auto command = [&](double turn) {
    const double theta_d = 0.3 + turn;
    const Vec2 ego_p = from_skewed(20.0, -2.0, theta_d);
    const EgoObs ego{ego_p.x, ego_p.y, theta_d + 0.1, 9.0};
    // neighbours ahead, beside and behind, given in the skewed frame
    std::vector<NeighborObs> nb;
    for (const Vec2 o : {Vec2{33.0, -1.0}, Vec2{27.0, 1.5}, Vec2{14.0, -2.5}}) {
      const Vec2 f = from_skewed(o.x, o.y, theta_d);
      nb.push_back({f.x, f.y, theta_d, 8.0, 1.0});
    }
    return straight_nlfc(ego, theta_d, kVStar, nb, p, p.entering, vp);
  };
  const NlfcOutput base = command(0.0);
  const NlfcOutput alone = straight_nlfc({0.0, 0.0, 0.4, 9.0}, 0.3, kVStar, {}, p, p.entering, vp);
  EXPECT_LT(base.F, alone.F);  // the leader 8 m ahead slows the ego
  for (const double turn : {0.7, 2.0, -2.9}) {
    const NlfcOutput turned = command(turn);
    EXPECT_NEAR(turned.F, base.F, 1e-9);
    EXPECT_NEAR(turned.tan_delta, base.tan_delta, 1e-9);
  }
}

}  // namespace
}  // namespace lanefree
