// Desired orientations on the ring (Section IV.B): shortest path (21)-(25),
// minimum deviation (26) and their convex combination (27).
#pragma once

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

}  // namespace lanefree
