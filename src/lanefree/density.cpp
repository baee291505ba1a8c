#include "lanefree/density.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>

namespace lanefree {

double polygon_area(const Vec2* poly, int n) {
  double a = 0.0;
  for (int i = 0; i < n; ++i) a += cross(poly[i], poly[(i + 1) % n]);
  return 0.5 * std::abs(a);
}

namespace {

// the area of the body with corners cb inside the rectangle whose counter-clockwise corners are ca
double overlap_area_with(const Vec2 ca[4], const Vec2 cb[4]) {
  Vec2 buf1[16], buf2[16];
  int n = 4;
  for (int i = 0; i < 4; ++i) buf1[i] = cb[i];
  Vec2* cur = buf1;
  Vec2* nxt = buf2;
  for (int e = 0; e < 4 && n > 0; ++e) {
    // keep the left side of the counter-clockwise edge ca[e] -> ca[e+1]
    const Vec2 nrm = perp(ca[(e + 1) % 4] - ca[e]);
    n = clip_convex(cur, n, nrm, dot(nrm, ca[e]), nxt);
    std::swap(cur, nxt);
  }
  return n >= 3 ? polygon_area(cur, n) : 0.0;
}

}  // namespace

double rectangle_overlap_area(const Body& a, const Body& b) {
  Vec2 ca[4];
  body_corners(a, ca);  // counter-clockwise
  Vec2 cb[4];
  body_corners(b, cb);
  return overlap_area_with(ca, cb);
}

Body density_rectangle(Vec2 p, double theta, double vehicle_length, const DensityParams& dp) {
  const Vec2 front = p + vehicle_length * unit(theta);
  Body r;
  r.theta = theta;
  r.length = dp.L;
  r.width = dp.W;
  r.p = front - (1.0 - dp.eta) * dp.L * unit(theta);
  return r;
}

double local_density(const Body& rect, std::span<const Body> others, const Roundabout& g,
                     double road_sample, std::span<const Quad> corners) {
  double covered = 0.0;
  Vec2 ca[4];
  body_corners(rect, ca);  // counter-clockwise
  // a body wholly beyond one edge line of the rectangle (by more than 1 mm) is
  // clipped away by that edge: its area is exactly 0 and it is skipped (the sum
  // is the same); the body lies within reach = |(length, width/2)| of its rear point
  const Vec2 rh = unit(rect.theta);
  const Vec2 rn = perp(rh);
  constexpr double kMargin = 1e-3;  // m, far above the rounding of the clipping
  for (size_t k = 0; k < others.size(); ++k) {
    const Body& o = others[k];
    const double reach = std::sqrt(o.length * o.length + 0.25 * o.width * o.width) + kMargin;
    const Vec2 rel = o.p - rect.p;
    const double l = dot(rel, rh);
    const double w = dot(rel, rn);
    if (l < -reach || l > rect.length + reach || std::abs(w) > 0.5 * rect.width + reach) continue;
    if (k < corners.size()) {
      covered += overlap_area_with(ca, corners[k].c);
    } else {
      Vec2 cb[4];
      body_corners(o, cb);
      covered += overlap_area_with(ca, cb);
    }
  }
  if (covered <= 0.0) return 0.0;
  // on-road share of the rectangle, by sampling cell centres
  const int nl = std::max(1, static_cast<int>(std::round(rect.length / road_sample)));
  const int nw = std::max(1, static_cast<int>(std::round(rect.width / road_sample)));
  const Vec2 h = unit(rect.theta);
  const Vec2 n = perp(h);
  // only the branches that the rectangle meets can hold a sample (1 mm: far
  // above the rounding of a sample point against the corners)
  const std::uint64_t near_branches = g.branches_meeting(ca, 4, kMargin);
  // a row of samples on a segment that lies wholly in the ring annulus (both ends
  // inside the outer circle, the segment clear of the island, by a margin far
  // above the rounding of a sample point) is on the road sample by sample; one
  // wholly inside the island is off it
  constexpr double kRowMargin = 1e-6;  // m
  const double r_far = g.outer_radius() - kRowMargin;
  const double r_near = g.inner_radius() + kRowMargin;
  const double r_island = g.inner_radius() - kRowMargin;
  const double w_first = 0.5 / nw * rect.width - 0.5 * rect.width;
  const double w_last = (nw - 0.5) / nw * rect.width - 0.5 * rect.width;
  int on = 0;
  for (int i = 0; i < nl; ++i) {
    const double l = (i + 0.5) * rect.length / nl;
    const Vec2 along = rect.p + l * h;  // the sample is rect.p + l h + w n, summed in that order
    const Vec2 e0 = along + w_first * n;
    const Vec2 e1 = along + w_last * n;
    const double r0 = dot(e0, e0);
    const double r1 = dot(e1, e1);
    // the point of the row's segment nearest the centre: beyond the island by
    // the margin, no sample of the row is in it
    const Vec2 d = e1 - e0;
    const double dd = dot(d, d);
    const double t = dd > 0.0 ? std::clamp(-dot(e0, d) / dd, 0.0, 1.0) : 0.0;
    const Vec2 q = e0 + t * d;
    const bool off_island = dot(q, q) >= r_near * r_near;
    if (off_island && r0 <= r_far * r_far && r1 <= r_far * r_far) {
      on += nw;
      continue;
    }
    if (r0 <= r_island * r_island && r1 <= r_island * r_island) continue;
    // off the island with both ends well inside one strip of the mask: the strip
    // is convex, so every sample of the row is in it
    bool in_one_strip = false;
    for (std::uint64_t m = off_island ? near_branches : 0; m != 0 && !in_one_strip; m &= m - 1) {
      const Branch& b = g.branch(std::countr_zero(m));
      in_one_strip = b.strip_holds(e0, kRowMargin) && b.strip_holds(e1, kRowMargin);
    }
    if (in_one_strip) {
      on += nw;
      continue;
    }
    for (int j = 0; j < nw; ++j) {
      const double w = (j + 0.5) * rect.width / nw - 0.5 * rect.width;
      if (g.on_road_among(along + w * n, near_branches)) ++on;
    }
  }
  const double road_area = rect.length * rect.width * on / (nl * nw);
  if (road_area <= 0.0) return 1.0;
  return std::min(1.0, covered / road_area);
}

double max_density(const VehicleParams& vp, const DensityParams& dp) {
  // (18)
  return vp.length * vp.width / ((vp.length + dp.sigma_safety) * (vp.width + dp.w_safety));
}

double adaptive_speed_branch(double v_star, double rho, double rho_max, const DensityParams& dp) {
  if (rho <= 0.0) return v_star;
  // (17)
  const double v = std::min(v_star, dp.lambda_s * (1.0 / rho - 1.0 / rho_max));
  return std::max(v, dp.min_desired_speed);
}

double adaptive_speed_ring(double v_star, double r, double rho, double rho_max,
                           const DensityParams& dp) {
  if (rho <= 0.0) return v_star;
  // (19), expressed as a speed at the vehicle's radius
  const double v = std::min(v_star, r * dp.lambda_r * (1.0 / rho - 1.0 / rho_max));
  return std::max(v, dp.min_desired_speed);
}

double sector_speed(double v_star, double rho_sec, double rho_max, const DensityParams& dp) {
  // (20) third term
  return std::max(dp.min_desired_speed, v_star * (1.0 - rho_sec / rho_max));
}

bool Sector::contains(Vec2 p, double r_in, double r_out) const {
  const double r2 = dot(p, p);
  if (r2 < r_in * r_in || r2 > r_out * r_out) return false;
  return holds_angle(std::atan2(p.y, p.x));
}

bool Sector::holds_angle(double phi) const { return wrap_2pi(phi - from) <= span; }

Sector entry_sector(const Roundabout& g, int branch, const DensityParams& dp) {
  const Branch& b = g.branch(branch);
  Sector s;
  s.from = b.angle - deg2rad(dp.sector_upstream_deg);
  s.span = (b.entry_corner + deg2rad(dp.sector_downstream_deg)) - s.from;
  const double ri = g.inner_radius();
  const double ro = g.outer_radius();
  s.area = 0.5 * s.span * (ro * ro - ri * ri);
  return s;
}

}  // namespace lanefree
