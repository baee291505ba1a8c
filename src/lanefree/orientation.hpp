// Desired orientations on the ring (Section IV.B): shortest path (21)-(25),
// minimum deviation (26) and their convex combination (27).
#pragma once

#include "lanefree/math.hpp"

namespace lanefree {

// (22)-(23) radius-dependent visibility threshold of an exit point on the outer circle
double visibility_threshold(double r, double r_in, double r_out);

// (25) desired deviation from the circular angle of the shortest path from (r, phi)
// to the exit point (r_out, phi_e); `remaining` is the counter-clockwise angular
// distance from phi to phi_e (rad, >= 0; > 2pi is not expected).
double shortest_path_deviation(double r, double phi, double remaining, double r_in, double r_out);

// (26) constant deviation of the minimum-deviation path to the exit point
double min_deviation(double r, double remaining, double r_out);

// (27) s_d = alpha s_SP + (1 - alpha) s_MD
double desired_deviation(double alpha, double r, double phi, double remaining, double r_in,
                         double r_out);

// Exit arc (an extension, decisions.md D33): the heading at p of the circle that
// passes through p and touches the exit half's axis-parallel line at the mouth
// point m, travelled so as to arrive at m along the axis (angle theta_axis). By the
// chord-tangent property the chord p->m makes equal angles with both tangents:
// theta = 2 angle(m - p) - theta_axis.
double exit_arc_heading(Vec2 p, Vec2 m, double theta_axis);

// Radius of that circle, m (infinite when p lies on the line through m).
double exit_arc_radius(Vec2 p, Vec2 m, double theta_axis);

// Where the exit arc takes over from (27) near an exit.
struct ExitApproach {
  double theta_axis = 0.0;  // rad, outbound axis of the exit branch
  Vec2 a;                   // axis direction
  Vec2 n;                   // left normal of the axis
  Vec2 mouth;               // m, mouth point: where the arc ends, along the axis
  double far = 30.0;        // m from the mouth point: (27) only beyond, blend inside
  double near = 12.0;       // m: the exit arc only inside
  // rad, the steepest chord m - p (against the axis) whose heading the arc asks for;
  // a steeper one is held at it (corridor.exit_arc_max_chord_deg; pi/2: no limit)
  double max_chord = 0.5 * kPi;
};

// The exit arc at p, if p is in its zone: upstream (clockwise) of the mouth point,
// short of it along the axis, and closer to it than `far`.
struct ExitArcSample {
  bool in_zone = false;
  double weight = 0.0;    // 0 at `far` from m, 1 inside `near`
  double heading = 0.0;   // rad, the arc's heading at p (chord at most max_chord steep)
  double radius = 0.0;    // m, the arc's radius
  double distance = 0.0;  // m, |m - p|
};
ExitArcSample exit_arc_sample(Vec2 p, const ExitApproach& ea);

// Exit loop (decisions.md D37): for a next-branch OD, which enters the ring too close
// to the mouth for the arc, the circle through p that reaches m along the axis,
// whatever its chord (no max_chord limit: this circle loops inward from the entry and
// comes back out to the mouth). Defined upstream of m and short of it along the axis.
struct ExitLoopSample {
  bool valid = false;
  double heading = 0.0;  // rad, the circle's heading at p
  double radius = 0.0;   // m
};
ExitLoopSample exit_loop_sample(Vec2 p, const ExitApproach& ea);

// Innermost radius (distance from the roundabout centre) of that circle through p, m.
double exit_loop_inner_radius(Vec2 p, Vec2 m, double theta_axis);

}  // namespace lanefree
