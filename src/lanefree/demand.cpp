#include "lanefree/demand.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numeric>

#include "lanefree/simulation.hpp"  // SplitMix64

namespace lanefree {

std::vector<ProfileInterval> profile_intervals(double duration, double interval) {
  assert(duration > 0.0 && interval > 0.0);
  // a remainder below 1e-9 of an interval is rounding, not an interval of its own
  const auto count = static_cast<std::size_t>(std::max(1.0, std::ceil(duration / interval - 1e-9)));
  std::vector<ProfileInterval> out(count);
  for (std::size_t k = 0; k < count; ++k) {
    out[k].start = static_cast<double>(k) * interval;
    out[k].length = (k + 1 == count) ? duration - out[k].start : interval;
  }
  return out;
}

std::vector<std::int64_t> largest_remainder(std::int64_t total, std::span<const double> weights) {
  const double sum = std::accumulate(weights.begin(), weights.end(), 0.0);
  assert(total >= 0 && sum > 0.0);
  std::vector<std::int64_t> out(weights.size(), 0);
  std::vector<double> frac(weights.size(), 0.0);
  std::int64_t given = 0;
  for (std::size_t k = 0; k < weights.size(); ++k) {
    const double quota = static_cast<double>(total) * weights[k] / sum;
    out[k] = static_cast<std::int64_t>(std::floor(quota));
    frac[k] = quota - std::floor(quota);
    given += out[k];
  }
  // the floors sum to at most total, and to more than total - (number of positive
  // weights): one pass over the largest fractional parts settles the rest
  std::vector<std::size_t> order(weights.size());
  std::iota(order.begin(), order.end(), std::size_t{0});
  std::stable_sort(order.begin(), order.end(),
                   [&](std::size_t a, std::size_t b) { return frac[a] > frac[b]; });
  for (std::size_t r = 0; given < total && r < order.size(); ++r) {
    if (weights[order[r]] <= 0.0) continue;
    ++out[order[r]];
    ++given;
  }
  assert(given == total);
  return out;
}

std::vector<std::vector<double>> od_weights(const DemandGenerate& g, const GeometryDef& geo) {
  if (!g.matrix.empty()) return g.matrix;
  const std::size_t n = geo.branches.size();
  std::vector<std::vector<double>> w(n, std::vector<double>(n, 0.0));
  for (std::size_t o = 0; o < n; ++o)
    for (std::size_t d = 0; d < n; ++d)
      w[o][d] = geo.branches[o].entry_width * geo.branches[d].exit_width;
  return w;
}

std::vector<VehicleDemand> generate_demand(const DemandGenerate& g, const GeometryDef& geo,
                                           std::uint64_t seed) {
  SplitMix64 rng(seed ^ kDemandSeedSalt);
  const std::vector<ProfileInterval> iv = profile_intervals(g.duration, g.interval);
  std::vector<double> rate(iv.size(), 1.0);
  for (std::size_t k = 0; k < iv.size() && k < g.profile.size(); ++k) rate[k] = g.profile[k];
  std::vector<double> share(iv.size());
  for (std::size_t k = 0; k < iv.size(); ++k) share[k] = rate[k] * iv[k].length;
  const std::vector<std::int64_t> counts = largest_remainder(g.total, share);

  // 1-2: release times, interval by interval, sorted inside each interval
  std::vector<double> times;
  times.reserve(static_cast<std::size_t>(g.total));
  for (std::size_t k = 0; k < iv.size(); ++k) {
    const auto first = times.size();
    for (std::int64_t i = 0; i < counts[k]; ++i)
      times.push_back(iv[k].start + iv[k].length * rng.uniform());
    std::sort(times.begin() + static_cast<std::ptrdiff_t>(first), times.end());
  }

  // 3: ODs by inverse transform of the cumulative weights (row-major: origin, then destination)
  const auto w = od_weights(g, geo);
  const std::size_t n = geo.branches.size();
  std::vector<double> cum;
  cum.reserve(n * n);
  double acc = 0.0;
  for (std::size_t o = 0; o < n; ++o)
    for (std::size_t d = 0; d < n; ++d) cum.push_back(acc += w[o][d]);
  std::vector<VehicleDemand> out;
  out.reserve(times.size());
  for (double t : times) {
    const double x = rng.uniform() * acc;
    // the first OD whose cumulative weight exceeds x: zero weights are never drawn
    auto it = std::upper_bound(cum.begin(), cum.end(), x);
    if (it == cum.end()) --it;                           // x == acc only through rounding
    while (it != cum.begin() && *it == *(it - 1)) --it;  // never land on a zero weight
    const auto idx = static_cast<std::size_t>(it - cum.begin());
    VehicleDemand v;
    v.release_time = t;
    v.origin = static_cast<int>(idx / n);
    v.destination = static_cast<int>(idx % n);
    out.push_back(v);
  }
  return out;
}

}  // namespace lanefree
