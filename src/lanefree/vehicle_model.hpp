// Kinematic bicycle model (1) and its exact sampled-data form (8).
#pragma once

namespace lanefree {

// state of (1): rear-axle midpoint (m), heading (rad), speed (m/s)
struct VehicleState {
  double x, y, theta, v;
};

// inputs of (1), held constant over a sampling period
struct Control {
  double F;      // m/s^2, longitudinal acceleration
  double delta;  // rad, steering angle
};

struct StepInfo {
  // speed would have gone negative: vehicle stopped inside the step
  bool stopped_in_step = false;
};

// (8) exact sampled-data bicycle model: integrates (1) over dt with constant
// F and delta, in a form that has the exact limit at delta -> 0 (decisions.md D1).
// speed never goes negative inside the step: braking below zero stops the
// vehicle at t = -v/F and it stays at rest for the remainder.
// theta is not wrapped. requires s.v >= 0, wheelbase > 0, dt >= 0.
// step_exact with the curvature tan(delta) / wheelbase given (the same result)
VehicleState step_exact_curvature(const VehicleState& s, double F, double k, double dt,
                                  StepInfo* info);
VehicleState step_exact(const VehicleState& s, Control c, double wheelbase, double dt,
                        StepInfo* info = nullptr);

// path curvature of (1) for a steering angle: tan(delta) / sigma (1/m)
double curvature_from_steering(double delta, double wheelbase);
// inverse of curvature_from_steering: atan(c * sigma) (rad)
double steering_from_curvature(double c, double wheelbase);
// (2) u = v tan(delta) / sigma (rad/s)
double yaw_rate(double v, double delta, double wheelbase);

}  // namespace lanefree
