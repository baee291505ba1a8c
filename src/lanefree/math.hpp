// Small 2-D vector and angle functions used by every module.
#pragma once

#include <cmath>
#include <numbers>

namespace lanefree {

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kTwoPi = 2.0 * std::numbers::pi;

inline constexpr double deg2rad(double d) { return d * kPi / 180.0; }
inline constexpr double rad2deg(double r) { return r * 180.0 / kPi; }

struct Vec2 {
  double x = 0.0;
  double y = 0.0;
};

inline constexpr Vec2 operator+(Vec2 a, Vec2 b) { return {a.x + b.x, a.y + b.y}; }
inline constexpr Vec2 operator-(Vec2 a, Vec2 b) { return {a.x - b.x, a.y - b.y}; }
inline constexpr Vec2 operator*(double s, Vec2 a) { return {s * a.x, s * a.y}; }
inline constexpr Vec2 operator*(Vec2 a, double s) { return {s * a.x, s * a.y}; }
inline constexpr double dot(Vec2 a, Vec2 b) { return a.x * b.x + a.y * b.y; }
inline constexpr double cross(Vec2 a, Vec2 b) { return a.x * b.y - a.y * b.x; }
inline double norm(Vec2 a) { return std::hypot(a.x, a.y); }
// norm(a) against r, decided without the hypot where the squared length is clear
// of r^2 by far more than its rounding (a relative 1e-9; the squared length is
// within a few ulp of the exact one): -1 clearly below, +1 clearly above, 0 too
// close to tell (or not finite). The comparisons below give the same answer as
// comparing norm(a) in every case, NaN included, at a fraction of its cost.
inline int norm_side(Vec2 a, double r) {
  const double q = a.x * a.x + a.y * a.y;
  const double r2 = r * r;
  if (r > 0.0 && q < r2 * (1.0 - 1e-9)) return -1;
  if (r >= 0.0 && q > r2 * (1.0 + 1e-9)) return 1;
  return 0;
}
inline bool norm_less(Vec2 a, double r) {
  const int s = norm_side(a, r);
  return s != 0 ? s < 0 : norm(a) < r;
}
inline bool norm_at_most(Vec2 a, double r) {
  const int s = norm_side(a, r);
  return s != 0 ? s < 0 : norm(a) <= r;
}
inline bool norm_greater(Vec2 a, double r) {
  const int s = norm_side(a, r);
  return s != 0 ? s > 0 : norm(a) > r;
}
inline bool norm_at_least(Vec2 a, double r) {
  const int s = norm_side(a, r);
  return s != 0 ? s > 0 : norm(a) >= r;
}
inline Vec2 unit(double angle) { return {std::cos(angle), std::sin(angle)}; }
// left normal of a direction
inline constexpr Vec2 perp(Vec2 a) { return {-a.y, a.x}; }

// wrap to (-pi, pi]
// (fmod is exact and returns x itself for 0 <= x < y: the common case skips it
// with the same result)
inline double wrap_pi(double a) {
  double b = a + kPi;
  if (!(b > 0.0 && b < kTwoPi)) {
    b = std::fmod(b, kTwoPi);
    if (b <= 0.0) b += kTwoPi;
  }
  return b - kPi;
}
// wrap to [0, 2pi)
inline double wrap_2pi(double a) {
  if (a >= 0.0 && a < kTwoPi) return a;
  a = std::fmod(a, kTwoPi);
  if (a < 0.0) a += kTwoPi;
  if (a >= kTwoPi) a -= kTwoPi;
  return a;
}

// Oriented rectangle of a vehicle body: rear-edge midpoint p, heading theta;
// the body spans [0, length] ahead of p and [-width/2, width/2] beside it (eq. 40).
struct Body {
  Vec2 p;
  double theta = 0.0;
  double length = 4.2;
  double width = 1.7;
};

// the body grown by `c` on every side (same heading, same centre)
// h is unit(b.theta), where the caller has it already
inline Body grown_body(const Body& b, Vec2 h, double c) {
  return {b.p - c * h, b.theta, b.length + 2.0 * c, b.width + 2.0 * c};
}
inline Body grown_body(const Body& b, double c) { return grown_body(b, unit(b.theta), c); }

// corners in counter-clockwise order: rear-right, front-right, front-left, rear-left;
// h is unit(b.theta), where the caller has it already
inline void body_corners(const Body& b, Vec2 h, Vec2 out[4]) {
  const Vec2 n = perp(h);
  const double hw = 0.5 * b.width;
  out[0] = b.p - hw * n;
  out[1] = b.p + b.length * h - hw * n;
  out[2] = b.p + b.length * h + hw * n;
  out[3] = b.p + hw * n;
}
inline void body_corners(const Body& b, Vec2 out[4]) { body_corners(b, unit(b.theta), out); }

// a body's corners, as body_corners gives them
struct Quad {
  Vec2 c[4];
};

}  // namespace lanefree
