// Exact body-overlap test (decisions.md D2) and the (39) pre-filter.
#include "lanefree/collision.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "lanefree/math.hpp"

namespace lanefree {
namespace {

constexpr double kL = 4.2;
constexpr double kW = 1.7;

Body body(double x, double y, double theta, double length = kL, double width = kW) {
  return Body{Vec2{x, y}, theta, length, width};
}

// body placed by its centre rather than its rear-edge midpoint
Body centred(double cx, double cy, double theta, double length = kL, double width = kW) {
  return body(cx - 0.5 * length * std::cos(theta), cy - 0.5 * length * std::sin(theta), theta,
              length, width);
}

// appendix a's test: is point q strictly inside body b
bool point_inside(const Body& b, Vec2 q) {
  const Vec2 d = q - b.p;
  const double s = dot(d, unit(b.theta));
  const double t = dot(d, perp(unit(b.theta)));
  return s > 0.0 && s < b.length && std::abs(t) < 0.5 * b.width;
}

bool any_vertex_inside(const Body& a, const Body& b) {
  Vec2 c[4];
  body_corners(a, c);
  for (const Vec2& q : c) {
    if (point_inside(b, q)) return true;
  }
  return false;
}

// rigid motion: rotate by r about the origin, then translate by t
Body moved(const Body& b, double r, Vec2 t) {
  const Vec2 e = unit(r);
  const Vec2 p{e.x * b.p.x - e.y * b.p.y + t.x, e.y * b.p.x + e.x * b.p.y + t.y};
  return Body{p, b.theta + r, b.length, b.width};
}

// a body of heading phi whose rearmost point (smallest x) lies at
// (kL + gap, 0): on the front edge of body(0, 0, 0), gap beyond it
Body ahead_of_front(double phi, double gap) {
  Vec2 c[4];
  body_corners(body(0, 0, phi), c);
  Vec2 q = c[0];
  for (const Vec2& v : c) {
    if (v.x < q.x) q = v;
  }
  return body(kL + gap - q.x, -q.y, phi);
}

void expect_pair(const Body& a, const Body& b, bool overlap) {
  EXPECT_EQ(bodies_overlap(a, b), overlap);
  EXPECT_EQ(bodies_overlap(b, a), overlap);
  EXPECT_EQ(collide(a, b), overlap);
  EXPECT_EQ(collide(b, a), overlap);
  EXPECT_EQ(overlap_depth(a, b) > 0.0, overlap);
  EXPECT_EQ(overlap_depth(a, b), overlap_depth(b, a));
}

TEST(Collision, NoCollisionDistanceIsEq39) {
  EXPECT_NEAR(no_collision_distance(4.2, 1.7), std::sqrt(4.0 * 4.2 * 4.2 + 1.7 * 1.7), 1e-15);
  EXPECT_NEAR(no_collision_distance(3.0, 0.0), 6.0, 1e-15);
  // twice the distance from the rear-edge midpoint to a front corner
  EXPECT_NEAR(no_collision_distance(kL, kW), 2.0 * std::hypot(kL, 0.5 * kW), 1e-14);
}

TEST(Collision, Disjoint) {
  expect_pair(body(0, 0, 0), body(10, 0, 0), false);   // one behind the other
  expect_pair(body(0, 0, 0), body(0, 2.0, 0), false);  // side by side, 0.3 m gap
  expect_pair(body(0, 0, 0), body(5, 3, 1.0), false);
  expect_pair(body(0, 0, 0), body(100, -50, 2.0), false);  // rejected by (39)
}

TEST(Collision, ClearlyOverlapping) {
  expect_pair(body(0, 0, 0), body(2.0, 0.5, 0), true);
  expect_pair(body(0, 0, 0), body(3.0, -1.0, 0.8), true);
  expect_pair(body(0, 0, 0), body(1.0, 0.0, kPi), true);  // head-on
  // the depth along the lateral axis: 1.7 - 1.0 = 0.7 m
  EXPECT_NEAR(overlap_depth(body(0, 0, 0), body(0.5, 1.0, 0)), 0.7, 1e-12);
  // or along the longitudinal axis when that is smaller: 4.2 - 4.0 = 0.2 m
  EXPECT_NEAR(overlap_depth(body(0, 0, 0), body(4.0, 0.1, 0)), 0.2, 1e-12);
}

TEST(Collision, PlusSignCrossingIsDetected) {
  // D2: two bodies crossing at right angles through a common centre, the
  // long one narrower than the other is long, so no corner lies in the other
  for (double rot : {0.0, 0.3, 1.0, 2.5, -1.9}) {
    const Body a = centred(7.0, -3.0, rot);
    const Body b = centred(7.0, -3.0, rot + kPi / 2.0);
    EXPECT_FALSE(any_vertex_inside(a, b));
    EXPECT_FALSE(any_vertex_inside(b, a));
    expect_pair(a, b, true);
    EXPECT_NEAR(overlap_depth(a, b), kW, 1e-12);  // pushing one out sideways: w
  }
}

TEST(Collision, TouchingAlongAnEdgeIsNotACollision) {
  // side by side, sharing the long edge y = 0.85
  expect_pair(body(0, 0, 0), body(0, kW, 0), false);
  expect_pair(body(0, 0, 0), body(1.3, kW, 0), false);  // shifted along it
  // nose to tail, sharing the short edge x = 4.2
  expect_pair(body(0, 0, 0), body(kL, 0, 0), false);
  // and rotated as a whole
  for (double rot : {0.4, 1.1, -2.2, kPi / 3.0}) {
    const Vec2 n = perp(unit(rot));
    expect_pair(body(2, 3, rot), body(2 + kW * n.x, 3 + kW * n.y, rot), false);
    // a hair further in is a collision
    const double in = kW - 1e-6;
    expect_pair(body(2, 3, rot), body(2 + in * n.x, 3 + in * n.y, rot), true);
  }
  // a perpendicular body whose side lies on the front edge
  expect_pair(body(0, 0, 0), centred(kL + 0.5 * kW, 0.3, kPi / 2.0), false);
}

TEST(Collision, TouchingAtACornerIsNotACollision) {
  // diagonal neighbour: front-left corner of a == rear-right corner of b
  expect_pair(body(0, 0, 0), body(kL, kW, 0), false);
  // a corner of a 45-degree body resting on the middle of the front edge
  expect_pair(body(0, 0, 0), ahead_of_front(kPi / 4.0, 0.0), false);
  expect_pair(body(0, 0, 0), ahead_of_front(kPi / 4.0, -1e-6), true);
  expect_pair(body(0, 0, 0), ahead_of_front(kPi / 4.0, 1e-6), false);
}

TEST(Collision, NestedAndIdentical) {
  expect_pair(body(0, 0, 0), body(0, 0, 0), true);
  expect_pair(body(3, 4, 1.2), body(3, 4, 1.2), true);
  // small body strictly inside a large one: no edge crosses, no separation
  expect_pair(centred(0, 0, 0.5, 10.0, 6.0), centred(0.2, 0.1, 1.3, 2.0, 1.0), true);
  EXPECT_NEAR(overlap_depth(body(0, 0, 0), body(0, 0, 0)), kW, 1e-12);
}

TEST(Collision, RotatedAtManyAngles) {
  // b turned by phi, its point nearest to a just beyond / just within a's
  // front edge; then the whole pair moved rigidly, which must change nothing
  for (int i = 0; i < 72; ++i) {
    const double phi = kTwoPi * i / 72.0;
    const double r = 0.37 * i;
    const Vec2 t{3.0 * i - 100.0, 50.0 - 2.0 * i};
    for (double gap : {1e-6, 0.0, -1e-6, -0.5}) {
      const Body a = body(0, 0, 0);
      const Body b = ahead_of_front(phi, gap);
      const bool ov = gap < 0.0;
      expect_pair(a, b, ov);
      expect_pair(moved(a, r, t), moved(b, r, t), ov);
    }
  }
}

TEST(Collision, PreFilterKeepsFig18WorstCase) {
  // fig. 18: two bodies nose to nose touching front corner to front corner,
  // their reference points D_NC apart on the line through that corner. b is a
  // rotated by pi about a's front-left corner
  const double dnc = no_collision_distance(kL, kW);
  for (double rot : {0.0, 0.6, 2.0, -2.7}) {
    const Body a = body(1.0, -2.0, rot);
    Vec2 c[4];
    body_corners(a, c);
    const Vec2 corner = c[2];
    const Vec2 along = corner - a.p;
    const Vec2 u = (1.0 / norm(along)) * along;
    const Body touching{a.p + 2.0 * along, rot + kPi, kL, kW};
    EXPECT_NEAR(norm(touching.p - a.p), dnc, 1e-12);
    expect_pair(a, touching, false);
    // slightly less than D_NC apart: a real (tiny) overlap the pre-filter
    // must not throw away
    const Body closer{touching.p - 1e-6 * u, rot + kPi, kL, kW};
    EXPECT_LT(norm(closer.p - a.p), dnc);
    expect_pair(a, closer, true);
    // slightly more: apart
    const Body further{touching.p + 1e-6 * u, rot + kPi, kL, kW};
    expect_pair(a, further, false);
  }
}

TEST(Collision, CollideAgreesWithExactTestOnRandomPairs) {
  std::mt19937_64 rng(20240521);
  std::uniform_real_distribution<double> pos(-6.0, 6.0);
  std::uniform_real_distribution<double> ang(-kPi, kPi);
  std::uniform_real_distribution<double> len(3.5, 5.5);
  std::uniform_real_distribution<double> wid(1.5, 2.2);
  int hits = 0;
  int near_misses = 0;
  const int n = 5000;
  for (int i = 0; i < n; ++i) {
    const Body a = body(pos(rng), pos(rng), ang(rng), len(rng), wid(rng));
    const Body b = body(pos(rng), pos(rng), ang(rng), len(rng), wid(rng));
    const bool ov = bodies_overlap(a, b);
    ASSERT_EQ(collide(a, b), ov) << i;
    ASSERT_EQ(collide(b, a), ov) << i;
    ASSERT_EQ(bodies_overlap(b, a), ov) << i;
    const double d = overlap_depth(a, b);
    ASSERT_EQ(d, overlap_depth(b, a)) << i;
    ASSERT_EQ(d > 0.0, ov) << i;
    ASSERT_GE(d, 0.0);
    // a vertex inside the other implies overlap (the converse fails: the plus sign, D2)
    if (any_vertex_inside(a, b) || any_vertex_inside(b, a)) {
      ASSERT_TRUE(ov) << i;
    }
    if (ov) ++hits;
    if (!ov && norm(b.p - a.p) < no_collision_distance(5.5, 2.2)) ++near_misses;
  }
  // the sample exercises both outcomes and the exact test behind the filter
  EXPECT_GT(hits, n / 10);
  EXPECT_GT(near_misses, n / 10);
}

TEST(Collision, RandomOverlapIsConfirmedByPointSampling) {
  // independent check of the sat: a point strictly inside both bodies exists
  // iff they overlap (sampled on a fine grid for clear-cut cases)
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> pos(-4.0, 4.0);
  std::uniform_real_distribution<double> ang(-kPi, kPi);
  int checked = 0;
  for (int i = 0; i < 300; ++i) {
    const Body a = body(pos(rng), pos(rng), ang(rng));
    const Body b = body(pos(rng), pos(rng), ang(rng));
    const double depth = overlap_depth(a, b);
    bool common = false;
    for (int s = 0; s <= 120 && !common; ++s) {
      for (int t = 0; t <= 40 && !common; ++t) {
        const Vec2 q = a.p + (kL * s / 120.0) * unit(a.theta) +
                       (kW * (t / 40.0 - 0.5)) * perp(unit(a.theta));
        common = point_inside(b, q);
      }
    }
    // skip grazing pairs the grid cannot resolve
    if (depth > 0.0 && depth < 0.1) continue;
    ++checked;
    EXPECT_EQ(common, depth > 0.0) << i;
  }
  EXPECT_GT(checked, 200);
}

// the overlap test with the headings' unit vectors given is the same test
TEST(Collision, GivenHeadingsGiveTheSameOverlap) {
  std::mt19937_64 rng(70);
  std::uniform_real_distribution<double> pos(-6.0, 6.0), th(-kPi, kPi);
  int overlapping = 0;
  for (int k = 0; k < 2000; ++k) {
    const Body a{{pos(rng), pos(rng)}, th(rng), 4.2, 1.7};
    const Body b{{pos(rng), pos(rng)}, th(rng), 4.2, 1.7};
    const bool plain = bodies_overlap(a, b);
    EXPECT_EQ(plain, bodies_overlap(a, unit(a.theta), b, unit(b.theta)));
    const Body ga = grown_body(a, 0.05);
    EXPECT_EQ(ga.p.x, grown_body(a, unit(a.theta), 0.05).p.x);
    EXPECT_EQ(ga.p.y, grown_body(a, unit(a.theta), 0.05).p.y);
    overlapping += plain;
  }
  EXPECT_GT(overlapping, 200);
  EXPECT_LT(overlapping, 1800);
}

}  // namespace
}  // namespace lanefree
