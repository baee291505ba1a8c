// The immutable model of a run: the scenario, the roundabout, the OD corridors
// and everything derived from them once, before the first step.
#pragma once

#include <cstdint>
#include <vector>

#include "lanefree/corridor.hpp"
#include "lanefree/density.hpp"
#include "lanefree/geometry.hpp"
#include "lanefree/orientation.hpp"
#include "lanefree/params.hpp"

namespace lanefree {

// Driving phases (docs/decisions.md D5). Phases only move forward, so a vehicle
// cannot chatter between two controllers.
enum class Phase : std::uint8_t { EntryBranch, RingEntering, Rotating, RingExiting, ExitBranch };
const char* to_string(Phase p);

// Immutable: what the world is.
struct Model {
  ScenarioDef scenario;
  Roundabout geometry;
  std::vector<Corridor> corridors;  // index origin * branch_count + destination
  BodyOffsets offsets;
  std::vector<Sector> sectors;  // per entrance, for rho_sec of (20)
  // per exit branch: the exit arc of a narrow exit (active = false: (27) alone, D33)
  struct ExitArc {
    bool active = false;
    ExitApproach approach;
    double start_radius = 0.0;  // m, radius of the arc's start, the target of (27)
    double start_lag = 0.0;     // rad, polar angle from the arc's start to the exit point
  };
  std::vector<ExitArc> exit_arcs;
  double rho_max = 0.0;         // (18)
  // m: beyond this front-to-front distance the potential (11) is below
  // simulation.interaction_tolerance of its peak, and the pair is not evaluated
  double interaction_cutoff = 0.0;
  double extent = 0.0;  // m, half size of the square that holds the network

  explicit Model(const ScenarioDef& def);
  const Params& params() const { return scenario.params; }
  const Corridor& corridor(int o, int d) const {
    return corridors[static_cast<size_t>(o * geometry.branch_count() + d)];
  }
};

// The corridor zone of a phase: the two branch phases and the three ring phases.
Zone zone_of(Phase p);

}  // namespace lanefree
