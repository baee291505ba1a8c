#include "lanefree/model.hpp"

#include <algorithm>
#include <cmath>

namespace lanefree {

const char* to_string(Phase p) {
  switch (p) {
    case Phase::EntryBranch: return "entry_branch";
    case Phase::RingEntering: return "ring_entering";
    case Phase::Rotating: return "rotating";
    case Phase::RingExiting: return "ring_exiting";
    case Phase::ExitBranch: return "exit_branch";
  }
  return "?";
}

Model::Model(const ScenarioDef& def)
    : scenario(def),
      geometry(def.geometry),
      offsets(body_offsets(geometry, def.params.vehicle, def.params.boundary,
                           planned_turn_radius(def.params.vehicle, def.params.corridor.loop_steer_share))) {
  const Params& P = def.params;
  const int n = geometry.branch_count();
  corridors.reserve(static_cast<size_t>(n * n));
  for (int o = 0; o < n; ++o)
    for (int d = 0; d < n; ++d) corridors.push_back(make_corridor(geometry, o, d, P.corridor, offsets));
  for (int k = 0; k < n; ++k) sectors.push_back(entry_sector(geometry, k, P.density));
  rho_max = max_density(P.vehicle, P.density);
  // D33: a narrow exit is reached on a quarter circle of radius rho that ends at the
  // centre of the exit half on the outer circle (m), along the axis; (27) aims at its start
  for (int k = 0; k < n; ++k) {
    const Branch& b = geometry.branch(k);
    ExitArc ea;
    const double rho = P.corridor.exit_arc_radius;
    ea.active = has_exit_arc(geometry, k, P.corridor);
    const Vec2 mouth = exit_mouth_point(geometry, k);
    const Vec2 start = exit_arc_start(geometry, k, rho);
    ea.approach = {b.angle,
                   b.a,
                   b.n,
                   mouth,
                   std::sqrt(2.0) * rho + 0.75 * rho,
                   std::sqrt(2.0) * rho,
                   deg2rad(P.corridor.exit_arc_max_chord_deg)};
    ea.start_radius = norm(start);
    ea.start_lag = wrap_pi(b.exit_point - std::atan2(start.y, start.x));
    exit_arcs.push_back(ea);
  }
  // (11): |V'(d)| <= gamma1 eps  when  d >= gamma2 (gamma3 + ln(1/eps - 1)). A neighbour
  // moves an acceleration by at most gamma1(v_max) eps v_max / v* through (9) and by
  // (R_out / w*) gamma1(v_max) eps v_max through Phi of (13)-(14); eps is chosen so that
  // both stay below simulation.interaction_tolerance (m/s^2). The elliptic distances
  // (10), (15), (45) are never shorter than the Euclidean one, so the cut-off is safe.
  const double tol = P.simulation.interaction_tolerance;
  const double vmax = P.vehicle.v_max;
  auto reach = [](double eps, double g2, double g3) { return g2 * std::max(0.0, g3 + std::log(1.0 / eps - 1.0)); };
  const double g1s = P.straight.gamma1_0 + P.straight.gamma1_v * vmax;
  const double g1c = P.circular.gamma1_0 + P.circular.gamma1_v * vmax;
  const double eps_s = std::min(0.5, tol * P.speed.v_star / (g1s * vmax));
  const double eps_c = std::min(0.5, tol * P.speed.omega_star / (geometry.outer_radius() * g1c * vmax));
  interaction_cutoff = std::max({reach(eps_s, P.straight.gamma2, P.straight.gamma3),
                                 reach(eps_c, P.circular.rotating.gamma2, P.circular.gamma3),
                                 reach(eps_c, P.circular.entering.gamma2, P.circular.gamma3),
                                 reach(eps_c, P.circular.exiting.gamma2, P.circular.gamma3), P.circular.lambda});
  extent = geometry.outer_radius();
  for (const Branch& b : geometry.branches())
    extent = std::max(extent, b.end_along + b.entry_width + b.exit_width + P.vehicle.length);
  extent += 10.0;
}

Zone zone_of(Phase p) {
  switch (p) {
    case Phase::EntryBranch: return Zone::EntryBranch;
    case Phase::ExitBranch: return Zone::ExitBranch;
    default: return Zone::Ring;
  }
}

}  // namespace lanefree
