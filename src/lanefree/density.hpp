// Local density (Appendix C) and the adaptive desired speed (17)-(20).
#pragma once

#include <span>

#include "lanefree/geometry.hpp"
#include "lanefree/math.hpp"
#include "lanefree/params.hpp"

namespace lanefree {

// Area of a convex polygon.
double polygon_area(const Vec2* poly, int n);
// Area of the intersection of two oriented rectangles (exact convex clipping).
double rectangle_overlap_area(const Body& a, const Body& b);

// The moving rectangle of Appendix C for an ego at rear-axle point p with heading
// theta: length L, width W, a fraction eta of it ahead of the ego's front.
Body density_rectangle(Vec2 p, double theta, double vehicle_length, const DensityParams& dp);

// rho in [0, 1]: the share of the rectangle's on-road area covered by the other
// vehicles' bodies (partial areas counted). The on-road area is measured on a
// grid of sample points spaced `road_sample` metres. `corners`, where given,
// holds each of `others`' body_corners (the same numbers, computed once).
double local_density(const Body& rect, std::span<const Body> others, const Roundabout& g,
                     double road_sample = 2.0, std::span<const Quad> corners = {});

// (18) rho_max = sigma w / ((sigma + sigma_safety)(w + w_safety))
double max_density(const VehicleParams& vp, const DensityParams& dp);

// (17) on a branch: min(v*, lambda_s (1/rho - 1/rho_max)); (19) on the ring as a
// speed: min(v*, r lambda_r (1/rho - 1/rho_max)); floored at min_desired_speed.
double adaptive_speed_branch(double v_star, double rho, double rho_max, const DensityParams& dp);
double adaptive_speed_ring(double v_star, double r, double rho, double rho_max,
                           const DensityParams& dp);
// (20) the entering vehicles' extra term v* (1 - rho_sec / rho_max)
double sector_speed(double v_star, double rho_sec, double rho_max, const DensityParams& dp);

// The ring sector ahead of entrance k used for rho_sec (decisions.md D11).
struct Sector {
  double from = 0.0;  // rad, polar angle where the sector starts (clockwise end)
  double span = 0.0;  // rad, counter-clockwise extent
  double area = 0.0;  // m^2
  bool contains(Vec2 p, double r_in, double r_out) const;
  // a point at polar angle phi between the circles is in the sector
  bool holds_angle(double phi) const;
};
Sector entry_sector(const Roundabout& g, int branch, const DensityParams& dp);

}  // namespace lanefree
