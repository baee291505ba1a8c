// Property test over generated roundabouts: on each of a fixed set of roundabouts
// drawn across the envelope, every OD is driven by a lone vehicle from three
// lateral positions of its release range, and the physical bar is checked from
// the audit of each trip. The seeds were fixed before any controller was tuned
// on them.
#include <gtest/gtest.h>

#include <array>
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "lanefree/generator.hpp"
#include "lanefree/scenario_io.hpp"
#include "lanefree/simulation.hpp"

namespace lanefree {
namespace {

struct LoneResult {
  int trips = 0;
  int failed = 0;       // trips that fail the bar (hard or soft)
  int hard_failed = 0;  // trips with a hard count: collision, off-road, wrong-way, wrong exit, unfinished, numerical
  int planned_laps = 0;  // trips that chose one more lap on the entry branch (D52, D68): not failures
  std::string report;   // one line per failed trip
};

// s of simulated time a lone trip may take before it counts as unfinished: the
// longest route (a U-turn round the outer circle and both branches) at 2 m/s
double trip_limit(const GeometryDef& g) {
  double longest = 0.0;
  for (const BranchDef& b : g.branches) longest = std::max(longest, b.length);
  return (2.0 * kPi * g.outer_radius + 2.0 * longest) / 2.0;
}

LoneResult drive_each_od(std::uint64_t seed) {
  const GeometryDef geo = generate_roundabout(seed);
  ScenarioDef base = parse_scenario(roundabout_toml("gen", geo, seed), "generated.toml");
  const int n = static_cast<int>(base.geometry.branches.size());
  base.params.simulation.duration = trip_limit(base.geometry);
  const auto probe = std::make_shared<const Model>(base);
  LoneResult out;
  std::ostringstream rep;
  for (int o = 0; o < n; ++o)
    for (int d = 0; d < n; ++d) {
      const LateralRange lr = release_lateral_range(*probe, o, d);
      for (int k = 0; k < 3; ++k) {
        ScenarioDef sc = base;
        VehicleDemand v;
        v.origin = o;
        v.destination = d;
        v.lateral = lr.lo + (lr.hi - lr.lo) * 0.5 * k;
        sc.demand.vehicles = {v};
        sc.demand.explicit_count = 1;
        Simulation sim(std::make_shared<const Model>(sc));
        std::vector<Row> rows;
        while (!sim.finished()) sim.step(rows);
        sim.finalize();
        const Audit& a = sim.audit();
        const Trip& t = sim.trips().front();
        ++out.trips;
        out.planned_laps += static_cast<int>(a.planned_laps);
        const bool hard_ok = a.collision_events == 0 && a.offroad_steps == 0 && a.wrong_way_steps == 0 &&
                             a.wrong_exits == 0 && a.unfinished == 0 && a.numerical_issues == 0;
        const bool ok = hard_ok && a.missed_exits == 0 && a.dev_beyond_theta == 0 && a.corridor_violations == 0;
        if (ok) continue;
        ++out.failed;
        out.hard_failed += !hard_ok;
        rep << "  seed " << seed << " OD " << o << "->" << d << " (" << to_string(probe->corridor(o, d).kind)
            << ") lateral " << *v.lateral << ": offroad " << a.offroad_steps << " (max "
            << a.max_offroad_depth << " m), wrong-way " << a.wrong_way_steps << ", missed "
            << a.missed_exits << ", wrong exit " << a.wrong_exits << ", unfinished " << a.unfinished
            << ", beyond Theta " << a.dev_beyond_theta << ", corridor " << a.corridor_violations
            << ", numerical " << a.numerical_issues << ", exit " << t.exit_branch << "\n";
      }
    }
  out.report = rep.str();
  return out;
}

std::string describe(std::uint64_t seed) {
  const GeometryDef g = generate_roundabout(seed);
  std::ostringstream s;
  s << "roundabout seed " << seed << ": R_in " << g.inner_radius << " R_out " << g.outer_radius << ", "
    << g.branches.size() << " branches";
  return s.str();
}

// Thirty roundabouts spread over the envelope (seeds 1-30 of the generator, fixed
// before any controller was tuned on them).
//
// The bar (every count zero, soft ones included) is the acceptance target; it does
// not hold yet on every roundabout (docs/results.md). This test is a ratchet: no
// roundabout may fail more lone trips than measured on 2026-12-18 with the chord
// tangent to a narrow exit's arc (decisions.md D66; one trip left, of seed 18;
// per seed below),
// and with LANEFREE_FULL_BAR=1 in the environment (`make verify-lone`) it asserts
// the bar itself. The report of every failing trip is printed either way.
struct Limit {
  int hard;  // trips with a hard count
  int all;   // trips failing the bar, hard or soft
};
constexpr std::array<Limit, 30> kMeasured = {{
    {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0},
    {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 1}, {0, 0}, {0, 0},
    {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0}, {0, 0},
}};

bool full_bar() {
  const char* v = std::getenv("LANEFREE_FULL_BAR");
  return v != nullptr && std::string(v) == "1";
}

class LoneVehicles : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(LoneVehicles, EveryOdFromThreeLateralPositionsMeetsTheBar) {
  const std::uint64_t seed = GetParam();
  const LoneResult r = drive_each_od(seed);
  const Limit lim = full_bar() ? Limit{0, 0} : kMeasured[static_cast<size_t>(seed - 1)];
  std::printf("%s: %d trips, %d fail the bar (%d with a hard count), %d planned laps\n", describe(seed).c_str(),
              r.trips, r.failed, r.hard_failed, r.planned_laps);
  EXPECT_GT(r.trips, 0);
  EXPECT_LE(r.hard_failed, lim.hard) << describe(seed) << "\n" << r.report;
  EXPECT_LE(r.failed, lim.all) << describe(seed) << "\n" << r.report;
}

INSTANTIATE_TEST_SUITE_P(Generated, LoneVehicles, ::testing::Range<std::uint64_t>(1, 31));

}  // namespace
}  // namespace lanefree
