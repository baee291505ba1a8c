#include "lanefree/vehicle_model.hpp"

#include <cassert>
#include <cmath>

namespace lanefree {

namespace {

// sin(z)/z without the 0/0 at z = 0; below the threshold the truncated
// series is exact to far below one ulp (next term z^8/9! < 3e-22)
double sinc(double z) {
  if (std::abs(z) < 1e-2) {
    const double z2 = z * z;
    return 1.0 - z2 / 6.0 * (1.0 - z2 / 20.0 * (1.0 - z2 / 42.0));
  }
  return std::sin(z) / z;
}

}  // namespace

VehicleState step_exact(const VehicleState& s, Control c, double wheelbase, double dt,
                        StepInfo* info) {
  assert(wheelbase > 0.0);
  return step_exact_curvature(s, c.F, curvature_from_steering(c.delta, wheelbase), dt, info);
}

VehicleState step_exact_curvature(const VehicleState& s, double F, double k, double dt,
                                  StepInfo* info) {
  assert(s.v >= 0.0 && "negative speed is not part of the model");
  assert(dt >= 0.0);

  // travelled arc length; with v >= 0 throughout, ell is also the path length
  double ell = 0.0;
  double v1 = 0.0;
  const bool stops = s.v + F * dt < 0.0;  // only possible with F < 0
  if (stops) {
    // decelerate to rest at t_stop = -v/F, then stay at rest (D1)
    ell = s.v * s.v / (-2.0 * F);
    v1 = 0.0;
  } else {
    ell = s.v * dt + 0.5 * F * dt * dt;  // F T^2 / 2, not the authors' F T^2
    v1 = s.v + F * dt;
  }
  if (info != nullptr) info->stopped_in_step = stops;

  // (8) rewritten with sin(a+b)-sin(a) = 2 cos(a+b/2) sin(b/2), b = k ell:
  // the chord has length ell*sinc(b/2) and points along theta + b/2
  const double half = 0.5 * k * ell;
  const double chord = ell * sinc(half);
  const double mid = s.theta + half;

  VehicleState out{};
  out.x = s.x + chord * std::cos(mid);
  out.y = s.y + chord * std::sin(mid);
  out.theta = s.theta + k * ell;
  out.v = v1;
  return out;
}

double curvature_from_steering(double delta, double wheelbase) {
  return std::tan(delta) / wheelbase;
}

double steering_from_curvature(double c, double wheelbase) { return std::atan(c * wheelbase); }

double yaw_rate(double v, double delta, double wheelbase) {
  return v * std::tan(delta) / wheelbase;  // (2)
}

}  // namespace lanefree
