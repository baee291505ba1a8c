#include "lanefree/collision.hpp"

#include <algorithm>
#include <cmath>

namespace lanefree {

namespace {

struct Interval {
  double lo, hi;
};

Interval project(const Vec2 corners[4], Vec2 axis) {
  Interval r{dot(corners[0], axis), dot(corners[0], axis)};
  for (int i = 1; i < 4; ++i) {
    const double d = dot(corners[i], axis);
    r.lo = std::min(r.lo, d);
    r.hi = std::max(r.hi, d);
  }
  return r;
}

// sat: two convex polygons are disjoint iff some edge normal separates them;
// a rectangle has two distinct edge normals, so four axes in all. returns the
// smallest interval overlap over those axes (negative or small when separated).
// unlike the vertex-in-rectangle test of appendix a, this also sees two
// bodies crossing like a plus sign (decisions.md D2)
double min_axis_overlap(const Body& a, Vec2 ha, const Body& b, Vec2 hb) {
  // shift to the midpoint of the reference points: keeps the numbers small far
  // from the origin, and a + b is commutative so the result is symmetric
  const Vec2 o = 0.5 * (a.p + b.p);
  Body ra = a;
  Body rb = b;
  ra.p = a.p - o;
  rb.p = b.p - o;
  Vec2 ca[4];
  Vec2 cb[4];
  body_corners(ra, ha, ca);
  body_corners(rb, hb, cb);
  const Vec2 axes[4] = {ha, perp(ha), hb, perp(hb)};
  double best = INFINITY;
  for (const Vec2& ax : axes) {
    const Interval ia = project(ca, ax);
    const Interval ib = project(cb, ax);
    best = std::min(best, std::min(ia.hi, ib.hi) - std::max(ia.lo, ib.lo));
  }
  return best;
}

// largest distance from the rear-edge midpoint to any point of the body: the
// front corners
double reach(const Body& b) { return std::hypot(b.length, 0.5 * b.width); }

}  // namespace

double no_collision_distance(double length, double width) {
  return std::sqrt(4.0 * length * length + width * width);  // (39)
}

// each heading's cosine and sine once: the same values as unit() each time
double min_axis_overlap(const Body& a, const Body& b) {
  return min_axis_overlap(a, unit(a.theta), b, unit(b.theta));
}

bool bodies_overlap(const Body& a, const Body& b) {
  return min_axis_overlap(a, b) > kContactTolerance;
}

bool bodies_overlap(const Body& a, Vec2 ha, const Body& b, Vec2 hb) {
  return min_axis_overlap(a, ha, b, hb) > kContactTolerance;
}

double overlap_depth(const Body& a, const Body& b) {
  const double d = min_axis_overlap(a, b);
  return d > kContactTolerance ? d : 0.0;
}

bool collide(const Body& a, const Body& b) {
  // (39) pre-filter: beyond the sum of the reaches (= D_NC for equal bodies,
  // the Fig. 18 front-corner contact) the bodies are strictly apart. the
  // tolerance keeps rounding in this bound from rejecting a real overlap
  const double bound = reach(a) + reach(b) + kContactTolerance;
  const Vec2 d = b.p - a.p;
  if (dot(d, d) > bound * bound) return false;
  return bodies_overlap(a, b);
}

}  // namespace lanefree
