// Property test over generated roundabouts: on each of a fixed set of roundabouts
// drawn across the envelope, every OD is driven by a lone vehicle from three
// lateral positions of its release range, and the physical bar is checked from
// the audit of each trip. The seeds were fixed before any controller was tuned
// on them.
#include <gtest/gtest.h>

#include <cstdio>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "envelope_cases.hpp"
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

// the generated roundabout of `seed` with no demand, each run long enough for a lone trip
ScenarioDef lone_base(std::uint64_t seed) {
  ScenarioDef base = parse_scenario(roundabout_toml("gen", generate_roundabout(seed), seed), "generated.toml");
  base.params.simulation.duration = trip_limit(base.geometry);
  return base;
}

struct LoneTrip {
  Audit audit;
  Trip trip;
};
// one vehicle o -> d released at `lateral` (and `speed`, else v*), run to its end
LoneTrip drive_lone(ScenarioDef sc, int o, int d, double lateral, std::optional<double> speed = std::nullopt) {
  VehicleDemand v;
  v.origin = o;
  v.destination = d;
  v.lateral = lateral;
  v.speed = speed;
  sc.demand.vehicles = {v};
  sc.demand.explicit_count = 1;
  Simulation sim(std::make_shared<const Model>(sc));
  std::vector<Row> rows;
  while (!sim.finished()) sim.step(rows);
  sim.finalize();
  return {sim.audit(), sim.trips().front()};
}

// every OD of `base`, from `laterals` evenly spaced release positions across each
// OD's range (3: its two ends and its middle, 1: its middle); `speed` the release
// speed (none: v*); `label` names the roundabout in the report
LoneResult drive_each_od_of(const ScenarioDef& base, const std::string& label, int laterals = 3,
                            std::optional<double> speed = std::nullopt) {
  const int n = static_cast<int>(base.geometry.branches.size());
  const auto probe = std::make_shared<const Model>(base);
  LoneResult out;
  std::ostringstream rep;
  for (int o = 0; o < n; ++o)
    for (int d = 0; d < n; ++d) {
      const LateralRange lr = release_lateral_range(*probe, o, d);
      for (int k = 0; k < laterals; ++k) {
        const double share = laterals == 1 ? 0.5 : static_cast<double>(k) / (laterals - 1);
        const double lateral = lr.lo + (lr.hi - lr.lo) * share;
        const LoneTrip run = drive_lone(base, o, d, lateral, speed);
        const Audit& a = run.audit;
        const Trip& t = run.trip;
        ++out.trips;
        out.planned_laps += static_cast<int>(a.planned_laps);
        const bool hard_ok = a.collision_events == 0 && a.offroad_steps == 0 && a.wrong_way_steps == 0 &&
                             a.wrong_exits == 0 && a.unfinished == 0 && a.numerical_issues == 0;
        const bool ok = hard_ok && a.missed_exits == 0 && a.dev_beyond_theta == 0 && a.corridor_violations == 0;
        if (ok) continue;
        ++out.failed;
        out.hard_failed += !hard_ok;
        rep << "  " << label << " OD " << o << "->" << d << " (" << to_string(probe->corridor(o, d).kind)
            << ") lateral " << lateral << ": offroad " << a.offroad_steps << " (max "
            << a.max_offroad_depth << " m), wrong-way " << a.wrong_way_steps << ", missed "
            << a.missed_exits << ", wrong exit " << a.wrong_exits << ", unfinished " << a.unfinished
            << ", beyond Theta " << a.dev_beyond_theta << ", corridor " << a.corridor_violations
            << ", numerical " << a.numerical_issues << ", exit " << t.exit_branch << "\n";
      }
    }
  out.report = rep.str();
  return out;
}

LoneResult drive_each_od(std::uint64_t seed, int laterals = 3, std::optional<double> speed = std::nullopt) {
  return drive_each_od_of(lone_base(seed), "seed " + std::to_string(seed), laterals, speed);
}

std::string describe(std::uint64_t seed) {
  const GeometryDef g = generate_roundabout(seed);
  std::ostringstream s;
  s << "roundabout seed " << seed << ": R_in " << g.inner_radius << " R_out " << g.outer_radius << ", "
    << g.branches.size() << " branches";
  return s.str();
}

// Thirty roundabouts spread over the envelope (seeds 1-30 of the generator, fixed
// before any controller was tuned on them), held to the whole bar: every count
// zero, soft ones included (met by every trip since the entering reference
// governor, decisions.md D77, 2026-12-18). The report of every failing trip is
// printed.
class LoneVehicles : public ::testing::TestWithParam<std::uint64_t> {};

// prints the counts of `r` and holds every trip of roundabout `seed` to the whole bar
void expect_every_trip_meets_the_bar(std::uint64_t seed, const LoneResult& r, const char* how) {
  std::printf("%s%s: %d trips, %d fail the bar (%d with a hard count), %d planned laps\n", describe(seed).c_str(),
              how, r.trips, r.failed, r.hard_failed, r.planned_laps);
  EXPECT_GT(r.trips, 0);
  EXPECT_EQ(r.hard_failed, 0) << describe(seed) << "\n" << r.report;
  EXPECT_EQ(r.failed, 0) << describe(seed) << "\n" << r.report;
}

TEST_P(LoneVehicles, EveryOdFromThreeLateralPositionsMeetsTheBar) {
  const std::uint64_t seed = GetParam();
  expect_every_trip_meets_the_bar(seed, drive_each_od(seed), "");
}

INSTANTIATE_TEST_SUITE_P(Generated, LoneVehicles, ::testing::Range<std::uint64_t>(1, 31));

// The same thirty roundabouts, every OD from the middle of its release range at
// 2 m/s, as a vehicle leaves a queue: it accelerates at F_max all the way to its
// exit instead of braking from v* into it, and tracks its desired orientation
// more closely. Before D82 seed 2's next-branch OD 7 -> 9 (an exit half of 3.34 m
// on a ring of R_out 30.5 m, neither a loop nor the exit arc) followed (27) out to
// the outer circle, reached the exit median 55-70 deg off the exit axis and cut
// the exit's corner off the road (0.085 m); released at v* it lagged (27), stayed
// further in and passed. Held to the whole bar, as the trips at v*.
class LoneVehiclesSlow : public ::testing::TestWithParam<std::uint64_t> {};

TEST_P(LoneVehiclesSlow, EveryOdReleasedAtTwoMetresASecondMeetsTheBar) {
  const std::uint64_t seed = GetParam();
  expect_every_trip_meets_the_bar(seed, drive_each_od(seed, 1, 2.0), ", released at 2 m/s");
}

INSTANTIATE_TEST_SUITE_P(Generated, LoneVehiclesSlow, ::testing::Range<std::uint64_t>(1, 31));

// D77: seed 18's OD 6 -> 7 (entry corner binding the first turn at 12 m/s). With
// the entering reference governor no lone trip of the OD leaves the reference
// beyond Theta_enter; without it (the offset of D5 relaxing with distance alone)
// one of its three lateral positions did, 81.1 deg against 80 (2026-12-18)
// D85: the envelope's corner, its smallest and thinnest ring (R_in 15 m, R_out
// 27 m) with three evenly spaced branches of 3.5 m halves, the last one's exit
// half 3.0 m, the narrowest the envelope allows. Every OD from three lateral
// positions meets the whole bar with the exit arc's radius of D85 (R_out / 4 =
// 6.75 m); with the former rule's half ring width (6 m) lone trips into the
// 3.0 m half put a body off the road (6 of 27 trips, up to 0.07 m, 2026-12-18).
TEST(LoneVehiclesEnvelopeCorner, TheSmallestThinnestRingWithAThreeMetreExitMeetsTheBar) {
  testing::RingSpec spec;
  spec.inner_radius = kEnvelope.inner_radius_min;
  spec.outer_radius = kEnvelope.inner_radius_min + kEnvelope.ring_width_min;
  spec.branches = 3;
  spec.entry_width = 3.5;
  spec.exit_width = 3.5;
  spec.length = 40.0;
  spec.last_exit_width = kEnvelope.half_width_min;
  ScenarioDef base = parse_scenario(testing::ring_toml(spec), "corner.toml");
  base.params.simulation.duration = trip_limit(base.geometry);
  ASSERT_DOUBLE_EQ(base.params.corridor.exit_arc_radius, 0.25 * spec.outer_radius);
  const LoneResult r = drive_each_od_of(base, "envelope corner");
  std::printf("envelope corner: %d trips, %d fail the bar (%d with a hard count)\n", r.trips, r.failed,
              r.hard_failed);
  EXPECT_EQ(r.trips, 27);
  EXPECT_EQ(r.failed, 0) << r.report;
  ScenarioDef former = base;
  former.params.corridor.exit_arc_radius = 0.5 * (spec.outer_radius - spec.inner_radius);
  const LoneResult f = drive_each_od_of(former, "envelope corner, half ring width");
  std::printf("with the half ring width: %d of %d trips with a hard count\n", f.hard_failed, f.trips);
  EXPECT_GT(f.hard_failed, 0);
}

TEST(LoneVehiclesGovernor, TheEnteringReferenceGovernorKeepsAHeldTurnWithinTheta) {
  ScenarioDef base = lone_base(18);
  // since D82 this OD goes round once (no loop, no exit arc, a narrow exit); the
  // turn onto the ring that D77 is about is the one it takes without that lap
  base.params.corridor.narrow_exit_lap = false;
  const LateralRange lr = release_lateral_range(Model(base), 6, 7);
  for (bool governor : {true, false}) {
    SCOPED_TRACE(governor ? "governor on" : "governor off");
    base.params.circular.entering_reference_governor = governor;
    long beyond = 0;
    double worst = 0.0;
    for (int k = 0; k < 3; ++k) {
      const LoneTrip run = drive_lone(base, 6, 7, lr.lo + (lr.hi - lr.lo) * 0.5 * k);
      beyond += run.audit.dev_beyond_theta;
      worst = std::max(worst, run.audit.max_dev[static_cast<size_t>(Phase::RingEntering)]);
      EXPECT_EQ(run.trip.exit_branch, 7);
      EXPECT_EQ(run.audit.offroad_steps, 0);
    }
    std::printf("seed 18, 6 -> 7, governor %s: %ld steps beyond Theta, worst entering deviation %.1f deg\n",
                governor ? "on" : "off", beyond, rad2deg(worst));
    if (governor) {
      EXPECT_EQ(beyond, 0);
    } else {
      EXPECT_GT(beyond, 0);
    }
  }
}

}  // namespace
}  // namespace lanefree
