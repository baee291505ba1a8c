// The driver on its own: observation in, command out, on a generated roundabout,
// without a Simulation.
#include "lanefree/driver.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <vector>

#include "lanefree/generator.hpp"
#include "lanefree/orientation.hpp"
#include "lanefree/scenario_io.hpp"

namespace lanefree {
namespace {

TEST(TurnBrakingBound, BrakesOnTheCurveOnceItNeedsTheDeceleration) {
  const double inf = std::numeric_limits<double>::infinity();
  // already at or below the turn's speed: no bound
  EXPECT_EQ(turn_braking_bound(5.0, 5.0, 10.0, 0.0, -4.0), inf);
  EXPECT_EQ(turn_braking_bound(4.0, 5.0, 10.0, 0.0, -4.0), inf);
  // 12 -> 6 m/s over 54 m needs (144 - 36) / 108 = 1 m/s^2
  EXPECT_NEAR(turn_braking_bound(12.0, 6.0, 54.0, 0.0, -4.0), -1.0, 1e-12);
  EXPECT_NEAR(turn_braking_bound(12.0, 6.0, 54.0, 1.0, -4.0), -1.0, 1e-12);
  // under the deceleration from which it brakes: not yet
  EXPECT_EQ(turn_braking_bound(12.0, 6.0, 54.0, 1.5, -4.0), inf);
  // never beyond what the vehicle can do, and at the turn itself at once
  EXPECT_EQ(turn_braking_bound(12.0, 6.0, 5.0, 0.0, -4.0), -4.0);
  EXPECT_EQ(turn_braking_bound(12.0, 6.0, 0.0, 0.0, -4.0), -4.0);
}

// boundary.side_parallel_deg (D16): a neighbour on the left 35 deg askew of the ego
// bounds it by its nearest corner, along the ego's heading; within a 40 deg limit
// it is beside the ego, and the line of its facing side bounds it
TEST(SideNeighbours, AnAskewNeighbourBoundsByItsCornerAParallelOneByItsSide) {
  const VehicleParams vp;
  BoundaryParams bp;
  const EgoObs ego{0.0, 0.0, 0.0, 5.0};
  const double askew = deg2rad(35.0);
  const std::vector<Body> bodies{{{0.5, 3.5}, askew, vp.length, vp.width}};
  BoundarySet corner;
  add_side_neighbours(corner, ego, bodies, vp, bp);
  ASSERT_EQ(corner.group_count, 1);
  EXPECT_NEAR(corner.groups[0].member[0].nrm.x, 0.0, 1e-12);
  EXPECT_NEAR(corner.groups[0].member[0].nrm.y, -1.0, 1e-12);
  bp.side_parallel_deg = 40.0;
  BoundarySet side;
  add_side_neighbours(side, ego, bodies, vp, bp);
  ASSERT_EQ(side.group_count, 1);
  EXPECT_NEAR(side.groups[0].member[0].nrm.x, std::sin(askew), 1e-12);
  EXPECT_NEAR(side.groups[0].member[0].nrm.y, -std::cos(askew), 1e-12);
}

// a lone vehicle on the entry branch of `origin`, `along` m out on the axis at the
// middle of the entry half, heading inbound at speed v, bound for `destination`
EgoContext entering(const Model& m, int origin, int destination, double along, double v) {
  const Branch& b = m.geometry.branch(origin);
  const Vec2 p = along * b.a + 0.5 * b.entry_width * b.n;
  EgoContext e{};
  e.obs = {p.x, p.y, wrap_pi(b.angle + kPi), v};
  e.phase = Phase::EntryBranch;
  e.origin = origin;
  e.destination = destination;
  e.leaving_by = -1;
  e.progress = wrap_pi(std::atan2(p.y, p.x) - b.angle);
  e.lapping = false;
  e.s_d = 0.0;
  e.s_d_rate = 0.0;
  e.rho_sec = 0.0;
  e.line_lifted = false;
  e.motion.p = p;
  e.motion.front = p + m.params().vehicle.length * unit(e.obs.theta);
  e.motion.theta = e.obs.theta;
  e.motion.v = v;
  return e;
}

TEST(Driver, DecidesFromItsObservationAloneOnAGeneratedRoundabout) {
  // seed 13: R 18 / 38.2 m, 16 branches; OD 1 -> 2 is a next-branch OD that loops
  const std::uint64_t seed = 13;
  const ScenarioDef sc = parse_scenario(roundabout_toml("g", generate_roundabout(seed), seed), "g.toml");
  const Model m(sc);
  ASSERT_TRUE(m.corridor(1, 2).loops);
  const VehicleParams& vp = sc.params.vehicle;
  const double R = m.geometry.outer_radius();
  // far out at v*: the loop's braking curve already holds it below the NLFC's F
  const EgoContext far = entering(m, 1, 2, R + 40.0, 12.0);
  const Decision d = decide(m, far, {});
  EXPECT_LT(d.F, 0.0) << "brakes for the loop ahead";
  EXPECT_GE(d.F, vp.F_min);
  EXPECT_LT(d.v_desired, 12.0);
  EXPECT_LE(std::abs(d.delta), deg2rad(vp.delta_max_deg));
  // a pure function: the same observation gives the same command
  const Decision again = decide(m, far, {});
  EXPECT_EQ(d.F, again.F);
  EXPECT_EQ(d.delta, again.delta);
  // slow already: no braking for the turn
  const Decision slow = decide(m, entering(m, 1, 2, R + 40.0, 2.0), {});
  EXPECT_GT(slow.F, d.F);
  // an invisible OD from the same spot brakes later (no loop ahead)
  const EgoContext far_od = entering(m, 1, 9, R + 40.0, 12.0);
  ASSERT_EQ(m.corridor(1, 9).kind, OdKind::Invisible);
  EXPECT_GT(decide(m, far_od, {}).F, d.F);
}

TEST(Driver, AFrontOffTheRoadBrakesToAStop) {
  // D50: off the ring in a gap between two mouths, heading outward: it cannot drive on
  const std::uint64_t seed = 13;
  const ScenarioDef sc = parse_scenario(roundabout_toml("g", generate_roundabout(seed), seed), "g.toml");
  const Model m(sc);
  const Branch& b1 = m.geometry.branch(1);
  const Branch& b2 = m.geometry.branch(2);
  const double gap = 0.5 * (b1.entry_corner + b2.exit_corner);  // polar angle between the two mouths
  const Vec2 p = (m.geometry.outer_radius() - 2.0) * unit(gap);
  EgoContext e = entering(m, 1, 2, 0.0, 5.0);
  e.obs = {p.x, p.y, gap, 5.0};
  e.phase = Phase::Rotating;
  e.motion.p = p;
  e.motion.front = p + sc.params.vehicle.length * unit(gap);
  ASSERT_FALSE(m.geometry.on_road(e.motion.front));
  const Decision d = decide(m, e, {});
  EXPECT_TRUE(d.contained);
  EXPECT_EQ(d.F, sc.params.vehicle.F_min);
  // on the ring, heading along it: not contained
  EgoContext ok = e;
  ok.obs.theta = gap + 0.5 * kPi;
  EXPECT_FALSE(decide(m, ok, {}).contained);
}

// D52: seed 13's OD 10 -> 11 (18.1 deg apart, R_out 38.2 m) loops; from the entry
// half's median side the loop is wider than from its far side. A loop is driven
// only where its radius is at least L / tan(0.7 delta_max) = 4.2 / tan(35 deg) = 6.0 m
TEST(Driver, ALoopTighterThanTheVehicleCanSteerIsNotDriven) {
  const std::uint64_t seed = 13;
  const ScenarioDef sc = parse_scenario(roundabout_toml("g", generate_roundabout(seed), seed), "g.toml");
  const Model m(sc);
  ASSERT_TRUE(m.corridor(10, 11).loops);
  const Branch& b = m.geometry.branch(10);
  const double R = m.geometry.outer_radius();
  const double tightest = 4.2 / std::tan(deg2rad(35.0));
  // the rear axle's crossing of the outer circle at lateral `lat`: the loop's radius there
  auto radius_from = [&](double lat) {
    const Vec2 at = std::sqrt(R * R - lat * lat) * b.a + lat * b.n;
    ExitApproach ea = m.exit_arcs[11].approach;
    ea.mouth = m.corridor(10, 11).loop_mouth;
    return exit_loop_sample(at, ea).radius;
  };
  const Vec2 far_side = (R + 20.0) * b.a + 3.64 * b.n;
  EXPECT_LT(radius_from(3.64), tightest);
  EXPECT_TRUE(loop_too_tight(m, 10, 11, far_side));
  // on the median side the loop is wider; it is driven where it reaches 6.0 m
  const bool wide = radius_from(1.0) >= tightest;
  EXPECT_EQ(loop_too_tight(m, 10, 11, (R + 20.0) * b.a + 1.0 * b.n), !wide);
  // not a looping OD, or the rule off: never
  EXPECT_FALSE(loop_too_tight(m, 10, 13, far_side));
  ScenarioDef off = sc;
  off.params.corridor.loop_steer_share = 0.0;
  EXPECT_FALSE(loop_too_tight(Model(off), 10, 11, far_side));
}

// D68: seed 6's OD 5 -> 6 with its exit half narrowed to 3.1 m: the half holds
// the front's sweep of loops down to (sigma^2 - s^2) / (2 s) = 6.75 m, s = 3.1 -
// 2 (w/2 + margin), wider than the steering limit of D52 (6.0 m). A loop between
// the two is not driven (one lap more); a wider one is
TEST(Driver, ALoopWhoseSweepTheExitHalfCannotHoldIsNotDriven) {
  const std::uint64_t seed = 6;
  ScenarioDef sc = parse_scenario(roundabout_toml("g", generate_roundabout(seed), seed), "g.toml");
  sc.geometry.branches[6].exit_width = 3.1;
  const Model m(sc);
  const Corridor& c = m.corridor(5, 6);
  ASSERT_TRUE(c.loops);
  const Branch& b = m.geometry.branch(5);
  const double R = m.geometry.outer_radius();
  auto radius_from = [&](const Model& mm, double lat) {
    const Vec2 at = std::sqrt(R * R - lat * lat) * b.a + lat * b.n;
    ExitApproach ea = mm.exit_arcs[6].approach;
    ea.mouth = mm.corridor(5, 6).loop_mouth;
    return exit_loop_sample(at, ea).radius;
  };
  const double s = 3.1 - 2.0 * m.offsets.line;
  EXPECT_NEAR(c.loop_min_radius, (4.2 * 4.2 - s * s) / (2.0 * s), 1e-9);
  EXPECT_GT(c.loop_min_radius, m.offsets.turn_radius);
  ScenarioDef off = sc;
  off.params.corridor.loop_fits_exit = false;
  const Model m_off(off);
  // across the entry half, from its median side outwards: each entering position's
  // loop is driven exactly where it is at least the radius the half holds
  int between = 0;
  for (double lat = 1.0; lat < b.entry_width - 1.0; lat += 0.05) {
    const Vec2 p = (R + 20.0) * b.a + lat * b.n;
    const double r = radius_from(m, lat);
    EXPECT_EQ(loop_too_tight(m, 5, 6, p), r < c.loop_min_radius) << lat;
    if (r >= m.offsets.turn_radius && r < c.loop_min_radius) {
      ++between;
      // the rule off: D52's steering limit alone, which this loop meets
      if (radius_from(m_off, lat) >= m.offsets.turn_radius) {
        EXPECT_FALSE(loop_too_tight(m_off, 5, 6, p)) << lat;
      }
    }
  }
  EXPECT_GT(between, 0);
  EXPECT_FALSE(loop_too_tight(m, 5, 6, (R + 20.0) * b.a + 1.0 * b.n));
}

// D74: generator seed 103 at 1.5x capacity. A vehicle from B8 to B0, braked in its
// entry mouth with its steering held at right lock, came out of the braking with
// its front 0.9 m beyond the outer circle, heading 5 deg clockwise of the entry
// edge's normal (the state below, from the run). The hard edge of the entry half
// then bound its turn by the sign of B: full right lock, up the entry half and off
// the network. The edge is now left by the turn towards the desired orientation,
// the left turn back onto the ring
TEST(Driver, ARingVehicleInItsEntryMouthTurnsBackOntoTheRing) {
  const std::uint64_t seed = 103;
  const ScenarioDef sc = parse_scenario(roundabout_toml("g", generate_roundabout(seed), seed), "g.toml");
  const Model m(sc);
  const double L = sc.params.vehicle.length;
  EgoContext e = entering(m, 8, 0, 0.0, 4.349);
  const Vec2 p{41.694, 36.103};
  e.obs = {p.x, p.y, 2.0874, 4.349};
  e.phase = Phase::Rotating;
  e.progress = 0.1062;
  e.s_d = 0.2435;
  e.motion.p = p;
  e.motion.front = p + L * unit(e.obs.theta);
  e.motion.theta = e.obs.theta;
  ASSERT_GT(norm(e.motion.front), m.geometry.outer_radius());
  const Branch& b = m.geometry.branch(8);
  // heading within 15 deg of the entry edge's normal, a little clockwise of it
  const double off_normal = wrap_pi(e.obs.theta - std::atan2(b.n.y, b.n.x));
  ASSERT_LT(off_normal, 0.0);
  ASSERT_GT(off_normal, -deg2rad(15.0));
  const Decision d = decide(m, e, {});
  EXPECT_LT(d.deviation, 0.0) << "clockwise of the desired orientation";
  EXPECT_GT(d.delta, 0.0) << "turns left, towards the ring";
}

}  // namespace
}  // namespace lanefree
