#include "lanefree/controllers.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "lanefree/geometry.hpp"

namespace lanefree {

namespace {
// speeds below this are treated as this when converting a yaw rate into a steering angle
constexpr double kSteerSpeedFloor = 0.5;  // m/s
// rad: a front heading within this of a ring circle's radial crosses the
// circulation, as the wrong-way audit counts it (D50: 105 deg from the tangent);
// D72 turns it off such a circle the counter-clockwise way
constexpr double kCirculationSlack = 15.0 * kPi / 180.0;
// lower cap of (cos e - cos Theta) in the orientation barrier, as a share of
// (1 - cos Theta): the barrier of (9)/(14) is singular at |e| = Theta and
// meaningless beyond it (decisions.md D9)
constexpr double kBarrierFloor = 0.02;

double barrier_gap(double cos_e, double cos_theta) {
  return std::max(cos_e - cos_theta, kBarrierFloor * (1.0 - cos_theta));
}
}  // namespace

double potential_derivative(double d, double gamma1, double gamma2, double gamma3) {
  // (11) V'(d) = gamma1 (1 / (1 + exp(gamma3 - d / gamma2)) - 1)
  return gamma1 * (1.0 / (1.0 + std::exp(gamma3 - d / gamma2)) - 1.0);
}

double smooth_ramp(double x, double eps) {
  // (12)
  if (x <= -eps) return 0.0;
  if (x < 0.0) return (x + eps) * (x + eps) / (2.0 * eps);
  return (eps * eps + 2.0 * eps * x) / (2.0 * eps);
}

double viscous_kernel(double d, double q, double lambda) {
  // (16)
  return d < lambda ? q * (lambda - d) * (lambda - d) : 0.0;
}

namespace {

// The ego's part of (42)-(44), the same for all its neighbours: computed once per
// ego and step (circular_nlfc), with the same operations as aura_coordinates.
struct AuraEgo {
  Vec2 p;
  double r = 0.0;
  double phi = 0.0;
  Vec2 u;  // unit(phi + s_d), used only when s_d != 0
  double s_d = 0.0;
};

AuraEgo aura_ego(Vec2 ego, double s_d) {
  AuraEgo e;
  e.p = ego;
  e.r = norm(ego);
  e.phi = std::atan2(ego.y, ego.x);
  e.s_d = s_d;
  if (std::abs(s_d) >= 1e-9) e.u = unit(e.phi + s_d);
  return e;
}

// (42)-(44) for a neighbour at `other` whose norm and polar angle are rj, phij
AuraPolar aura_with(const AuraEgo& e, Vec2 other, double rj, double phij) {
  AuraPolar out;
  out.ri = e.r;
  out.phii = e.phi;
  out.rj = rj;
  out.phij = phij;
  const double s_d = e.s_d;
  const Vec2 ego = e.p;
  if (std::abs(s_d) < 1e-9) return out;
  // (42)-(43): lines through both vehicles at angle phi + s_d_i; centre where they cross
  const Vec2 ui = e.u;
  const Vec2 uj = unit(out.phij + s_d);
  const double den = cross(ui, uj);
  if (std::abs(den) < 1e-9) return out;  // parallel lines: keep the roundabout frame
  const double t = cross(other - ego, uj) / den;
  const Vec2 c = ego + t * ui;
  // the centre must lie on the inner side of the ego (as the roundabout centre
  // does) and not between the two vehicles, where the distance would collapse
  // (Appendix B); otherwise the roundabout frame is kept (decisions.md D14)
  if (t >= 0.0 || dot(ego - c, other - c) <= 0.0) return out;
  // (44)
  out.ri = norm(ego - c);
  out.phii = std::atan2(ego.y - c.y, ego.x - c.x);
  out.rj = norm(other - c);
  out.phij = std::atan2(other.y - c.y, other.x - c.x);
  out.transformed = true;
  return out;
}

}  // namespace

NeighborObs with_polar(NeighborObs nb) {
  nb.phif = std::atan2(nb.yf, nb.xf);
  nb.rf = norm(Vec2{nb.xf, nb.yf});
  nb.sin_s = std::sin(wrap_pi(nb.theta - (nb.phif + 0.5 * kPi)));
  nb.polar = true;
  return nb;
}

AuraPolar aura_coordinates(Vec2 ego, Vec2 other, double s_d) {
  return aura_with(aura_ego(ego, s_d), other, norm(other), std::atan2(other.y, other.x));
}

double aura_distance(const AuraPolar& a, double p) {
  // (45)
  const double dr = a.ri - a.rj;
  // 2 r r' (1 - cos) written as 4 r r' sin^2(dphi/2): no cancellation for a far centre
  const double h = std::sin(0.5 * wrap_pi(a.phii - a.phij));
  return std::sqrt(p * dr * dr + 4.0 * a.ri * a.rj * h * h);
}

NlfcOutput straight_nlfc(const EgoObs& ego, double theta_d, double v_star,
                         std::span<const NeighborObs> neighbors, const StraightNlfcParams& p,
                         const StraightPhaseGains& g, const VehicleParams& vp) {
  const double sigma = vp.length;
  const double v = ego.v;
  // skewed frame of the desired orientation (Section III.A); aura on the front axle
  const Skewed me = to_skewed(ego.x + sigma * std::cos(ego.theta), ego.y + sigma * std::sin(ego.theta),
                              ego.theta, theta_d);
  const double gamma1 = p.gamma1_0 + p.gamma1_v * v;
  double sx = 0.0;  // sum V'(d) (x_i - x_j) / d
  double sy = 0.0;  // sum V'(d) (y_i - y_j) / d
  // to_skewed's rotation by theta_d, its cosine and sine once for every neighbour
  const double cd = std::cos(theta_d);
  const double sd = std::sin(theta_d);
  for (const NeighborObs& nb : neighbors) {
    const double dx = me.x - (nb.xf * cd + nb.yf * sd);
    const double dy = me.y - (nb.yf * cd - nb.xf * sd);
    const double d = std::sqrt(dx * dx + p.p * dy * dy);  // (10)
    if (d < 1e-9) continue;
    const double vd = nb.weight * potential_derivative(d, gamma1, p.gamma2, p.gamma3);
    sx += vd * dx / d;
    sy += vd * dy / d;
  }
  const double xi = me.xi;
  // (9) speed loop; v cos(theta) - v* is tracked as v - v* (docs/decisions.md D4)
  const double c_max = vp.v_max / (v_star * (vp.v_max - v_star));
  const double K = g.mu2 + sx / v_star + c_max * smooth_ramp(-sx, p.epsilon);
  NlfcOutput out;
  out.F = -K * (v - v_star) - sx;
  // (9) steering loop with the orientation barrier of Theta
  const double gap = barrier_gap(std::cos(xi), std::cos(deg2rad(g.Theta_deg)));
  const double vs = std::max(v, kSteerSpeedFloor);
  const double denom = v_star + p.A / (vs * gap * gap);
  const double u = -(g.mu1 * v * std::sin(xi) + p.p * sy + std::sin(xi) * out.F) / denom;
  out.tan_delta = sigma * u / vs;
  return out;
}

NlfcOutput circular_nlfc(const EgoObs& ego, double s_d, double s_d_rate, double v_star, double omega_star,
                         std::span<const NeighborObs> neighbors, const CircularNlfcParams& p,
                         const CircularPhaseGains& g, const VehicleParams& vp, double dt) {
  const double sigma = vp.length;
  const double v = ego.v;
  const Polar me = to_polar(ego.x, ego.y, ego.theta);
  const double r = std::max(me.r, 1e-6);
  const double e = wrap_pi(me.s - s_d);
  // interaction terms use the front-axle aura centre
  const double xf = ego.x + sigma * std::cos(ego.theta);
  const double yf = ego.y + sigma * std::sin(ego.theta);
  const double gamma1 = p.gamma1_0 + p.gamma1_v * v;
  double phi_sum = 0.0;     // sum V' r_j sin(phi_i - phi_j) / d
  double lambda_int = 0.0;  // - sum (p (r_i - r_j) + r_j (1 - cos)) V' / d
  double M = 0.0;           // sum kappa(d) (g2(sin s_j) - g2(sin s_i)), g2 = identity
  // the ego's share of the aura and of M, the same for every neighbour
  const AuraEgo aura_i = aura_ego({xf, yf}, s_d);
  const double sin_si = std::sin(me.s);
  for (const NeighborObs& given : neighbors) {
    const NeighborObs nb = given.polar ? given : with_polar(given);
    // Appendix B aura aligned with the ego's desired deviation
    const AuraPolar ap = aura_with(aura_i, {nb.xf, nb.yf}, nb.rf, nb.phif);
    const double dphi = wrap_pi(ap.phii - ap.phij);
    const double dr = ap.ri - ap.rj;
    // (45), (15) when s_d = 0, as aura_distance; its sine of half the angle is used below too
    const double half = std::sin(0.5 * dphi);
    const double d = std::sqrt(p.p * dr * dr + 4.0 * ap.ri * ap.rj * half * half);
    if (d < 1e-9) continue;
    const double vd = nb.weight * potential_derivative(d, gamma1, g.gamma2, p.gamma3);
    phi_sum += ap.ri * vd * ap.rj * std::sin(dphi) / d;
    lambda_int -= (p.p * dr + 2.0 * ap.rj * half * half) * vd / d;
    M += viscous_kernel(d, p.q, p.lambda) * (nb.sin_s - sin_si);
  }
  // (14) Phi; G is off as in the paper
  const double Phi = phi_sum / omega_star;
  const double c_max = vp.v_max / (vp.v_max - v_star);
  // (14) K with the speed gain (docs/decisions.md D3, D4)
  const double K = p.mu1 + Phi + smooth_ramp(-c_max * Phi, p.epsilon);
  NlfcOutput out;
  // (13) with r w*/cos(s) replaced by v*
  out.F = -K * (v - v_star) - Phi * v_star;
  const double cs = std::cos(me.s);
  const double Lambda = (v * cs / r - omega_star) * v * cs / (r * r) + lambda_int;
  const double ce = std::cos(e);
  const double gap = barrier_gap(ce, std::cos(deg2rad(g.Theta_deg)));
  const double a = (p.b - 1.0 / (r * r)) * v * v * std::max(ce, 0.0) + omega_star * v / r + p.A / (gap * gap);
  // (13) u = v cos(s)/r - (mu sin e + (b F sin e + Lambda) v - M) / a  (D9)
  const double se = std::sin(e);
  // D49: the b F sin(e) term compensates the yaw effect of the acceleration the
  // vehicle will have, which the input limits hold to [F_min, F_max]: a law far
  // above its limit (a fast vehicle entering, F = -20 m/s^2) would otherwise turn
  // the steering round, towards the clockwise side
  const double F_applied = std::clamp(out.F, vp.F_min, vp.F_max);
  // D69: a standing vehicle's wheels point to s_d; the neighbour terms act through
  // 1/a, which is gap^2 / A at v = 0 (up to 1 / A = 200), and would turn them to
  // full lock towards the neighbours' orientation while it stands
  const bool standing = p.standstill_orientation && v < kSteerSpeedFloor;
  double u_fb = standing ? -(g.mu2 * se) / a : -(g.mu2 * se + (p.b * F_applied * se + Lambda) * v - M) / a;
  // the gain of (13) grows like 1/v^2; sampled at dt it would overshoot s_d and
  // chatter at low speed: a correction toward s_d stops at s_d within one step
  if (p.yaw_rate_cap && dt > 0.0 && u_fb * e < 0.0 && std::abs(u_fb) * dt > std::abs(e)) u_fb = -e / dt;
  double u = v * cs / r + u_fb;
  if (p.desired_rate_feedforward) u += s_d_rate;  // track a moving s_d (decisions.md D8)
  out.tan_delta = sigma * u / std::max(v, kSteerSpeedFloor);
  return out;
}

namespace {

struct Bound {
  double value;
  double clearance;
};

void tighten_lo(Bound& cur, double value, double clearance) {
  if (value > cur.value) cur = {value, clearance};
}
void tighten_hi(Bound& cur, double value, double clearance) {
  if (value < cur.value) cur = {value, clearance};
}

}  // namespace

double crossed_bound_curvature(double lo, double lo_clearance, double hi, double hi_clearance,
                               double blend) {
  // D46: the nearer boundary alone would switch sides whenever the two clearances
  // cross, and a vehicle squeezed between two violated corridor bounds (e.g. its
  // corridor line and a side neighbour) then steers lo, hi, lo, ... each step; with
  // blend > 0 a weight that falls smoothly with the clearance keeps the command
  // continuous (off by default: on the rush hour it left more corridor steps)
  if (blend <= 0.0) return lo_clearance <= hi_clearance ? lo : hi;
  // weights relative to the nearer bound: w = exp(-(g - g_min) / blend), in (0, 1]
  const double g_min = std::min(lo_clearance, hi_clearance);
  const double w_lo = std::exp(-(lo_clearance - g_min) / blend);
  const double w_hi = std::exp(-(hi_clearance - g_min) / blend);
  return (w_lo * lo + w_hi * hi) / (w_lo + w_hi);
}

namespace {

// does the ray from q along h leave the circle member through the mouth?
bool ray_enters_mouth(Vec2 q, Vec2 h, const ConstraintGroup& grp) {
  const Constraint& circ = grp.member[1];
  if (circ.kind != Constraint::Kind::InsideCircle) return false;
  // |q + t h| = R for the smallest t >= 0 (q inside: exactly one positive root)
  const double b = dot(q, h);
  const double c = dot(q, q) - circ.radius * circ.radius;
  const double disc = b * b - c;
  if (disc < 0.0) return false;
  const double t = -b + std::sqrt(disc);
  if (t < 0.0) return false;
  const Vec2 x = q + t * h;
  return grp.gate[0].clearance(x) >= 0.0 && grp.gate[1].clearance(x) >= 0.0;
}

// D47: is the front inside the mouth's band (both gate half-planes hold at it: the
// exit half's lateral strip, carried along the axis into the ring) and heading
// outward? Driving on, it leaves through the mouth, whatever the ray's angle.
// `slack` (m) relaxes both gate half-planes (D76).
bool front_in_mouth_band(Vec2 q, Vec2 h, const ConstraintGroup& grp, double slack = 0.0) {
  if (grp.gate[0].clearance(q) < -slack || grp.gate[1].clearance(q) < -slack) return false;
  // the gate's edge normal n is the axis's left normal, so the axis is -perp(n)
  const Vec2 axis = -1.0 * perp(grp.gate[0].nrm);
  return dot(h, axis) > 0.0;
}

// D76: is the front past the circle member (outside the offset circle) and in the
// mouth's band relaxed by the boundary margin the gates carry (the body touches,
// at most, the exit half's edge or the median), heading outward?
bool front_through_mouth(Vec2 q, Vec2 h, const ConstraintGroup& grp, double margin) {
  const Constraint& circ = grp.member[1];
  if (circ.kind != Constraint::Kind::InsideCircle || circ.clearance(q) >= 0.0) return false;
  return front_in_mouth_band(q, h, grp, margin);
}

// D7: a road corner bounds the turn from beside the rear axle to kCornerAhead
// ahead of the front (measured at 6-7 m/s, about three steps of travel); D55:
// or to the distance the front covers in boundary.corner_ahead_time, if longer
constexpr double kCornerAhead = 2.0;  // m

// D53: a body turning at constant curvature c about a centre 1/|c| to one side
// sweeps with that side the region outside the circle of radius 1/|c| - side
// about the centre; a corner at (l, e) in the rear-axle frame, clearance g from
// the side, stays clear of it for good when it lies inside that circle:
// l^2 + (1/|c| - |e|)^2 <= (1/|c| - side)^2, i.e. |c| <= 2 g / (l^2 + e^2 - side^2)
double swept_corner_curvature(double l, double e, double side, double g) {
  if (g <= 0.0) return 0.0;
  const double den = l * l + e * e - side * side;
  return den > 0.0 ? 2.0 * g / den : std::numeric_limits<double>::infinity();
}

}  // namespace

CurvatureBounds boundary_bounds(const EgoObs& ego, const BoundarySet& set, const BoundaryParams& bp,
                                const BodyOffsets& off) {
  const double sigma = off.length;
  const Vec2 p{ego.x, ego.y};
  const Vec2 h = unit(ego.theta);
  const Vec2 hn = perp(h);
  const Vec2 pf = p + sigma * h;
  Bound lo_h{-1e9, 1e9}, hi_h{1e9, 1e9}, lo_s{-1e9, 1e9}, hi_s{1e9, 1e9};
  for (int i = 0; i < set.group_count; ++i) {
    const ConstraintGroup& grp = set.groups[static_cast<size_t>(i)];
    if (grp.gated && (ray_enters_mouth(pf, h, grp) || front_in_mouth_band(pf, h, grp))) continue;
    // reflex corner: the member with the most clearance is the one that binds
    int best = 0;
    double gbest = grp.member[0].clearance(pf);
    for (int m = 1; m < grp.count; ++m) {
      const double gm = grp.member[static_cast<size_t>(m)].clearance(pf);
      if (gm > gbest) {
        gbest = gm;
        best = m;
      }
    }
    const Constraint& c = grp.member[static_cast<size_t>(best)];
    const Vec2 grad = c.gradient(pf);
    // (29)/(33)/(34) in path length on the body front: dg/dl = grad.h + sigma c grad.h_perp >= -kappa g
    const double A0 = dot(grad, h);
    double B = sigma * dot(grad, hn);
    // heading straight at the boundary: either turn works, take the left one
    // rather than dropping the bound (a tiny |B| then asks for full lock)
    if (std::abs(B) < 1e-6) B = B >= 0.0 ? 1e-6 : -1e-6;
    // approached within kCirculationSlack of head-on, the sign of B is no choice of
    // the method's; the turn that leaves the boundary (+1 left, -1 right) is:
    // D72: for a circle about the ring's centre, towards the counter-clockwise
    // tangent (inward at the island or an inner arc: the right turn; outward at the
    // outer circle: the left turn), not against the circulation;
    // D74: for a straight road edge, towards the desired orientation, not (as the
    // sign of B did for a ring vehicle in its entry mouth) up the entry half
    if (A0 < -std::cos(kCirculationSlack)) {
      int turn = 0;
      if (c.kind == Constraint::Kind::OutsideCircle) turn = -1;
      else if (c.kind == Constraint::Kind::InsideCircle) turn = 1;
      else if (grp.hard) turn = set.preferred_turn;
      if ((turn > 0 && B < 0.0) || (turn < 0 && B > 0.0)) B = -B;
    }
    const double bound = (-bp.kappa * gbest - A0) / B;
    // D76: a mouth's bound beyond the steering lock (no curvature the vehicle can
    // take keeps it), the front already on the exit half's road and heading out:
    // the group is waived, the vehicle leaves
    const bool beyond_lock = B > 0.0 ? bound > off.max_curvature : bound < -off.max_curvature;
    if (grp.gated && off.max_curvature > 0.0 && beyond_lock && front_through_mouth(pf, h, grp, off.margin))
      continue;
    if (B > 0.0) {
      tighten_lo(grp.hard ? lo_h : lo_s, bound, gbest);
    } else {
      tighten_hi(grp.hard ? hi_h : hi_s, bound, gbest);
    }
  }
  // road corners passing beside the body: keep them outside its side
  for (int i = 0; i < set.corner_count; ++i) {
    const CornerConstraint& cc = set.corners[static_cast<size_t>(i)];
    const Vec2 rel = cc.q - p;
    const double l = dot(rel, h);
    const double e = dot(rel, hn);
    const double side = 0.5 * off.width + off.margin;
    if (l <= 1e-3 || l > sigma + std::max(kCornerAhead, bp.corner_ahead_time * ego.v)) continue;
    // dg/dl = l c >= -kappa g bounds the turn towards the corner, or the swept
    // circle's bound where that is wider (D53)
    const bool swept = cc.swept && bp.swept_entry_corner;
    auto c_max = [&](double g) { return std::max(bp.kappa * g / l, swept ? swept_corner_curvature(l, e, side, g) : 0.0); };
    if (cc.right_side) {
      if (e >= 0.0 || e < -(side + 3.0)) continue;
      const double g = -side - e;  // >= 0 while the corner is clear of the right side
      tighten_lo(lo_h, -c_max(g), g);
    } else {
      if (e <= 0.0 || e > side + 3.0) continue;
      const double g = e - side;
      tighten_hi(hi_h, c_max(g), g);
    }
  }
  CurvatureBounds out;
  // D10: crossing road-edge bounds: the nearer boundary wins
  if (lo_h.value > hi_h.value) {
    out.crossed_hard = true;
    lo_h.value = hi_h.value =
        crossed_bound_curvature(lo_h.value, lo_h.clearance, hi_h.value, hi_h.clearance, 0.0);
  }
  // corridor bounds act inside the road-edge interval; crossing ones resolved the same way
  double lo = std::clamp(lo_s.value, lo_h.value, hi_h.value);
  double hi = std::clamp(hi_s.value, lo_h.value, hi_h.value);
  if (lo_s.value > hi_h.value || hi_s.value < lo_h.value) out.crossed_soft = true;
  if (lo > hi) {
    out.crossed_soft = true;
    lo = hi = crossed_bound_curvature(lo, lo_s.clearance, hi, hi_s.clearance, bp.crossed_blend);
  }
  out.lo = lo;
  out.hi = hi;
  return out;
}

}  // namespace lanefree
