#include "lanefree/safety.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <deque>
#include <memory>
#include <thread>

#include "lanefree/collision.hpp"
#include "lanefree/geometry.hpp"
#include "lanefree/parallel.hpp"

namespace lanefree {

bool skewed_cross_point(Vec2 pi, double theta_i, Vec2 pj, double theta_j, Vec2& out) {
  // (35)-(36), written with direction vectors so vertical paths need no special case
  const Vec2 ui = unit(theta_i);
  const Vec2 uj = unit(theta_j);
  const double den = cross(ui, uj);
  if (std::abs(den) < 1e-9) return false;  // identical orientations: the paths do not cross
  const double t = cross(pj - pi, uj) / den;
  out = pi + t * ui;
  return true;
}

int circle_line_crossings(double r, Vec2 p, double theta, Vec2 out[2]) {
  // (46)-(48): |p + t u| = r  ->  t^2 + 2 (p.u) t + |p|^2 - r^2 = 0
  const Vec2 u = unit(theta);
  const double b = dot(p, u);
  const double c = dot(p, p) - r * r;
  const double disc = b * b - c;
  if (disc < 0.0) return 0;
  if (disc == 0.0) {
    out[0] = p + (-b) * u;
    return 1;
  }
  const double sq = std::sqrt(disc);
  out[0] = p + (-b - sq) * u;
  out[1] = p + (-b + sq) * u;
  return 2;
}

namespace {

// ring_cross_point from each front's k = tan(s), u = ln r and polar angle
bool ring_cross_at(double ki, double ui, double phi_i, double kj, double uj, double phi_j,
                   Vec2& out) {
  if (std::abs(ki - kj) < 1e-9) return false;  // parallel in (phi, ln r): concentric or alike
  const double dj = wrap_pi(phi_j - phi_i);    // j's start, from i's
  // ui - ki a = uj - kj (a - dj)
  const double a = (uj - ui + kj * dj) / (kj - ki);
  if (a < 0.0 || a < dj || a >= kPi) return false;
  const double r = std::exp(ui - ki * a);
  out = {r * std::cos(phi_i + a), r * std::sin(phi_i + a)};
  return true;
}

}  // namespace

bool ring_cross_point(Vec2 front_i, double s_i, Vec2 front_j, double s_j, Vec2& out) {
  // u = ln r falls by k = tan(s) per radian of counter-clockwise travel
  return ring_cross_at(std::tan(s_i), std::log(norm(front_i)), std::atan2(front_i.y, front_i.x),
                       std::tan(s_j), std::log(norm(front_j)), std::atan2(front_j.y, front_j.x),
                       out);
}

namespace {

// m, lateral margin beside the ego's width within which an oncoming body is in its path
constexpr double kOncomingMargin = 0.15;
// 1/m, below this the ego's turn is treated as straight (radius above 500 m)
constexpr double kMinTurnCurvature = 0.002;

// a motion on the ring: its angle to the counter-clockwise circle through its
// front (0 for a circular one); beyond safety.max_spiral_deg the straight line
// predicts it
double ring_angle(const MotionObs& m) {
  if (m.circular) return 0.0;
  return wrap_pi(m.theta_d - std::atan2(m.front.y, m.front.x) - 0.5 * kPi);
}

bool ahead_on_line(Vec2 from, double theta, Vec2 x) { return dot(x - from, unit(theta)) > 0.0; }
// x ahead on the circle of a front whose polar angle is from_phi (ccw_angle < pi)
bool ahead_on_circle(double from_phi, Vec2 x) {
  return wrap_2pi(std::atan2(x.y, x.x) - from_phi) < kPi;
}

// does the ego have to give way to the obstacle at a crossing?
bool yields(const MotionObs& ego, const MotionObs& obs, double d_ego, double d_obs,
            bool rotating_priority, const SafetyParams& sp) {
  if (!sp.crossing_priority) return true;  // as printed: every cross-point ahead binds (D16)
  if (ego.entering != obs.entering) {
    const bool ego_gives = rotating_priority ? ego.entering : obs.entering;
    // D75: not to a vehicle whose F was lowered for the ego in the last step (the
    // ego its leader or its cross-point): it waits on the ego, and giving way would
    // hold both
    if (ego_gives && sp.waited_for_goes && obs.held_by == ego.id) return false;
    return ego_gives;
  }
  // a give-way already decided holds while the crossing lasts (D34): arrival
  // times swap as soon as the one that gives way slows down. Not when the other
  // is itself waiting on the one giving way: that would hold both for good
  if (sp.give_way_hold && ego.yields_to == obs.id && obs.held_by != ego.id) return true;
  if (sp.give_way_hold && obs.yields_to == ego.id && ego.held_by != obs.id) return false;
  // same class: the one that reaches the crossing later gives way (ties: larger id)
  const double t_ego = d_ego / std::max(ego.v, 0.5);
  const double t_obs = d_obs / std::max(obs.v, 0.5);
  if (t_obs != t_ego) return t_obs < t_ego;
  return obs.id < ego.id;
}

// Path distance from the ego's front to the part of a body inside a band
// lo <= lateral <= hi ahead of the front, in a frame where the path is the x
// axis; +inf when no part is inside or it is farther than `range`.
double band_distance_between(const Vec2 local[4], double lo, double hi, double range) {
  double min_x = 1e18;
  double max_x = -1e18;
  for (int k = 0; k < 4; ++k) {
    min_x = std::min(min_x, local[k].x);
    max_x = std::max(max_x, local[k].x);
  }
  if (max_x < 0.0 || min_x > range) return 1e18;
  Vec2 a[8];
  Vec2 b[8];
  int n = clip_convex(local, 4, {0.0, -1.0}, -hi, a);  // y <= hi
  n = clip_convex(a, n, {0.0, 1.0}, lo, b);            // y >= lo
  n = clip_convex(b, n, {1.0, 0.0}, 0.0, a);           // x >= 0
  double d = 1e18;
  for (int k = 0; k < n; ++k) d = std::min(d, a[k].x);
  return d <= range ? d : 1e18;
}

double band_distance(const Vec2 local[4], double half_width, double range) {
  return band_distance_between(local, -half_width, half_width, range);
}

// the body's corners in the frame of the straight line from `front` along h
void line_frame(Vec2 front, Vec2 h, const Vec2 corners[4], Vec2 local[4]) {
  const Vec2 n = perp(h);
  for (int k = 0; k < 4; ++k) local[k] = {dot(corners[k] - front, h), dot(corners[k] - front, n)};
}

// The same along a circle through the ego's front: centre c, radius rf, turning
// counter-clockwise (ccw) or clockwise, unrolled to (arc length, offset to the
// left). The body is small against the radius, so its corners map to a convex
// quadrilateral there; at most half the circle is searched.
double arc_band_distance(Vec2 front, Vec2 c, bool ccw, const Vec2 corners[4], double half_width,
                         double range) {
  const double rf = norm(front - c);
  const double a0 = std::atan2(front.y - c.y, front.x - c.x);
  Vec2 local[4];
  for (int k = 0; k < 4; ++k) {
    const double a = wrap_pi(std::atan2(corners[k].y - c.y, corners[k].x - c.x) - a0);
    const double rk = norm(corners[k] - c);
    local[k] = ccw ? Vec2{rf * a, rf - rk} : Vec2{-rf * a, rk - rf};
  }
  return band_distance(local, half_width, std::min(range, 0.5 * kPi * rf));
}

// arc_band_distance about the roundabout centre, counter-clockwise, from the
// front's and the corners' polar coordinates (the same numbers)
double centre_arc_band_distance(const MotionObs& ego, const MotionObs& ob, double half_width,
                                double range) {
  const double rf = ego.front_r;
  Vec2 local[4];
  for (int k = 0; k < 4; ++k)
    local[k] = {rf * wrap_pi(ob.corner_phi[k] - ego.front_phi), rf - ob.corner_r[k]};
  return band_distance(local, half_width, std::min(range, 0.5 * kPi * rf));
}

// Where the ego is going, as bands ahead of its front (Appendix D.C): along the
// heading, or along its circle about the roundabout centre for circular motion,
// and in either case also along the arc it is turning on now, when faster than
// turn_band_speed (m/s).
double path_band_distance(const MotionObs& ego, const MotionObs& ob, double half_width,
                          double range, double turn_band_speed) {
  const Vec2* corners = ob.corners;
  double d = 1e18;
  if (ego.circular) {
    d = centre_arc_band_distance(ego, ob, half_width, range);
  } else {
    Vec2 local[4];
    line_frame(ego.front, ego.h, corners, local);
    d = band_distance(local, half_width, range);
  }
  // at low speed the steering command is no guide to the path (it swings while
  // standing): the arc is used only when moving
  if (ego.v > turn_band_speed && std::abs(ego.curvature) > kMinTurnCurvature) {
    // rear-axle circle of radius 1/|curvature|; the front runs on a concentric one
    const Vec2 c = ego.p + (1.0 / ego.curvature) * perp(ego.h);
    d = std::min(d,
                 arc_band_distance(ego.front, c, ego.curvature > 0.0, corners, half_width, range));
  }
  return d;
}

// D40: the band along the ego's desired orientation (a leaver's exit axis), within
// the exit half: the branch median is the axis line through the roundabout's
// centre, the entry half on its left. A front already across the median keeps
// the whole band (bodies in that half are in its way). D80: an askew body whose
// front is on the exit side but a corner across the median keeps the band out to
// that corner, where it still is
double axis_band_distance(const MotionObs& ego, double axis, const Vec2 corners[4],
                          double half_width, double range, bool body_reach) {
  Vec2 local[4];
  const Vec2 hd = unit(axis);
  line_frame(ego.front, hd, corners, local);
  const double median = -dot(ego.front, perp(hd));  // offset from the front
  double hi = median > 0.0 ? std::min(half_width, median) : half_width;
  if (body_reach && median > 0.0) {
    double reach = -1e18;
    for (const Vec2& q : ego.corners) reach = std::max(reach, dot(q - ego.front, perp(hd)));
    if (reach > median) hi = std::max(hi, std::min(half_width, reach));
  }
  return band_distance_between(local, -half_width, hi, range);
}

}  // namespace

MotionObs with_derived(MotionObs m, const VehicleParams& vp) {
  m.h = unit(m.theta);
  m.front_r = norm(m.front);
  m.front_phi = std::atan2(m.front.y, m.front.x);
  m.front_log_r = std::log(m.front_r);
  m.ring_s = ring_angle(m);
  m.tan_ring_s = std::tan(m.ring_s);
  body_corners({m.p, m.theta, vp.length, vp.width}, m.h, m.corners);
  for (int k = 0; k < 4; ++k) {
    m.corner_r[k] = norm(m.corners[k]);
    m.corner_phi[k] = std::atan2(m.corners[k].y, m.corners[k].x);
  }
  m.derived = true;
  return m;
}

void skew_along_heading_when_askew(MotionObs& m, const SafetyParams& sp) {
  if (sp.ring_spirals && std::abs(wrap_pi(m.theta - m.theta_d)) > deg2rad(sp.heading_skew_deg)) {
    m.circular = false;
    m.theta_d = m.theta;
  }
}

SafetyResult safety_limit(const MotionObs& ego_given, std::span<const MotionObs> obstacles,
                          const SafetyParams& sp, const VehicleParams& vp, bool ring,
                          double outer_radius, bool rotating_priority) {
  const MotionObs ego = ego_given.derived ? ego_given : with_derived(ego_given, vp);
  SafetyResult res;
  const double D0 = ring ? sp.D0_circular : sp.D0_straight;
  const double D1 = ring ? sp.D1_circular : sp.D1_straight;
  // (i) speed-dependent vicinity between reference points; for leaders never
  // shorter than what a vehicle standing D_s behind one needs to keep seeing it
  const double d_th = D0 + D1 * ego.v;
  const double d_leader = std::max(d_th, sp.D_s + 2.0 * vp.length + 2.0);
  const double lateral_gate = vp.width + sp.w_th;
  // D35: a leader's safety distance, as an offset to D_s: its own from the front,
  // or D42's D_o from the rear axle, sigma more than the path distance from the front
  const double leader_extra = sp.D_s_leader > 0.0        ? sp.D_s_leader - sp.D_s
                              : sp.leader_from_rear_axle ? -vp.length
                                                         : 0.0;
  double best = 1e18;         // the smallest D_o less (its safety distance - D_s)
  double target_speed = 0.0;  // speed of the conflict point along the ego's heading
  // an oncoming body keeps the full D_s: the shorter gap is for following (D35)
  auto consider = [&](double dist, ConflictKind kind, int id, double speed, bool following) {
    const double margin = following ? dist - leader_extra : dist;
    if (margin < best) {
      best = margin;
      res.D_o = dist;
      res.kind = kind;
      res.obstacle = id;
      target_speed = speed;
    }
  };
  const double s_ego = ego.ring_s;
  const double max_spiral = deg2rad(sp.max_spiral_deg);
  const bool ego_spiral = sp.ring_spirals && ego.on_ring && std::abs(s_ego) < max_spiral;
  MotionObs filled;  // an obstacle given without its derived part
  for (const MotionObs& ob_given : obstacles) {
    const Vec2 rel = ob_given.p - ego.p;
    if (norm_at_least(rel, d_leader)) continue;
    const MotionObs& ob = ob_given.derived ? ob_given : (filled = with_derived(ob_given, vp));
    const bool crossings = norm_less(rel, d_th);
    // (ii) a possible cross-point of the two predicted paths
    Vec2 cand[2];
    int nc = 0;
    if (!crossings) {
      // beyond the crossing vicinity: only a leader can matter
    } else if (const double s_ob = ego_spiral && ob.on_ring ? ob.ring_s : kPi;
               std::abs(s_ob) < max_spiral) {
      // both on the ring: spirals and circles (D34)
      Vec2 x;
      // exiting paths meet up to a body length into the mouth
      if (ring_cross_at(ego.tan_ring_s, ego.front_log_r, ego.front_phi, ob.tan_ring_s,
                        ob.front_log_r, ob.front_phi, x) &&
          norm(x) <= outer_radius + vp.length)
        cand[nc++] = x;
    } else if (!ego.circular && !ob.circular) {
      Vec2 x;
      if (skewed_cross_point(ego.front, ego.theta_d, ob.front, ob.theta_d, x) &&
          norm(x) <= outer_radius && ahead_on_line(ego.front, ego.theta_d, x) &&
          ahead_on_line(ob.front, ob.theta_d, x))
        cand[nc++] = x;
    } else if (ego.circular && !ob.circular) {
      Vec2 roots[2];
      const int n = circle_line_crossings(ego.front_r, ob.front, ob.theta_d, roots);
      for (int k = 0; k < n; ++k)
        if (ahead_on_circle(ego.front_phi, roots[k]) &&
            ahead_on_line(ob.front, ob.theta_d, roots[k]))
          cand[nc++] = roots[k];
    } else if (!ego.circular && ob.circular) {
      Vec2 roots[2];
      const int n = circle_line_crossings(ob.front_r, ego.front, ego.theta_d, roots);
      for (int k = 0; k < n; ++k)
        if (ahead_on_line(ego.front, ego.theta_d, roots[k]) &&
            ahead_on_circle(ob.front_phi, roots[k]))
          cand[nc++] = roots[k];
    }
    for (int k = 0; k < nc; ++k) {
      const double d_ego = norm(cand[k] - ego.front);
      const double d_obs = norm(cand[k] - ob.front);
      if (yields(ego, ob, d_ego, d_obs, rotating_priority, sp))
        consider(d_ego, ConflictKind::CrossPoint, ob.id, 0.0, false);
    }
    // (iii) the closest vehicle in a narrow corridor around the ego's own path
    // (Appendix D.C), decided on the obstacle's body: the part of the body inside
    // the band of width w + w_th ahead of the ego's front, along the heading
    // (skewed motion) or along the ego's circle (circular motion). D_o is the
    // path distance from the ego's front to the nearest point of that part
    // (decisions.md D15).
    const Vec2* corners = ob.corners;
    // an oncoming body (e.g. in the other half of a branch) counts only inside the
    // ego's own width: its path is handled as a crossing (decisions.md D15)
    const bool oncoming = std::cos(ob.theta - ego.theta) <= 0.0;
    const double half_band = oncoming ? 0.5 * vp.width + kOncomingMargin : 0.5 * lateral_gate;
    // D80: a leaver whose front is in its exit's mouth, still on the ring, too
    const bool axis_band = oncoming && ((ego.leaving && sp.leaver_axis_band) ||
                                        (ego.at_exit_mouth && sp.mouth_axis_band));
    const double d_band =
        axis_band ? axis_band_distance(ego, ego.leaving ? ego.theta_d : ego.exit_axis, corners,
                                       half_band, d_leader, sp.mouth_axis_band)
                  : path_band_distance(ego, ob, half_band, d_leader, sp.turn_band_speed);
    if (d_band < d_leader) {
      const double v_along = oncoming ? 0.0 : std::max(0.0, ob.v * std::cos(ob.theta - ego.theta));
      consider(d_band, ConflictKind::Leader, ob.id, v_along, !oncoming);
    }
  }
  if (res.kind == ConflictKind::None) return res;
  // (37)-(38) with the sign that matches K_s = [20, 9] (D15): F_s = K1 (D_o - D_s) - K2 v,
  // eigenvalues -4, -5
  const double gap = best - sp.D_s;
  double fs = sp.K1 * gap - sp.K2 * ego.v;
  // the linear law cannot see the braking limit: never ask for less deceleration
  // than the constant one that brings the ego down to the conflict's own speed
  // D_s (a leader's: D_s_leader) short of it (decisions.md D15)
  const double closing = ego.v * ego.v - target_speed * target_speed;
  const double f_stop = closing <= 0.0 ? 0.0 : gap > 0.05 ? -closing / (2.0 * gap) : vp.F_min;
  if (sp.braking_curve && f_stop < 0.5 * vp.F_min) fs = std::min(fs, f_stop);
  res.F_s = fs;
  return res;
}

std::vector<int> predicted_contacts(std::span<const VehicleState> states,
                                    std::span<const Control> commands, const SpatialGrid& grid,
                                    const VehicleParams& vp, double dt, int steps, double clearance,
                                    std::span<const size_t> which) {
  const size_t n = states.size();
  std::vector<int> hit(n, -1);
  if (steps <= 0) return hit;
  const size_t ks = static_cast<size_t>(steps);
  // each vehicle's predicted bodies, rolled forward when first needed
  std::vector<Body> path(n * ks);
  std::vector<char> rolled(n, 0);
  auto path_of = [&](size_t i) {
    if (!rolled[i]) {
      VehicleState s = states[i];
      for (size_t k = 0; k < ks; ++k) {
        s = step_exact(s, commands[i], vp.length, dt, nullptr);
        path[i * ks + k] = {{s.x, s.y}, s.theta, vp.length, vp.width};
      }
      rolled[i] = 1;
    }
    return &path[i * ks];
  };
  auto body_now = [&](size_t i) {
    return Body{{states[i].x, states[i].y}, states[i].theta, vp.length, vp.width};
  };
  const double reach =
      no_collision_distance(vp.length, vp.width) + 2.0 * clearance + 2.0 * vp.v_max * steps * dt;
  std::vector<int> near;
  auto check = [&](size_t i) {
    if (states[i].v <= 0.0 && commands[i].F <= 0.0) return;  // standing and staying put
    grid.query(states[i].x, states[i].y, reach, near);
    const Body now_i = body_now(i);
    for (int jj : near) {
      const size_t j = static_cast<size_t>(jj);
      if (j == i) continue;
      const Body now_j = body_now(j);
      if (bodies_overlap(now_i, now_j)) continue;
      const Body grown_now_j = grown_body(now_j, clearance);
      const Body* pi = path_of(i);
      const Body* pj = path_of(j);
      for (size_t k = 0; k < ks; ++k) {
        if (bodies_overlap(pi[k], grown_now_j) ||
            bodies_overlap(pi[k], grown_body(pj[k], clearance))) {
          hit[i] = jj;
          return;
        }
      }
    }
  };
  if (which.empty()) {
    for (size_t i = 0; i < n; ++i) check(i);
  } else {
    for (size_t i : which) check(i);
  }
  return hit;
}

namespace {

// one body of a path: its reference point and heading (its length and width are
// the vehicle's); unit(theta) is computed only where two paths come close
struct PathBody {
  Vec2 p;
  double theta = 0.0;
};

Body body_of(const PathBody& b, const VehicleParams& vp) {
  return {b.p, b.theta, vp.length, vp.width};
}

// a path's bodies and the box that holds their reference points
struct Path {
  std::vector<PathBody> bodies;
  double x0 = 0.0, x1 = 0.0, y0 = 0.0, y1 = 0.0;
};

// true when no reference point of `a` comes within `r` of one of `b` at any step:
// the boxes are at least r apart along x or y (with a margin far above rounding)
bool boxes_apart(const Path& a, const Path& b, double r) {
  constexpr double kMargin = 1e-6;  // m
  const double gap = std::max({a.x0 - b.x1, b.x0 - a.x1, a.y0 - b.y1, b.y0 - a.y1});
  return gap >= r + kMargin;
}

// true when every reference point of `a` is at least `r` from `p`
bool box_far_from(const Path& a, Vec2 p, double r) {
  constexpr double kMargin = 1e-6;  // m
  const double dx = std::max({a.x0 - p.x, 0.0, p.x - a.x1});
  const double dy = std::max({a.y0 - p.y, 0.0, p.y - a.y1});
  return norm_at_least({dx, dy}, r + kMargin);
}

// the bodies of a vehicle that applies `first` for one step, then brakes at
// F_min with steering `delta_after` until it stands: steps 1.., never empty
// (the last one stands for all later steps)
void roll_to_rest(VehicleState s, Control first, double delta_after, const VehicleParams& vp,
                  double dt, Path& path) {
  std::vector<PathBody>& out = path.bodies;
  out.clear();
  path.x0 = path.x1 = s.x;
  path.y0 = path.y1 = s.y;
  auto add = [&] {
    out.push_back({{s.x, s.y}, s.theta});
    path.x0 = std::min(path.x0, s.x);
    path.x1 = std::max(path.x1, s.x);
    path.y0 = std::min(path.y0, s.y);
    path.y1 = std::max(path.y1, s.y);
  };
  s = step_exact(s, first, vp.length, dt, nullptr);
  add();
  const double k = curvature_from_steering(delta_after, vp.length);
  while (s.v > 0.0) {
    s = step_exact_curvature(s, vp.F_min, k, dt, nullptr);
    add();
  }
}

}  // namespace

namespace {
// a path slot of braking_path_contacts: the call's epoch e marks it being rolled
// (2e + 1) or ready (2e + 2); any smaller value is an empty slot left from an
// earlier call, so the slots need no clearing between calls. One cache line each:
// two workers do not write to one
struct alignas(64) PathSlot {
  std::atomic<std::uint64_t> state{0};
  const Path* path = nullptr;  // set before the state turns ready
};
}  // namespace

struct BrakingPathScratch::Paths {
  // per worker, the paths it rolled and how many of them this call uses: a worker
  // writes only into its own (stable addresses, the capacity kept from call to
  // call; one cache line apart)
  struct alignas(64) Pool {
    std::deque<Path> paths;
    size_t used = 0;
  };
  std::vector<Pool> pools;
  // the braking and commit slots of each vehicle index, kept from call to call
  std::unique_ptr<PathSlot[]> braking, commit;
  size_t slots = 0;
  std::uint64_t epoch = 0;
};
BrakingPathScratch::BrakingPathScratch() : paths(std::make_unique<Paths>()) {}
BrakingPathScratch::~BrakingPathScratch() = default;
BrakingPathScratch::BrakingPathScratch(BrakingPathScratch&&) noexcept = default;
BrakingPathScratch& BrakingPathScratch::operator=(BrakingPathScratch&&) noexcept = default;

bool creep_touches(const VehicleState& s0, Control first, const VehicleParams& vp, double dt,
                   std::span<const Body> others) {
  const Body now{{s0.x, s0.y}, s0.theta, vp.length, vp.width};
  Path path;
  roll_to_rest(s0, first, first.delta, vp, dt, path);
  for (const PathBody& body : path.bodies)
    for (const Body& o : others)
      if (!bodies_overlap(now, o) && bodies_overlap(body_of(body, vp), o)) return true;
  return false;
}

int choose_creep(const VehicleState& s0, double F, std::span<const double> tries,
                 const Body& holder, std::span<const Body> thirds,
                 const std::function<bool(const Body&)>& on_road, const VehicleParams& vp,
                 double dt, double creep_speed, double horizon, double clearance) {
  if (!(F >= kMinCreepAccel)) return -1;
  const Body now{{s0.x, s0.y}, s0.theta, vp.length, vp.width};
  const int count = static_cast<int>(tries.size());
  for (double share : {1.0, 0.5, 0.25, 0.1, 0.05, 0.02, 0.01, 0.0}) {
    const Body grown = grown_body(holder, share * clearance);
    if (bodies_overlap(now, grown)) continue;
    for (int k = 0; k < count; ++k) {
      const double delta = tries[static_cast<size_t>(k)];
      VehicleState s = s0;
      bool clear = true;
      for (double tt = 0.0; tt < horizon && clear; tt += dt) {
        s = step_exact(s, {std::min(F, (creep_speed - s.v) / dt), delta}, vp.length, dt, nullptr);
        const Body body{{s.x, s.y}, s.theta, vp.length, vp.width};
        if (bodies_overlap(body, grown)) clear = false;
        if (k > 0 && !on_road(body)) clear = false;
      }
      if (clear && !creep_touches(s0, {F, delta}, vp, dt, thirds)) return k;
    }
  }
  return -1;
}

std::vector<int> braking_path_contacts(
    std::span<const VehicleState> states, std::span<const Control> commands,
    std::span<const double> wheels, const SpatialGrid& grid, const VehicleParams& vp, double dt,
    double clearance, std::span<const size_t> which,
    const std::function<double(size_t, const Body&)>& offroad_depth, double road_tolerance,
    double road_slack, std::vector<double>* brake_steer, double max_lateral_accel, WorkerPool* pool,
    BrakingPathScratch* scratch) {
  const size_t n = states.size();
  std::vector<int> hit(n, -1);
  if (brake_steer != nullptr) brake_steer->assign(wheels.begin(), wheels.end());
  const double brake = vp.F_min;
  // paths (roll_to_rest), rolled when first needed, by whichever thread needs one
  // first, into that worker's own pool: in each call a slot goes from empty to
  // being rolled to ready once. A path depends on the snapshot alone, so which
  // thread rolls it changes no body of it
  BrakingPathScratch local;
  BrakingPathScratch::Paths& room = *(scratch != nullptr ? scratch : &local)->paths;
  const size_t workers = pool != nullptr ? static_cast<size_t>(pool->threads()) : 1;
  if (room.pools.size() < workers) room.pools.resize(workers);
  for (BrakingPathScratch::Paths::Pool& pool_w : room.pools) pool_w.used = 0;
  auto take = [&](size_t worker) -> Path& {
    BrakingPathScratch::Paths::Pool& mine = room.pools[worker];
    if (mine.used == mine.paths.size()) mine.paths.emplace_back();
    return mine.paths[mine.used++];
  };
  if (room.slots < n) {
    room.slots = std::max(n, 2 * room.slots);
    room.braking = std::make_unique<PathSlot[]>(room.slots);
    room.commit = std::make_unique<PathSlot[]>(room.slots);
  }
  PathSlot* braking = room.braking.get();
  PathSlot* commit = room.commit.get();
  const std::uint64_t epoch = ++room.epoch;
  const std::uint64_t kRolling = 2 * epoch + 1;
  const std::uint64_t kReady = 2 * epoch + 2;
  auto ready = [&](PathSlot& slot, size_t worker, const auto& roll) -> const Path& {
    std::uint64_t seen = slot.state.load(std::memory_order_acquire);
    if (seen == kReady) return *slot.path;
    while (seen < kRolling) {
      if (slot.state.compare_exchange_weak(seen, kRolling, std::memory_order_acq_rel)) {
        Path& path = take(worker);
        roll(path);
        slot.path = &path;
        slot.state.store(kReady, std::memory_order_release);
        return path;
      }
    }
    // another thread is rolling it: a few microseconds
    while (slot.state.load(std::memory_order_acquire) != kReady) std::this_thread::yield();
    return *slot.path;
  };
  auto brake_with = [&](size_t i, double delta, Path& out) {
    roll_to_rest(states[i], {brake, delta}, delta, vp, dt, out);
  };
  auto braking_of = [&](size_t i, size_t worker = 0) -> const Path& {
    return ready(braking[i], worker, [&](Path& out) { brake_with(i, wheels[i], out); });
  };
  auto commit_of = [&](size_t i, size_t worker = 0) -> const Path& {
    return ready(commit[i], worker, [&](Path& out) {
      roll_to_rest(states[i], commands[i], commands[i].delta, vp, dt, out);
    });
  };
  auto at = [](const std::vector<PathBody>& p, size_t k) -> const PathBody& {
    return p[std::min(k, p.size() - 1)];
  };

  // beyond this distance between reference points two bodies cannot meet with clearance
  const double touch = no_collision_distance(vp.length, vp.width) + 2.0 * clearance;
  // the first step at which two paths come within c of each other, or npos
  constexpr size_t npos = static_cast<size_t>(-1);
  auto first_meet = [&](const Path& pa, const Path& pb, double c) {
    if (boxes_apart(pa, pb, touch)) return npos;
    const std::vector<PathBody>& a = pa.bodies;
    const std::vector<PathBody>& b = pb.bodies;
    const size_t len = std::max(a.size(), b.size());
    for (size_t k = 0; k < len; ++k) {
      const PathBody& ba = at(a, k);
      const PathBody& bb = at(b, k);
      if (norm_at_least(ba.p - bb.p, touch)) continue;
      const Vec2 ha = unit(ba.theta);
      const Vec2 hb = unit(bb.theta);
      if (bodies_overlap(grown_body(body_of(ba, vp), ha, c), ha, grown_body(body_of(bb, vp), hb, c),
                         hb))
        return k;
    }
    return npos;
  };
  auto stop_reach = [&](size_t i) {
    const double v = std::max(states[i].v, 0.0) + std::max(0.0, commands[i].F) * dt;
    return v * dt + v * v / (2.0 * std::abs(brake));
  };
  double reach_max = 0.0;
  for (size_t i = 0; i < n; ++i) reach_max = std::max(reach_max, stop_reach(i));
  auto body_now = [&](size_t i) {
    return Body{{states[i].x, states[i].y}, states[i].theta, vp.length, vp.width};
  };
  std::vector<int> near;
  std::vector<size_t> others;  // i's neighbours that its paths could meet, in index order
  auto gather_into = [&](size_t i, std::vector<int>& found, std::vector<size_t>& out) {
    grid.query(states[i].x, states[i].y, touch + stop_reach(i) + reach_max, found);
    const Body now_i = body_now(i);
    const Vec2 h_i = unit(now_i.theta);
    out.clear();
    for (int jj : found) {
      const size_t j = static_cast<size_t>(jj);
      if (j == i) continue;
      const Body now_j = body_now(j);
      // the distance first: it rejects most of what the query finds, without trigonometry
      if (norm_at_least(now_i.p - now_j.p, touch + stop_reach(i) + stop_reach(j))) continue;
      if (bodies_overlap(now_i, h_i, now_j, unit(now_j.theta)))
        continue;  // in contact already: the audit has it
      out.push_back(j);
    }
  };
  auto gather = [&](size_t i) { gather_into(i, near, others); };
  // the clearance grows with the pair's speed, from none at rest (a standing
  // vehicle may creep up to another) to `clearance` at 2 m/s
  auto clear_of = [&](size_t i, size_t j) {
    return clearance * std::min(1.0, 0.5 * std::max(states[i].v, states[j].v));
  };
  // pass 1, the flags: the first of `others` whose braking or commit path i's
  // commit path meets
  auto flag_with = [&](size_t i, std::vector<int>& found, std::vector<size_t>& out, size_t worker) {
    if (states[i].v <= 0.0 && commands[i].F <= 0.0) return;  // standing and staying put
    gather_into(i, found, out);
    if (out.empty()) return;
    const Path& mine = commit_of(i, worker);
    for (size_t j : out) {
      // j's paths stay within stop_reach(j) of where it is: a neighbour that far
      // from i's path box is not rolled for i
      if (box_far_from(mine, {states[j].x, states[j].y}, stop_reach(j) + touch)) continue;
      const double c = clear_of(i, j);
      if (first_meet(mine, braking_of(j, worker), c) != npos ||
          first_meet(mine, commit_of(j, worker), c) != npos) {
        hit[i] = static_cast<int>(j);
        return;
      }
    }
  };
  auto flag = [&](size_t i) { flag_with(i, near, others, 0); };
  // pass 2, the steering a flagged vehicle brakes with. Its braking path is held
  // against what each neighbour will do: an unflagged one's commit path, a
  // flagged one's braking path (its wheels' until it has chosen, then the one
  // chosen). Tried in turn: the command's steering, the wheels', straight, full
  // lock either way; the first whose braking path is clear and keeps the body
  // on the road. A vehicle with none waits until every other flagged vehicle has
  // chosen (in index order), then takes the first such path against those
  // choices; else the first clear one that leaves the road by at most
  // `road_slack`; else the one on the road whose path meets another's latest;
  // but where that meeting is at once (the next step or the one after), the one
  // that meets latest among those that leave the road by at most kFallbackDepth:
  // the vehicle plans again at the next step, and an imminent contact is worse
  // than a brief excursion; else the wheels'. Whatever was picked, if it meets
  // another at once while some path does not, the shallowest of those is taken
  // instead (decisions.md D36, D41)
  constexpr double kFallbackDepth = 0.3;  // m
  constexpr size_t kImminent = 1;         // path steps
  // the try whose path meets another's latest (the shallower one of a tie)
  struct Latest {
    int t = -1;
    size_t step = 0;
    double depth = 0.0;
    void offer(int t_, size_t step_, double depth_) {
      if (t < 0 || step_ > step || (step_ == step && depth_ < depth)) {
        t = t_;
        step = step_;
        depth = depth_;
      }
    }
  };
  auto first_block = [&](size_t i, const Path& mine) {
    size_t first = npos;
    for (size_t j : others) {
      const Path& theirs = hit[j] >= 0 ? braking_of(j) : commit_of(j);
      first = std::min(first, first_meet(mine, theirs, clear_of(i, j)));
    }
    return first;
  };
  // true when a steering is chosen (always on the last round)
  auto steer = [&](size_t i, bool last_round) {
    gather(i);
    // D43: the swerve turns at most at max_lateral_accel, v^2 tan(delta) / sigma
    double dmax = deg2rad(vp.delta_max_deg);
    if (max_lateral_accel > 0.0 && states[i].v > 0.0)
      dmax = std::min(dmax, std::atan(max_lateral_accel * vp.length / (states[i].v * states[i].v)));
    const double tries[5] = {commands[i].delta, wheels[i], 0.0, -dmax, dmax};
    Path alt;
    int pick = -1;
    int slack_first = -1;
    Latest on_road, excursion;
    size_t meets_at[5] = {0, 0, 0, 0, 0};  // filled for every try when none is clear
    double depth_at[5] = {0.0, 0.0, 0.0, 0.0, 0.0};
    for (int t = 0; t < 5 && pick < 0; ++t) {
      brake_with(i, tries[t], alt);
      double depth = 0.0;
      if (offroad_depth)
        for (const PathBody& b : alt.bodies)
          depth = std::max(depth, offroad_depth(i, body_of(b, vp)));
      const size_t meets = first_block(i, alt);
      meets_at[t] = meets;
      depth_at[t] = depth;
      const bool clear = meets == npos;
      if (clear && depth <= road_tolerance) pick = t;
      if (clear && depth <= road_slack && slack_first < 0) slack_first = t;
      if (depth <= road_tolerance) on_road.offer(t, meets, depth);
      if (depth <= kFallbackDepth) excursion.offer(t, meets, depth);
    }
    if (pick < 0 && !last_round) return false;
    if (pick < 0) pick = slack_first;
    if (pick < 0 && on_road.t >= 0 && on_road.step > kImminent) pick = on_road.t;
    if (pick < 0 && excursion.t >= 0 && (on_road.t < 0 || excursion.step > on_road.step))
      pick = excursion.t;
    if (pick < 0) pick = on_road.t;
    // D41: a contact at once is worse than any excursion of a braking path that
    // is planned again at the next step
    if (pick < 0 || meets_at[pick] <= kImminent) {
      int later = -1;
      for (int t = 0; t < 5; ++t)
        if (meets_at[t] > kImminent && (later < 0 || depth_at[t] < depth_at[later])) later = t;
      if (later >= 0) pick = later;
    }
    (*brake_steer)[i] = pick >= 0 ? tries[pick] : wheels[i];
    // (pass 2 runs on one thread: the slot is rewritten, not raced for)
    Path& chosen = take(0);
    brake_with(i, (*brake_steer)[i], chosen);
    braking[i].path = &chosen;
    braking[i].state.store(kReady, std::memory_order_release);
    return true;
  };
  if (which.empty() && pool != nullptr && pool->threads() > 1) {
    // pass 1 on the workers: each vehicle's flag in its slot, the paths rolled
    // on demand as at one thread
    std::vector<std::vector<int>> nears(static_cast<size_t>(pool->threads()));
    std::vector<std::vector<size_t>> otherss(nears.size());
    pool->for_each(n, [&](size_t i, int worker) {
      const size_t w = static_cast<size_t>(worker);
      flag_with(i, nears[w], otherss[w], w);
    });
  } else if (which.empty()) {
    for (size_t i = 0; i < n; ++i) flag(i);
  } else {
    for (size_t i : which) flag(i);
  }
  if (brake_steer != nullptr) {
    std::vector<size_t> waiting;
    for (size_t i = 0; i < n; ++i)
      if (hit[i] >= 0 && !steer(i, false)) waiting.push_back(i);
    for (size_t i : waiting) steer(i, true);
  }
  return hit;
}

}  // namespace lanefree
