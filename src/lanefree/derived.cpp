#include "lanefree/derived.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "lanefree/math.hpp"

namespace lanefree {

namespace {
// deg, the paper's phi_b (Fig. 5b)
constexpr double kPaperPhiB = 30.0;
// share of the tangent angle acos(R_in/R_out) that phi_b may take at most
constexpr double kPhiBTangentShare = 0.8;
// m, the exit arc's radius where the ring leaves room for it (D33)
constexpr double kExitArcRadius = 8.0;
}  // namespace

double derived_omega_star(const GeometryDef& g, const SpeedParams& s) {
  return s.v_star / g.outer_radius;
}

double derived_phi_b_deg(const GeometryDef& g) {
  const double tangent = rad2deg(std::acos(g.inner_radius / g.outer_radius));
  return std::min(kPaperPhiB, kPhiBTangentShare * tangent);
}

double derived_exit_arc_width(const VehicleParams& vp) { return vp.length + vp.width; }

double derived_exit_arc_radius(const GeometryDef& g) {
  return std::min({kExitArcRadius, 0.25 * g.outer_radius, 0.5 * (g.outer_radius - g.inner_radius)});
}

void resolve_derived(ScenarioDef& sc, const std::function<bool(const std::string&)>& given) {
  Params& P = sc.params;
  const GeometryDef& g = sc.geometry;
  auto derive = [&](const char* key, double& field, double value, const char* unit, const char* rule) {
    if (given(key)) return;
    field = value;
    sc.derived.push_back({key, value, unit, rule});
  };
  derive("speed.omega_star", P.speed.omega_star, derived_omega_star(g, P.speed), "rad/s",
         "speed.v_star / geometry.outer_radius");
  derive("corridor.phi_b_deg", P.corridor.phi_b_deg, derived_phi_b_deg(g), "deg",
         "min(30, 0.8 acos(inner_radius / outer_radius))");
  derive("corridor.exit_arc_width", P.corridor.exit_arc_width, derived_exit_arc_width(P.vehicle), "m",
         "vehicle.length + vehicle.width");
  derive("corridor.exit_arc_radius", P.corridor.exit_arc_radius, derived_exit_arc_radius(g), "m",
         "min(8, outer_radius / 4, (outer_radius - inner_radius) / 2)");
}

}  // namespace lanefree
