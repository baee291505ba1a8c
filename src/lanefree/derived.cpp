#include "lanefree/derived.hpp"

#include <algorithm>
#include <cmath>

#include <fmt/format.h>

#include "lanefree/math.hpp"
#include "lanefree/param_registry.hpp"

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
  return std::min(kExitArcRadius, 0.25 * g.outer_radius);  // D48, D85
}

void resolve_derived(ScenarioDef& sc, const std::function<bool(const std::string&)>& given) {
  Params& P = sc.params;
  const GeometryDef& g = sc.geometry;
  // the unit and the rule as the parameter registry states them
  auto derive = [&](const char* key, double& field, double value) {
    if (given(key)) return;
    field = value;
    const ParamInfo* info = find_param(key);
    sc.derived.push_back({key, value, std::string(info->unit), std::string(info->derived_rule)});
  };
  derive("speed.omega_star", P.speed.omega_star, derived_omega_star(g, P.speed));
  derive("corridor.phi_b_deg", P.corridor.phi_b_deg, derived_phi_b_deg(g));
  derive("corridor.exit_arc_width", P.corridor.exit_arc_width, derived_exit_arc_width(P.vehicle));
  derive("corridor.exit_arc_radius", P.corridor.exit_arc_radius, derived_exit_arc_radius(g));
}

}  // namespace lanefree
