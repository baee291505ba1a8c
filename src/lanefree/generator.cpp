#include "lanefree/generator.hpp"

#include <algorithm>
#include <cmath>
#include <vector>

#include <fmt/format.h>

#include "lanefree/math.hpp"
#include "lanefree/simulation.hpp"  // SplitMix64

namespace lanefree {

namespace {

// a stream apart from the simulation's and the demand's draws of the same seed
constexpr std::uint64_t kGeneratorSeedSalt = 0x6A09E667F3BCC908ULL;

double round_to(double x, double step) { return std::round(x / step) * step; }

}  // namespace

double mouth_span(double outer_radius, double entry_width, double exit_width) {
  return std::asin(entry_width / outer_radius) + std::asin(exit_width / outer_radius);
}

GeometryDef generate_roundabout(std::uint64_t seed, const GeneratorOptions& opt) {
  const Envelope& env = opt.envelope;
  SplitMix64 rng(seed ^ kGeneratorSeedSalt);
  auto between = [&](double lo, double hi) { return lo + (hi - lo) * rng.uniform(); };
  GeometryDef g;
  // radii log-uniform, so small and large rings are drawn alike; values on a
  // 0.1 m grid so that the scenario text holds them exactly
  const double r_in = round_to(
      std::exp(between(std::log(env.inner_radius_min), std::log(env.inner_radius_max))), 0.1);
  const double width = round_to(between(env.ring_width_min, env.ring_width_max), 0.1);
  g.inner_radius = std::clamp(r_in, env.inner_radius_min, env.inner_radius_max);
  g.outer_radius = g.inner_radius + std::clamp(width, env.ring_width_min, env.ring_width_max);
  const int n = std::min(env.branches_max,
                         env.branches_min + static_cast<int>(rng.uniform() *
                                                             (env.branches_max - env.branches_min + 1)));
  const double R = g.outer_radius;
  std::vector<double> entry(static_cast<size_t>(n)), exit(static_cast<size_t>(n)),
      length(static_cast<size_t>(n)), share(static_cast<size_t>(n));
  for (int k = 0; k < n; ++k) {
    entry[static_cast<size_t>(k)] = between(env.half_width_min, env.half_width_max);
    exit[static_cast<size_t>(k)] = between(env.half_width_min, env.half_width_max);
    length[static_cast<size_t>(k)] = round_to(between(env.length_min, opt.length_max), 0.1);
    share[static_cast<size_t>(k)] = between(opt.gap_share_min, 1.0);
  }
  // widths too wide to fit are scaled towards the minimum until the mouths take
  // at most mouth_fill_max of the circle (bisection on the scale)
  auto fill = [&](double scale) {
    double sum = 0.0;
    for (int k = 0; k < n; ++k) {
      const double en = env.half_width_min + scale * (entry[static_cast<size_t>(k)] - env.half_width_min);
      const double ex = env.half_width_min + scale * (exit[static_cast<size_t>(k)] - env.half_width_min);
      sum += mouth_span(R, en, ex);
    }
    return sum / kTwoPi;
  };
  double scale = 1.0;
  if (fill(1.0) > opt.mouth_fill_max) {
    double lo = 0.0, hi = 1.0;
    for (int it = 0; it < 50; ++it) {
      const double mid = 0.5 * (lo + hi);
      (fill(mid) > opt.mouth_fill_max ? hi : lo) = mid;
    }
    scale = lo;
  }
  double spans = 0.0;
  for (int k = 0; k < n; ++k) {
    auto& en = entry[static_cast<size_t>(k)];
    auto& ex = exit[static_cast<size_t>(k)];
    // rounded down to the cm grid, so the rounding never widens a mouth
    en = std::floor(100.0 * (env.half_width_min + scale * (en - env.half_width_min))) / 100.0;
    ex = std::floor(100.0 * (env.half_width_min + scale * (ex - env.half_width_min))) / 100.0;
    en = std::max(en, env.half_width_min);
    ex = std::max(ex, env.half_width_min);
    spans += mouth_span(R, en, ex);
  }
  // uneven gaps between consecutive mouths, then the axis angles that they give
  double share_sum = 0.0;
  for (double s : share) share_sum += s;
  const double free_arc = kTwoPi - spans;
  double at = between(0.0, kTwoPi);  // where branch 0's exit corner lies
  for (int k = 0; k < n; ++k) {
    const size_t i = static_cast<size_t>(k);
    BranchDef b;
    b.name = fmt::format("B{}", k);
    const double to_axis = std::asin(exit[i] / R);
    b.angle_deg = rad2deg(wrap_2pi(at + to_axis));
    b.entry_width = entry[i];
    b.exit_width = exit[i];
    b.length = length[i];
    g.branches.push_back(b);
    at += mouth_span(R, entry[i], exit[i]) + free_arc * share[i] / share_sum;
  }
  // angles on a 0.001 degree grid: the rounding moves a mouth by under 0.3 cm, far
  // less than the smallest gap
  for (BranchDef& b : g.branches) b.angle_deg = round_to(b.angle_deg, 0.001);
  return g;
}

std::string roundabout_toml(const std::string& name, const GeometryDef& g, std::uint64_t seed,
                            double vehicles_per_minute, double duration) {
  std::string out;
  out += fmt::format("# A generated roundabout (lanefree generate --seed {}).\n\n", seed);
  out += fmt::format("name = \"{}\"\n\n[geometry]\n", name);
  out += fmt::format("inner_radius = {:.1f}  # m, R_in\nouter_radius = {:.1f}  # m, R_out\n", g.inner_radius,
                     g.outer_radius);
  for (const BranchDef& b : g.branches) {
    out += "\n[[geometry.branches]]\n";
    out += fmt::format("name = \"{}\"\nangle_deg = {:.3f}\nentry_width = {:.2f}\nexit_width = {:.2f}\nlength = {:.1f}\n",
                       b.name, b.angle_deg, b.entry_width, b.exit_width, b.length);
  }
  if (vehicles_per_minute > 0.0 && duration > 0.0) {
    const auto total = static_cast<long long>(std::llround(vehicles_per_minute * duration / 60.0));
    out += fmt::format(
        "\n# {} vehicles a minute for {} s, OD weights entry width x exit width\n"
        "[demand.generate]\ntotal = {}\nduration = {}\n",
        vehicles_per_minute, duration, std::max(1LL, total), duration);
  }
  return out;
}

}  // namespace lanefree
