// The vehicle controllers as pure functions of an observation: the straight /
// skewed NLFC (9)-(12), the circular NLFC (13)-(16) and the lateral boundary
// controllers (28)-(34). None of them reads the simulator.
#pragma once

#include <span>

#include "lanefree/corridor.hpp"
#include "lanefree/math.hpp"
#include "lanefree/params.hpp"

namespace lanefree {

// The ego vehicle's own state (rear-axle midpoint, heading, speed).
struct EgoObs {
  double x = 0.0;
  double y = 0.0;
  double theta = 0.0;
  double v = 0.0;
};

// What the ego knows about a neighbour. The aura is centred on the front axle
// (Section III.B), so positions are front-axle points.
struct NeighborObs {
  double xf = 0.0;
  double yf = 0.0;
  double theta = 0.0;
  double v = 0.0;
  double weight = 1.0;  // potential amplification (entering-priority policy), 1 by default
  // the front's polar coordinates and the sine of its heading's deviation from
  // the counter-clockwise tangent there, the same for every ego that sees it:
  // with_polar() fills them once per vehicle and step; circular_nlfc computes
  // them itself (the same values) where `polar` is false
  bool polar = false;
  double rf = 0.0;     // norm of (xf, yf)
  double phif = 0.0;   // atan2(yf, xf)
  double sin_s = 0.0;  // sin(wrap_pi(theta - (phif + pi/2)))
};

// `nb` with its polar part filled
NeighborObs with_polar(NeighborObs nb);

struct NlfcOutput {
  double F = 0.0;        // m/s^2, before limits
  double tan_delta = 0.0;  // tan of the steering angle, before limits
};

// (11) derivative of the distance potential
double potential_derivative(double d, double gamma1, double gamma2, double gamma3);
// (12) smooth ramp
double smooth_ramp(double x, double epsilon);
// (16) orientation viscous kernel
double viscous_kernel(double d, double q, double lambda);

// Appendix B: polar coordinates of an ego/neighbour pair (front-axle points)
// about the centre where the two lines through the vehicles at angle phi + s_d
// of the ego cross (42)-(44). s_d = 0 gives the roundabout's own polar frame.
struct AuraPolar {
  double ri = 0.0;
  double phii = 0.0;
  double rj = 0.0;
  double phij = 0.0;
  bool transformed = false;  // false: the fallback (roundabout-centred) frame was used
};
AuraPolar aura_coordinates(Vec2 ego, Vec2 other, double s_d);
// (45) / (15) elliptic distance in those coordinates
double aura_distance(const AuraPolar& a, double p);

// (9)-(10) straight NLFC in the skewed frame of the desired orientation theta_d.
NlfcOutput straight_nlfc(const EgoObs& ego, double theta_d, double v_star,
                         std::span<const NeighborObs> neighbors, const StraightNlfcParams& p,
                         const StraightPhaseGains& g, const VehicleParams& vp);

// (13)-(16) circular NLFC with s replaced by s - s_d and r w*/cos(s) by v*;
// s_d_rate (rad/s) is added to the yaw rate when feedforward is on.
NlfcOutput circular_nlfc(const EgoObs& ego, double s_d, double s_d_rate, double v_star, double omega_star,
                         std::span<const NeighborObs> neighbors, const CircularNlfcParams& p,
                         const CircularPhaseGains& g, const VehicleParams& vp, double dt = 0.0);
// dt > 0: the sampled-data guard of decisions.md D9 (the feedback yaw rate never
// turns the heading past the desired deviation within one step).

// Curvature interval allowed by the boundary controllers (1/m; c = tan(delta)/sigma).
struct CurvatureBounds {
  double lo = -1e9;
  double hi = 1e9;
  bool crossed_hard = false;  // two road-edge bounds crossed (D10)
  bool crossed_soft = false;  // corridor bounds crossed or conflicted with road-edge ones
};

// The curvature taken when two bounds cross (lo > hi): with blend 0 the bound of
// the nearer boundary (the smaller clearance) alone, as for road edges (D10);
// with blend > 0 (corridor bounds, boundary.crossed_blend, D46) their blend with
// weights exp(-clearance / blend), clearances in m.
double crossed_bound_curvature(double lo, double lo_clearance, double hi, double hi_clearance,
                               double blend);

// (29)/(33)/(34) lateral boundary controllers, one per constraint of `set`.
CurvatureBounds boundary_bounds(const EgoObs& ego, const BoundarySet& set, const BoundaryParams& bp,
                                const BodyOffsets& off);

}  // namespace lanefree
