#include "lanefree/driver.hpp"

#include <algorithm>
#include <cmath>
#include <optional>

#include "lanefree/density.hpp"
#include "lanefree/orientation.hpp"

namespace lanefree {

namespace {

// The exit arc of a narrow destination exit, or nullptr: its speed cap holds for
// every OD, next-branch ones included (D33)
// D47: where the loop of a vehicle at p starts: p itself on the ring, and while the
// reference point (the rear axle) is still on the entry branch, the point where
// it will cross the outer circle, its lateral position kept. The rear axle of a
// kinematic bicycle moves on circles; a loop through a point still outside would
// turn it away from a close exit first.
Vec2 loop_start(const Roundabout& g, int origin, Vec2 p) {
  const double R = g.outer_radius();
  if (dot(p, p) <= R * R) return p;
  const Branch& bo = g.branch(origin);
  const double lat = std::clamp(bo.lateral(p), 0.0, bo.entry_width);
  return std::sqrt(R * R - lat * lat) * bo.a + lat * bo.n;
}

const Model::ExitArc* narrow_exit_of(const Model& m, int destination) {
  const Model::ExitArc& ea = m.exit_arcs[static_cast<size_t>(destination)];
  return ea.active ? &ea : nullptr;
}

// The exit arc an OD takes to its exit, or nullptr: only narrow exits have one, and
// a next-branch OD mostly enters where the arc would start, so it takes none (D33;
// it loops in instead, D37) unless its corridor says so (Corridor::exit_arc, D67).
// A vehicle going round again after a missed exit (D39) comes from far upstream:
// it takes the arc whatever its OD.
const Model::ExitArc* exit_arc_of(const Model& m, int origin, int destination, bool lapping) {
  // D67: a short OD that does not loop in takes it where it starts beyond its entry
  if (!lapping && !m.corridor(origin, destination).exit_arc) return nullptr;
  return narrow_exit_of(m, destination);
}

// The narrow exit a next-branch OD loops to (D37), or nullptr (also after a missed exit).
std::optional<ExitApproach> exit_loop_of(const Model& m, int origin, int destination, bool lapping) {
  if (lapping || !m.params().corridor.next_branch_loop) return std::nullopt;
  const Corridor& c = m.corridor(origin, destination);
  // D47: every next-branch OD loops in where its loop clears the island, narrow exit
  // or not, to the corridor's loop mouth point
  if (!c.loops) return std::nullopt;
  ExitApproach ea = m.exit_arcs[static_cast<size_t>(destination)].approach;
  ea.mouth = c.loop_mouth;
  return ea;
}

}  // namespace

double turn_braking_bound(double v, double v_turn, double distance, double decel, double F_min) {
  // the constant deceleration that brings v down to v_turn over `distance`, once
  // it reaches `decel`; never below F_min (what the vehicle can do)
  if (v <= v_turn) return std::numeric_limits<double>::infinity();
  if (distance <= 0.0) return F_min;
  const double needed = (v * v - v_turn * v_turn) / (2.0 * distance);
  if (needed < decel) return std::numeric_limits<double>::infinity();
  return std::max(F_min, -needed);
}

// the line of the neighbour's side that faces the ego, offset by w/2 + margin

void add_side_neighbours(BoundarySet& set, const EgoObs& ego, std::span<const Body> bodies, const VehicleParams& vp,
                         const BoundaryParams& bp, std::span<const Quad> corners) {
  const Vec2 p{ego.x, ego.y};
  const Vec2 h = unit(ego.theta);
  const Vec2 hn = perp(h);
  const double half = 0.5 * vp.width;
  // a neighbour whose heading is within this of the ego's is beside it, and the line
  // of its facing side bounds the ego (D16); beyond, its nearest corner does
  const double side_parallel = deg2rad(bp.side_parallel_deg);
  for (size_t k = 0; k < bodies.size(); ++k) {
    const Body& b = bodies[k];
    if (set.full()) return;
    if (norm_greater(b.p - p, 2.0 * vp.length + 6.0)) continue;
    Vec2 c[4];
    if (k < corners.size())
      std::copy(corners[k].c, corners[k].c + 4, c);
    else
      body_corners(b, c);
    double lmin = 1e9, lmax = -1e9, emin = 1e9, emax = -1e9;
    for (const Vec2& q : c) {
      const Vec2 rel = q - p;
      lmin = std::min(lmin, dot(rel, h));
      lmax = std::max(lmax, dot(rel, h));
      emin = std::min(emin, dot(rel, hn));
      emax = std::max(emax, dot(rel, hn));
    }
    if (lmax < -0.5 || lmin > vp.length + 1.0) continue;  // behind, or ahead (longitudinal control)
    const bool left = emin > half;
    const bool right = emax < -half;
    if (!left && !right) continue;
    if ((left ? emin - half : -emax - half) > 3.0) continue;
    // an askew neighbour: the line of its side runs across the ego's path, and keeping
    // to it would steer the ego into it; its nearest corner, along the ego's heading, bounds
    // instead
    if (std::abs(wrap_pi(b.theta - ego.theta)) > side_parallel) {
      const Vec2 nrm = left ? -1.0 * hn : hn;
      const double e_near = left ? emin : emax;
      set.add(single(half_plane(p + e_near * hn + (half + bp.margin) * nrm, nrm), false));
      continue;
    }
    // the neighbour's side facing the ego, as a half-plane the ego's front must keep to
    const Vec2 bh = unit(b.theta);
    Vec2 nrm = perp(bh);
    const Vec2 centre = b.p + 0.5 * b.length * bh;
    if (dot(p - centre, nrm) < 0.0) nrm = -1.0 * nrm;
    set.add(single(half_plane(centre + (0.5 * b.width + half + bp.margin) * nrm, nrm), false));
  }
}

// The desired deviation on the ring at p: (27) towards the exit point, or for a
// narrow exit (27) towards the start of the exit arc, then the arc (D33), or for a
// next-branch OD to a narrow exit the exit loop (D37).
// `remaining` is the angle left to the exit point (rad); `lapping`: going round
// again after a missed exit (D39).
double ring_deviation(const Model& m, double alpha, int origin, int destination, bool lapping,
                      Vec2 p, double remaining) {
  const Roundabout& g = m.geometry;
  const double r = norm(p);
  const double phi = std::atan2(p.y, p.x);
  // D37: a next-branch OD to a narrow exit follows the circle through it that
  // reaches the mouth point along the axis, while it is upstream of the mouth
  if (const std::optional<ExitApproach> loop = exit_loop_of(m, origin, destination, lapping)) {
    const ExitLoopSample ls = exit_loop_sample(loop_start(g, origin, p), *loop);
    if (ls.valid) return wrap_pi(ls.heading - (phi + 0.5 * kPi));
  }
  const Model::ExitArc* ea = exit_arc_of(m, origin, destination, lapping);
  if (ea == nullptr)
    return desired_deviation(alpha, r, phi, remaining, g.inner_radius(), g.outer_radius());
  const double circular = phi + 0.5 * kPi;
  const ExitArcSample arc = exit_arc_sample(p, ea->approach);
  const double rem_start = remaining - ea->start_lag;
  // past the mouth: (27) to the exit point, as without the arc
  if (!arc.in_zone && rem_start <= 0.0)
    return desired_deviation(alpha, r, phi, remaining, g.inner_radius(), g.outer_radius());
  // (27) towards the arc's start; past it, along the ring's tangent until the arc takes over
  const double s27 = rem_start > 0.0 ? desired_deviation(alpha, r, phi, rem_start, g.inner_radius(),
                                                         ea->start_radius)
                                     : 0.0;
  // D52: a lap planned before the exit passes its arc's zone once on the way round
  if (!arc.in_zone || remaining > kPi) return s27;
  return wrap_pi(s27 + arc.weight * wrap_pi(arc.heading - (circular + s27)));
}

bool loop_too_tight(const Model& m, int origin, int destination, Vec2 p) {
  // D52's planned turn radius, or D68's radius whose sweep the exit half holds
  const double tightest = m.corridor(origin, destination).loop_min_radius;
  if (tightest <= 0.0) return false;
  const std::optional<ExitApproach> loop = exit_loop_of(m, origin, destination, false);
  if (!loop) return false;
  const ExitLoopSample ls = exit_loop_sample(loop_start(m.geometry, origin, p), *loop);
  if (!ls.valid) return false;
  return ls.radius < tightest;
}

bool narrow_exit_lap(const Model& m, int origin, int destination) {
  if (!m.params().corridor.narrow_exit_lap) return false;
  const Corridor& c = m.corridor(origin, destination);
  if (c.kind != OdKind::NextBranch || c.loops || c.exit_arc) return false;
  return narrow_exit_of(m, destination) != nullptr;
}

Decision decide(const Model& m, const EgoContext& ego, const Senses& sn) {
  const Params& P = m.params();
  const VehicleParams& vp = P.vehicle;
  const Roundabout& g = m.geometry;
  const Corridor& cor = m.corridor(ego.origin, ego.destination);
  const bool ring = zone_of(ego.phase) == Zone::Ring;
  Decision d;
  // adaptive desired speed (17)-(20) from the local density of Appendix C
  const Vec2 p{ego.obs.x, ego.obs.y};
  double v_star = P.speed.v_star;
  if (!sn.bodies.empty()) {
    const Body rect = density_rectangle(p, ego.obs.theta, vp.length, P.density);
    const double rho = local_density(rect, sn.bodies, g, 2.0, sn.corners);
    v_star = ring ? adaptive_speed_ring(v_star, norm(p), rho, m.rho_max, P.density)
                  : adaptive_speed_branch(v_star, rho, m.rho_max, P.density);
  }
  // D33: slow enough for the exit arc (the NLFC follows a tight arc only at moderate speed)
  double F_turn = std::numeric_limits<double>::infinity();  // D47's bound on F for a turn ahead
  const std::optional<ExitApproach> exit_loop = exit_loop_of(m, ego.origin, ego.destination, ego.lapping);
  const Model::ExitArc* exit_arc = ring ? narrow_exit_of(m, ego.destination) : nullptr;
  // D52: on a planned lap the exit's arc is not this lap's while more than half a turn is left
  if (ego.planned_lap && cor.exit_total - ego.progress > kPi) exit_arc = nullptr;
  if (exit_loop && ego.phase != Phase::ExitBranch) {
    // D37: at most sqrt(a r) on the loop of radius r, and on the entry branch at
    // most what brakes to it at a/2 by the outer circle; there the loop is the one
    // from where the vehicle will cross the outer circle, its lateral position kept
    // (D47: the loop through the vehicle itself is defined only near the mouth)
    const ExitLoopSample ls = exit_loop_sample(loop_start(g, ego.origin, p), *exit_loop);
    if (ls.valid) {
      const double a = P.corridor.exit_arc_accel;
      // held between the tightest turn of the body (sigma / tan delta_max) and 4 sqrt(2) rho
      const double r_min = vp.length / std::tan(deg2rad(vp.delta_max_deg));
      const double rr = std::clamp(ls.radius, r_min, 4.0 * exit_loop->near);
      const double to_ring =
          ring ? 0.0 : std::max(0.0, norm(p + vp.length * unit(ego.obs.theta)) - g.outer_radius());
      v_star =
          std::max(std::min(v_star, std::sqrt(a * (rr + to_ring))), P.density.min_desired_speed);
      // D47: the entering NLFC tracks its desired speed at mu2 = 0.1 1/s, far too
      // slowly to make the cap: on the entry branch the vehicle also brakes on the
      // curve that reaches sqrt(a r) at the outer circle
      if (!ring)
        F_turn = turn_braking_bound(ego.obs.v, std::sqrt(a * rr), to_ring, 0.0, vp.F_min);
      exit_arc = nullptr;
    }
  }
  if (exit_arc != nullptr) {
    const ExitApproach& ea = exit_arc->approach;
    const ExitArcSample arc = exit_arc_sample(p, ea);
    // D47: the zone's cap below starts at `far` from the mouth point, where a vehicle
    // at v* is too fast for it on a large ring; before the zone it brakes (at a/2
    // once needed) on the curve that meets the cap at `far`
    if (exit_arc_of(m, ego.origin, ego.destination, ego.lapping) != nullptr) {
      const double a = P.corridor.exit_arc_accel;
      const double v_far = std::sqrt(a * (P.corridor.exit_arc_radius + 2.0 * (ea.far - ea.near)));
      F_turn = std::min(F_turn, turn_braking_bound(ego.obs.v, v_far, norm(ea.mouth - p) - ea.far,
                                                   0.5 * a, vp.F_min));
    }
    if (arc.in_zone) {
      const double a = P.corridor.exit_arc_accel;
      // a next-branch OD is not on the arc: it slows at a down to the speed of a
      // circle of the arc's radius at the mouth
      const bool on_arc = exit_arc_of(m, ego.origin, ego.destination, ego.lapping) != nullptr;
      const double v_arc = on_arc
                               ? std::sqrt(a * (std::min(arc.radius, 4.0 * ea.near) +
                                                2.0 * std::max(0.0, arc.distance - ea.near)))
                               : std::sqrt(a * (P.corridor.exit_arc_radius + 2.0 * arc.distance));
      v_star = std::max(std::min(v_star, v_arc), P.density.min_desired_speed);
    }
  }
  bool stop_at_line = false;
  if (ego.phase == Phase::EntryBranch && !P.policy.entering_priority) {
    const double jam =
        P.density.sector_jam_density > 0.0 ? P.density.sector_jam_density : m.rho_max;
    const double v_sec = sector_speed(P.speed.v_star, ego.rho_sec, jam, P.density);  // (20)
    v_star = std::min(v_star, v_sec);
    // (20) at its floor: the sector is jammed, wait before the outer circle (D19)
    stop_at_line =
        P.density.entry_stop_line && !ego.line_lifted && v_sec <= P.density.min_desired_speed;
  }
  d.v_desired = v_star;

  NlfcOutput nl;
  switch (ego.phase) {
    case Phase::EntryBranch: {
      const double theta_d = g.branch(ego.origin).angle + kPi;  // inbound along the axis
      nl = straight_nlfc(ego.obs, theta_d, v_star, sn.neighbors, P.straight, P.straight.entering, vp);
      d.deviation = wrap_pi(ego.obs.theta - theta_d);
      break;
    }
    case Phase::ExitBranch: {
      const int b = ego.leaving_by >= 0 ? ego.leaving_by : ego.destination;
      const double theta_d = g.branch(b).angle;
      nl = straight_nlfc(ego.obs, theta_d, v_star, sn.neighbors, P.straight, P.straight.exiting, vp);
      d.deviation = wrap_pi(ego.obs.theta - theta_d);
      break;
    }
    default: {
      const CircularPhaseGains& gains = ego.phase == Phase::RingEntering ? P.circular.entering
                                        : ego.phase == Phase::Rotating   ? P.circular.rotating
                                                                         : P.circular.exiting;
      nl = circular_nlfc(ego.obs, ego.s_d, ego.s_d_rate, v_star, P.speed.omega_star, sn.neighbors, P.circular,
                         gains, vp, P.simulation.dt);
      d.deviation = wrap_pi(to_polar(p.x, p.y, ego.obs.theta).s - ego.s_d);
      break;
    }
  }
  if (!std::isfinite(nl.F) || !std::isfinite(nl.tan_delta)) {
    d.numerical = true;
    nl.F = std::isfinite(nl.F) ? nl.F : vp.F_min;
    nl.tan_delta = std::isfinite(nl.tan_delta) ? nl.tan_delta : 0.0;
  }
  // lateral boundary controllers bound the curvature
  const Vec2 pf = p + vp.length * unit(ego.obs.theta);
  const double front_progress = ego.progress + wrap_pi(std::atan2(pf.y, pf.x) - std::atan2(p.y, p.x));
  BoundarySet set =
      boundary_set(g, cor, zone_of(ego.phase), front_progress, m.offsets, ego.lapping, ego.planned_lap);
  // D74: the turn that reduces the orientation error (deviation = heading - desired)
  set.preferred_turn = d.deviation > 0.0 ? -1 : d.deviation < 0.0 ? 1 : 0;
  if (P.boundary.side_neighbours)
    add_side_neighbours(set, ego.obs, sn.bodies, vp, P.boundary, sn.corners);
  const CurvatureBounds cb = boundary_bounds(ego.obs, set, P.boundary, m.offsets);
  double c = nl.tan_delta / vp.length;
  if (c < cb.lo || c > cb.hi) d.boundary_active = true;
  c = std::clamp(c, cb.lo, cb.hi);
  d.crossed = cb.crossed_hard || cb.crossed_soft;
  // the longitudinal safety controller bounds the acceleration from above
  double F = nl.F;
  if (!sn.obstacles.empty()) {
    const SafetyResult sr =
        safety_limit(ego.motion, sn.obstacles, P.safety, vp, ring, g.outer_radius(), !P.policy.entering_priority);
    d.F_bound = sr.F_s;
    if (sr.F_s < F) {
      F = sr.F_s;
      d.safety_active = true;
      d.conflict = static_cast<int>(sr.kind);
      d.conflict_with = sr.obstacle;
    }
  }
  if (F_turn < F) {
    F = F_turn;
    d.F_bound = std::min(d.F_bound, F_turn);
  }
  if (stop_at_line) {
    // the safety law (37)-(38) with the stop line as a standing obstacle, D_s = 0;
    // a vehicle that can no longer stop before it (F_min) goes on
    const double D_line = norm(pf) - g.outer_radius() - P.density.stop_line_margin;
    if (D_line > 0.0 && ego.obs.v * ego.obs.v < 2.0 * std::abs(vp.F_min) * D_line) {
      const double f_line = std::min(P.safety.K1 * D_line - P.safety.K2 * ego.obs.v,
                                     -ego.obs.v * ego.obs.v / (2.0 * D_line));
      d.F_bound = std::min(d.F_bound, f_line);
      if (f_line < F) {
        F = f_line;
        d.safety_active = true;
        d.line_held = true;
      }
    }
  }
  // D50: containment. A vehicle whose front axle has left the drivable area (off
  // the ring and outside every branch strip) brakes to a stop and stays there: it
  // can only leave the network through an exit, and the audit counts it (body off
  // the road, unfinished trip) instead of losing it
  if (!g.on_road(pf)) {
    F = vp.F_min;
    d.contained = true;
  }
  // input limits
  const double dmax = deg2rad(vp.delta_max_deg);
  double delta = std::atan(c * vp.length);
  if (std::abs(delta) > dmax) {
    d.steer_clipped = true;
    delta = std::clamp(delta, -dmax, dmax);
  }
  if (F < vp.F_min || F > vp.F_max) {
    d.accel_clipped = true;
    F = std::clamp(F, vp.F_min, vp.F_max);
  }
  d.F = F;
  d.delta = delta;
  return d;
}


}  // namespace lanefree
