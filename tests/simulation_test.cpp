// The simulation as a whole, in-process: the FIFO release queue when the
// release spot is taken, bit-for-bit determinism, and the 20-vehicle Etoile run
// (scenarios/etoile-20.toml) against the audit.
#include "lanefree/simulation.hpp"

#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "lanefree/driver.hpp"
#include "lanefree/generator.hpp"
#include "lanefree/math.hpp"
#include "lanefree/params.hpp"
#include "lanefree/scenario_io.hpp"

namespace lanefree {
namespace {

ScenarioDef etoile() { return load_scenario(std::string(LANEFREE_SOURCE_DIR) + "/scenarios/etoile.toml"); }

VehicleDemand demand(double t, int o, int d, std::optional<double> lateral = std::nullopt) {
  VehicleDemand v;
  v.release_time = t;
  v.origin = o;
  v.destination = d;
  v.lateral = lateral;
  return v;
}

struct Outcome {
  std::vector<Trip> trips;
  Audit audit;
  double t_end = 0.0;
  std::vector<Row> rows;  // every row of every step, in order
  std::size_t steps = 0;
};

Outcome run(const ScenarioDef& sc, bool keep_rows = false) {
  Simulation sim(std::make_shared<const Model>(sc));
  Outcome out;
  std::vector<Row> rows;
  while (!sim.finished()) {
    sim.step(rows);
    ++out.steps;
    if (keep_rows) out.rows.insert(out.rows.end(), rows.begin(), rows.end());
  }
  sim.finalize();
  out.trips = sim.trips();
  out.audit = sim.audit();
  out.t_end = sim.time();
  return out;
}

TEST(SimulationQueue, BlockedReleaseSpotQueuesInFifoOrder) {
  ScenarioDef sc = etoile();
  sc.name = "queue";
  sc.params.simulation.duration = 200.0;
  // three vehicles due at once at the same spot of the Champs-Elysees entry half
  for (int k = 0; k < 3; ++k) sc.demand.vehicles.push_back(demand(0.0, 0, 3, 7.0));
  const Outcome o = run(sc);
  ASSERT_EQ(o.trips.size(), 3U);
  for (int k = 0; k < 3; ++k) {
    const Trip& t = o.trips[static_cast<size_t>(k)];
    SCOPED_TRACE("trip " + std::to_string(k));
    EXPECT_TRUE(t.released);
    EXPECT_EQ(t.lateral, 7.0);
    EXPECT_EQ(t.exit_branch, 3) << "exits at its destination";
    EXPECT_TRUE(std::isfinite(t.exit_time));
    EXPECT_EQ(t.offroad_steps, 0);
  }
  EXPECT_EQ(o.trips[0].entered_time, 0.0);
  EXPECT_GT(o.trips[1].entered_time, o.trips[0].entered_time) << "FIFO: second after first";
  EXPECT_GT(o.trips[2].entered_time, o.trips[1].entered_time) << "FIFO: third after second";
  EXPECT_GT(o.trips[1].queued, 0.0);
  EXPECT_GT(o.trips[2].queued, o.trips[1].queued);
  EXPECT_EQ(o.trips[0].queued, 0.0);
  // the second waits at least until the first has driven its length plus the clear distance
  EXPECT_GE(o.trips[1].entered_time, (4.2 + 3.0) / 12.6);
  ASSERT_EQ(o.audit.max_queue.size(), 12U);
  EXPECT_GE(o.audit.max_queue[0], 2);
  for (size_t k = 1; k < 12; ++k) EXPECT_EQ(o.audit.max_queue[k], 0) << k;
  EXPECT_GT(o.audit.queue_vehicle_seconds, 0.0);
  EXPECT_EQ(o.audit.not_released, 0);
  EXPECT_EQ(o.audit.unfinished, 0);
  EXPECT_EQ(o.audit.wrong_exits, 0);
  EXPECT_EQ(o.audit.collision_events, 0);
  EXPECT_EQ(o.audit.collision_steps, 0);
  EXPECT_EQ(o.audit.offroad_steps, 0);
  EXPECT_LT(o.t_end, 200.0) << "finished before the duration";
  // first out first (same OD, same lateral position)
  EXPECT_LT(o.trips[0].exit_time, o.trips[1].exit_time);
  EXPECT_LT(o.trips[1].exit_time, o.trips[2].exit_time);
}

std::uint64_t bits(double v) { return std::bit_cast<std::uint64_t>(v); }

std::size_t state_hash(const std::vector<Row>& rows) {
  std::size_t h = 0;
  auto mix = [&h](std::uint64_t v) { h ^= std::hash<std::uint64_t>{}(v) + 0x9E3779B97F4A7C15ULL + (h << 6) + (h >> 2); };
  for (const Row& r : rows) {
    mix(static_cast<std::uint64_t>(r.id));
    mix(bits(r.x));
    mix(bits(r.y));
    mix(bits(r.theta));
    mix(bits(r.v));
    mix(bits(r.F));
    mix(bits(r.delta));
  }
  return h;
}

TEST(SimulationDeterminism, TwoRunsAreBitIdentical) {
  ScenarioDef sc = etoile();
  sc.name = "determinism";
  sc.params.simulation.duration = 40.0;
  // random lateral positions (seeded) and conflicting ODs
  sc.demand.vehicles = {demand(0.0, 0, 6), demand(0.0, 6, 0), demand(0.5, 3, 9), demand(1.0, 9, 3),
                        demand(1.5, 1, 4), demand(2.0, 0, 2)};
  const Outcome a = run(sc, true);
  const Outcome b = run(sc, true);
  ASSERT_GT(a.rows.size(), 1000U);
  ASSERT_EQ(a.steps, b.steps);
  ASSERT_EQ(a.rows.size(), b.rows.size());
  for (size_t k = 0; k < a.rows.size(); ++k) {
    const Row& p = a.rows[k];
    const Row& q = b.rows[k];
    ASSERT_EQ(p.id, q.id) << "row " << k;
    ASSERT_EQ(bits(p.x), bits(q.x)) << "row " << k;
    ASSERT_EQ(bits(p.y), bits(q.y)) << "row " << k;
    ASSERT_EQ(bits(p.theta), bits(q.theta)) << "row " << k;
    ASSERT_EQ(bits(p.v), bits(q.v)) << "row " << k;
    ASSERT_EQ(bits(p.F), bits(q.F)) << "row " << k;
    ASSERT_EQ(bits(p.delta), bits(q.delta)) << "row " << k;
    ASSERT_EQ(p.phase, q.phase) << "row " << k;
  }
  EXPECT_EQ(state_hash(a.rows), state_hash(b.rows));
  for (size_t k = 0; k < a.trips.size(); ++k) {
    EXPECT_EQ(bits(a.trips[k].lateral), bits(b.trips[k].lateral));
    EXPECT_EQ(bits(a.trips[k].alpha), bits(b.trips[k].alpha));
    EXPECT_EQ(bits(a.trips[k].distance), bits(b.trips[k].distance));
  }
  // a different seed draws different lateral positions, so the runs differ
  ScenarioDef sc2 = sc;
  sc2.params.simulation.seed = 2;
  const Outcome c = run(sc2, true);
  EXPECT_NE(bits(c.trips[0].lateral), bits(a.trips[0].lateral));
  EXPECT_NE(state_hash(c.rows), state_hash(a.rows));
}

TEST(SimulationStopLine, EnteringVehicleWaitsBeforeTheRingWhileItsSectorIsJammed) {
  // decisions.md D19: with a jam density so small that one ring vehicle in the
  // sector jams it, the entering vehicle from branch 0 must hold its front
  // outside the outer circle while (20) is at its floor, stop there, and go on later
  ScenarioDef sc = etoile();
  // (a sector reaching 60 deg upstream is jammed by the ring vehicles before the
  // entering one comes close, so that it can still stop at the line)
  sc.params.density.sector_jam_density = 1e-4;
  sc.params.density.sector_upstream_deg = 60.0;
  sc.params.release.random_lateral = false;
  sc.demand.vehicles = {demand(0.0, 11, 5), demand(0.0, 10, 5), demand(3.0, 0, 6),
                        demand(3.0, 11, 5), demand(6.0, 11, 5)};
  const Outcome o = run(sc, true);
  const double r_out = sc.geometry.outer_radius;
  const double sigma = sc.params.vehicle.length;
  bool stopped = false;
  double min_front_radius_at_floor = 1e9;
  for (const Row& r : o.rows) {
    if (r.id != 2 || r.phase != Phase::EntryBranch) continue;
    const double rf = norm(Vec2{r.x, r.y} + sigma * unit(r.theta));
    if (r.v_desired <= sc.params.density.min_desired_speed)
      min_front_radius_at_floor = std::min(min_front_radius_at_floor, rf);
    if (r.v < 0.05) {
      stopped = true;
      EXPECT_GE(rf, r_out) << "standing with its front on the ring";
    }
  }
  EXPECT_TRUE(stopped);
  EXPECT_LT(min_front_radius_at_floor, 1e9) << "(20) never reached its floor";
  EXPECT_GE(min_front_radius_at_floor, r_out);
  EXPECT_EQ(o.audit.collision_events, 0);
  EXPECT_EQ(o.audit.unfinished, 0);
  EXPECT_EQ(o.trips[2].exit_branch, 6);
}

// one vehicle appended to a hand-made world state
void push(WorldState& s, Vec2 p, double theta, double v, Phase ph, int conflict = 0, int with = -1,
          bool line_held = false) {
  s.x.push_back(p.x);
  s.y.push_back(p.y);
  s.theta.push_back(theta);
  s.v.push_back(v);
  s.phase.push_back(ph);
  s.conflict.push_back(conflict);
  s.conflict_with.push_back(with);
  s.line_held.push_back(line_held ? 1 : 0);
  s.line_lifted.push_back(0);
}

TEST(SimulationStopLine, ASlowRingVehicleWaitingOnALineHeldOneLiftsItsLine) {
  // decisions.md D19: ids 7 (held at the line), 8 (on the ring, waiting on 7),
  // 9 (entering, queued behind 7), 10 (on the ring, moving, also naming 7)
  constexpr int kLeader = static_cast<int>(ConflictKind::Leader);
  WorldState s;
  push(s, {89.0, 2.0}, kPi, 0.0, Phase::EntryBranch, 0, -1, true);
  push(s, {80.0, -6.0}, 0.5 * kPi + 0.6, 0.3, Phase::RingExiting, kLeader, 7);
  push(s, {97.0, 2.0}, kPi, 0.0, Phase::EntryBranch, kLeader, 7);
  push(s, {78.0, 10.0}, 0.5 * kPi, 5.0, Phase::Rotating, kLeader, 7);
  std::vector<int> ids(11, -1);  // id -> index
  for (int k = 0; k < 4; ++k) ids[static_cast<size_t>(7 + k)] = k;
  EXPECT_EQ(stop_lines_to_lift(s, ids, 1.0), std::vector<size_t>{0});
  // a queue on the branch alone, or a ring vehicle still moving, lifts nothing
  s.conflict[1] = 0;
  EXPECT_TRUE(stop_lines_to_lift(s, ids, 1.0).empty());
  // nor does a waiting ring vehicle once the line is lifted, or when it is not held
  s.conflict[1] = kLeader;
  s.line_lifted[0] = 1;
  EXPECT_TRUE(stop_lines_to_lift(s, ids, 1.0).empty());
  s.line_lifted[0] = 0;
  s.line_held[0] = 0;
  EXPECT_TRUE(stop_lines_to_lift(s, ids, 1.0).empty());
}

TEST(SimulationRelease, StartsNoFasterThanItCanStopBehindAVehicleOfItsHalf) {
  // decisions.md D11: release on branch 0 at lateral 2 m, set speed 12 m/s
  const ScenarioDef sc = etoile();
  const Model m(sc);
  const Branch& b = m.geometry.branch(0);
  const Params& P = m.params();
  const Vec2 p = b.end_along * b.a + 2.0 * b.n;
  auto start_speed = [&](double ahead, double lateral_off, double v_other) {
    WorldState s;
    push(s, p - ahead * b.a + lateral_off * b.n, b.angle + kPi, v_other, Phase::EntryBranch);
    return release_speed(s, b, p, 2.0, 12.0, P);
  };
  // straight ahead: that vehicle's speed
  EXPECT_DOUBLE_EQ(start_speed(20.0, 0.5, 5.0), 5.0);
  // standing 10 m ahead, 3 m to the side: stops 1 m behind it at F_min
  EXPECT_NEAR(start_speed(10.0, 3.0, 0.0), std::sqrt(2.0 * 4.0 * (10.0 - 4.2 - 1.0)), 1e-12);
  // far to the side, far ahead or behind: the set speed
  EXPECT_DOUBLE_EQ(start_speed(10.0, 6.0, 0.0), 12.0);
  EXPECT_DOUBLE_EQ(start_speed(45.0, 0.0, 0.0), 12.0);
  EXPECT_DOUBLE_EQ(start_speed(-5.0, 0.0, 0.0), 12.0);
}

// Heading off the exit axis (rad) when the body front crosses the outer circle, for
// each lone vehicle of `ods`; every one must leave by its destination with its body
// on the road.
// `lateral`: where each is released across its entry half, as a share of its width
// (default: the centre).
std::vector<double> mouth_misalignment(ScenarioDef sc, const std::vector<std::pair<int, int>>& ods,
                                       const std::vector<double>& lateral = {}) {
  sc.params.release.random_lateral = false;
  sc.demand.vehicles.clear();
  for (size_t k = 0; k < ods.size(); ++k) {
    sc.demand.vehicles.push_back(
        demand(60.0 * static_cast<double>(k), ods[k].first, ods[k].second));
    if (k < lateral.size())
      sc.demand.vehicles.back().lateral =
          lateral[k] * sc.geometry.branches[static_cast<size_t>(ods[k].first)].entry_width;
  }
  const Outcome o = run(sc, true);
  EXPECT_EQ(o.audit.collision_events, 0);
  EXPECT_EQ(o.audit.offroad_steps, 0);
  EXPECT_EQ(o.audit.unfinished, 0);
  for (size_t k = 0; k < ods.size(); ++k) EXPECT_EQ(o.trips[k].exit_branch, ods[k].second);
  const double sigma = sc.params.vehicle.length;
  std::vector<double> out(ods.size(), -1.0);
  for (const Row& r : o.rows) {
    const auto k = static_cast<size_t>(r.id);
    if (out[k] >= 0.0 || r.phase != Phase::ExitBranch) continue;
    if (norm(Vec2{r.x, r.y} + sigma * unit(r.theta)) < sc.geometry.outer_radius) continue;
    const double axis = deg2rad(sc.geometry.branches[static_cast<size_t>(ods[k].second)].angle_deg);
    out[k] = std::abs(wrap_pi(r.theta - axis));
  }
  return out;
}

TEST(SimulationExitArc, NarrowExitsAreReachedCloserToTheirAxis) {
  // decisions.md D33: the 4.4 m exits (Mac-Mahon 4, Iena 10), from origins whose
  // corridors are invisible (the arc's case; the visible 2 -> 4 is measured in D33)
  const std::vector<std::pair<int, int>> ods = {{0, 10}, {6, 10}, {11, 10}, {7, 4}, {0, 4}};
  const std::vector<double> with_arc = mouth_misalignment(etoile(), ods);
  ScenarioDef off = etoile();
  off.params.corridor.exit_arc_width = 0.0;
  const std::vector<double> without = mouth_misalignment(off, ods);
  double sum_with = 0.0, sum_without = 0.0;
  for (size_t k = 0; k < ods.size(); ++k) {
    std::printf("%d -> %d: %.1f deg off the axis with the arc, %.1f deg without\n", ods[k].first,
                ods[k].second, rad2deg(with_arc[k]), rad2deg(without[k]));
    EXPECT_GE(with_arc[k], 0.0) << "never crossed the mouth";
    EXPECT_LT(with_arc[k], deg2rad(35.0));
    sum_with += with_arc[k];
    sum_without += without[k];
  }
  EXPECT_LT(sum_with, 0.8 * sum_without);
}

TEST(SimulationPhases, ALeaverTurnedBackOntoTheRingIsHandedBack) {
  // D38: at the Hoche mouth (57.1 deg), R_out = 84 m
  const ScenarioDef sc = etoile();
  const Model m(sc);
  const Roundabout& g = m.geometry;
  const double sigma = sc.params.vehicle.length;
  const Branch& b = g.branch(2);
  const Vec2 mouth = 83.0 * b.a - 2.0 * b.n;
  // leaving along the axis, front in the branch: not back
  EXPECT_FALSE(back_on_ring(g, mouth, mouth + sigma * b.a));
  // swerved round at the mouth, heading back into the ring: both axles inside
  EXPECT_TRUE(back_on_ring(g, mouth, mouth - sigma * b.a));
  // turned across the mouth with the front still outside: not yet
  EXPECT_FALSE(back_on_ring(g, mouth, 85.0 * b.a));
  // well out in the branch, even pointing back: its rear axle is outside
  EXPECT_FALSE(back_on_ring(g, 90.0 * b.a, 90.0 * b.a - sigma * b.a));
}

}  // namespace

// write access to the state, to put a vehicle past its exit
class SimulationProbe {
 public:
  static WorldState& state(Simulation& s) { return s.state_; }
};

namespace {

TEST(SimulationPhases, TheHandBackIsSwitchedByLeaverHandBack) {
  // D38: a lone 0 -> 6 leaver put back on the ring (rear axle 80 m from the
  // centre, heading inward) is handed back to the ring-exiting phase at the next
  // step; with corridor.leaver_hand_back = false it keeps the exit-branch phase
  for (bool hand_back : {true, false}) {
    SCOPED_TRACE(hand_back ? "hand-back on" : "hand-back off");
    ScenarioDef sc = etoile();
    sc.params.release.random_lateral = false;
    sc.params.corridor.leaver_hand_back = hand_back;
    sc.demand.vehicles = {demand(0.0, 0, 6)};
    Simulation sim(std::make_shared<const Model>(sc));
    std::vector<Row> rows;
    WorldState& s = SimulationProbe::state(sim);
    while (!sim.finished() && (s.size() == 0 || s.phase[0] != Phase::ExitBranch)) sim.step(rows);
    ASSERT_EQ(s.size(), 1U);
    const double phi = std::atan2(s.y[0], s.x[0]);
    s.x[0] = 80.0 * std::cos(phi);
    s.y[0] = 80.0 * std::sin(phi);
    s.theta[0] = phi + kPi;
    sim.step(rows);
    ASSERT_EQ(s.size(), 1U);
    EXPECT_EQ(s.phase[0], hand_back ? Phase::RingExiting : Phase::ExitBranch);
  }
}

TEST(SimulationMissedExit, PastTheAxisOfItsDestinationIsMissed) {
  const ScenarioDef sc = etoile();
  const Model m(sc);
  const Corridor& c = m.corridor(0, 6);
  EXPECT_FALSE(missed_exit(c, c.exit_total));
  EXPECT_FALSE(missed_exit(c, c.total));
  EXPECT_TRUE(missed_exit(c, c.total + 1e-6));
  // lapping: the whole ring is the corridor, the entry branch no longer is
  const Roundabout& g = m.geometry;
  const Vec2 far_side =
      0.5 * (g.inner_radius() + g.outer_radius()) * unit(g.branch(0).angle + kPi * 1.5);
  EXPECT_FALSE(c.contains(g, far_side, -0.5 * kPi));
  EXPECT_TRUE(c.contains(g, far_side, -0.5 * kPi, true));
  const Branch& bo = g.branch(0);
  const Vec2 on_entry = (g.outer_radius() + 5.0) * bo.a + 3.0 * bo.n;
  EXPECT_TRUE(c.contains(g, on_entry, 0.05));
  EXPECT_FALSE(c.contains(g, on_entry, 0.05, true));
}

// a lone Champs-Elysees -> Grande-Armee vehicle (0 -> 6) moved 45 degrees on round
// the centre when its rear axle is 30-40 degrees before its exit axis: past its
// exit. Runs to the end; the lowest radius of its missed-exit lap in min_r
// the Etoile with one vehicle, Champs-Elysees -> Grande-Armee (0 -> 6), released
// at the middle of its range, for `duration` s
ScenarioDef lone_champs_to_grande_armee(double duration) {
  ScenarioDef sc = etoile();
  sc.params.release.random_lateral = false;
  sc.params.simulation.duration = duration;
  sc.demand.vehicles = {demand(0.0, 0, 6)};
  return sc;
}

struct MovedPastItsExit {
  ScenarioDef sc;
  Trip trip;
  Audit audit;
  bool moved = false;
  double min_r = 1e9;
};
MovedPastItsExit move_past_its_exit(bool missed_exit_lap) {
  MovedPastItsExit out;
  ScenarioDef& sc = out.sc;
  sc = lone_champs_to_grande_armee(200.0);
  sc.params.corridor.missed_exit_lap = missed_exit_lap;
  Simulation sim(std::make_shared<const Model>(sc));
  const Corridor& c = sim.model().corridor(0, 6);
  std::vector<Row> rows;
  bool& moved = out.moved;
  double& min_r = out.min_r;
  while (!sim.finished() && sim.time() < sc.params.simulation.duration) {
    sim.step(rows);
    WorldState& s = SimulationProbe::state(sim);
    if (s.size() == 0) continue;
    if (sim.trips()[0].missed_exits > 0) min_r = std::min(min_r, std::hypot(s.x[0], s.y[0]));
    if (moved || s.phase[0] == Phase::EntryBranch) continue;
    const double before = c.total - s.progress[0];
    if (before > deg2rad(40.0) || before < deg2rad(30.0)) continue;
    const double turn = deg2rad(45.0);
    const double x = s.x[0];
    const double y = s.y[0];
    s.x[0] = std::cos(turn) * x - std::sin(turn) * y;
    s.y[0] = std::sin(turn) * x + std::cos(turn) * y;
    s.theta[0] = wrap_pi(s.theta[0] + turn);
    s.progress[0] += turn;
    moved = true;
  }
  sim.finalize();
  out.trip = sim.trips()[0];
  out.audit = sim.audit();
  return out;
}

TEST(SimulationMissedExit, AVehiclePastItsExitGoesRoundAgainAndLeavesThere) {
  // D39: it goes round once more and leaves by Grande-Armee
  const MovedPastItsExit run = move_past_its_exit(true);
  const ScenarioDef& sc = run.sc;
  const double min_r = run.min_r;
  ASSERT_TRUE(run.moved);
  const Trip& t = run.trip;
  const Audit& a = run.audit;
  std::printf("missed exit: out by %d at %.1f s after %.1f m, closest to the centre %.1f m\n",
              t.exit_branch, t.exit_time, t.distance, min_r);
  EXPECT_EQ(t.missed_exits, 1);
  EXPECT_EQ(a.missed_exits, 1);
  EXPECT_EQ(t.exit_branch, 6);
  EXPECT_EQ(a.collision_events, 0);
  EXPECT_EQ(a.offroad_steps, 0) << a.max_offroad_depth << " m";
  EXPECT_EQ(a.corridor_violations, 0);
  EXPECT_EQ(a.numerical_issues, 0);
  // round again: more than a lap of the island, and inside the ring all the way
  EXPECT_GT(t.distance, 2.0 * kPi * sc.geometry.inner_radius);
  EXPECT_GT(min_r, sc.geometry.inner_radius);
}

TEST(SimulationMissedExit, WithoutTheLapAMissedExitIsNotCountedOrDrivenAgain) {
  // corridor.missed_exit_lap = false (D39 off): no lap is taken and none counted
  const MovedPastItsExit run = move_past_its_exit(false);
  ASSERT_TRUE(run.moved);
  EXPECT_EQ(run.trip.missed_exits, 0);
  EXPECT_EQ(run.audit.missed_exits, 0);
  EXPECT_FALSE(run.trip.lapping());
}

// A lone 0 -> 6 vehicle (lone_champs_to_grande_armee), put at `rear` heading
// `theta` the first step it is in the ring-exiting phase, its progress that of
// its polar angle past Grande-Armee's axis, then run to its end
struct PutLeaver {
  Trip trip;
  Audit audit;
  bool moved = false;
  double distance_at_move = 0.0;  // m driven before it was put there
};
PutLeaver put_leaver(ScenarioDef sc, Vec2 rear, double theta) {
  Simulation sim(std::make_shared<const Model>(sc));
  const Corridor& c = sim.model().corridor(0, 6);
  const double past_axis = wrap_pi(std::atan2(rear.y, rear.x) - sim.model().geometry.branch(6).angle);
  std::vector<Row> rows;
  PutLeaver out;
  while (!sim.finished() && sim.time() < sc.params.simulation.duration) {
    sim.step(rows);
    WorldState& s = SimulationProbe::state(sim);
    if (out.moved || s.size() == 0 || s.phase[0] != Phase::RingExiting) continue;
    s.x[0] = rear.x;
    s.y[0] = rear.y;
    s.theta[0] = theta;
    s.progress[0] = c.total + past_axis;
    out.distance_at_move = sim.trips()[0].distance;
    out.moved = true;
  }
  sim.finalize();
  out.trip = sim.trips()[0];
  out.audit = sim.audit();
  return out;
}

// D71: a lone 0 -> 6 vehicle put with its rear axle 0.3 m past Grande-Armee's
// axis, 4.5 m inside the outer circle, heading out 15 deg off the axis towards the
// entry half: its front is in the mouth beyond the outer circle's offset. It is
// leaving, not missing its exit; with corridor.exit_in_mouth = false it goes round
TEST(SimulationMissedExit, AFrontInItsExitsMouthIsLeavingNotMissingIt) {
  const ScenarioDef base = etoile();
  const Model probe(base);
  const Roundabout& g = probe.geometry;
  const Branch& b = g.branch(6);
  const double R = g.outer_radius();
  const Vec2 rear = (R - 4.5) * b.a + 0.3 * b.n;
  const double theta = b.angle + deg2rad(15.0);
  const Vec2 front = rear + probe.offsets.length * unit(theta);
  ASSERT_GT(norm(front), R - probe.offsets.outer);
  ASSERT_LT(norm(front), R);
  EXPECT_TRUE(leaving_by_mouth(g, 6, front, probe.offsets));
  EXPECT_FALSE(leaving_by_mouth(g, 7, front, probe.offsets));
  EXPECT_FALSE(leaving_by_mouth(g, 6, rear, probe.offsets));
  for (bool rule : {true, false}) {
    SCOPED_TRACE(rule ? "exit_in_mouth on" : "exit_in_mouth off");
    ScenarioDef sc = lone_champs_to_grande_armee(200.0);
    sc.params.corridor.exit_in_mouth = rule;
    const PutLeaver run = put_leaver(sc, rear, theta);
    ASSERT_TRUE(run.moved);
    const Trip& t = run.trip;
    EXPECT_EQ(t.missed_exits, rule ? 0 : 1);
    EXPECT_EQ(t.exit_branch, 6);
    EXPECT_EQ(run.audit.offroad_steps, 0) << run.audit.max_offroad_depth << " m";
    EXPECT_EQ(run.audit.collision_events, 0);
  }
}

TEST(SimulationMissedExit, AnAxisInTheEntryHalfHasBothAxlesThere) {
  // D79 on Grande-Armee's mouth: rear axle across the axis line and front more
  // than a body width w across the median
  const ScenarioDef sc = etoile();
  const Model m(sc);
  const Branch& b = m.geometry.branch(6);
  const double w = sc.params.vehicle.width;
  const double R = m.geometry.outer_radius();
  const auto at = [&](double along, double lat) { return along * b.a + lat * b.n; };
  EXPECT_TRUE(axis_in_entry_half(b, at(R - 3.0, 0.5), at(R + 0.5, w + 0.3), w));
  // a front less than w across is still turning into its own half
  EXPECT_FALSE(axis_in_entry_half(b, at(R - 3.0, 0.5), at(R + 0.5, w - 0.3), w));
  // a rear axle in the exit half: the body is turning in, not out through the entry half
  EXPECT_FALSE(axis_in_entry_half(b, at(R - 3.0, -0.2), at(R + 0.5, w + 0.3), w));
}

// D79: a lone 0 -> 6 vehicle put with its rear axle 0.5 m on the entry side of
// Grande-Armee's axis line, heading out 30 deg off the axis towards the entry
// half, its front axle 2.6 m across the median and half the outer circle's offset
// inside the circle, in the mouth. It does not drive out through the entry half:
// it goes round once more and leaves by its own exit, on the road all the way.
// With corridor.entry_half_lap = false it leaves there (D71: it is in the mouth).
TEST(SimulationMissedExit, ALeaverWhoseAxisIsInTheEntryHalfGoesRoundAgain) {
  const ScenarioDef base = etoile();
  const Model probe(base);
  const Roundabout& g = probe.geometry;
  const Branch& b = g.branch(6);
  const double R = g.outer_radius();
  const double theta = b.angle + deg2rad(30.0);
  const double sigma = probe.offsets.length;
  const Vec2 rear = (R - 0.5 * probe.offsets.outer - sigma * std::cos(deg2rad(30.0))) * b.a + 0.5 * b.n;
  const Vec2 front = rear + sigma * unit(theta);
  ASSERT_LT(norm(front), R);
  ASSERT_TRUE(leaving_by_mouth(g, 6, front, probe.offsets));
  ASSERT_GT(b.lateral(front), base.params.vehicle.width);
  for (bool rule : {true, false}) {
    SCOPED_TRACE(rule ? "entry_half_lap on" : "entry_half_lap off");
    ScenarioDef sc = lone_champs_to_grande_armee(300.0);
    sc.params.corridor.entry_half_lap = rule;
    const PutLeaver run = put_leaver(sc, rear, theta);
    ASSERT_TRUE(run.moved);
    const Trip& t = run.trip;
    const double travelled_at_move = run.distance_at_move;
    std::printf("entry_half_lap %s: %d missed, out by %d after %.0f m more\n", rule ? "on" : "off",
                t.missed_exits, t.exit_branch, t.distance - travelled_at_move);
    EXPECT_EQ(t.missed_exits, rule ? 1 : 0);
    EXPECT_EQ(t.exit_branch, 6);
    EXPECT_TRUE(std::isfinite(t.exit_time));
    EXPECT_EQ(run.audit.collision_events, 0);
    EXPECT_EQ(run.audit.offroad_steps, 0) << run.audit.max_offroad_depth << " m";
    // the lap: more than a turn of the island after the move
    if (rule) {
      EXPECT_GT(t.distance - travelled_at_move, 2.0 * kPi * g.inner_radius());
    }
  }
}

// D84: generator seed 110's ring with B5's entry half narrowed to 4 m (its exit
// half is 3.01 m). A U-turn leaver 5 -> 5 stands in its mouth, rear axle 2.75 m
// inside the outer circle at the exit half's edge, heading 49.5 deg off the axis
// towards the median, its front corner across it; an entering vehicle stands in
// the entry half 6.4 m beyond the outer circle, held by that corner. The two hold
// each other (D20). Neither the leaver's decided steering nor its right lock keeps
// clear of the entering vehicle, and its left lock (away from its exit) would
// turn it round towards the median until no turn into the 3.01 m half stays on
// the road. With the rule the entering vehicle creeps past first and both leave
// by their own exits on the road; without it the leaver cuts the exit corner
// (0.53 m) and stands there. Poses traced from one entrance alone offered 30
// vehicles a minute (2026-12-18).
TEST(SimulationDeadlock, ALeaverInItsMouthDoesNotCreepAwayFromItsExitWhileTheOtherCan) {
  GeometryDef gd = generate_roundabout(110);
  gd.branches[5].entry_width = 4.0;
  std::string text = roundabout_toml("g110-b5-entry-4m", gd, 1);
  text += "\n[[demand.vehicles]]\nrelease_time = 0.0\norigin = 5\ndestination = 5\nspeed = 12\n";
  text += "\n[[demand.vehicles]]\nrelease_time = 46.0\norigin = 5\ndestination = 1\nspeed = 12\n";
  for (bool rule : {true, false}) {
    SCOPED_TRACE(rule ? "creep_towards_exit on" : "creep_towards_exit off");
    ScenarioDef sc = parse_scenario(text, "d83.toml");
    sc.params.simulation.duration = 300.0;
    sc.params.safety.creep_towards_exit = rule;
    Simulation sim(std::make_shared<const Model>(sc));
    const Branch& b = sim.model().geometry.branch(5);
    const double R = sim.model().geometry.outer_radius();
    const Vec2 leaver = (R - 2.75) * b.a - 2.66 * b.n;
    const Vec2 entering = (R + 6.36) * b.a + 1.51 * b.n;
    std::vector<Row> rows;
    bool moved = false;
    while (!sim.finished() && sim.time() < sc.params.simulation.duration) {
      sim.step(rows);
      WorldState& s = SimulationProbe::state(sim);
      if (moved || s.size() < 2 || s.phase[0] != Phase::RingExiting) continue;
      // the leaver's own progress is kept: it is put where it would be a step later
      if (wrap_pi(std::atan2(s.y[0], s.x[0]) - std::atan2(leaver.y, leaver.x)) < -0.02) continue;
      ASSERT_EQ(s.phase[1], Phase::EntryBranch);
      s.x[0] = leaver.x;
      s.y[0] = leaver.y;
      s.theta[0] = b.angle + deg2rad(49.5);
      s.v[0] = 0.66;
      s.x[1] = entering.x;
      s.y[1] = entering.y;
      s.theta[1] = b.angle + deg2rad(177.4);
      s.v[1] = 0.0;
      moved = true;
    }
    sim.finalize();
    ASSERT_TRUE(moved);
    const Audit& a = sim.audit();
    std::printf("creep_towards_exit %s: off-road steps %lld (%.2f m), unfinished %lld, releases %lld\n",
                rule ? "on" : "off", static_cast<long long>(a.offroad_steps), a.max_offroad_depth,
                static_cast<long long>(a.unfinished), static_cast<long long>(a.deadlock_releases));
    if (rule) {
      EXPECT_EQ(a.offroad_steps, 0) << a.max_offroad_depth << " m";
      EXPECT_EQ(a.unfinished, 0);
      EXPECT_EQ(a.collision_events, 0);
      EXPECT_EQ(sim.trips()[0].exit_branch, 5);
      EXPECT_EQ(sim.trips()[1].exit_branch, 1);
    } else {
      EXPECT_GT(a.offroad_steps, 0);
      EXPECT_GT(a.unfinished, 0);
    }
  }
}

// D73: a vehicle in a ring phase put on its entry branch's entry half, heading out
// up the branch, is travelling the wrong way there and, at the branch's end,
// leaves the network by a wrong exit: it does not drive on beyond the road
TEST(SimulationContainment, ARingVehicleThatDrivesUpABranchLeavesByAWrongExitAtItsEnd) {
  const ScenarioDef sc = lone_champs_to_grande_armee(300.0);
  Simulation sim(std::make_shared<const Model>(sc));
  const Branch& b = sim.model().geometry.branch(0);
  std::vector<Row> rows;
  bool moved = false;
  while (!sim.finished() && sim.time() < sc.params.simulation.duration) {
    sim.step(rows);
    WorldState& s = SimulationProbe::state(sim);
    if (moved || s.size() == 0 || s.phase[0] != Phase::Rotating) continue;
    const Vec2 p = (b.end_along - 20.0) * b.a + 2.0 * b.n;
    s.x[0] = p.x;
    s.y[0] = p.y;
    s.theta[0] = b.angle;
    moved = true;
  }
  sim.finalize();
  ASSERT_TRUE(moved);
  const Trip& t = sim.trips()[0];
  EXPECT_TRUE(std::isfinite(t.exit_time));
  EXPECT_EQ(t.exit_branch, 0);
  EXPECT_EQ(sim.audit().wrong_exits, 1);
  EXPECT_GT(sim.audit().wrong_way_steps, 0);
  EXPECT_EQ(sim.audit().unfinished, 0);
}

TEST(SimulationExitLoop, NextBranchOdsReachNarrowExitsCloseToTheirAxis) {
  // decisions.md D37: Wagram -> Mac-Mahon (3 -> 4) and Kleber -> Iena (9 -> 10)
  // released near the median, in the middle and near the edge of their entry half
  std::vector<std::pair<int, int>> ods;
  std::vector<double> lateral;
  for (const std::pair<int, int>& od : {std::pair{3, 4}, std::pair{9, 10}})
    for (double f : {0.15, 0.5, 0.85}) {
      ods.push_back(od);
      lateral.push_back(f);
    }
  const std::vector<double> with_loop = mouth_misalignment(etoile(), ods, lateral);
  ScenarioDef off = etoile();
  off.params.corridor.next_branch_loop = false;
  const std::vector<double> without = mouth_misalignment(off, ods, lateral);
  double sum_with = 0.0, sum_without = 0.0;
  for (size_t k = 0; k < ods.size(); ++k) {
    std::printf("%d -> %d at %.0f %%: %.1f deg off the axis with the loop, %.1f deg without\n",
                ods[k].first, ods[k].second, 100.0 * lateral[k], rad2deg(with_loop[k]),
                rad2deg(without[k]));
    EXPECT_GE(with_loop[k], 0.0) << "never crossed the mouth";
    EXPECT_LT(with_loop[k], deg2rad(20.0));
    sum_with += with_loop[k];
    sum_without += without[k];
  }
  EXPECT_LT(sum_with, 0.5 * sum_without);
}

// a lone trip that planned its lap and left by `exit` with every count of the bar at 0
void expect_clean_planned_lap(const Outcome& o, int exit) {
  ASSERT_EQ(o.trips.size(), 1u);
  EXPECT_TRUE(o.trips[0].planned_lap);
  EXPECT_EQ(o.trips[0].exit_branch, exit);
  EXPECT_EQ(o.audit.missed_exits, 0);
  EXPECT_EQ(o.audit.offroad_steps, 0);
  EXPECT_EQ(o.audit.wrong_way_steps, 0);
  EXPECT_EQ(o.audit.corridor_violations, 0);
  EXPECT_EQ(o.audit.dev_beyond_theta, 0);
}

// D52: on generated roundabout 13 (R 18 / 38.2 m, 16 branches) the loop of OD
// 10 -> 11 from 3.64 m off the median is tighter than the vehicle can steer; it
// goes round once more by plan and leaves by its exit, no exit missed. With the
// rule off, it misses the exit (the lap of D39) on the same trip
TEST(SimulationPlannedLap, ATooTightLoopGoesRoundOnceAndLeavesByItsExit) {
  const std::uint64_t seed = 13;
  ScenarioDef sc = parse_scenario(roundabout_toml("g", generate_roundabout(seed), seed), "g.toml");
  sc.params.simulation.duration = 200.0;
  sc.demand.vehicles = {demand(0.0, 10, 11, 3.64)};
  sc.demand.explicit_count = 1;
  const Outcome o = run(sc);
  expect_clean_planned_lap(o, 11);
  // about a whole lap of the outer circle (240 m) further than the loop would be
  EXPECT_GT(o.trips[0].distance, 2.0 * kPi * 25.0);
  ScenarioDef off = sc;
  off.params.corridor.loop_steer_share = 0.0;
  const Outcome o_off = run(off);
  EXPECT_FALSE(o_off.trips[0].planned_lap);
  EXPECT_GE(o_off.audit.missed_exits, 1);
}

TEST(SimulationPlannedLap, AShortOdIntoANarrowExitItHasNoWayIntoGoesRoundOnce) {
  // D82: generator seed 124 (R 28.6 / 43.3 m), B5 -> B0, 51 deg apart, into an
  // exit half of 3.03 m. Its loop would not clear the island and the exit arc
  // starts too soon after the entry (D67), so (27) alone led it to the mouth
  // 53-68 deg off the exit axis; released at 2 m/s from a queue it cut the exit
  // corner off the road. It now goes round once and takes the arc.
  const std::uint64_t seed = 124;
  ScenarioDef sc = parse_scenario(roundabout_toml("g", generate_roundabout(seed), seed), "g.toml");
  sc.params.simulation.duration = 300.0;
  VehicleDemand v = demand(0.0, 5, 0, 3.0);
  v.speed = 2.0;
  sc.demand.vehicles = {v};
  sc.demand.explicit_count = 1;
  const Model m(sc);
  ASSERT_FALSE(m.corridor(5, 0).loops);
  ASSERT_FALSE(m.corridor(5, 0).exit_arc);
  EXPECT_TRUE(narrow_exit_lap(m, 5, 0));
  EXPECT_FALSE(narrow_exit_lap(m, 5, 5));  // a U-turn is not a short OD
  EXPECT_FALSE(narrow_exit_lap(m, 5, 1));  // B1's exit is 12.7 m wide
  const Outcome o = run(sc);
  expect_clean_planned_lap(o, 0);
  EXPECT_GT(o.trips[0].distance, 2.0 * kPi * 28.6);
  ScenarioDef off = sc;
  off.params.corridor.narrow_exit_lap = false;
  EXPECT_FALSE(narrow_exit_lap(Model(off), 5, 0));
  const Outcome o_off = run(off);
  EXPECT_FALSE(o_off.trips[0].planned_lap);
  EXPECT_GT(o_off.audit.offroad_steps, 0) << "without the lap the body leaves the road at the exit corner";
}

TEST(SimulationEtoile20, AuditOfTheTwentyVehicleRun) {
  const ScenarioDef sc = load_scenario(std::string(LANEFREE_SOURCE_DIR) + "/scenarios/etoile-20.toml");
  ASSERT_EQ(sc.demand.vehicles.size(), 20U);
  const Outcome o = run(sc);
  const Audit& a = o.audit;
  int exited_right = 0;
  std::ostringstream wrong;
  for (const Trip& t : o.trips) {
    if (t.exit_branch == t.destination) {
      ++exited_right;
    } else {
      wrong << " trip " << t.id << " (" << t.origin << "->" << t.destination << ") exit " << t.exit_branch << ";";
    }
  }
  EXPECT_EQ(a.not_released, 0);
  EXPECT_EQ(a.unfinished, 0);
  EXPECT_EQ(a.wrong_exits, 0);
  EXPECT_EQ(exited_right, 20) << wrong.str();
  EXPECT_EQ(a.collision_events, 0) << "max overlap " << a.max_overlap_depth << " m, first at step "
                                    << a.first_collision_step;
  EXPECT_EQ(a.offroad_steps, 0) << "max depth " << a.max_offroad_depth << " m";
  EXPECT_GT(a.max_speed, sc.params.speed.v_star) << "nudged above v*";
  EXPECT_LT(a.max_speed, sc.params.vehicle.v_max);
  EXPECT_EQ(a.numerical_issues, 0);
  // the last-resort stages stay (nearly) idle in light traffic (decisions.md
  // D20, D36): the braking-path guard sees a whole stopping distance ahead, so
  // it may act now and then (here: an exiting vehicle turning towards an
  // entering one that stops), the 0.5 s contact guard (D21) not at all
  EXPECT_EQ(a.deadlock_releases, 0);
  EXPECT_LE(a.contact_guard_brakes, a.vehicle_steps / 1000) << a.vehicle_steps << " vehicle-steps";
  ScenarioDef rollout = sc;
  rollout.params.safety.braking_guard = false;
  const Outcome r = run(rollout);
  EXPECT_EQ(r.audit.collision_events, 0);
  EXPECT_EQ(r.audit.contact_guard_brakes, 0);
}

}  // namespace
}  // namespace lanefree
