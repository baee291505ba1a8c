// Generated demand ([demand.generate]): vehicles drawn from an OD weight matrix and
// a release-rate profile with the seeded generator (docs/decisions.md D30).
#pragma once

#include <cstdint>
#include <span>
#include <vector>

#include "lanefree/params.hpp"

namespace lanefree {

// Start and length (s) of each profile interval of [0, duration): intervals of
// `interval` seconds, the last one cut at `duration`.
struct ProfileInterval {
  double start = 0.0;
  double length = 0.0;
};
std::vector<ProfileInterval> profile_intervals(double duration, double interval);

// Integers summing to `total`, proportional to `weights` (>= 0, not all 0), by the
// largest-remainder (Hamilton) method: floor of each quota, then one more to the
// largest fractional parts, ties to the lower index.
std::vector<std::int64_t> largest_remainder(std::int64_t total, std::span<const double> weights);

// The OD weights of g for the geometry: g.matrix, or entry_width(o) * exit_width(d).
std::vector<std::vector<double>> od_weights(const DemandGenerate& g, const GeometryDef& geo);

// The generated vehicles in release-time order (lateral and speed left to the
// release stage). Deterministic in (g, geo, seed):
//   1. counts per interval k: largest_remainder(total, profile[k] * length_k);
//   2. inside interval k, its count of release times uniform in [start_k, start_k + length_k);
//   3. in release-time order, each vehicle's OD drawn with probability weight(o, d) / sum.
// The generator is SplitMix64 seeded with seed ^ kDemandSeedSalt, a stream apart
// from the one the simulation draws alpha and lateral positions from.
std::vector<VehicleDemand> generate_demand(const DemandGenerate& g, const GeometryDef& geo,
                                           std::uint64_t seed);

inline constexpr std::uint64_t kDemandSeedSalt = 0x6A09E667F3BCC909ULL;  // sqrt(2), fractional bits

}  // namespace lanefree
