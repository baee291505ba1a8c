// Coordinate transforms (4), (6)-(7) and the roundabout geometry: branch frames,
// branch_at / on_road, and the exact body-on-road test (Section IV.A, decisions.md D7).
#include "lanefree/geometry.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <random>
#include <string>
#include <vector>

#include "lanefree/math.hpp"
#include "lanefree/params.hpp"
#include "lanefree/scenario_io.hpp"

namespace lanefree {
namespace {

constexpr double kRin = 46.0;
constexpr double kRout = 84.0;
constexpr double kL = 4.2;
constexpr double kW = 1.7;

const GeometryDef& etoile_def() {
  static const GeometryDef def =
      load_scenario(std::string(LANEFREE_SOURCE_DIR) + "/scenarios/etoile.toml").geometry;
  return def;
}
const Roundabout& etoile() {
  static const Roundabout g(etoile_def());
  return g;
}

Vec2 polar_pt(double r, double phi_deg) { return r * unit(deg2rad(phi_deg)); }

Body body_at(Vec2 p, double theta) { return Body{p, theta, kL, kW}; }

// body whose front-edge midpoint is at f, heading theta
Body body_front_at(Vec2 f, double theta) { return body_at(f - kL * unit(theta), theta); }

// ---------------------------------------------------------------------------
// (4) polar coordinates and (6)-(7) skewed coordinates

TEST(GeometryTransforms, PolarRoundTripAndDefinition) {
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> rad(0.5, 200.0);
  std::uniform_real_distribution<double> ang(-3.0 * kPi, 3.0 * kPi);
  for (int i = 0; i < 2000; ++i) {
    const double r = rad(rng);
    const double phi = ang(rng);
    const double theta = ang(rng);
    const double x = r * std::cos(phi);
    const double y = r * std::sin(phi);
    const Polar q = to_polar(x, y, theta);
    EXPECT_NEAR(q.r, r, 1e-12 * r);
    EXPECT_NEAR(q.r * std::cos(q.phi), x, 1e-12 * r);
    EXPECT_NEAR(q.r * std::sin(q.phi), y, 1e-12 * r);
    // phi in (-pi, pi], s = theta - (phi + pi/2) wrapped to (-pi, pi]
    EXPECT_GT(q.phi, -kPi - 1e-15);
    EXPECT_LE(q.phi, kPi + 1e-15);
    EXPECT_GT(q.s, -kPi - 1e-15);
    EXPECT_LE(q.s, kPi + 1e-15);
    EXPECT_NEAR(wrap_pi(q.s - (theta - q.phi - 0.5 * kPi)), 0.0, 1e-12);
  }
}

TEST(GeometryTransforms, PolarDeviationSigns) {
  for (double phi_deg = -180.0; phi_deg < 180.0; phi_deg += 15.0) {
    const double phi = deg2rad(phi_deg);
    const Vec2 p = polar_pt(65.0, phi_deg);
    // counter-clockwise along the circle: s = 0
    EXPECT_NEAR(to_polar(p.x, p.y, phi + 0.5 * kPi).s, 0.0, 1e-12) << phi_deg;
    // straight toward the centre: s = +pi/2; away from it: s = -pi/2
    EXPECT_NEAR(to_polar(p.x, p.y, phi + kPi).s, 0.5 * kPi, 1e-12) << phi_deg;
    EXPECT_NEAR(to_polar(p.x, p.y, phi).s, -0.5 * kPi, 1e-12) << phi_deg;
    // clockwise along the circle: |s| = pi
    EXPECT_NEAR(std::abs(to_polar(p.x, p.y, phi - 0.5 * kPi).s), kPi, 1e-12) << phi_deg;
  }
  // (5) r' = -v sin(s): a short step with s = +0.3 decreases r by ~ d sin(0.3)
  const Vec2 p = polar_pt(60.0, 40.0);
  const double theta = deg2rad(40.0) + 0.5 * kPi + 0.3;
  const double d = 1e-4;
  const Vec2 q = p + d * unit(theta);
  EXPECT_NEAR((norm(q) - norm(p)) / d, -std::sin(0.3), 1e-5);
}

TEST(GeometryTransforms, SkewedRoundTripAndDefinition) {
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> pos(-200.0, 200.0);
  std::uniform_real_distribution<double> ang(-2.0 * kPi, 4.0 * kPi);
  for (int i = 0; i < 5000; ++i) {
    const double x = pos(rng);
    const double y = pos(rng);
    const double theta = ang(rng);
    const double tp = ang(rng);
    const Skewed s = to_skewed(x, y, theta, tp);
    // (6) written out
    EXPECT_NEAR(s.x, x * std::cos(tp) + y * std::sin(tp), 1e-12);
    EXPECT_NEAR(s.y, y * std::cos(tp) - x * std::sin(tp), 1e-12);
    // (7) xi = theta - theta', wrapped to (-pi, pi]
    EXPECT_NEAR(wrap_pi(s.xi - (theta - tp)), 0.0, 1e-12);
    EXPECT_GT(s.xi, -kPi - 1e-15);
    EXPECT_LE(s.xi, kPi + 1e-15);
    // rotation: length preserved, inverse is exact to rounding
    EXPECT_NEAR(std::hypot(s.x, s.y), std::hypot(x, y), 1e-12);
    const Vec2 back = from_skewed(s.x, s.y, tp);
    EXPECT_NEAR(back.x, x, 1e-12);
    EXPECT_NEAR(back.y, y, 1e-12);
  }
  // hand values: theta' = 90 deg maps (1, 0) to (0, -1) and (0, 1) to (1, 0)
  const Skewed a = to_skewed(1.0, 0.0, 0.0, 0.5 * kPi);
  EXPECT_NEAR(a.x, 0.0, 1e-15);
  EXPECT_NEAR(a.y, -1.0, 1e-15);
  EXPECT_NEAR(a.xi, -0.5 * kPi, 1e-15);
  const Skewed b = to_skewed(0.0, 1.0, 0.0, 0.5 * kPi);
  EXPECT_NEAR(b.x, 1.0, 1e-15);
  EXPECT_NEAR(b.y, 0.0, 1e-15);
}

TEST(GeometryTransforms, SkewedKinematicsMatchEq7) {
  // moving a distance d along theta changes (x', y') by d (cos xi, sin xi)
  const double tp = deg2rad(121.0);
  const double theta = deg2rad(150.0);
  const Vec2 p{-40.0, 70.0};
  const double d = 2.5;
  const Vec2 q = p + d * unit(theta);
  const Skewed s0 = to_skewed(p.x, p.y, theta, tp);
  const Skewed s1 = to_skewed(q.x, q.y, theta, tp);
  EXPECT_NEAR(s1.x - s0.x, d * std::cos(s0.xi), 1e-12);
  EXPECT_NEAR(s1.y - s0.y, d * std::sin(s0.xi), 1e-12);
  EXPECT_NEAR(s0.xi, deg2rad(29.0), 1e-12);
}

// ---------------------------------------------------------------------------
// The Etoile: frames and corners

TEST(GeometryEtoile, BranchFramesAndCorners) {
  const Roundabout& g = etoile();
  ASSERT_EQ(g.branch_count(), 12);
  EXPECT_DOUBLE_EQ(g.inner_radius(), kRin);
  EXPECT_DOUBLE_EQ(g.outer_radius(), kRout);
  const GeometryDef& def = etoile_def();
  for (int k = 0; k < 12; ++k) {
    const Branch& b = g.branch(k);
    const BranchDef& bd = def.branches[static_cast<size_t>(k)];
    SCOPED_TRACE(bd.name);
    EXPECT_NEAR(wrap_pi(b.angle - deg2rad(bd.angle_deg)), 0.0, 1e-12);
    EXPECT_NEAR(b.a.x, std::cos(deg2rad(bd.angle_deg)), 1e-12);
    EXPECT_NEAR(b.a.y, std::sin(deg2rad(bd.angle_deg)), 1e-12);
    // n is the left normal: unit, orthogonal, counter-clockwise of a
    EXPECT_NEAR(norm(b.n), 1.0, 1e-12);
    EXPECT_NEAR(dot(b.a, b.n), 0.0, 1e-12);
    EXPECT_NEAR(cross(b.a, b.n), 1.0, 1e-12);
    EXPECT_DOUBLE_EQ(b.end_along, kRout + bd.length);
    // corners lie on the outer circle on the branch edges
    const Vec2 ce = kRout * unit(b.entry_corner);
    const Vec2 cx = kRout * unit(b.exit_corner);
    const Vec2 ep = kRout * unit(b.exit_point);
    EXPECT_NEAR(b.lateral(ce), bd.entry_width, 1e-9);
    EXPECT_GT(b.along(ce), 0.0);
    EXPECT_NEAR(b.lateral(cx), -bd.exit_width, 1e-9);
    EXPECT_GT(b.along(cx), 0.0);
    EXPECT_NEAR(b.lateral(ep), -0.5 * bd.exit_width, 1e-9);
    // entry corner counter-clockwise of the axis, exit corner clockwise of it
    EXPECT_NEAR(b.entry_corner - b.angle, std::asin(bd.entry_width / kRout), 1e-12);
    EXPECT_NEAR(b.angle - b.exit_corner, std::asin(bd.exit_width / kRout), 1e-12);
    EXPECT_GT(b.angle - b.exit_point, 0.0);
    EXPECT_LT(b.angle - b.exit_point, b.angle - b.exit_corner);
  }
  // Champs-Elysees by hand: asin(13.92/84) = 0.1664823, asin(6.96/84) = 0.0829522
  const Branch& ce = g.branch(0);
  EXPECT_NEAR(ce.entry_corner, 0.1664823, 1e-7);
  EXPECT_NEAR(ce.exit_corner, -0.1664823, 1e-7);
  EXPECT_NEAR(ce.exit_point, -0.0829522, 1e-7);
  EXPECT_NEAR(ce.n.x, 0.0, 1e-15);
  EXPECT_NEAR(ce.n.y, 1.0, 1e-15);
  // Wagram (90 deg): n = (-1, 0); Iena (301 deg) is stored wrapped: -59 deg
  EXPECT_NEAR(g.branch(3).n.x, -1.0, 1e-15);
  EXPECT_NEAR(g.branch(10).angle, deg2rad(-59.0), 1e-12);
}

TEST(GeometryEtoile, BranchAtAndOnRoad) {
  const Roundabout& g = etoile();
  // ring middle and the island
  for (double phi = 0.0; phi < 360.0; phi += 7.5) {
    EXPECT_EQ(g.branch_at(polar_pt(65.0, phi)), -1);
    EXPECT_TRUE(g.on_road(polar_pt(65.0, phi)));
    EXPECT_TRUE(g.on_road(polar_pt(46.0 + 1e-9, phi)));
    EXPECT_TRUE(g.on_road(polar_pt(83.99, phi)));
    EXPECT_FALSE(g.on_road(polar_pt(45.9, phi)));
    EXPECT_FALSE(g.on_road(polar_pt(20.0, phi)));
  }
  EXPECT_FALSE(g.on_road({0.0, 0.0}));
  EXPECT_EQ(g.branch_at({0.0, 0.0}), -1);
  // inside a branch strip the point is inside the island's lateral band too: still
  // not road, and branch_at is -1 inside the outer circle
  EXPECT_EQ(g.branch_at({30.0, 5.0}), -1);
  EXPECT_FALSE(g.on_road({30.0, 5.0}));
  EXPECT_EQ(g.branch_at({80.0, 5.0}), -1);

  for (int k = 0; k < 12; ++k) {
    const Branch& b = g.branch(k);
    SCOPED_TRACE(b.name);
    const double far = kRout + 10.0;
    // entry half (counter-clockwise side), exit half (clockwise side), the far end
    const Vec2 in_entry = far * b.a + 0.5 * b.entry_width * b.n;
    const Vec2 in_exit = far * b.a - 0.5 * b.exit_width * b.n;
    const Vec2 far_end = (kRout + 64.0) * b.a + 0.9 * b.entry_width * b.n;
    EXPECT_EQ(g.branch_at(in_entry), k);
    EXPECT_EQ(g.branch_at(in_exit), k);
    EXPECT_EQ(g.branch_at(far_end), k);
    EXPECT_TRUE(g.on_road(in_entry));
    EXPECT_TRUE(g.on_road(in_exit));
    // beyond either edge by 5 cm
    const Vec2 past_entry = far * b.a + (b.entry_width + 0.05) * b.n;
    const Vec2 past_exit = far * b.a - (b.exit_width + 0.05) * b.n;
    EXPECT_EQ(g.branch_at(past_entry), -1);
    EXPECT_EQ(g.branch_at(past_exit), -1);
    EXPECT_FALSE(g.on_road(past_entry));
    EXPECT_FALSE(g.on_road(past_exit));
    // up to the edges
    EXPECT_EQ(g.branch_at(far * b.a + (b.entry_width - 1e-9) * b.n), k);
    // the gap to the next branch counter-clockwise, 0.5 m outside the outer circle
    const Branch& nb = g.branch((k + 1) % 12);
    const double mid = b.entry_corner + 0.5 * wrap_2pi(nb.exit_corner - b.entry_corner);
    const Vec2 gap_pt = (kRout + 0.5) * unit(mid);
    EXPECT_EQ(g.branch_at(gap_pt), -1);
    EXPECT_FALSE(g.on_road(gap_pt));
    // just inside the outer circle at the same angle: ring
    EXPECT_TRUE(g.on_road((kRout - 0.01) * unit(mid)));
  }
  // hand-picked: 15 deg, 84.5 m lies between Champs-Elysees (corner 9.54 deg) and
  // Friedland (corner 26.0 deg)
  EXPECT_EQ(g.branch_at(polar_pt(84.5, 15.0)), -1);
  EXPECT_FALSE(g.on_road(polar_pt(84.5, 15.0)));
  EXPECT_EQ(g.branch_at({100.0, 13.9}), 0);
  EXPECT_EQ(g.branch_at({100.0, -13.9}), 0);
  EXPECT_EQ(g.branch_at({100.0, 14.0}), -1);
  EXPECT_EQ(g.branch_at({100.0, -14.0}), -1);
  EXPECT_EQ(g.branch_at({-100.0, 11.0}), 6);  // Grande-Armee exit half (y > 0)
  EXPECT_EQ(g.branch_at({-100.0, -11.0}), 6);
}

// ---------------------------------------------------------------------------
// body_on_road / body_offroad_depth

TEST(GeometryBodyOnRoad, RingAndIsland) {
  const Roundabout& g = etoile();
  // tangential body in the ring middle
  const Body mid = body_at({65.0, -2.1}, 0.5 * kPi);
  EXPECT_TRUE(g.body_on_road(mid));
  EXPECT_DOUBLE_EQ(g.body_offroad_depth(mid), 0.0);

  // heading straight at the centre along +x: the front-edge midpoint is the
  // body's point nearest to the centre
  const Body poke = body_front_at({kRin - 0.1, 0.0}, kPi);
  EXPECT_FALSE(g.body_on_road(poke));
  EXPECT_NEAR(g.body_offroad_depth(poke), 0.1, 1e-9);
  const Body clear = body_front_at({kRin + 0.01, 0.0}, kPi);
  EXPECT_TRUE(g.body_on_road(clear));
  EXPECT_DOUBLE_EQ(g.body_offroad_depth(clear), 0.0);
  const Body deep = body_front_at(polar_pt(kRin - 0.3, 200.0), deg2rad(20.0));
  EXPECT_NEAR(g.body_offroad_depth(deep), 0.3, 1e-9);

  // tangential body whose inner side is 0.2 m inside the island at its rear
  // corner (the body's nearest point to the centre is that corner's foot: the
  // inner side line is at distance r - w/2 from the centre, reached at the rear)
  const Body side = body_at({kRin + 0.5 * kW - 0.2, 0.0}, 0.5 * kPi);
  EXPECT_NEAR(g.body_offroad_depth(side), 0.2, 1e-9);
  EXPECT_FALSE(g.body_on_road(side));

  // tolerance: a 3 cm penetration passes with 5 cm tolerance, fails exactly
  const Body small = body_front_at({kRin - 0.03, 0.0}, kPi);
  EXPECT_NEAR(g.body_offroad_depth(small), 0.03, 1e-9);
  EXPECT_TRUE(g.body_on_road(small, 0.05));
  EXPECT_FALSE(g.body_on_road(small, 0.0));
  EXPECT_FALSE(g.body_on_road(small, 0.02));
}

// body_offroad_depth answers 0 at once for a body well inside the ring annulus
// (every corner inside the outer circle, the disk about its centre clear of the
// island); the two edges of that shortcut still see the least excursion
TEST(GeometryBodyOnRoad, TheAnnulusShortcutMissesNoExcursion) {
  const Roundabout& g = etoile();
  // tangential at the ring's middle: on the road, whatever the angle
  for (double deg = 0.0; deg < 360.0; deg += 7.5)
    EXPECT_DOUBLE_EQ(g.body_offroad_depth(body_at(polar_pt(65.0, deg), deg2rad(deg + 90.0))), 0.0)
        << deg;
  // a corner 0.1 mm beyond the outer circle in the Champs-Elysees / Friedland gap
  // (15 deg), heading radially out: the front corners are the farthest points
  const double r_front = std::sqrt(std::pow(kRout + 1e-4, 2) - 0.25 * kW * kW);
  const Body just_out = body_at(polar_pt(r_front - kL, 15.0), deg2rad(15.0));
  EXPECT_NEAR(g.body_offroad_depth(just_out), 1e-4, 1e-9);
  // the inner side dips 1 cm into the island at its middle while all four corners
  // stay outside R_in (a tangential body whose side's midpoint is nearest the
  // centre): the chord between two corners, not a corner, is off the road
  const double side = kRin - 0.01;  // distance of the inner side's line from the centre
  const Vec2 t = unit(deg2rad(200.0 + 90.0));
  const Vec2 rear = polar_pt(side + 0.5 * kW, 200.0) - 0.5 * kL * t;
  const Body chord = body_at(rear, deg2rad(200.0 + 90.0));
  Vec2 c[4];
  body_corners(chord, c);
  for (const Vec2& q : c) ASSERT_GT(norm(q), kRin);
  EXPECT_NEAR(g.body_offroad_depth(chord), 0.01, 1e-9);
}

TEST(GeometryBodyOnRoad, OuterCircleMouthsAndGaps) {
  const Roundabout& g = etoile();
  // straddling the outer circle inside the Champs-Elysees mouth (entry half):
  // rear inside the ring, front 2.2 m out in the strip
  const Body mouth = body_at({82.0, 5.0}, 0.0);
  EXPECT_TRUE(g.body_on_road(mouth));
  EXPECT_DOUBLE_EQ(g.body_offroad_depth(mouth), 0.0);
  // same in the exit half of Wagram (x > 0 above the ring), heading outbound
  const Body wagram = body_at({5.0, 82.0}, 0.5 * kPi);
  EXPECT_TRUE(g.body_on_road(wagram));
  // straddling the outer circle in the Champs-Elysees / Friedland gap (15 deg),
  // heading radially out: the front corners are the farthest points,
  // sqrt(86.2^2 + 0.85^2) - 84 = 2.204191 m outside the circle; the branch edges
  // are > 8 m away, so that is the distance to the road
  const Body gap = body_at(polar_pt(82.0, 15.0), deg2rad(15.0));
  EXPECT_FALSE(g.body_on_road(gap));
  EXPECT_NEAR(g.body_offroad_depth(gap), std::hypot(86.2, 0.85) - kRout, 1e-9);
  EXPECT_NEAR(g.body_offroad_depth(gap), 2.204191, 1e-6);
  // tangential body centred at r = 83.10 in that gap: outer corners at
  // sqrt(83.95^2 + 2.1^2) = 83.9763 < 84, on the road; centred at 83.15 they are
  // at 84.0263, off it by 0.0263
  const double t15 = deg2rad(105.0);
  const Body inside = body_at(polar_pt(83.10, 15.0) - 2.1 * unit(t15), t15);
  EXPECT_TRUE(g.body_on_road(inside));
  const Body outside = body_at(polar_pt(83.15, 15.0) - 2.1 * unit(t15), t15);
  EXPECT_FALSE(g.body_on_road(outside));
  EXPECT_NEAR(g.body_offroad_depth(outside), std::hypot(84.0, 2.1) - kRout, 1e-9);

  // far out in the strip; crossing the entry edge (y = 13.92) by 0.2 m, the exit
  // edge (y = -13.92) by 0.15 m
  const Body strip = body_at({120.0, 5.0}, kPi);
  EXPECT_TRUE(g.body_on_road(strip));
  EXPECT_DOUBLE_EQ(g.body_offroad_depth(strip), 0.0);
  const Body over_entry = body_at({124.2, 13.92 + 0.2 - 0.5 * kW}, kPi);
  EXPECT_FALSE(g.body_on_road(over_entry));
  EXPECT_NEAR(g.body_offroad_depth(over_entry), 0.2, 1e-9);
  const Body over_exit = body_at({120.0, -13.92 - 0.15 + 0.5 * kW}, 0.0);
  EXPECT_FALSE(g.body_on_road(over_exit));
  EXPECT_NEAR(g.body_offroad_depth(over_exit), 0.15, 1e-9);
  const Body along_edge = body_at({120.0, 13.92 - 0.5 * kW - 0.001}, 0.0);
  EXPECT_TRUE(g.body_on_road(along_edge));
  // every branch: a body 20 m out in each half is on the road, one crossing each
  // side edge by 0.25 m is off it by 0.25 m
  for (int k = 0; k < 12; ++k) {
    const Branch& b = g.branch(k);
    SCOPED_TRACE(b.name);
    const Vec2 base = (kRout + 20.0) * b.a;
    const Body e = body_at(base + 0.5 * b.entry_width * b.n, b.angle + kPi);
    const Body x = body_at(base - 0.5 * b.exit_width * b.n, b.angle);
    EXPECT_TRUE(g.body_on_road(e));
    EXPECT_TRUE(g.body_on_road(x));
    const Body e_out = body_at(base + (b.entry_width + 0.25 - 0.5 * kW) * b.n, b.angle);
    const Body x_out = body_at(base - (b.exit_width + 0.25 - 0.5 * kW) * b.n, b.angle);
    EXPECT_NEAR(g.body_offroad_depth(e_out), 0.25, 1e-9);
    EXPECT_NEAR(g.body_offroad_depth(x_out), 0.25, 1e-9);
  }
}

// the concave (reflex) corner of the road where the Champs-Elysees entry edge
// y = 13.92 meets the outer circle, at q_in = (sqrt(84^2 - 13.92^2), 13.92)
TEST(GeometryBodyOnRoad, ConcaveCornerBodyVertex) {
  const Roundabout& g = etoile();
  const double xc = std::sqrt(kRout * kRout - 13.92 * 13.92);  // 82.8386
  // body along the branch, front-left corner 1 cm beyond the edge line and 5 cm
  // beyond the circle's x at that height: that vertex is in the gap, depth
  // min(radial, edge) = 0.01 m (edge distance; the radial one is larger)
  const double ylft = 13.92 + 0.01;
  const double xf = std::sqrt(kRout * kRout - ylft * ylft) + 0.05;
  const Body cross_in = body_at({xf - kL, ylft - 0.5 * kW}, 0.0);
  EXPECT_FALSE(g.body_on_road(cross_in));
  EXPECT_NEAR(g.body_offroad_depth(cross_in), 0.01, 1e-6);
  // same body 1 mm on the road side of the edge line: its front-left corner is
  // beyond the circle but inside the strip
  const Body touch = body_at({xf - kL, 13.92 - 0.001 - 0.5 * kW}, 0.0);
  EXPECT_TRUE(g.body_on_road(touch));
  EXPECT_DOUBLE_EQ(g.body_offroad_depth(touch), 0.0);
  // body heading -30 deg whose left side passes 1 mm from q_in on the road side
  // (its rear part inside the circle, its front part in the strip)
  const double h = deg2rad(-30.0);
  const Vec2 nl = perp(unit(h));
  const Vec2 qin{xc, 13.92};
  const Body tilted = body_at(qin - 0.001 * nl - 2.1 * unit(h) - 0.5 * kW * nl, h);
  EXPECT_TRUE(g.body_on_road(tilted));
  EXPECT_DOUBLE_EQ(g.body_offroad_depth(tilted), 0.0);
}

TEST(GeometryBodyOnRoad, ConcaveCornerBodySide) {
  // known issue: body_offroad_depth takes min(radial, edge distance) only at the
  // vertices of the body clipped to each gap wedge. When the body's SIDE (not a
  // vertex) crosses the reflex corner q_in, every clipped vertex outside the circle
  // lies on the edge line (edge distance 0) and the depth comes out 0, although
  // part of the body is in the gap. Case: heading -40 deg, left side's midpoint at
  // q_in + 1.7 * n_left = (83.9313, 15.2223): 1.3006 m outside the circle and
  // 1.3023 m beyond the edge line y = 13.92, i.e. 1.30 m off the road.
  // Expected body_on_road false / depth >= 1.30; got true / 0.
  const Roundabout& g = etoile();
  const double xc = std::sqrt(kRout * kRout - 13.92 * 13.92);
  const double h = deg2rad(-40.0);
  const Vec2 nl = perp(unit(h));
  const Vec2 qin{xc, 13.92};
  const Vec2 side_mid = qin + 1.7 * nl;
  ASSERT_FALSE(g.on_road(side_mid));  // a point of the body is off the road
  EXPECT_NEAR(norm(side_mid) - kRout, 1.3006, 1e-4);
  EXPECT_NEAR(side_mid.y - 13.92, 1.3023, 1e-4);
  const Body b = body_at(side_mid - 2.1 * unit(h) - 0.5 * kW * nl, h);
  EXPECT_FALSE(g.body_on_road(b));
  EXPECT_GE(g.body_offroad_depth(b), 1.30);
  // 1 cm across the corner also goes unseen
  const Body small =
      body_at(qin + 0.01 * nl - 2.1 * unit(deg2rad(-30.0)) - 0.5 * kW * nl, deg2rad(-30.0));
  EXPECT_FALSE(g.body_on_road(small));
}

// ---------------------------------------------------------------------------
// brute force: sample the body, compare with a lower bound of the distance to
// the road (exact in the island; in the gaps min of the radial distance and the
// distance to each branch's rectangle, which is <= the distance to the road)

double distance_lower_bound(const Roundabout& g, Vec2 q) {
  const double r = norm(q);
  if (r < g.inner_radius()) return g.inner_radius() - r;
  if (r <= g.outer_radius()) return 0.0;
  if (g.branch_at(q) >= 0) return 0.0;
  double d = r - g.outer_radius();
  for (const Branch& b : g.branches()) {
    const double dx = std::max(0.0, -b.along(q));
    const double dy = std::max({0.0, b.lateral(q) - b.entry_width, -b.exit_width - b.lateral(q)});
    d = std::min(d, std::hypot(dx, dy));
  }
  return d;
}

double sampled_depth(const Roundabout& g, const Body& b) {
  const Vec2 h = unit(b.theta);
  const Vec2 n = perp(h);
  double best = 0.0;
  constexpr int kNl = 84;
  constexpr int kNw = 34;
  for (int i = 0; i <= kNl; ++i) {
    for (int j = 0; j <= kNw; ++j) {
      const Vec2 q =
          b.p + (b.length * i / kNl) * h + (b.width * (static_cast<double>(j) / kNw - 0.5)) * n;
      best = std::max(best, distance_lower_bound(g, q));
    }
  }
  return best;
}

// random bodies around every entry and exit corner of the Etoile
struct CornerSweep {
  int bodies = 0;
  int misclassified = 0;  // off the road by sampling, body_on_road says on it
  double worst_misclassified = 0.0;
  int underestimated = 0;  // flagged off the road, but depth below the sampled one
  double worst_shortfall = 0.0;
};

CornerSweep sweep_corners(const Roundabout& g) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> off(-3.0, 3.0);
  std::uniform_real_distribution<double> ang(-kPi, kPi);
  CornerSweep out;
  for (const Branch& br : g.branches()) {
    for (const double corner : {br.entry_corner, br.exit_corner}) {
      for (int i = 0; i < 60; ++i) {
        const double theta = ang(rng);
        const Vec2 centre = kRout * unit(corner) + Vec2{off(rng), off(rng)};
        const Body b = body_at(centre - 0.5 * kL * unit(theta), theta);
        const double sampled = sampled_depth(g, b);
        const double code = g.body_offroad_depth(b);
        ++out.bodies;
        EXPECT_EQ(g.body_on_road(b), code <= 0.0);
        if (sampled > 1e-9 && code <= 0.0) {
          ++out.misclassified;
          out.worst_misclassified = std::max(out.worst_misclassified, sampled);
        } else if (code < sampled - 1e-9) {
          ++out.underestimated;
          out.worst_shortfall = std::max(out.worst_shortfall, sampled - code);
        }
        // never reports a body off the road that sampling (to its resolution) finds on it
        if (sampled <= 0.0) {
          EXPECT_LE(code, 0.01);
        }
      }
    }
  }
  return out;
}

TEST(GeometryBodyOnRoad, RandomBodiesAtReflexCornersClassification) {
  const CornerSweep s = sweep_corners(etoile());
  EXPECT_EQ(s.bodies, 1440);
  EXPECT_EQ(s.misclassified, 0);
}

TEST(GeometryBodyOnRoad, RandomBodiesAtReflexCornersDepth) {
  const CornerSweep s = sweep_corners(etoile());
  EXPECT_EQ(s.underestimated, 0);
}

TEST(GeometryBodyOnRoad, ConcaveCornerDepthOnASide) {
  // known issue, same root cause as ConcaveCornerBodySide: near Marceau's entry
  // corner (-26.19 deg), a body (p = (77.052563, -34.190188), theta = -1.346153 rad)
  // has corners 3.541 m out / 0.914 m beyond the entry edge and 0.980 m out / 3.931
  // m beyond it. The point of its left side 2.23 m ahead of the rear,
  // (78.3780, -36.1748), is 2.3234 m outside the outer circle and 2.3293 m beyond
  // the edge (lateral 9.659 vs 7.33): >= 2.32 m from the road. Expected depth
  // >= 2.32; got 0.9796 (the best corner).
  const Roundabout& g = etoile();
  const Body b = body_at({77.052563, -34.190188}, -1.346153);
  const Branch& m = g.branch(11);
  const Vec2 q = b.p + 2.23 * unit(b.theta) + 0.5 * kW * perp(unit(b.theta));
  EXPECT_NEAR(norm(q) - kRout, 2.3234, 1e-4);
  EXPECT_NEAR(m.lateral(q) - m.entry_width, 2.3293, 1e-4);
  EXPECT_FALSE(g.body_on_road(b));  // the classification is right here
  EXPECT_GE(sampled_depth(g, b), 2.3);
  EXPECT_GE(g.body_offroad_depth(b), 2.32);
}

// ---------------------------------------------------------------------------
// other branch layouts: gaps wider than 180 deg and a single branch

GeometryDef layout(const std::vector<double>& angles_deg) {
  GeometryDef d;
  d.inner_radius = kRin;
  d.outer_radius = kRout;
  for (double a : angles_deg) {
    BranchDef b;
    b.name = "branch";
    b.angle_deg = a;
    b.entry_width = 8.0;
    b.exit_width = 6.0;
    d.branches.push_back(b);
  }
  return d;
}

void check_gap_everywhere(const Roundabout& g, double from_deg, double to_deg) {
  // a radially outward body straddling the outer circle at every degree of the gap
  // is 2.204191 m off the road (front corners), a tangential one in the ring is on it
  for (double a = from_deg; a <= to_deg; a += 1.0) {
    SCOPED_TRACE(a);
    const Body out = body_at(polar_pt(82.0, a), deg2rad(a));
    EXPECT_FALSE(g.body_on_road(out));
    EXPECT_NEAR(g.body_offroad_depth(out), std::hypot(86.2, 0.85) - kRout, 1e-9);
    const Body ring = body_at(polar_pt(70.0, a), deg2rad(a) + 0.5 * kPi);
    EXPECT_TRUE(g.body_on_road(ring));
    EXPECT_FALSE(g.on_road(polar_pt(84.2, a)));
    EXPECT_EQ(g.branch_at(polar_pt(84.2, a)), -1);
    // a body fully outside (radially 10 m out): at least as deep as sampling finds
    const Body far = body_at(polar_pt(94.0, a), deg2rad(a));
    const double d = g.body_offroad_depth(far);
    EXPECT_GE(d, sampled_depth(g, far) - 1e-9);
    EXPECT_GE(d, 2.0);
  }
}

TEST(GeometryOtherLayouts, ThreeBranchesWithAWideGap) {
  // branches at 0, 40, 80 deg: the gap from 80 deg round to 360 deg is ~270 deg
  const Roundabout g(layout({0.0, 40.0, 80.0}));
  ASSERT_EQ(g.branch_count(), 3);
  for (int k = 0; k < 3; ++k) {
    const Branch& b = g.branch(k);
    EXPECT_EQ(g.branch_at((kRout + 10.0) * b.a + 4.0 * b.n), k);
    EXPECT_EQ(g.branch_at((kRout + 10.0) * b.a - 3.0 * b.n), k);
    EXPECT_TRUE(g.body_on_road(body_at((kRout - 2.0) * b.a + 4.0 * b.n, b.angle)));
    EXPECT_TRUE(g.body_on_road(body_at((kRout + 20.0) * b.a - 3.0 * b.n, b.angle)));
    EXPECT_NEAR(
        g.body_offroad_depth(body_at((kRout + 20.0) * b.a + (8.0 + 0.4 - 0.5 * kW) * b.n, b.angle)),
        0.4, 1e-9);
    EXPECT_NEAR(
        g.body_offroad_depth(body_at((kRout + 20.0) * b.a - (6.0 + 0.4 - 0.5 * kW) * b.n, b.angle)),
        0.4, 1e-9);
  }
  // the wide gap: from past the 80-deg branch's entry corner (80 + 5.46 deg) to
  // before the 0-deg branch's exit corner (-4.10 deg)
  check_gap_everywhere(g, 88.0, 353.0);
  // the narrow gaps
  check_gap_everywhere(g, 8.0, 33.0);
  check_gap_everywhere(g, 48.0, 73.0);
}

TEST(GeometryOtherLayouts, SingleBranch) {
  const Roundabout g(layout({90.0}));
  ASSERT_EQ(g.branch_count(), 1);
  EXPECT_EQ(g.branch_at({-4.0, 100.0}), 0);  // entry half: counter-clockwise side, x < 0
  EXPECT_EQ(g.branch_at({3.0, 100.0}), 0);
  EXPECT_EQ(g.branch_at({-8.5, 100.0}), -1);
  EXPECT_EQ(g.branch_at({6.5, 100.0}), -1);
  EXPECT_TRUE(g.body_on_road(body_at({-4.0, 82.0}, 0.5 * kPi)));
  EXPECT_TRUE(g.body_on_road(body_at({3.0, 120.0}, 0.5 * kPi)));
  EXPECT_NEAR(g.body_offroad_depth(body_at({-8.0 - 0.3 + 0.5 * kW, 120.0}, 0.5 * kPi)), 0.3, 1e-9);
  EXPECT_NEAR(g.body_offroad_depth(body_at({6.0 + 0.3 - 0.5 * kW, 120.0}, 0.5 * kPi)), 0.3, 1e-9);
  // all the way round: the gap covers ~350 deg, from 95.5 deg to 444 deg (= 84 deg)
  check_gap_everywhere(g, 97.0, 443.0);
}

// D70: the branches a convex polygon meets, and on_road with only those tried,
// give on_road's answer at every point inside the polygon
TEST(Geometry, OnRoadAmongTheBranchesMetIsOnRoad) {
  const Roundabout& g = etoile();
  std::mt19937_64 rng(70);
  std::uniform_real_distribution<double> r(0.0, 200.0), phi(-kPi, kPi), u(0.0, 1.0);
  int off_ring = 0, masked_out = 0;
  for (int trial = 0; trial < 400; ++trial) {
    const Body rect{r(rng) * unit(phi(rng)), phi(rng), 80.0, 10.0};
    Vec2 c[4];
    body_corners(rect, c);
    const std::uint64_t mask = g.branches_meeting(c, 4, 1e-3);
    masked_out += std::popcount(mask) < g.branch_count();
    const Vec2 h = unit(rect.theta);
    const Vec2 n = perp(h);
    for (int k = 0; k < 50; ++k) {
      const Vec2 p = rect.p + u(rng) * rect.length * h + (u(rng) - 0.5) * rect.width * n;
      EXPECT_EQ(g.on_road_among(p, mask), g.on_road(p));
      off_ring += dot(p, p) > g.outer_radius() * g.outer_radius();
    }
    // every branch tried: on_road itself
    EXPECT_EQ(g.on_road_among(rect.p, ~std::uint64_t{0}), g.on_road(rect.p));
  }
  EXPECT_GT(off_ring, 5000);
  EXPECT_GT(masked_out, 300);
}

TEST(GeometryMedianDepth, HowFarABodyOnABranchReachesIntoTheOtherHalf) {
  // D78: the braking-path guard treats a branch median as a road edge
  const Roundabout& g = etoile();
  const Branch& b = g.branch(0);
  const double along = kRout + 20.0;
  // an inbound body 0.5 m clear of the median in the entry half reaches nowhere
  const Vec2 in_half = along * b.a + (0.5 + 0.5 * kW) * b.n;
  EXPECT_DOUBLE_EQ(median_depth(g, 0, true, body_at(in_half, b.angle + kPi)), 0.0);
  // centred 0.3 m on the exit side of the median: its far side is 0.3 + w/2 across
  const Vec2 across = along * b.a - 0.3 * b.n;
  EXPECT_NEAR(median_depth(g, 0, true, body_at(across, b.angle + kPi)), 0.3 + 0.5 * kW, 1e-9);
  // the same body leaving (outbound) reaches w/2 - 0.3 into the entry half
  EXPECT_NEAR(median_depth(g, 0, false, body_at(across, b.angle)), 0.5 * kW - 0.3, 1e-9);
  // inside the outer circle the median bounds nothing
  const Vec2 on_ring = (kRout - 10.0) * b.a - 0.3 * b.n;
  EXPECT_DOUBLE_EQ(median_depth(g, 0, true, body_at(on_ring, b.angle + kPi)), 0.0);
}

}  // namespace
}  // namespace lanefree
