#include "lanefree/safety.hpp"

#include <algorithm>
#include <cmath>

#include "lanefree/geometry.hpp"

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

// counter-clockwise angle from a to b in [0, 2pi)
double ccw_angle(Vec2 a, Vec2 b) { return wrap_2pi(std::atan2(b.y, b.x) - std::atan2(a.y, a.x)); }

bool ahead_on_line(Vec2 from, double theta, Vec2 x) { return dot(x - from, unit(theta)) > 0.0; }
bool ahead_on_circle(Vec2 from, Vec2 x) { return ccw_angle(from, x) < kPi; }

// does the ego have to give way to the obstacle at a crossing?
bool yields(const MotionObs& ego, const MotionObs& obs, double d_ego, double d_obs, bool rotating_priority) {
  if (ego.entering != obs.entering) return rotating_priority ? ego.entering : obs.entering;
  // same class: the one that reaches the crossing later gives way (ties: larger id)
  const double t_ego = d_ego / std::max(ego.v, 0.5);
  const double t_obs = d_obs / std::max(obs.v, 0.5);
  if (t_obs != t_ego) return t_obs < t_ego;
  return obs.id < ego.id;
}

}  // namespace

SafetyResult safety_limit(const MotionObs& ego, std::span<const MotionObs> obstacles, const SafetyParams& sp,
                          const VehicleParams& vp, bool ring, double outer_radius, bool rotating_priority) {
  SafetyResult res;
  const double D0 = ring ? sp.D0_circular : sp.D0_straight;
  const double D1 = ring ? sp.D1_circular : sp.D1_straight;
  // (i) speed-dependent vicinity between reference points; for leaders never
  // shorter than what a vehicle standing D_s behind one needs to keep seeing it
  const double d_th = D0 + D1 * ego.v;
  const double d_leader = std::max(d_th, sp.D_s + 2.0 * vp.length + 2.0);
  const double lateral_gate = vp.width + sp.w_th;
  const double r_ego = norm(ego.p);
  const Skewed ego_now = to_skewed(ego.p.x, ego.p.y, ego.theta, ego.theta);
  double best = 1e18;
  double target_speed = 0.0;  // speed of the conflict point along the ego's heading
  auto consider = [&](double dist, ConflictKind kind, int id, double speed) {
    if (dist < best) {
      best = dist;
      res.kind = kind;
      res.obstacle = id;
      target_speed = speed;
    }
  };
  for (const MotionObs& ob : obstacles) {
    const double dist = norm(ob.p - ego.p);
    if (dist >= d_leader) continue;
    const bool crossings = dist < d_th;
    // (ii) a possible cross-point of the two predicted paths
    Vec2 cand[2];
    int nc = 0;
    if (!crossings) {
      // beyond the crossing vicinity: only a leader can matter
    } else if (!ego.circular && !ob.circular) {
      Vec2 x;
      if (skewed_cross_point(ego.front, ego.theta_d, ob.front, ob.theta_d, x) && norm(x) <= outer_radius &&
          ahead_on_line(ego.front, ego.theta_d, x) && ahead_on_line(ob.front, ob.theta_d, x))
        cand[nc++] = x;
    } else if (ego.circular && !ob.circular) {
      Vec2 roots[2];
      const int n = circle_line_crossings(norm(ego.front), ob.front, ob.theta_d, roots);
      for (int k = 0; k < n; ++k)
        if (ahead_on_circle(ego.front, roots[k]) && ahead_on_line(ob.front, ob.theta_d, roots[k])) cand[nc++] = roots[k];
    } else if (!ego.circular && ob.circular) {
      Vec2 roots[2];
      const int n = circle_line_crossings(norm(ob.front), ego.front, ego.theta_d, roots);
      for (int k = 0; k < n; ++k)
        if (ahead_on_line(ego.front, ego.theta_d, roots[k]) && ahead_on_circle(ob.front, roots[k])) cand[nc++] = roots[k];
    }
    for (int k = 0; k < nc; ++k) {
      const double d_ego = norm(cand[k] - ego.front);
      const double d_obs = norm(cand[k] - ob.front);
      if (yields(ego, ob, d_ego, d_obs, rotating_priority)) consider(d_ego, ConflictKind::CrossPoint, ob.id, 0.0);
    }
    // (iii) the closest vehicle in a narrow corridor around the ego's own path;
    // oncoming vehicles (e.g. in the other half of a branch) are not leaders,
    // their paths are handled as crossings (decisions.md D15)
    // Appendix D.C with one refinement: the obstacle's body centre must be ahead of
    // the ego's front, so two vehicles side by side never hold each other up
    bool in_path = false;
    const Vec2 ob_centre = ob.p + 0.5 * vp.length * unit(ob.theta);
    const bool oncoming = std::cos(ob.theta - ego.theta) <= 0.0;
    const Skewed oc = to_skewed(ob_centre.x, ob_centre.y, ob.theta, ego.theta);
    const Skewed ef = to_skewed(ego.front.x, ego.front.y, ego.theta, ego.theta);
    if (oncoming) {
      // an oncoming body counts only when it is already inside the ego's own lane width
      in_path = oc.x >= ef.x && std::abs(oc.y - ego_now.y) < vp.width + 0.3;
    } else if (ego.circular) {
      const double dphi = ccw_angle(ego.front, ob_centre);
      in_path = dphi < 0.5 * kPi && std::abs(norm(ob.p) - r_ego) < lateral_gate;
    } else {
      in_path = oc.x >= ef.x && std::abs(oc.y - ego_now.y) < lateral_gate;
    }
    if (in_path) {
      // distance from the ego's front to the obstacle's body
      Vec2 corners[4];
      body_corners({ob.p, ob.theta, vp.length, vp.width}, corners);
      const double v_along = oncoming ? 0.0 : std::max(0.0, ob.v * std::cos(ob.theta - ego.theta));
      consider(point_polygon_distance(ego.front, corners, 4), ConflictKind::Leader, ob.id, v_along);
    }
  }
  if (res.kind == ConflictKind::None) return res;
  res.D_o = best;
  // (37)-(38) with the sign of note 2: F_s = K1 (D_o - D_s) - K2 v, eigenvalues -4, -5
  double fs = sp.K1 * (res.D_o - sp.D_s) - sp.K2 * ego.v;
  // the linear law cannot see the braking limit: never ask for less deceleration
  // than the constant one that brings the ego down to the conflict's own speed
  // D_s short of it (decisions.md D15)
  const double gap = res.D_o - sp.D_s;
  const double closing = ego.v * ego.v - target_speed * target_speed;
  const double f_stop = closing <= 0.0 ? 0.0 : gap > 0.05 ? -closing / (2.0 * gap) : vp.F_min;
  if (f_stop < 0.5 * vp.F_min) fs = std::min(fs, f_stop);
  res.F_s = fs;
  return res;
}

}  // namespace lanefree
