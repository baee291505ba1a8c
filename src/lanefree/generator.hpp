// The supported envelope of circular roundabouts and a seeded generator of
// valid roundabouts across it (docs/envelope.md).
#pragma once

#include <cstdint>
#include <string>

#include "lanefree/params.hpp"

namespace lanefree {

// Which roundabouts lanefree supports: the loader rejects geometries outside it
// (exit 2), and the generator draws inside it.
struct Envelope {
  double inner_radius_min = 15.0;   // m
  double inner_radius_max = 150.0;  // m
  double ring_width_min = 12.0;     // m, R_out - R_in
  double ring_width_max = 50.0;     // m
  int branches_min = 3;
  int branches_max = 16;
  double half_width_min = 3.0;   // m, entry and exit halves independently
  double half_width_max = 15.0;  // m
  double length_min = 30.0;      // m, branch length beyond the outer circle
};

// The envelope lanefree states (docs/envelope.md).
inline constexpr Envelope kEnvelope{};

// Angular span (rad) on the outer circle of a branch's mouth, from its exit
// corner (clockwise of the axis) to its entry corner.
double mouth_span(double outer_radius, double entry_width, double exit_width);

// What the generator draws. Every roundabout it returns lies inside `env`, with
// mouths that do not overlap.
struct GeneratorOptions {
  Envelope envelope = kEnvelope;
  double length_max = 80.0;  // m, branch lengths are drawn in [length_min, length_max]
  // most of the outer circle that mouths may take together; widths drawn wider
  // are scaled down towards the minimum until they fit
  double mouth_fill_max = 0.7;
  // the smallest gap between two mouths as a share of an even gap (gaps are
  // uneven: each is drawn in [gap_share_min, 1] and then normalised)
  double gap_share_min = 0.05;
};

// A roundabout drawn from `seed`: ring radii, branch count, widths, lengths and
// uneven axis angles. Same seed, same roundabout, on every platform (own
// generator, no standard-library distributions).
GeometryDef generate_roundabout(std::uint64_t seed, const GeneratorOptions& opt = {});

// The scenario text of a generated roundabout: `name`, its geometry and, when
// vehicles_per_minute > 0, a generated demand of that rate over `duration` s
// (OD weights entry width x exit width, the default of [demand.generate]).
std::string roundabout_toml(const std::string& name, const GeometryDef& g, std::uint64_t seed,
                            double vehicles_per_minute = 0.0, double duration = 0.0);

}  // namespace lanefree
