// The driver: what one vehicle decides in one step, as a pure function of the
// immutable model, its own state and what it senses of its neighbours
// (observation in, command out). It never reads or writes the simulation, so it
// can be tested on its own for any geometry, and an outside controller can take
// its place for chosen vehicles.
#pragma once

#include <limits>
#include <span>

#include "lanefree/controllers.hpp"
#include "lanefree/corridor.hpp"
#include "lanefree/model.hpp"
#include "lanefree/safety.hpp"

namespace lanefree {

// What one vehicle decides this step: a pure function of the model, its own
// state and what it senses of its neighbours.
struct Decision {
  double F = 0.0;
  double delta = 0.0;
  double deviation = 0.0;  // orientation error against the phase's desired orientation
  double v_desired = 0.0;  // adaptive desired speed used
  bool accel_clipped = false;
  bool steer_clipped = false;
  bool speed_capped = false;
  bool boundary_active = false;
  bool crossed = false;
  bool safety_active = false;
  bool numerical = false;
  bool line_held = false;  // the stop line of D19 lowered F
  bool contained = false;  // the front axle is off the road: braked to a stop (D50)
  double F_bound =
      std::numeric_limits<double>::infinity();  // the safety law's and stop line's bound on F
  int conflict = 0;
  int conflict_with = -1;
};

struct EgoContext {
  EgoObs obs;
  Phase phase;
  int origin;
  int destination;
  int leaving_by;
  double progress;
  bool lapping;     // going round again after a missed exit (D39)
  double s_d;       // desired deviation (ring phases), rad
  double s_d_rate;  // rad/s
  double rho_sec;   // density of the sector ahead of the own entrance (entering vehicles)
  bool line_lifted;  // the stop line of D19 no longer holds this vehicle
  MotionObs motion;
  bool planned_lap = false;  // on the lap planned before entering, no exit missed since (D52)
};

// Everything the ego senses of the others this step.
struct Senses {
  std::span<const NeighborObs> neighbors;  // within the interaction cut-off
  std::span<const MotionObs> obstacles;    // candidates for the safety controller
  std::span<const Body> bodies;            // for the local density
  std::span<const Quad> corners;           // body_corners of each of `bodies`, or empty
};

// The command of one vehicle: adaptive desired speed (17)-(20), the phase's NLFC
// (9) or (13), the lateral boundary controllers (28)-(34) with the side-neighbour
// bounds (D16), the longitudinal safety controller (35)-(38), the stop line (D19)
// and the input limits.
Decision decide(const Model& m, const EgoContext& ego, const Senses& sn);

// The desired deviation on the ring at p: (27) towards the exit point, or for a
// narrow exit (27) towards the start of the exit arc, then the arc (D33), or for a
// next-branch OD to a narrow exit the exit loop (D37). `remaining` is the angle
// left to the exit point (rad); `lapping`: going round again after a missed exit (D39).
double ring_deviation(const Model& m, double alpha, int origin, int destination, bool lapping,
                      Vec2 p, double remaining);

// D52: is the next-branch loop of (origin, destination), from where the rear axle
// at p crosses (or is inside) the outer circle, tighter than the radius at which
// the vehicle needs corridor.loop_steer_share of its steering lock? false where
// the OD does not loop
bool loop_too_tight(const Model& m, int origin, int destination, Vec2 p);

// D82: does the OD plan one lap more from its entry branch because it is a short
// OD into a narrow exit that neither loops in (D37) nor takes the exit arc (D67)?
// (With `corridor.narrow_exit_lap`.) Its approach would be (27) alone, which
// meets a narrow exit half 50-70 deg off its axis.
bool narrow_exit_lap(const Model& m, int origin, int destination);

// D47: a bound on the acceleration (m/s^2) ahead of a turn: once the constant
// deceleration that brings speed v down to v_turn over `distance` m reaches
// `decel`, that deceleration (floored at F_min); else +infinity (no bound).
double turn_braking_bound(double v, double v_turn, double distance, double decel, double F_min);

// Vehicles beside the ego become side boundaries for its boundary controllers
// (a lateral complement of the longitudinal safety controller, decisions.md D16).
// `corners`, where given, holds body_corners of each of `bodies`.
void add_side_neighbours(BoundarySet& set, const EgoObs& ego, std::span<const Body> bodies,
                         const VehicleParams& vp, const BoundaryParams& bp,
                         std::span<const Quad> corners = {});

}  // namespace lanefree
