// Collision detection between vehicle bodies (Appendix A, corrected: decisions.md D2).
#pragma once

#include "lanefree/math.hpp"

namespace lanefree {

// projection intervals that overlap by no more than this (m) count as
// touching, not colliding: it absorbs rounding so that bodies sharing an edge
// or a corner are reliably reported as not overlapping
inline constexpr double kContactTolerance = 1e-9;

// (39) D_NC = sqrt(4 sigma^2 + w^2): rear-midpoint distance beyond which two
// sigma x w bodies cannot collide (Fig. 18)
double no_collision_distance(double length, double width);

// exact separating-axis test on the two oriented rectangles; true only for a
// strictly positive overlap (more than kContactTolerance on every axis)
bool bodies_overlap(const Body& a, const Body& b);
// the same with each body's unit(theta) given (ha, hb)
bool bodies_overlap(const Body& a, Vec2 ha, const Body& b, Vec2 hb);

// minimum penetration depth over the separating axes (m); 0 if not overlapping.
// symmetric in a and b
double overlap_depth(const Body& a, const Body& b);

// (39) as a cheap pre-filter on the rear-midpoint distance, then the exact test;
// always agrees with bodies_overlap
bool collide(const Body& a, const Body& b);

}  // namespace lanefree
