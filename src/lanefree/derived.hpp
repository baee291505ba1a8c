// Settings that lanefree derives from the geometry and the vehicle where a
// scenario does not give them (docs/decisions.md D48). Each rule reproduces the
// paper's value on the Étoile and scales with the roundabout elsewhere.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "lanefree/params.hpp"

namespace lanefree {

// speed.omega_star (rad/s): v* / R_out, the angular speed of v* on the outer
// circle; the paper's omega* in [0, v_max / R_out] (12 m/s / 84 m = 0.143 on the Étoile)
double derived_omega_star(const GeometryDef& g, const SpeedParams& s);
// corridor.phi_b_deg (deg): the paper's 30 deg where the approach line from the
// inner circle leaves the island outward with room (30 <= 0.8 acos(R_in/R_out)),
// else 0.8 acos(R_in/R_out), a fifth of the tangent angle away from grazing it
double derived_phi_b_deg(const GeometryDef& g);
// corridor.exit_arc_width (m): sigma + w, a half narrower than the body's length
// plus its width is reached on an exit arc
double derived_exit_arc_width(const VehicleParams& vp);
// corridor.exit_arc_radius (m): 8 m, at most R_out / 4 (the loader's bound). Not
// held to half the ring width (D85): on the thinnest rings that made the arc too
// tight for a body to turn on it into a 3 m half; with R_out - R_in >= 12 m its
// start still lies at least 4 m outside the island
double derived_exit_arc_radius(const GeometryDef& g);

// Fills every derivable key that `given` says the scenario does not set, and
// records it in scenario.derived.
void resolve_derived(ScenarioDef& scenario, const std::function<bool(const std::string&)>& given);

}  // namespace lanefree
