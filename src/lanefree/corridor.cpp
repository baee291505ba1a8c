#include "lanefree/corridor.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>

#include "lanefree/orientation.hpp"

namespace lanefree {

const char* to_string(OdKind k) {
  switch (k) {
    case OdKind::Visible: return "visible";
    case OdKind::NextBranch: return "next-branch";
    case OdKind::Invisible: return "invisible";
  }
  return "?";
}

double Constraint::clearance(Vec2 q) const {
  switch (kind) {
    case Kind::HalfPlane: return dot(q - p0, nrm);
    case Kind::InsideCircle: return radius - norm(q);
    case Kind::OutsideCircle: return norm(q) - radius;
  }
  return 0.0;
}

Vec2 Constraint::gradient(Vec2 q) const {
  if (kind == Kind::HalfPlane) return nrm;
  const double r = std::max(norm(q), 1e-9);
  const Vec2 radial = (1.0 / r) * q;
  return kind == Kind::InsideCircle ? -1.0 * radial : radial;
}

Constraint half_plane(Vec2 p0, Vec2 nrm) {
  Constraint c;
  c.kind = Constraint::Kind::HalfPlane;
  c.p0 = p0;
  c.nrm = nrm;
  return c;
}
Constraint circle(Constraint::Kind k, double radius) {
  Constraint c;
  c.kind = k;
  c.radius = radius;
  return c;
}
ConstraintGroup single(Constraint c, bool hard) {
  ConstraintGroup g;
  g.member[0] = c;
  g.count = 1;
  g.hard = hard;
  return g;
}

namespace {

// D47: on a circle of radius rho the rear axle's path, the front axle runs on the
// concentric circle of radius sqrt(rho^2 + sigma^2): this far outside it (m)
double front_sweep(double rho, double sigma) { return std::hypot(rho, sigma) - rho; }

ConstraintGroup mouth(Constraint edge, Constraint outer, Constraint median) {
  ConstraintGroup g;
  g.member[0] = edge;
  g.member[1] = outer;
  g.count = 2;
  g.hard = true;
  g.gated = true;
  g.gate = {edge, median};
  return g;
}
ConstraintGroup either(Constraint a, Constraint b, bool hard) {
  ConstraintGroup g;
  g.member[0] = a;
  g.member[1] = b;
  g.count = 2;
  g.hard = hard;
  return g;
}

// D68: rounds of the mouth point's fixed point (each moves it by the change of
// the tightest loop's sweep, a small fraction of the previous move)
constexpr int kLoopFitRounds = 4;

// is there any branch strictly between origin and destination (counter-clockwise)?
bool is_next_branch(const Roundabout& g, int o, int d) {
  if (o == d) return false;
  const double span = wrap_2pi(g.branch(d).angle - g.branch(o).angle);
  for (int k = 0; k < g.branch_count(); ++k) {
    if (k == o || k == d) continue;
    const double a = wrap_2pi(g.branch(k).angle - g.branch(o).angle);
    if (a > 0.0 && a < span) return false;
  }
  return true;
}

constexpr double kPieceWindow = 5.0 * kPi / 180.0;   // rad, overlap of adjacent boundary pieces

// the lowest entry lateral position from which a visible OD's chord (spanning
// `total`) can be reached. The chord leaves lat tan(total/2) of room along the
// axis at the mouth for a vehicle at lateral lat (D12). D54: the front, which the
// boundary controllers bound (D7), is lat sin(total/2) from the chord there, and
// its turn of pi/2 - total/2 onto the chord at radius rho takes rho (1 - sin(total/2))
double chord_lateral_min(double total, const CorridorParams& cp, const BodyOffsets& off) {
  const double d12 = cp.mouth_clearance / std::tan(0.5 * total);
  if (!cp.chord_turn_room || off.turn_radius <= 0.0) return d12;
  const double half_sin = std::sin(0.5 * total);
  return std::max(d12, (off.turn_radius * (1.0 - half_sin) + off.margin) / half_sin);
}

// D66: half the angle a visible OD's chord spans, from the entry's median point.
// The chord to the exit's median point spans total; a narrow exit is reached on
// the quarter circle of D33 (radius rho, centre rho clockwise of the exit half's
// centre on the outer circle), which lies partly inside that chord, so the chord's
// boundary holds the front off the arc and a leaver arrives far off the exit
// axis. The line from the median point tangent to the circle, the circle on its
// outer side, lets the arc be driven; it is taken where it spans more than the
// chord and clears the island.
double chord_half_span(const Roundabout& g, int origin, int destination, double total,
                       const CorridorParams& cp) {
  const double half = 0.5 * total;
  if (!cp.chord_to_exit_arc || !has_exit_arc(g, destination, cp)) return half;
  const Branch& bo = g.branch(origin);
  const double rho = cp.exit_arc_radius;
  const Vec2 centre = exit_mouth_point(g, destination) - rho * g.branch(destination).n;
  const Vec2 dc = centre - g.outer_radius() * bo.a;
  const double d = norm(dc);
  if (d <= rho) return half;
  // the tangent's normal lies acos(rho / d) from the direction to the centre; of
  // the two tangents, the one whose normal points out of the ring at mid-chord
  const double beta = std::atan2(dc.y, dc.x) - bo.angle;
  const double psi = wrap_pi(beta - std::acos(rho / d));
  if (psi <= half || psi >= 0.5 * kPi) return half;
  if (g.outer_radius() * std::cos(psi) < g.inner_radius()) return half;
  return psi;
}

// D68: a loop of radius rho turns the front on a circle sqrt(rho^2 + sigma^2)
// about its centre, so the body's band across the exit half is w + 2 margin plus
// the front's sweep sqrt(rho^2 + sigma^2) - rho beyond the rear axle. The half of
// width W holds it down to the radius whose sweep is W - 2 (w/2 + margin): a loop
// tighter than that (or than D52's planned turn radius) is not driven. The mouth
// point of D47 centres the band of the loop from the entry's median point; the
// loop from the far side of the entry half is tighter and sweeps further, so the
// mouth point moves towards the exit edge until that loop's band (of the tightest
// radius driven at least) ends at the median's offset line, never past the
// edge's offset line.
double loop_fit_radius(double exit_width, const BodyOffsets& off) {
  const double s = exit_width - 2.0 * off.line;
  if (s <= 0.0) return std::numeric_limits<double>::infinity();
  return std::max(0.0, (off.length * off.length - s * s) / (2.0 * s));
}

void fit_loop_to_exit(const Roundabout& g, Corridor& c, const BodyOffsets& off) {
  const Branch& bo = g.branch(c.origin);
  const Branch& bd = g.branch(c.destination);
  const double R = g.outer_radius();
  c.loop_min_radius = std::max(c.loop_min_radius, loop_fit_radius(bd.exit_width, off));
  // the farthest start of a loop: where a vehicle released at the far side of the
  // entry half crosses the outer circle
  const double far_lat = release_lateral_limits(bo, off, OdKind::NextBranch).hi;
  const Vec2 far = std::sqrt(R * R - far_lat * far_lat) * bo.a + far_lat * bo.n;
  // moving the mouth point towards the edge tightens that loop a little: a few
  // rounds reach the fixed point to well under a millimetre
  for (int round = 0; round < kLoopFitRounds; ++round) {
    const double rho = std::max(exit_arc_radius(far, c.loop_mouth, bd.angle), c.loop_min_radius);
    const double lat_max = -off.line - front_sweep(rho, off.length);
    const double lat = bd.lateral(c.loop_mouth);
    if (lat <= lat_max + 1e-9) return;
    const double lat_new = std::max(-bd.exit_width + off.line, lat_max);
    c.loop_mouth = std::sqrt(R * R - lat_new * lat_new) * bd.a + lat_new * bd.n;
    if (lat_new > lat_max) return;  // at the edge's offset line: as far as it goes
  }
}

// D67: a short OD that does not loop in (D37: its loop would not clear the
// island) would reach a narrow exit on (27) alone, nearly along the ring's
// tangent, and turn into a half narrower than that turn needs at the mouth. It
// takes the exit arc of D33 where the arc's start lies outside the corridor's
// inner arc and far enough past the entry for the vehicle to be on the ring by
// then: the entry half, the turn onto the ring at the planned radius rho of D52
// (rho along the ring), rho more to settle on (27), the body length from the
// front, which crosses the outer circle first, to the reference point (the rear
// axle), and the descent to the arc's start, exit_arc_radius inside the outer
// circle, at no more than 45 deg to the tangent (as far along the ring):
// (entry_width + 2 rho + sigma + exit_arc_radius) / R past the origin axis. D33's
// "a next-branch OD enters where the arc would start" holds only on small rings.
bool short_od_takes_arc(const Roundabout& g, const Corridor& c, const CorridorParams& cp,
                        const BodyOffsets& off) {
  if (!cp.short_od_exit_arc || c.loops) return false;
  const Branch& bo = g.branch(c.origin);
  const Vec2 start = exit_arc_start(g, c.destination, cp.exit_arc_radius);
  const double at = wrap_2pi(std::atan2(start.y, start.x) - bo.angle);
  const double entry_run =
      (bo.entry_width + 2.0 * off.turn_radius + off.length + cp.exit_arc_radius) / g.outer_radius();
  return at > entry_run && at < c.total && norm(start) >= c.arc_radius + off.margin;
}

}  // namespace

LateralRange release_lateral_limits(const Branch& b, const BodyOffsets& off, OdKind kind) {
  // the body and its boundary margin inside the half, 5 cm to spare; a visible OD
  // keeps kCornerRoom from the entry edge (D11)
  const double side = off.line + 0.05;
  return {side, b.entry_width - side - (kind == OdKind::Visible ? kCornerRoom : 0.0)};
}

Corridor make_corridor(const Roundabout& g, int origin, int destination, const CorridorParams& cp,
                       const BodyOffsets& off) {
  Corridor c;
  c.origin = origin;
  c.destination = destination;
  const Branch& bo = g.branch(origin);
  const Branch& bd = g.branch(destination);
  const double R = g.outer_radius();
  c.total = wrap_2pi(bd.angle - bo.angle);
  if (c.total <= 1e-12) c.total = kTwoPi;  // U-turn: once around
  c.exit_total = c.total - (bd.angle - bd.exit_point);
  c.p_origin = R * bo.a;
  c.p_dest = R * bd.a;
  c.phi_b = deg2rad(cp.phi_b_deg);
  c.mouth_window = deg2rad(cp.mouth_window_deg);
  // visible when the chord between the two left-most points clears the island
  const bool chord_clear = c.total < kPi && R * std::cos(0.5 * c.total) >= g.inner_radius();
  // a short OD keeps outside an inner arc; it loops in to its exit where the loop
  // from the entry's median point (the deepest of the loops from the entry half)
  // lies outside the arc with corridor.loop_room to spare and clear of the island
  // (D37, D47)
  auto short_od = [&] {
    c.kind = OdKind::NextBranch;
    c.arc_radius = R - cp.next_arc_fraction * (R - g.inner_radius());
    if (!cp.next_branch_loop) return;
    c.loop_mouth = loop_mouth_point(g, destination, c.p_origin, off);
    c.loop_min_radius = off.turn_radius;
    // D68: a short OD turns into its exit at about the curvature it arrives with (on
    // its loop, or off the ring at the end of (27)): the exit corner bounds it by the
    // circle its side sweeps
    c.swept_exit_corner = cp.loop_fits_exit;
    if (cp.loop_fits_exit) fit_loop_to_exit(g, c, off);
    const double deepest = exit_loop_inner_radius(c.p_origin, c.loop_mouth, bd.angle);
    if (deepest - cp.loop_room < off.inner_radius) return;
    c.loops = true;
    c.arc_radius = std::min(c.arc_radius, deepest - cp.loop_room);
  };
  // the OD's kind and its entry lateral minimum from the printed chord; D66 moves
  // only the chord line of a visible OD
  const double lateral_min = chord_clear ? chord_lateral_min(c.total, cp, off) : 0.0;
  if (is_next_branch(g, origin, destination)) {
    short_od();
  } else if (chord_clear && lateral_min <= release_lateral_limits(bo, off, OdKind::Visible).hi) {
    c.kind = OdKind::Visible;
    const double half_span = chord_half_span(g, origin, destination, c.total, cp);
    c.chord_nrm = unit(bo.angle + half_span);
    // where the chord line meets the destination axis: R cos(psi) / cos(total - psi) out
    c.chord_end = half_span > 0.5 * c.total
                      ? (R * std::cos(half_span) / std::cos(c.total - half_span)) * bd.a
                      : c.p_dest;
    c.entry_lateral_min = lateral_min;
  } else if (chord_clear) {
    // D47: the chord clears the island but leaves no room at the entry mouth for
    // any lateral position of the entry half: a short OD, as a next-branch one
    short_od();
  } else {
    c.kind = OdKind::Invisible;
    const double a_j = bd.angle - c.phi_b;
    c.approach_p0 = g.inner_radius() * unit(a_j);
    const Vec2 t = c.p_dest - c.approach_p0;
    Vec2 nrm = (1.0 / norm(t)) * perp(t);
    const Vec2 probe = R * unit(bd.angle - 0.5 * c.phi_b);
    if (dot(probe - c.approach_p0, nrm) < 0.0) nrm = -1.0 * nrm;
    c.approach_nrm = nrm;
  }
  c.exit_arc = has_exit_arc(g, destination, cp) &&
               (c.kind != OdKind::NextBranch || short_od_takes_arc(g, c, cp, off));
  if (cp.entry_apron) c.entry_apron = entry_apron_clearance(bo, off);
  // D47: the arc ends on the half's centre line; its front runs sqrt(rho^2 + sigma^2)
  // - rho outside the rear's circle, so the body's left side reaches that sweep +
  // w/2 + margin beyond the centre line: past the median when the half is narrower
  // than twice that (3.97 m for the paper's vehicle and rho = 8 m; the Etoile's
  // narrow halves are 4.40 m)
  const double rho = cp.exit_arc_radius;
  const double sweep = front_sweep(rho, off.length);
  c.arc_crosses_median = c.exit_arc && bd.exit_width < 2.0 * (sweep + off.line);
  if (c.exit_arc) {
    c.exit_arc_centre = exit_mouth_point(g, destination) - rho * bd.n;
    c.exit_arc_rho = rho;
  }
  return c;
}

double entry_apron_clearance(const Branch& b, const BodyOffsets& off) {
  // a leaver whose rear axle is at its exit-edge bound (off.line inside the edge)
  // can put its front corner hypot(L, w/2) from there across the half, the most a
  // rectangle reaches from the rear edge's midpoint: past the median by that less
  // the half's width. The apron line slopes from the mouth into the ring at the
  // same rate, so the front may meet it up to one body length further in
  const double reach = std::hypot(off.length, 0.5 * off.width) + off.line - b.exit_width;
  if (reach <= 0.0) return 0.0;
  const double spare = std::max(0.0, b.entry_width - 2.0 * off.line);
  return std::min(reach, 0.5 * spare / (1.0 + 1.0 / kApronDepth));
}

Vec2 exit_mouth_point(const Roundabout& g, int branch) {
  // the point of Branch::exit_point; kept in this form (R unit(exit_point) differs
  // in the last bits, and the runs' outputs with it)
  const Branch& b = g.branch(branch);
  const double lat = -0.5 * b.exit_width;
  const double R = g.outer_radius();
  return std::sqrt(R * R - lat * lat) * b.a + lat * b.n;
}

Vec2 loop_mouth_point(const Roundabout& g, int branch, Vec2 from, const BodyOffsets& off) {
  // on a loop of radius rho the front axle runs on a circle of radius
  // sqrt(rho^2 + sigma^2) about the same centre, so while the rear axle stays
  // clockwise of the mouth point's line the front sweeps up to
  // sqrt(rho^2 + sigma^2) - rho beyond it: the body's band [rear - w/2 - margin,
  // rear + sweep + w/2 + margin] is centred in the exit half. rho is taken as half
  // the distance from `from` (the entry's median point) to the half's centre, the
  // radius of the half turn between the two
  const Branch& b = g.branch(branch);
  const double R = g.outer_radius();
  const double rho = 0.5 * norm(exit_mouth_point(g, branch) - from);
  const double sweep = front_sweep(rho, off.length);
  const double lat = std::max(-b.exit_width + off.line, -0.5 * (b.exit_width + sweep));
  return std::sqrt(R * R - lat * lat) * b.a + lat * b.n;
}

Vec2 exit_arc_start(const Roundabout& g, int branch, double rho) {
  const Branch& b = g.branch(branch);
  return exit_mouth_point(g, branch) - rho * b.a - rho * b.n;
}

bool has_exit_arc(const Roundabout& g, int branch, const CorridorParams& cp) {
  return g.branch(branch).exit_width < cp.exit_arc_width;
}

namespace {
// within `window` rad of the entry: not going round again after a missed exit
// (D39), or on a lap planned on the entry branch, whose progress was taken back
// by 2 pi there (D52)
bool still_entering(double progress, bool lapping, bool planned_lap, double window) {
  if (lapping && !planned_lap) return false;
  return (planned_lap ? progress + kTwoPi : progress) < window;
}
}  // namespace

bool Corridor::contains(const Roundabout& g, Vec2 p, double progress, bool lapping, bool planned_lap) const {
  const double R = g.outer_radius();
  const double r = norm(p);
  if (r > R) {
    const Branch& bo = g.branch(origin);
    const Branch& bd = g.branch(destination);
    const double lo = bo.lateral(p);
    if (bo.along(p) > 0.0 && lo >= 0.0 && lo <= bo.entry_width &&
        still_entering(progress, lapping, planned_lap, 0.5 * kPi))
      return true;
    const double ld = bd.lateral(p);
    return bd.along(p) > 0.0 && ld <= 0.0 && ld >= -bd.exit_width && progress > total - 0.5 * kPi;
  }
  if (r < g.inner_radius()) return false;
  if (lapping) return true;  // D39: the whole ring
  if (progress < 0.0 || progress > total) return false;
  // D86: the exit arc (D33) is the path planned into a narrow exit; the quarter disc
  // between it and the exit's corner, which the inner boundary printed for the OD
  // (chord, arc or approach line) cuts on thin rings, belongs to the corridor
  if (exit_arc) {
    const Branch& bd = g.branch(destination);
    const Vec2 q = p - exit_arc_centre;
    if (dot(q, bd.n) >= 0.0 && dot(q, bd.a) <= 0.0 && dot(q, q) <= exit_arc_rho * exit_arc_rho) return true;
  }
  switch (kind) {
    case OdKind::Visible: return dot(p - p_origin, chord_nrm) >= 0.0;
    case OdKind::NextBranch: return r >= arc_radius;
    case OdKind::Invisible:
      if (progress <= total - phi_b) return true;
      return dot(p - approach_p0, approach_nrm) >= 0.0;
  }
  return false;
}

std::vector<Vec2> Corridor::inner_polyline(const Roundabout& g, int samples_per_rad) const {
  const double phi_o = g.branch(origin).angle;
  std::vector<Vec2> out;
  auto arc = [&](double radius, double from, double to) {
    const int n = std::max(2, static_cast<int>((to - from) * samples_per_rad));
    for (int i = 0; i <= n; ++i) out.push_back(radius * unit(phi_o + from + (to - from) * i / n));
  };
  switch (kind) {
    case OdKind::Visible:
      out = {p_origin, chord_end};
      if (chord_end.x != p_dest.x || chord_end.y != p_dest.y) out.push_back(p_dest);  // D66: then along the axis
      break;
    case OdKind::NextBranch:
      out.push_back(p_origin);
      arc(arc_radius, 0.0, total);
      out.push_back(p_dest);
      break;
    case OdKind::Invisible:
      out.push_back(p_origin);
      arc(g.inner_radius(), 0.0, total - phi_b);
      out.push_back(p_dest);
      break;
  }
  return out;
}

double planned_turn_radius(const VehicleParams& vp, double share) {
  if (share <= 0.0) return 0.0;
  return vp.length / std::tan(share * deg2rad(vp.delta_max_deg));
}

BodyOffsets body_offsets(const Roundabout& g, const VehicleParams& vp, const BoundaryParams& bp, double turn_radius) {
  BodyOffsets o;
  o.turn_radius = turn_radius;
  o.margin = bp.margin;
  o.width = vp.width;
  o.length = vp.length;
  o.max_curvature = 1.0 / planned_turn_radius(vp, 1.0);  // the whole lock
  // the constrained point is the front of the body axis: the front corners are
  // w/2 beside it, and for straight edges and the (convex) outer disk the rear
  // follows from the front (docs/decisions.md, D7)
  o.line = 0.5 * vp.width + bp.margin;
  o.outer = 0.5 * vp.width + bp.margin;
  o.inner_radius = outside_circle_front_radius(g.inner_radius(), o);
  return o;
}

double outside_circle_front_radius(double r, const BodyOffsets& o) {
  // a body side of length sigma dips sigma^2/(8 r) towards the centre between its
  // ends, and the rear axle cuts inside its front by up to sqrt(rho^2 - sigma^2)
  const double side = r + 0.5 * o.width + o.margin + o.length * o.length / (8.0 * r);
  return std::sqrt(side * side + o.length * o.length);
}

BoundarySet boundary_set(const Roundabout& g, const Corridor& c, Zone zone, double front_progress,
                         const BodyOffsets& off, bool lapping, bool planned_lap) {
  BoundarySet set;
  const Branch& bo = g.branch(c.origin);
  const Branch& bd = g.branch(c.destination);
  const double R = g.outer_radius();
  const Constraint outer = circle(Constraint::Kind::InsideCircle, R - off.outer);
  // branch edges and medians, offset into the allowed side
  const Constraint entry_edge = half_plane((bo.entry_width - off.line) * bo.n, -1.0 * bo.n);
  const Constraint entry_median = half_plane(std::max(off.line, c.entry_lateral_min) * bo.n, bo.n);
  const Constraint exit_edge = half_plane((-bd.exit_width + off.line) * bd.n, bd.n);
  const Constraint exit_median = half_plane(-off.line * bd.n, -1.0 * bd.n);
  const Vec2 q_in = std::sqrt(R * R - bo.entry_width * bo.entry_width) * bo.a + bo.entry_width * bo.n;
  const Vec2 q_out = std::sqrt(R * R - bd.exit_width * bd.exit_width) * bd.a - bd.exit_width * bd.n;

  const double psi = front_progress;
  const bool near_entry =
      zone == Zone::EntryBranch || still_entering(psi, lapping, planned_lap, c.mouth_window);
  const bool near_exit = zone == Zone::ExitBranch || psi > c.total - c.mouth_window;

  // right side: the road edge, united with the branch edge at each own mouth
  if (zone == Zone::EntryBranch) {
    set.add(either(entry_edge, outer, true));
  } else if (zone == Zone::ExitBranch) {
    set.add(either(exit_edge, outer, true));
  } else if (near_entry && near_exit && c.origin != c.destination) {
    // short OD: both mouths in range; the outer circle is left only through them.
    // The entry side is waived as the exit's is while the front heads out through
    // the exit mouth (D47: else its outer circle turns a leaver back onto the ring)
    ConstraintGroup entry_side = either(entry_edge, outer, true);
    entry_side.gated = true;
    entry_side.gate = {exit_edge, exit_median};
    set.add(entry_side);
    set.add(mouth(exit_edge, outer, exit_median));
  } else if (near_entry) {
    set.add(either(entry_edge, outer, true));
  } else if (near_exit) {
    set.add(mouth(exit_edge, outer, exit_median));
  } else {
    set.add(single(outer, true));
  }
  if (near_entry && zone != Zone::ExitBranch) set.add_corner({q_in, true, true});
  if (near_exit && zone != Zone::EntryBranch) set.add_corner({q_out, true, c.swept_exit_corner && !lapping});

  // left side: the medians at the mouths (body offset), then the OD's inner
  // corridor boundary, which binds the reference point only (margin offset)
  // on the branches the median separates the two directions: it bounds the body
  // as firmly as a road edge (decisions.md D7)
  if (zone == Zone::ExitBranch) {
    set.add(single(exit_median, true));
    return set;
  }
  if (near_entry) set.add(single(entry_median, zone == Zone::EntryBranch));
  if (zone == Zone::EntryBranch && c.entry_apron > 0.0) {
    // D51: the line through the mouth at entry_apron beyond the median's offset line
    // and through the median's offset line kApronDepth body lengths out
    const double depth = kApronDepth * off.length;
    const Vec2 at_mouth = R * bo.a + (off.line + c.entry_apron) * bo.n;
    const Vec2 nrm = c.entry_apron * bo.a + depth * bo.n;
    set.add(single(half_plane(at_mouth, (1.0 / norm(nrm)) * nrm), true));
  }
  // a looping OD's circle, and an exit arc into a half too narrow for the front's
  // sweep on it, cross the median's line across the ring by construction (D47)
  if (zone == Zone::Ring && psi > c.total - c.mouth_window && !c.loops && !c.arc_crosses_median)
    set.add(single(exit_median, false));
  const Constraint island = circle(Constraint::Kind::OutsideCircle, off.inner_radius);
  if (lapping) {
    // D39: round again on the whole ring; the OD's inner boundary starts at its entry
    if (zone == Zone::Ring) set.add(single(island, true));
    return set;
  }
  const double m = off.margin;
  switch (c.kind) {
    case OdKind::Visible:
      if (zone == Zone::EntryBranch) break;
      set.add(single(half_plane(c.p_origin + m * c.chord_nrm, c.chord_nrm), false));
      if (zone == Zone::Ring) set.add(single(island, true));
      break;
    case OdKind::NextBranch:
      if (zone == Zone::EntryBranch) break;
      // the corridor bounds the reference point (the rear axle), which runs inside
      // the front on a curve: the front keeps sqrt((arc + m)^2 + sigma^2), where the
      // rear of a body tangent to the arc lies (D47)
      set.add(single(circle(Constraint::Kind::OutsideCircle, std::hypot(c.arc_radius + m, off.length)),
                     false));
      // the island bounds the body as for the other kinds, should the soft arc give way
      if (zone == Zone::Ring) set.add(single(island, true));
      break;
    case OdKind::Invisible:
      if (zone == Zone::EntryBranch) break;
      if (psi <= c.total - c.phi_b + kPieceWindow) set.add(single(island, true));
      if (psi >= c.total - c.phi_b - kPieceWindow)
        set.add(single(half_plane(c.approach_p0 + m * c.approach_nrm, c.approach_nrm), false));
      break;
  }
  return set;
}

}  // namespace lanefree
