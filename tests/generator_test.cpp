// The roundabout generator: every roundabout it draws lies inside the envelope,
// loads through the scenario loader unchanged, and has mouths that do not overlap.
#include "lanefree/generator.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <vector>

#include "lanefree/math.hpp"
#include "lanefree/scenario_io.hpp"

namespace lanefree {
namespace {

TEST(Generator, SameSeedSameRoundabout) {
  const std::string a = roundabout_toml("g", generate_roundabout(7), 7);
  const std::string b = roundabout_toml("g", generate_roundabout(7), 7);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, roundabout_toml("g", generate_roundabout(8), 7));
}

TEST(Generator, EveryDrawIsInsideTheEnvelopeAndLoads) {
  const Envelope& env = kEnvelope;
  int small_ring = 0, large_ring = 0, few = 0, many = 0;
  for (std::uint64_t seed = 1; seed <= 300; ++seed) {
    SCOPED_TRACE(seed);
    const GeometryDef g = generate_roundabout(seed);
    const double w = g.outer_radius - g.inner_radius;
    EXPECT_GE(g.inner_radius, env.inner_radius_min);
    EXPECT_LE(g.inner_radius, env.inner_radius_max);
    EXPECT_GE(w, env.ring_width_min - 1e-9);
    EXPECT_LE(w, env.ring_width_max + 1e-9);
    const int n = static_cast<int>(g.branches.size());
    EXPECT_GE(n, env.branches_min);
    EXPECT_LE(n, env.branches_max);
    small_ring += g.inner_radius < 30.0;
    large_ring += g.inner_radius > 100.0;
    few += n <= 4;
    many += n >= 15;
    // mouths in counter-clockwise order never overlap
    struct Span {
      double lo, hi;
    };
    std::vector<Span> spans;
    for (const BranchDef& b : g.branches) {
      EXPECT_GE(b.entry_width, env.half_width_min);
      EXPECT_LE(b.entry_width, env.half_width_max);
      EXPECT_GE(b.exit_width, env.half_width_min);
      EXPECT_LE(b.exit_width, env.half_width_max);
      EXPECT_GE(b.length, env.length_min);
      const double a = deg2rad(b.angle_deg);
      spans.push_back({a - std::asin(b.exit_width / g.outer_radius), a + std::asin(b.entry_width / g.outer_radius)});
    }
    std::sort(spans.begin(), spans.end(), [](const Span& x, const Span& y) { return x.lo < y.lo; });
    for (size_t i = 0; i < spans.size(); ++i) {
      const Span& s = spans[i];
      const Span& t = spans[(i + 1) % spans.size()];
      const double next_lo = i + 1 < spans.size() ? t.lo : t.lo + kTwoPi;
      EXPECT_LT(s.hi, next_lo) << "mouths " << i << " and " << (i + 1) % spans.size() << " overlap";
    }
    // the loader takes the text as it is
    const std::string text = roundabout_toml("gen", g, seed, 30.0, 600.0);
    ScenarioDef sc;
    ASSERT_NO_THROW(sc = parse_scenario(text, "generated.toml")) << text;
    EXPECT_EQ(sc.geometry.branches.size(), g.branches.size());
    EXPECT_EQ(sc.demand.vehicles.size(), 300U);
  }
  // the draws reach every corner of the envelope
  EXPECT_GT(small_ring, 10);
  EXPECT_GT(large_ring, 10);
  EXPECT_GT(few, 10);
  EXPECT_GT(many, 10);
}

// the reasons docs/envelope.md gives for the bounds, in the default parameters' numbers
TEST(Envelope, BoundsKeepTheirStatedReasons) {
  const Envelope& e = kEnvelope;
  const Params p;
  // the narrowest half leaves about 1 m beside a body and its two margins
  EXPECT_NEAR(e.half_width_min - (p.vehicle.width + 2.0 * p.boundary.margin), 1.1, 1e-9);
  // the widest half has a mouth on the smallest outer circle
  EXPECT_LT(e.half_width_max, e.inner_radius_min + e.ring_width_min);
  // minimum-width mouths on the smallest outer circle: with the most branches,
  // more than a vehicle length of outer circle is left between two mouths; with
  // one branch more, less
  const double r = e.inner_radius_min + e.ring_width_min;
  const double span = mouth_span(r, e.half_width_min, e.half_width_min);
  auto gap = [&](int n) { return r * (kTwoPi - n * span) / n; };
  EXPECT_GT(gap(e.branches_max), p.vehicle.length);
  EXPECT_LT(gap(e.branches_max + 1), p.vehicle.length);
  // on the shortest branch a vehicle released at v* can stop before the stop line
  const double to_line = e.length_min - p.vehicle.length - p.density.stop_line_margin;
  EXPECT_GT(to_line, p.speed.v_star * p.speed.v_star / (2.0 * -p.vehicle.F_min));
  // following the tightest inner circle takes under a third of the steering limit
  EXPECT_LT(std::atan(p.vehicle.length / e.inner_radius_min),
            deg2rad(p.vehicle.delta_max_deg) / 3.0);
}

}  // namespace
}  // namespace lanefree
