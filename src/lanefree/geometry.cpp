#include "lanefree/geometry.hpp"

#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <numeric>

namespace lanefree {

Polar to_polar(double x, double y, double theta) {
  // (4) r, phi and the deviation s from the circular angle phi + pi/2
  Polar q;
  q.r = std::hypot(x, y);
  q.phi = std::atan2(y, x);
  q.s = wrap_pi(theta - (q.phi + 0.5 * kPi));
  return q;
}

Skewed to_skewed(double x, double y, double theta, double theta_p) {
  // (6) rotate into the skewed path's frame; (7) xi = theta - theta'
  const double c = std::cos(theta_p);
  const double s = std::sin(theta_p);
  return {x * c + y * s, y * c - x * s, wrap_pi(theta - theta_p)};
}

Vec2 from_skewed(double xs, double ys, double theta_p) {
  const double c = std::cos(theta_p);
  const double s = std::sin(theta_p);
  return {xs * c - ys * s, xs * s + ys * c};
}

Roundabout::Roundabout(const GeometryDef& def) : r_in_(def.inner_radius), r_out_(def.outer_radius) {
  assert(r_in_ > 0.0 && r_out_ > r_in_);
  for (const BranchDef& bd : def.branches) {
    Branch b;
    b.name = bd.name;
    b.angle = wrap_pi(deg2rad(bd.angle_deg));
    b.a = unit(b.angle);
    b.n = perp(b.a);
    b.entry_width = bd.entry_width;
    b.exit_width = bd.exit_width;
    b.length = bd.length;
    b.end_along = r_out_ + bd.length;
    b.entry_corner = b.angle + std::asin(bd.entry_width / r_out_);
    b.exit_corner = b.angle - std::asin(bd.exit_width / r_out_);
    b.exit_point = b.angle - std::asin(0.5 * bd.exit_width / r_out_);
    branches_.push_back(b);
  }

  // gaps between consecutive mouths (counter-clockwise order), split into convex
  // wedges of at most ~60 degrees so every wedge is a proper two-half-plane cone
  std::vector<int> order(branches_.size());
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int i, int j) {
    return wrap_2pi(branches_[static_cast<size_t>(i)].angle) <
           wrap_2pi(branches_[static_cast<size_t>(j)].angle);
  });
  const size_t nb = order.size();
  for (size_t i = 0; i < nb; ++i) {
    const Branch& k = branches_[static_cast<size_t>(order[i])];
    const Branch& k2 = branches_[static_cast<size_t>(order[(i + 1) % nb])];
    const double start = k.entry_corner;
    double gap = wrap_2pi(k2.exit_corner - start);
    if (nb == 1) gap = kTwoPi - (k.entry_corner - k.exit_corner);
    const int pieces = std::max(2, static_cast<int>(std::ceil(gap / deg2rad(60.0))));
    std::vector<double> rays;
    for (int j = 1; j < pieces; ++j) rays.push_back(start + gap * j / pieces);
    // first wedge: beyond the entry edge of k, clockwise of the first ray
    gaps_.push_back({k.n, k.entry_width, -1.0 * perp(unit(rays.front())), 0.0, true, false});
    for (size_t j = 0; j + 1 < rays.size(); ++j)
      gaps_.push_back(
          {perp(unit(rays[j])), 0.0, -1.0 * perp(unit(rays[j + 1])), 0.0, false, false});
    // last wedge: counter-clockwise of the last ray, beyond the exit edge of k2
    gaps_.push_back({perp(unit(rays.back())), 0.0, -1.0 * k2.n, k2.exit_width, false, true});
  }
}

int Roundabout::branch_at(Vec2 p) const {
  if (dot(p, p) <= r_out_ * r_out_) return -1;
  for (size_t k = 0; k < branches_.size(); ++k) {
    if (branches_[k].strip_holds(p)) return static_cast<int>(k);
  }
  return -1;
}

bool Roundabout::on_road(Vec2 p) const {
  const double r2 = dot(p, p);
  if (r2 < r_in_ * r_in_) return false;
  if (r2 <= r_out_ * r_out_) return true;
  return branch_at(p) >= 0;
}

std::uint64_t Roundabout::branches_meeting(const Vec2* poly, int n, double margin) const {
  if (branches_.size() > 64) return ~std::uint64_t{0};
  std::uint64_t mask = 0;
  for (size_t k = 0; k < branches_.size(); ++k) {
    const Branch& b = branches_[k];
    bool behind = true, right = true, left = true;  // every corner beyond that edge
    for (int i = 0; i < n; ++i) {
      const double lat = b.lateral(poly[i]);
      behind = behind && b.along(poly[i]) < -margin;
      right = right && lat < -b.exit_width - margin;
      left = left && lat > b.entry_width + margin;
    }
    if (!behind && !right && !left) mask |= std::uint64_t{1} << k;
  }
  return mask;
}

bool Roundabout::in_strip_among(Vec2 p, std::uint64_t mask) const {
  if (branches_.size() > 64) return branch_at(p) >= 0;
  // bits of branches that exist only
  const std::uint64_t all =
      branches_.size() == 64 ? ~std::uint64_t{0} : (std::uint64_t{1} << branches_.size()) - 1;
  for (std::uint64_t m = mask & all; m != 0; m &= m - 1)
    if (branches_[static_cast<size_t>(std::countr_zero(m))].strip_holds(p)) return true;
  return false;
}

double point_polygon_distance(Vec2 q, const Vec2* poly, int n) {
  bool inside = true;
  double best = 1e300;
  for (int i = 0; i < n; ++i) {
    const Vec2 a = poly[i];
    const Vec2 b = poly[(i + 1) % n];
    const Vec2 ab = b - a;
    if (cross(ab, q - a) < 0.0) inside = false;
    const double len2 = dot(ab, ab);
    double t = len2 > 0.0 ? dot(q - a, ab) / len2 : 0.0;
    t = std::clamp(t, 0.0, 1.0);
    best = std::min(best, norm(q - (a + t * ab)));
  }
  return inside ? 0.0 : best;
}

int clip_convex(const Vec2* in, int n, Vec2 nrm, double c, Vec2* out) {
  int m = 0;
  for (int i = 0; i < n; ++i) {
    const Vec2 p = in[i];
    const Vec2 q = in[(i + 1) % n];
    const double dp = dot(p, nrm) - c;
    const double dq = dot(q, nrm) - c;
    if (dp >= 0.0) out[m++] = p;
    if ((dp >= 0.0) != (dq >= 0.0)) {
      const double t = dp / (dp - dq);
      out[m++] = p + t * (q - p);
    }
  }
  return m;
}

namespace {

Body shrunk(const Body& b, double tol) {
  if (tol <= 0.0) return b;
  Body s = b;
  s.length = std::max(0.0, b.length - 2.0 * tol);
  s.width = std::max(0.0, b.width - 2.0 * tol);
  s.p = b.p + tol * unit(b.theta);
  return s;
}

}  // namespace

bool Roundabout::body_on_road(const Body& body, double tolerance) const {
  const Body b = shrunk(body, tolerance);
  Vec2 corners[4];
  body_corners(b, corners);
  if (point_polygon_distance({0.0, 0.0}, corners, 4) < r_in_) return false;
  // each gap wedge: clip the body to it; the part lies outside the outer circle
  // iff a clipped vertex does (the farthest point of a convex set is a vertex)
  Vec2 a[8];
  Vec2 c[12];
  for (const GapPiece& g : gaps_) {
    const int na = clip_convex(corners, 4, g.n1, g.c1, a);
    if (na == 0) continue;
    const int nc = clip_convex(a, na, g.n2, g.c2, c);
    for (int i = 0; i < nc; ++i)
      if (dot(c[i], c[i]) > r_out_ * r_out_) return false;
  }
  return true;
}

double Roundabout::body_offroad_depth(const Body& body) const {
  Vec2 corners[4];
  body_corners(body, corners);
  // a body well inside the ring annulus is on the road: every corner inside the
  // outer circle (so no wedge below has a point beyond it) and the body's disk
  // about its centre clear of the island; the margin is far above rounding, so
  // what is skipped would have given 0 as well
  {
    constexpr double kMargin = 1e-9;  // m
    const Vec2 mid = 0.25 * (corners[0] + corners[1] + corners[2] + corners[3]);
    const double half_diagonal = 0.5 * std::hypot(body.length, body.width);
    const double r_far = r_out_ - kMargin;
    bool inside = norm(mid) - half_diagonal >= r_in_ + kMargin;
    for (const Vec2& q : corners) inside = inside && dot(q, q) <= r_far * r_far;
    if (inside) return 0.0;
  }
  // the island: how far the body reaches inside R_in
  double depth = std::max(0.0, r_in_ - point_polygon_distance({0.0, 0.0}, corners, 4));
  Vec2 a[8];
  Vec2 c[12];
  // is some body point at least d from the road inside this wedge: beyond its branch
  // edges by d and outside the outer circle by d? (exact for the convex clipped part)
  auto reaches = [&](const GapPiece& g, double d) {
    const int na = clip_convex(corners, 4, g.n1, g.c1 + (g.edge1 ? d : 0.0), a);
    if (na == 0) return false;
    const int nc = clip_convex(a, na, g.n2, g.c2 + (g.edge2 ? d : 0.0), c);
    const double r = r_out_ + d;
    for (int i = 0; i < nc; ++i)
      if (dot(c[i], c[i]) > r * r) return true;
    return false;
  };
  for (const GapPiece& g : gaps_) {
    if (!reaches(g, 0.0)) continue;
    // bisection on d: the largest distance of a body point from the road in this wedge
    double lo = 0.0;
    double hi = 1.0;
    for (const Vec2& q : corners) hi = std::max(hi, norm(q) - r_out_ + 1.0);
    for (int it = 0; it < 40; ++it) {
      const double mid = 0.5 * (lo + hi);
      (reaches(g, mid) ? lo : hi) = mid;
    }
    depth = std::max(depth, lo);
  }
  return depth;
}

double median_depth(const Roundabout& g, int branch, bool entering, const Body& body) {
  const Branch& b = g.branch(branch);
  Vec2 corners[4];
  body_corners(body, corners);
  double depth = 0.0;
  for (const Vec2& q : corners) {
    if (b.along(q) <= g.outer_radius()) continue;
    const double lat = b.lateral(q);  // > 0: the entry half
    depth = std::max(depth, entering ? -lat : lat);
  }
  return depth;
}

}  // namespace lanefree
