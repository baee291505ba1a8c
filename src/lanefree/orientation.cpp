#include "lanefree/orientation.hpp"

#include <algorithm>
#include <cmath>

#include "lanefree/math.hpp"

namespace lanefree {

double visibility_threshold(double r, double r_in, double r_out) {
  r = std::clamp(r, r_in, r_out);
  // (23) the threshold on the inner circle, (22) plus the tangent angle at radius r
  return std::acos(r_in / r) + std::acos(r_in / r_out);
}

double shortest_path_deviation(double r, double phi, double remaining, double r_in, double r_out) {
  r = std::max(r, r_in);
  const double phi_e = phi + remaining;
  double theta;
  if (remaining <= visibility_threshold(r, r_in, r_out)) {
    // (25) visible: straight to the exit point
    theta = std::atan2(r_out * std::sin(phi_e) - r * std::sin(phi), r_out * std::cos(phi_e) - r * std::cos(phi));
  } else if (r <= r_in * (1.0 + 1e-12)) {
    // (25) on the inner circle: follow it
    theta = phi + 0.5 * kPi;
  } else {
    // (24)-(25) along the tangent to the inner circle
    const double t = phi + std::acos(r_in / r);
    theta = std::atan2(r_in * std::sin(t) - r * std::sin(phi), r_in * std::cos(t) - r * std::cos(phi));
  }
  return wrap_pi(theta - (phi + 0.5 * kPi));
}

double min_deviation(double r, double remaining, double r_out) {
  // (26) s_MD = atan(-(ln R_out - ln r) / (phi_e - phi))
  const double lift = std::log(r_out) - std::log(std::min(r, r_out));
  if (remaining <= 0.0) return lift > 0.0 ? -0.5 * kPi : 0.0;
  return std::atan(-lift / remaining);
}

double desired_deviation(double alpha, double r, double phi, double remaining, double r_in,
                         double r_out) {
  // (27)
  return alpha * shortest_path_deviation(r, phi, remaining, r_in, r_out) +
         (1.0 - alpha) * min_deviation(r, remaining, r_out);
}

double exit_arc_heading(Vec2 p, Vec2 m, double theta_axis) {
  const Vec2 c = m - p;
  return wrap_pi(2.0 * std::atan2(c.y, c.x) - theta_axis);
}

namespace {
// the circle through p that touches the axis-parallel line at m has its centre at
// m + k n on the normal n through m: |p - m|^2 = 2 k (p - m).n. Signed k, or 0 when
// p lies on that line (an infinite circle)
double exit_circle_offset(Vec2 p, Vec2 m, double theta_axis) {
  const Vec2 d = p - m;
  const double side = dot(d, perp(unit(theta_axis)));
  if (std::abs(side) < 1e-12) return 0.0;
  return dot(d, d) / (2.0 * side);
}
}  // namespace

double exit_arc_radius(Vec2 p, Vec2 m, double theta_axis) {
  const double k = exit_circle_offset(p, m, theta_axis);
  return k == 0.0 ? 1e12 : std::abs(k);
}

ExitArcSample exit_arc_sample(Vec2 p, const ExitApproach& ea) {
  ExitArcSample out;
  const Vec2 d = ea.mouth - p;
  const double da = dot(d, ea.a);
  const double dn = dot(d, ea.n);
  out.distance = norm(d);
  if (out.distance >= ea.far || da <= 0.0 || dn <= 0.0) return out;
  out.in_zone = true;
  out.weight = std::clamp((ea.far - out.distance) / std::max(ea.far - ea.near, 1e-9), 0.0, 1.0);
  // a chord steeper than max_chord would ask for a loop inward first: until the chord
  // has come down to it the heading stays near the ring's tangent (chord-tangent
  // property: heading = axis + 2 chord angle)
  const double chord = std::min(std::atan2(dn, da), ea.max_chord);
  out.heading = wrap_pi(ea.theta_axis + 2.0 * chord);
  out.radius = exit_arc_radius(p, ea.mouth, ea.theta_axis);
  return out;
}

ExitLoopSample exit_loop_sample(Vec2 p, const ExitApproach& ea) {
  ExitLoopSample out;
  const Vec2 d = ea.mouth - p;
  // upstream of m (clockwise of it); D47: also beyond m along the axis, where the
  // rear axle of a vehicle entering close beside its exit still is when the front
  // reaches the ring (the circle then loops round by more than a half turn)
  if (dot(d, ea.n) <= 0.0) return out;
  out.valid = true;
  out.heading = exit_arc_heading(p, ea.mouth, ea.theta_axis);
  out.radius = exit_arc_radius(p, ea.mouth, ea.theta_axis);
  return out;
}

double exit_loop_inner_radius(Vec2 p, Vec2 m, double theta_axis) {
  // the circle's nearest point to the origin lies |c| - |k| from it, c = m + k n
  const double k = exit_circle_offset(p, m, theta_axis);
  if (k == 0.0) return norm(m);
  return std::max(0.0, norm(m + k * perp(unit(theta_axis))) - std::abs(k));
}

}  // namespace lanefree
