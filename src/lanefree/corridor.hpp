// OD corridors (Section IV.A) and the boundary primitives that the lateral
// boundary controllers turn into steering bounds (Section V.A).
#pragma once

#include <array>
#include <vector>

#include "lanefree/geometry.hpp"
#include "lanefree/math.hpp"
#include "lanefree/params.hpp"

namespace lanefree {

enum class OdKind { Visible, NextBranch, Invisible };
const char* to_string(OdKind k);

// A region boundary as seen by one point q: clearance(q) >= 0 inside.
struct Constraint {
  enum class Kind { HalfPlane, InsideCircle, OutsideCircle };
  Kind kind = Kind::HalfPlane;
  Vec2 p0;             // half-plane: a point of the (offset) line
  Vec2 nrm;            // half-plane: unit normal pointing into the allowed side
  double radius = 0;   // circles: offset radius, centre at the origin

  double clearance(Vec2 q) const;
  Vec2 gradient(Vec2 q) const;  // unit gradient of clearance
};

// A group is satisfied when ANY of its members is (a reflex corner of the road,
// e.g. the outer circle united with a branch edge); a set of groups must ALL be.
struct ConstraintGroup {
  std::array<Constraint, 2> member{};
  int count = 0;
  bool hard = false;  // road edge (keeps the body on the road) vs corridor interior
  // exit mouth: while the front's heading ray meets the circle member inside the
  // mouth (both gate half-planes hold at the hit point), the group is waived and
  // only the corner constraint guards the body (decisions.md D7)
  bool gated = false;
  std::array<Constraint, 2> gate{};
};

// Builders: a half-plane through p0 with unit normal nrm into the allowed side,
// a circle about the origin, and a group of one constraint.
Constraint half_plane(Vec2 p0, Vec2 nrm);
Constraint circle(Constraint::Kind k, double radius);
ConstraintGroup single(Constraint c, bool hard);

// A corner of the road that the body side must pass (point obstacle), e.g. where
// a branch edge meets the outer circle.
struct CornerConstraint {
  Vec2 q;
  bool right_side = true;  // obstacle expected on the vehicle's right
  // D53: bounded by the circle the body side sweeps at the present curvature
  // (entry mouths), not only by the first-order approach rate
  bool swept = false;
};

// Everything the boundary controllers of one vehicle see this step.
struct BoundarySet {
  std::array<ConstraintGroup, 16> groups{};
  int group_count = 0;
  std::array<CornerConstraint, 2> corners{};
  int corner_count = 0;
  // D74: the turn towards the phase's desired orientation (+1 left, -1 right, 0
  // none), taken off a straight road edge approached within 15 deg of head-on
  int preferred_turn = 0;

  bool full() const { return group_count >= static_cast<int>(groups.size()); }
  void add(const ConstraintGroup& g) {
    if (!full()) groups[static_cast<size_t>(group_count++)] = g;
  }
  void add_corner(CornerConstraint c) {
    if (corner_count < static_cast<int>(corners.size())) corners[static_cast<size_t>(corner_count++)] = c;
  }
};

// The offsets that keep the whole body inside when the front point is bounded.
struct BodyOffsets {
  double line = 0.0;          // m, straight edges: w/2 + margin
  double outer = 0.0;         // m, outer circle
  double inner_radius = 0.0;  // m, the offset radius for the island (front-point form)
  double margin = 0.0;
  double width = 0.0;
  double length = 0.0;
  // m, the tightest turn a planned path asks of the vehicle, L / tan(share delta_max)
  // with share = corridor.loop_steer_share (D52, D54); 0: no such limit
  double turn_radius = 0.0;
  // 1/m, the curvature at the steering lock, tan(delta_max) / L
  double max_curvature = 0.0;
};
// Where a vehicle is, as far as the corridor is concerned.
enum class Zone { EntryBranch, Ring, ExitBranch };

struct Corridor {
  int origin = 0;
  int destination = 0;
  OdKind kind = OdKind::Invisible;
  double total = 0.0;       // rad, counter-clockwise angle from origin axis to destination axis, (0, 2pi]
  double exit_total = 0.0;  // rad, from origin axis to the destination's exit aim point
  double phi_b = 0.0;       // rad, invisible ODs: start of the approach line before the exit axis
  // rad of ring (corridor.mouth_window_deg): the entry mouth bounds a front less than
  // this past the origin axis, the exit mouth one less than this short of the exit axis
  double mouth_window = 0.0;
  double arc_radius = 0.0;  // m, next-branch ODs: inner arc
  bool loops = false;       // next-branch ODs: loops in to its exit (D37, D47)
  Vec2 loop_mouth;          // where the loop meets the outer circle, along the axis (D47)
  double loop_min_radius = 0.0;  // m, a tighter loop is not driven: one lap more (D52, D68)
  bool swept_exit_corner = false;  // short ODs: the exit corner bounds the turn in by the swept circle (D68)
  bool exit_arc = false;    // reaches a narrow exit on the exit arc (D33)
  bool arc_crosses_median = false;  // and the body's sweep on the arc reaches past the median (D47)
  // D86: with exit_arc, the centre and radius of the exit arc's quarter circle; the
  // quarter disc between the arc and the exit's corner is part of the corridor
  Vec2 exit_arc_centre;
  double exit_arc_rho = 0.0;
  Vec2 p_origin;            // left-most point of the entry (median at the outer circle)
  Vec2 p_dest;              // left-most point of the exit (median at the outer circle)
  Vec2 chord_nrm;           // visible: outward normal of the chord p_origin-p_dest
  // visible: where the chord meets the destination axis: p_dest, or inside the ring
  // for the chord tangent to a narrow exit's arc (D66), which continues past the axis
  Vec2 chord_end;
  Vec2 approach_p0;         // invisible: inner point of the approach line
  Vec2 approach_nrm;        // invisible: normal of the approach line into the corridor
  // m from the median: lowest lateral position on the entry branch from which the
  // ring part can be reached (visible ODs: mouth_clearance / tan(total/2), or where
  // the front can turn onto the chord if further, D54); 0 otherwise
  double entry_lateral_min = 0.0;
  // m, D51: the extra clearance from the median that an entering body keeps at the
  // entry mouth (0: none); it tapers to 0 at kApronDepth body lengths out
  double entry_apron = 0.0;

  // Reference point inside the corridor; `progress` is the vehicle's unwrapped
  // counter-clockwise angle from the origin axis (needed for U-turns). `lapping`:
  // going round again after a missed exit (D39), when the corridor is the whole
  // ring and the destination's exit half.
  // `planned_lap` (D52): a lap planned on the entry branch, progress taken back by
  // 2 pi there: the entry half is still the corridor's on the way in.
  bool contains(const Roundabout& g, Vec2 p, double progress, bool lapping = false,
                bool planned_lap = false) const;
  // Inner boundary on the ring as a polyline (for figures).
  std::vector<Vec2> inner_polyline(const Roundabout& g, int samples_per_rad = 40) const;
};

// D51: the leaver's front-corner reach past the median at the mouth of branch `b`
// (0 when its exit half holds it), capped so that the entry half keeps half its
// spare width; and how many body lengths out from the mouth the clearance tapers
inline constexpr double kApronDepth = 4.0;
double entry_apron_clearance(const Branch& b, const BodyOffsets& off);

// m from the entry edge kept at release by vehicles of visible ODs, which turn
// right at once after the mouth corner (D11)
inline constexpr double kCornerRoom = 1.0;

// Lateral positions (m from the median) inside an entry half where a body of an
// OD of `kind` may start: its side and boundary margin inside the half, and for a
// visible OD kCornerRoom from the entry edge (D11).
struct LateralRange {
  double lo = 0.0;
  double hi = 0.0;
};
LateralRange release_lateral_limits(const Branch& b, const BodyOffsets& off, OdKind kind);

// The corridor of OD (origin, destination); `off` sizes the room a vehicle needs
// at the entry mouth (a visible OD whose chord leaves none gets the arc, D47).
Corridor make_corridor(const Roundabout& g, int origin, int destination, const CorridorParams& cp,
                       const BodyOffsets& off);

// D33: the centre of a branch's exit half on the outer circle (the mouth point m)
// and the start of the quarter circle of radius rho that ends at m along the axis
Vec2 exit_mouth_point(const Roundabout& g, int branch);
Vec2 exit_arc_start(const Roundabout& g, int branch, double rho);
// D47: the point of the outer circle inside the exit half of `branch` where a loop
// from `from` arrives along the axis: the body's swept band centred in the half
Vec2 loop_mouth_point(const Roundabout& g, int branch, Vec2 from, const BodyOffsets& off);
// does the exit of `branch` take an exit arc (narrower than cp.exit_arc_width)?
bool has_exit_arc(const Roundabout& g, int branch, const CorridorParams& cp);

BodyOffsets body_offsets(const Roundabout& g, const VehicleParams& vp, const BoundaryParams& bp, double turn_radius = 0.0);
// L / tan(share delta_max), the rear axle's radius at that steering angle (8); 0 when share <= 0
double planned_turn_radius(const VehicleParams& vp, double share);
// offset radius the front point must keep from a circle of radius r that the body must stay outside
double outside_circle_front_radius(double r, const BodyOffsets& o);

// Build the constraints the boundary controllers apply to the body's front
// point (offset so that the whole body stays inside), for a vehicle in `zone`
// whose front point has unwrapped progress `front_progress` (rad from the origin axis).
// `lapping` (D39): after a missed exit the OD's inner boundary and the entry mouth
// no longer apply; the island, the outer circle and the destination mouth do.
// `planned_lap` (D52): the lap was planned before entering (its progress was taken
// back by 2 pi on the entry branch), so the entry mouth applies as it would without.
BoundarySet boundary_set(const Roundabout& g, const Corridor& c, Zone zone, double front_progress,
                         const BodyOffsets& off, bool lapping = false, bool planned_lap = false);

}  // namespace lanefree
