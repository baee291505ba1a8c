// OD corridors on the Etoile (Section IV.A) and the boundary primitives handed to
// the lateral boundary controllers (Section V.A, decisions.md D7).
#include "lanefree/corridor.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <string>
#include <vector>

#include "lanefree/generator.hpp"
#include "lanefree/geometry.hpp"
#include "lanefree/math.hpp"
#include "lanefree/model.hpp"
#include "lanefree/orientation.hpp"
#include "lanefree/params.hpp"
#include "lanefree/scenario_io.hpp"

namespace lanefree {
namespace {

constexpr double kRin = 46.0;
constexpr double kRout = 84.0;

const ScenarioDef& etoile_scenario() {
  static const ScenarioDef s =
      load_scenario(std::string(LANEFREE_SOURCE_DIR) + "/scenarios/etoile.toml");
  return s;
}
const Roundabout& etoile() {
  static const Roundabout g(etoile_scenario().geometry);
  return g;
}
// the body offsets of the model, with the planned turn radius (D52, D54)
BodyOffsets model_offsets() {
  const Params& P = etoile_scenario().params;
  return body_offsets(etoile(), P.vehicle, P.boundary,
                      planned_turn_radius(P.vehicle, P.corridor.loop_steer_share));
}
Corridor corridor(int o, int d) {
  return make_corridor(etoile(), o, d, etoile_scenario().params.corridor, model_offsets());
}

Vec2 polar_pt(double r, double phi_deg) { return r * unit(deg2rad(phi_deg)); }

// unwrapped counter-clockwise angle of p from the origin axis of c (0 .. 2pi)
double progress_of(const Corridor& c, Vec2 p) {
  return wrap_2pi(std::atan2(p.y, p.x) - etoile().branch(c.origin).angle);
}

// ---------------------------------------------------------------------------
// OD kinds: the paper's Etoile rule (destination up to 3 branches away is visible,
// the next one uses an arc)

TEST(CorridorKinds, EtoileRuleForAll144Ods) {
  const Roundabout& g = etoile();
  ASSERT_EQ(g.branch_count(), 12);
  for (int o = 0; o < 12; ++o) {
    for (int k = 0; k < 12; ++k) {
      const int d = (o + k) % 12;
      const Corridor c = corridor(o, d);
      SCOPED_TRACE(g.branch(o).name + " -> " + g.branch(d).name);
      EXPECT_EQ(c.origin, o);
      EXPECT_EQ(c.destination, d);
      OdKind want = OdKind::Invisible;
      if (k == 1) want = OdKind::NextBranch;
      if (k == 2 || k == 3) want = OdKind::Visible;
      // D54: a chord two branches away that no entry position lets the front turn
      // onto at the planned radius is a short OD (the six of the narrow entries)
      if (k == 2 && g.branch(o).entry_width < 8.0) want = OdKind::NextBranch;
      EXPECT_EQ(c.kind, want) << to_string(c.kind);
      // total: counter-clockwise angle between the axes, (0, 2pi]
      if (k == 0) {
        EXPECT_DOUBLE_EQ(c.total, kTwoPi);
      } else {
        EXPECT_NEAR(c.total, wrap_2pi(g.branch(d).angle - g.branch(o).angle), 1e-12);
        EXPECT_GT(c.total, 0.0);
        EXPECT_LT(c.total, kTwoPi);
      }
      // the exit aim point lies a little before the destination axis
      EXPECT_NEAR(c.total - c.exit_total, g.branch(d).angle - g.branch(d).exit_point, 1e-12);
      EXPECT_GT(c.exit_total, 0.0);
      EXPECT_LT(c.exit_total, c.total);
      // left-most points: the medians on the outer circle
      EXPECT_NEAR(c.p_origin.x, kRout * g.branch(o).a.x, 1e-12);
      EXPECT_NEAR(c.p_origin.y, kRout * g.branch(o).a.y, 1e-12);
      EXPECT_NEAR(c.p_dest.x, kRout * g.branch(d).a.x, 1e-12);
      EXPECT_NEAR(c.p_dest.y, kRout * g.branch(d).a.y, 1e-12);
      // the visible ones are exactly those whose chord clears the island:
      // half-angle <= acos(46/84) = 56.8 deg (3 branches away spans at most 92.9 deg,
      // 4 away at least 116.1 deg on the Etoile)
      if (c.kind == OdKind::Visible) {
        EXPECT_GE(kRout * std::cos(0.5 * c.total), kRin);
        EXPECT_GE(dot(c.p_origin, c.chord_nrm), kRin);  // the chord's distance from the centre
      }
      if (c.kind == OdKind::Invisible && k != 0) {
        EXPECT_LT(kRout * std::cos(0.5 * c.total), kRin);
      }
    }
  }
  // hand values
  EXPECT_NEAR(corridor(0, 3).total, 0.5 * kPi, 1e-12);
  EXPECT_NEAR(corridor(0, 6).total, kPi, 1e-12);
  EXPECT_NEAR(corridor(11, 0).total, deg2rad(31.2), 1e-12);  // Marceau -> Champs-Elysees wraps
  // D47: 84 - 0.5 * (84 - 46) = 65 m, moved in to 3 m inside the loop to Friedland
  EXPECT_LT(corridor(0, 1).arc_radius, 65.0);
  EXPECT_NEAR(corridor(0, 1).arc_radius,
              exit_loop_inner_radius(corridor(0, 1).p_origin, corridor(0, 1).loop_mouth,
                                     etoile().branch(1).angle) -
                  3.0,
              1e-12);
  EXPECT_NEAR(corridor(0, 3).chord_nrm.x, std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(corridor(0, 3).chord_nrm.y, std::sqrt(0.5), 1e-12);
  EXPECT_NEAR(corridor(0, 6).phi_b, deg2rad(30.0), 1e-12);
}

TEST(CorridorKinds, AChordTheFrontCannotTurnOntoFromTheEntryIsAShortOd) {
  // D54: at the mouth the front of a vehicle at lateral lat is lat sin(T/2) from the
  // chord of an OD spanning T, and its turn of 90 deg - T/2 onto the chord at the
  // planned radius rho = L / tan(0.7 delta_max) takes rho (1 - sin(T/2)) of that
  const Roundabout& g = etoile();
  const BodyOffsets o = model_offsets();
  const VehicleParams& vp = etoile_scenario().params.vehicle;
  EXPECT_NEAR(o.turn_radius, vp.length / std::tan(0.7 * deg2rad(vp.delta_max_deg)), 1e-12);
  EXPECT_NEAR(o.turn_radius, 6.0, 0.05);
  auto needed = [&](const Corridor& c) {
    const double hs = std::sin(0.5 * c.total);
    return (o.turn_radius * (1.0 - hs) + o.margin) / hs;
  };
  // Champs-Elysees (13.92 m entry) to Hoche, 57 deg: visible, from that lateral on
  const Corridor wide = corridor(0, 2);
  EXPECT_EQ(wide.kind, OdKind::Visible);
  EXPECT_NEAR(wide.entry_lateral_min, needed(wide), 1e-12);
  EXPECT_GT(wide.entry_lateral_min, 2.0 / std::tan(0.5 * wide.total));  // more than D12 asks
  // three branches away (90 deg) D12's clearance still decides
  const Corridor far = corridor(0, 3);
  EXPECT_EQ(far.kind, OdKind::Visible);
  EXPECT_NEAR(far.entry_lateral_min, std::max(2.0, needed(far)), 1e-12);
  // from Friedland's 6.60 m entry half no lateral position leaves the room: a short OD
  const Corridor narrow = corridor(1, 3);
  ASSERT_NEAR(g.branch(1).entry_width, 6.60, 1e-9);
  EXPECT_GT(needed(narrow), release_lateral_limits(g.branch(1), o, OdKind::Visible).hi);
  EXPECT_EQ(narrow.kind, OdKind::NextBranch);
  // switched off: the paper's kind, with D12's clearance
  CorridorParams cp = etoile_scenario().params.corridor;
  cp.chord_turn_room = false;
  const Corridor paper = make_corridor(g, 1, 3, cp, o);
  EXPECT_EQ(paper.kind, OdKind::Visible);
  EXPECT_NEAR(paper.entry_lateral_min, 2.0 / std::tan(0.5 * paper.total), 1e-12);
}

// D66: the quarter circle of D33 (radius rho, centre rho clockwise of the exit
// half's centre on the outer circle) reaches into the chord to the exit's median
// point; the chord tangent to it keeps the whole arc in the corridor
TEST(CorridorKinds, AVisibleChordToANarrowExitIsTangentToItsArc) {
  const Roundabout& g = etoile();
  const BodyOffsets o = model_offsets();
  CorridorParams cp = etoile_scenario().params.corridor;
  EXPECT_TRUE(cp.chord_to_exit_arc);  // on in the Etoile's file, as by default
  const int friedland = 1, mac_mahon = 4;
  ASSERT_TRUE(has_exit_arc(g, mac_mahon, cp));
  const Branch& bd = g.branch(mac_mahon);
  const double rho = cp.exit_arc_radius;
  const Vec2 centre = exit_mouth_point(g, mac_mahon) - rho * bd.n;
  auto arc_point = [&](double t) { return centre - rho * std::cos(t) * bd.a + rho * std::sin(t) * bd.n; };
  auto lowest = [&](const Corridor& c) {
    double lo = 1e9;
    for (int i = 0; i <= 90; ++i) lo = std::min(lo, dot(arc_point(deg2rad(i)) - c.p_origin, c.chord_nrm));
    return lo;
  };
  const Corridor tangent = make_corridor(g, friedland, mac_mahon, cp, o);
  ASSERT_EQ(tangent.kind, OdKind::Visible);
  EXPECT_NEAR(dot(centre - tangent.p_origin, tangent.chord_nrm), rho, 1e-9);
  EXPECT_GE(lowest(tangent), -1e-9);
  // it spans more than the chord to the median point and still clears the island
  const double psi = std::acos(dot(tangent.chord_nrm, g.branch(friedland).a));
  EXPECT_GT(psi, 0.5 * tangent.total);
  EXPECT_GE(kRout * std::cos(psi), kRin);
  EXPECT_GT(dot(tangent.p_dest - tangent.p_origin, tangent.chord_nrm), 0.0);
  // the polyline: the chord to the destination axis, then the axis to the median point
  const std::vector<Vec2> pl = tangent.inner_polyline(g);
  ASSERT_EQ(pl.size(), 3u);
  EXPECT_NEAR(wrap_pi(std::atan2(pl[1].y, pl[1].x) - bd.angle), 0.0, 1e-9);
  EXPECT_LT(norm(pl[1]), kRout);
  EXPECT_NEAR(dot(pl[1] - tangent.p_origin, tangent.chord_nrm), 0.0, 1e-9);
  // the kind and the entry's lateral minimum stay those of the printed chord
  CorridorParams off = cp;
  off.chord_to_exit_arc = false;
  const Corridor printed = make_corridor(g, friedland, mac_mahon, off, o);
  ASSERT_EQ(printed.kind, OdKind::Visible);
  EXPECT_LT(lowest(printed), -0.5);  // part of the arc lies beyond the printed chord
  EXPECT_NEAR(printed.chord_nrm.x, unit(g.branch(friedland).angle + 0.5 * printed.total).x, 1e-12);
  EXPECT_DOUBLE_EQ(tangent.entry_lateral_min, printed.entry_lateral_min);
  // every OD of the Etoile has the same kind with the tangent as without it (the
  // span is wider, so D54's minimum at psi would make short ODs visible)
  for (int i = 0; i < g.branch_count(); ++i)
    for (int j = 0; j < g.branch_count(); ++j) {
      SCOPED_TRACE(testing::Message() << i << " -> " << j);
      EXPECT_EQ(make_corridor(g, i, j, cp, o).kind, make_corridor(g, i, j, off, o).kind);
    }
  // a wide exit keeps the chord to its median point
  const Corridor wide = make_corridor(g, friedland, 3, cp, o);
  EXPECT_NEAR(dot(wide.p_dest - wide.p_origin, wide.chord_nrm), 0.0, 1e-9);
}

// D67: on a large ring a short OD to a narrow exit that cannot loop in (its loop
// would cross the island) takes the exit arc, whose start lies well past its
// entry; where the arc would start by the entry turn it does not
TEST(CorridorKinds, AShortOdThatCannotLoopTakesTheExitArcWhereItStartsPastTheEntry) {
  GeometryDef gd;
  gd.inner_radius = 102.2;
  gd.outer_radius = 123.0;
  gd.branches = {{"a", 354.622, 3.46, 3.87, 50.0},
                 {"b", 22.321, 6.26, 3.2, 50.0},
                 {"c", 120.0, 8.0, 8.0, 50.0},
                 {"d", 240.0, 8.0, 8.0, 50.0}};
  const Roundabout g(gd);
  CorridorParams cp = etoile_scenario().params.corridor;
  cp.exit_arc_width = 5.9;
  cp.exit_arc_radius = 8.0;
  const VehicleParams vp = etoile_scenario().params.vehicle;
  const BodyOffsets o = body_offsets(g, vp, BoundaryParams{}, planned_turn_radius(vp, cp.loop_steer_share));
  const Corridor c = make_corridor(g, 0, 1, cp, o);
  EXPECT_EQ(c.kind, OdKind::NextBranch);
  EXPECT_FALSE(c.loops);
  EXPECT_TRUE(c.exit_arc);
  // the arc's start: (3.46 + 2 rho + 4.2 + 8) / 123 rad past the entry axis, at least
  const Vec2 start = exit_arc_start(g, 1, cp.exit_arc_radius);
  const double at = wrap_2pi(std::atan2(start.y, start.x) - g.branch(0).angle);
  EXPECT_GT(at, (3.46 + 2.0 * o.turn_radius + 4.2 + 8.0) / 123.0);
  EXPECT_GE(norm(start), c.arc_radius);
  cp.short_od_exit_arc = false;
  EXPECT_FALSE(make_corridor(g, 0, 1, cp, o).exit_arc);
  // the next branch 12 deg away: the arc would start by the entry turn
  cp.short_od_exit_arc = true;
  gd.branches[1].angle_deg = 6.6;
  const Roundabout close(gd);
  const Corridor near = make_corridor(close, 0, 1, cp, o);
  EXPECT_EQ(near.kind, OdKind::NextBranch);
  EXPECT_FALSE(near.exit_arc);
}

// ---------------------------------------------------------------------------
// contains()

// D33: the exit arc of a narrow exit ends at the centre of the exit half on the
// outer circle, along the axis; it starts rho back along the axis and rho upstream
TEST(ExitArcGeometry, MouthPointAndArcStart) {
  const Roundabout& g = etoile();
  const CorridorParams cp = etoile_scenario().params.corridor;
  for (int k = 0; k < g.branch_count(); ++k) {
    const Branch& b = g.branch(k);
    EXPECT_EQ(has_exit_arc(g, k, cp), b.exit_width < cp.exit_arc_width);
    const Vec2 m = exit_mouth_point(g, k);
    EXPECT_NEAR(norm(m), g.outer_radius(), 1e-9);
    EXPECT_NEAR(b.lateral(m), -0.5 * b.exit_width, 1e-9);
    const Vec2 s = exit_arc_start(g, k, 8.0);
    EXPECT_NEAR(b.lateral(s), -0.5 * b.exit_width - 8.0, 1e-9);
    EXPECT_NEAR(b.along(m) - b.along(s), 8.0, 1e-9);
  }
  // the Etoile's two 4.4 m exits (Mac-Mahon 4, Iena 10) are the narrow ones
  int narrow = 0;
  for (int k = 0; k < g.branch_count(); ++k) narrow += has_exit_arc(g, k, cp) ? 1 : 0;
  EXPECT_EQ(narrow, 2);
  EXPECT_TRUE(has_exit_arc(g, 4, cp));
  EXPECT_TRUE(has_exit_arc(g, 10, cp));
}

TEST(CorridorContains, VisibleChord) {
  const Roundabout& g = etoile();
  const Corridor c = corridor(0, 3);  // chord (84, 0) - (0, 84), 59.397 m from the centre
  ASSERT_EQ(c.kind, OdKind::Visible);
  for (double t = 0.05; t < 0.96; t += 0.05) {
    const Vec2 on = c.p_origin + t * (c.p_dest - c.p_origin);
    const Vec2 out = on + 0.01 * c.chord_nrm;  // toward the outer circle
    const Vec2 in = on - 0.01 * c.chord_nrm;   // toward the island
    EXPECT_TRUE(c.contains(g, out, progress_of(c, out))) << t;
    EXPECT_FALSE(c.contains(g, in, progress_of(c, in))) << t;
  }
  // at 45 deg the chord is at 84 cos 45 = 59.397 m
  EXPECT_TRUE(c.contains(g, polar_pt(59.41, 45.0), deg2rad(45.0)));
  EXPECT_FALSE(c.contains(g, polar_pt(59.38, 45.0), deg2rad(45.0)));
  EXPECT_TRUE(c.contains(g, polar_pt(83.9, 45.0), deg2rad(45.0)));
  EXPECT_FALSE(c.contains(g, polar_pt(50.0, 45.0), deg2rad(45.0)));
  // the origin branch: its entry half (y in [0, 13.92]) is in, its exit half is out
  EXPECT_TRUE(c.contains(g, {100.0, 5.0}, std::atan2(5.0, 100.0)));
  EXPECT_TRUE(c.contains(g, {140.0, 13.0}, std::atan2(13.0, 140.0)));
  EXPECT_FALSE(c.contains(g, {100.0, -5.0}, 0.0));
  EXPECT_FALSE(c.contains(g, {100.0, -5.0}, wrap_2pi(std::atan2(-5.0, 100.0))));
  EXPECT_FALSE(c.contains(g, {100.0, 14.5}, std::atan2(14.5, 100.0)));  // beyond the entry edge
  // the destination (Wagram, 90 deg): exit half x in [0, 11.72] is in, with
  // progress near the total; its entry half (x < 0) is out
  const double pr = std::atan2(100.0, 5.0);
  EXPECT_NEAR(pr, c.total, 0.06);
  EXPECT_TRUE(c.contains(g, {5.0, 100.0}, pr));
  EXPECT_FALSE(c.contains(g, {-5.0, 100.0}, std::atan2(100.0, -5.0)));
  EXPECT_FALSE(c.contains(g, {12.0, 100.0}, std::atan2(100.0, 12.0)));
  // progress outside [0, total] is out even at a point that is otherwise in
  EXPECT_TRUE(c.contains(g, polar_pt(80.0, 45.0), deg2rad(45.0)));
  EXPECT_FALSE(c.contains(g, polar_pt(80.0, 45.0), -0.01));
  EXPECT_FALSE(c.contains(g, polar_pt(80.0, 45.0), c.total + 0.01));
  // the island and outside the outer circle in a gap are never in
  EXPECT_FALSE(c.contains(g, polar_pt(40.0, 45.0), deg2rad(45.0)));
  EXPECT_FALSE(c.contains(g, polar_pt(84.5, 45.0), deg2rad(45.0)));
}

TEST(CorridorContains, NextBranchArc) {
  const Roundabout& g = etoile();
  // Champs-Elysees -> Friedland (30.5 deg): the arc, moved in for the loop (D47)
  const Corridor c = corridor(0, 1);
  ASSERT_EQ(c.kind, OdKind::NextBranch);
  const double arc = c.arc_radius;
  ASSERT_GT(arc, 60.0);
  for (double phi = 1.0; phi < 30.0; phi += 2.0) {
    EXPECT_FALSE(c.contains(g, polar_pt(arc - 0.1, phi), deg2rad(phi))) << phi;
    EXPECT_TRUE(c.contains(g, polar_pt(arc + 0.1, phi), deg2rad(phi))) << phi;
    EXPECT_TRUE(c.contains(g, polar_pt(83.9, phi), deg2rad(phi))) << phi;
    EXPECT_FALSE(c.contains(g, polar_pt(50.0, phi), deg2rad(phi))) << phi;
  }
  // Friedland exit half (clockwise of its axis) in, entry half out
  const Branch& f = g.branch(1);
  const Vec2 fx = 100.0 * f.a - 3.0 * f.n;
  const Vec2 fe = 100.0 * f.a + 3.0 * f.n;
  EXPECT_TRUE(c.contains(g, fx, progress_of(c, fx)));
  EXPECT_FALSE(c.contains(g, fe, progress_of(c, fe)));
  EXPECT_FALSE(c.contains(g, polar_pt(70.0, 20.0), c.total + 0.01));
}

TEST(CorridorContains, NextBranchLoopMovesTheArcIn) {
  // decisions.md D37, D47: Wagram -> Mac-Mahon (4.4 m exit) and Champs-Elysees ->
  // Friedland (6.6 m exit) keep their deepest loop, from the entry's median point to
  // the loop mouth point, 3 m outside the inner arc
  const Roundabout& g = etoile();
  for (const auto& [o, d] : {std::pair{3, 4}, std::pair{0, 1}}) {
    const Corridor c = corridor(o, d);
    ASSERT_EQ(c.kind, OdKind::NextBranch);
    EXPECT_TRUE(c.loops);
    const double deepest = exit_loop_inner_radius(c.p_origin, c.loop_mouth, g.branch(d).angle);
    EXPECT_LT(deepest, 70.0);
    EXPECT_GT(deepest, 55.0);
    EXPECT_NEAR(c.arc_radius, std::min(65.0, deepest - 3.0), 1e-9);
    // the loop mouth lies on the outer circle inside the exit half
    EXPECT_NEAR(norm(c.loop_mouth), kRout, 1e-9);
    const double lat = g.branch(d).lateral(c.loop_mouth);
    EXPECT_LT(lat, -0.5 * g.branch(d).exit_width + 1e-9);
    EXPECT_GT(lat, -g.branch(d).exit_width);
  }
  CorridorParams off = etoile_scenario().params.corridor;
  off.next_branch_loop = false;
  const Params& P = etoile_scenario().params;
  EXPECT_NEAR(make_corridor(g, 3, 4, off, body_offsets(g, P.vehicle, P.boundary)).arc_radius, 65.0, 1e-9);
}

// D37, D47 (corridor.loop_room): more room between the deepest loop and the inner
// arc moves the arc in by as much, and a loop without that room to the island is
// not driven
TEST(CorridorContains, TheLoopRoomIsKeptBetweenTheDeepestLoopAndTheArc) {
  const Roundabout& g = etoile();
  CorridorParams cp = etoile_scenario().params.corridor;
  const Corridor c3 = make_corridor(g, 3, 4, cp, model_offsets());
  ASSERT_TRUE(c3.loops);
  ASSERT_LT(c3.arc_radius, 65.0);  // the loop, not next_arc_fraction, sets the arc
  cp.loop_room = 5.0;
  const Corridor c5 = make_corridor(g, 3, 4, cp, model_offsets());
  ASSERT_TRUE(c5.loops);
  EXPECT_NEAR(c5.arc_radius, c3.arc_radius - 2.0, 1e-9);
  // room that would put the arc 1 m inside the island's offset radius: no loop
  const double deepest = exit_loop_inner_radius(c3.p_origin, c3.loop_mouth, g.branch(4).angle);
  cp.loop_room = deepest - model_offsets().inner_radius + 1.0;
  const Corridor none = make_corridor(g, 3, 4, cp, model_offsets());
  EXPECT_FALSE(none.loops);
  EXPECT_NEAR(none.arc_radius, 65.0, 1e-9);
}

// D68: generated seed 6, OD 5 -> 6 (axes 9.3 deg apart on R_out 138.5 m, a 3.30 m
// exit half). The loop from the far side of the entry half is the tightest; the
// front's sweep on it, sqrt(rho^2 + sigma^2) - rho, must stay inside the median's
// offset line, and a loop tighter than the half holds is not driven
TEST(CorridorContains, ALoopKeepsTheFrontsSweepInsideItsExitHalf) {
  const std::uint64_t seed = 6;
  const ScenarioDef sc = parse_scenario(roundabout_toml("g", generate_roundabout(seed), seed), "g.toml");
  const Model m(sc);
  const Corridor& c = m.corridor(5, 6);
  ASSERT_TRUE(c.loops);
  const BodyOffsets& off = m.offsets;
  const Branch& bo = m.geometry.branch(5);
  const Branch& bd = m.geometry.branch(6);
  const double R = m.geometry.outer_radius();
  // the radius whose sweep is the half less the body's band, W - 2 (w/2 + margin),
  // or D52's steering limit where that is larger (here)
  const double s = bd.exit_width - 2.0 * off.line;
  const double fit = (off.length * off.length - s * s) / (2.0 * s);
  EXPECT_NEAR(c.loop_min_radius, std::max(fit, off.turn_radius), 1e-9);
  // the loop from the far side, held to the tightest driven, sweeps to the median's line
  const double far_lat = release_lateral_limits(bo, off, OdKind::NextBranch).hi;
  const Vec2 far = std::sqrt(R * R - far_lat * far_lat) * bo.a + far_lat * bo.n;
  const double rho = std::max(exit_arc_radius(far, c.loop_mouth, bd.angle), c.loop_min_radius);
  const double lat = bd.lateral(c.loop_mouth);
  EXPECT_LE(lat + std::hypot(rho, off.length) - rho, -off.line + 1e-6);
  EXPECT_GE(lat, -bd.exit_width + off.line - 1e-9);
  EXPECT_NEAR(norm(c.loop_mouth), R, 1e-9);
  // D47's mouth point (centred for the loop from the median point) sweeps past it
  const Vec2 centred = loop_mouth_point(m.geometry, 6, c.p_origin, off);
  const double rho_c = std::max(exit_arc_radius(far, centred, bd.angle), c.loop_min_radius);
  EXPECT_GT(bd.lateral(centred) + std::hypot(rho_c, off.length) - rho_c, -off.line);
  // near the exit the corner of the exit half bounds a looping vehicle by its swept circle
  const BoundarySet near_exit = boundary_set(m.geometry, c, Zone::Ring, c.total - 0.01, off);
  bool swept_corner = false;
  for (int k = 0; k < near_exit.corner_count; ++k)
    swept_corner = swept_corner || (near_exit.corners[static_cast<size_t>(k)].swept &&
                                    bd.lateral(near_exit.corners[static_cast<size_t>(k)].q) < 0.0);
  EXPECT_TRUE(swept_corner);
  // the rule off: D47's mouth point, D52's radius and the first-order corner
  ScenarioDef off_sc = sc;
  off_sc.params.corridor.loop_fits_exit = false;
  const Model m_off(off_sc);
  const Corridor& c_off = m_off.corridor(5, 6);
  EXPECT_NEAR(norm(c_off.loop_mouth - centred), 0.0, 1e-12);
  EXPECT_NEAR(c_off.loop_min_radius, off.turn_radius, 1e-12);
  EXPECT_FALSE(c_off.swept_exit_corner);
}

TEST(CorridorContains, InvisibleApproachLine) {
  const Roundabout& g = etoile();
  const Corridor c = corridor(0, 6);  // Champs-Elysees -> Grande-Armee (180 deg)
  ASSERT_EQ(c.kind, OdKind::Invisible);
  // the whole ring width in the middle of the trip
  for (double phi = 10.0; phi <= 150.0; phi += 10.0) {
    for (double r : {46.0 + 1e-9, 46.01, 55.0, 65.0, 75.0, 83.99, 84.0 - 1e-9}) {
      EXPECT_TRUE(c.contains(g, polar_pt(r, phi), deg2rad(phi))) << phi << " " << r;
    }
    EXPECT_FALSE(c.contains(g, polar_pt(45.99, phi), deg2rad(phi))) << phi;
  }
  // near the exit: the approach line from 46 unit(150 deg) = (-39.837, 23) to
  // (-84, 0). Its radius along the ray at phi is cross(A, B - A) / cross(u, B - A)
  // with cross(A, B - A) = 1932: 48.900 m at 155 deg, 52.618 at 160, 57.421 at 165,
  // 63.722 at 170, 72.193 at 175 (84 at 180)
  const double line_r[] = {48.900129, 52.617950, 57.420575, 63.721633, 72.193202};
  for (int i = 0; i < 5; ++i) {
    const double phi = 155.0 + 5.0 * i;
    SCOPED_TRACE(phi);
    EXPECT_TRUE(c.contains(g, polar_pt(line_r[i] + 0.01, phi), deg2rad(phi)));
    EXPECT_FALSE(c.contains(g, polar_pt(line_r[i] - 0.01, phi), deg2rad(phi)));
    EXPECT_TRUE(c.contains(g, polar_pt(83.0, phi), deg2rad(phi)));
    EXPECT_FALSE(c.contains(g, polar_pt(47.0, phi), deg2rad(phi)));
  }
  // the Grande-Armee exit half is y in [0, 11.72] beyond x = -84
  EXPECT_TRUE(c.contains(g, {-100.0, 5.0}, progress_of(c, {-100.0, 5.0})));
  EXPECT_FALSE(c.contains(g, {-100.0, -5.0}, progress_of(c, {-100.0, -5.0})));
  // progress outside [0, total]
  EXPECT_FALSE(c.contains(g, polar_pt(70.0, 90.0), -0.01));
  EXPECT_FALSE(c.contains(g, polar_pt(70.0, 90.0), kPi + 0.01));
}

// D86: on the envelope's largest thin ring (R_in 150 m, R_out 162 m) with sixteen
// 3 m halves, the approach line of an invisible OD meets the outer circle at the
// exit's centre 22.8 deg off the tangent, and the exit arc (D33) runs inside it for
// the last metres before the mouth. The quarter disc between the arc and the exit's
// corner is in the corridor; the island's side of the arc is not.
TEST(CorridorContains, TheExitArcsQuarterDiscIsInTheCorridor) {
  GeometryDef gd;
  gd.inner_radius = 150.0;
  gd.outer_radius = 162.0;
  for (int k = 0; k < 16; ++k) {
    char name[8];
    std::snprintf(name, sizeof name, "b%d", k);
    gd.branches.push_back({name, 22.5 * k, 3.0, 3.0, 40.0});
  }
  const Roundabout g(gd);
  CorridorParams cp = etoile_scenario().params.corridor;
  cp.exit_arc_width = 5.9;
  cp.exit_arc_radius = 8.0;
  cp.phi_b_deg = 0.8 * rad2deg(std::acos(150.0 / 162.0));
  const VehicleParams vp = etoile_scenario().params.vehicle;
  const BodyOffsets o = body_offsets(g, vp, BoundaryParams{}, planned_turn_radius(vp, cp.loop_steer_share));
  const Corridor c = make_corridor(g, 0, 2, cp, o);
  ASSERT_EQ(c.kind, OdKind::Invisible);
  ASSERT_TRUE(c.exit_arc);
  const Branch& b = g.branch(2);
  const Vec2 m = exit_mouth_point(g, 2);
  const auto progress = [&](Vec2 p) { return wrap_2pi(std::atan2(p.y, p.x) - g.branch(0).angle); };
  // a point of the arc 20 deg before its end (1.2 m inside the outer circle, 2.7 m
  // beyond the exit half's edge line), and one 0.5 m on its corner side
  const Vec2 centre = m - 8.0 * b.n;
  const double phi = deg2rad(20.0);
  const Vec2 on_arc = centre + 8.0 * (std::cos(phi) * b.n - std::sin(phi) * b.a);
  const Vec2 corner_side = centre + 7.5 * (std::cos(phi) * b.n - std::sin(phi) * b.a);
  const Vec2 island_side = centre + 8.5 * (std::cos(phi) * b.n - std::sin(phi) * b.a);
  for (const Vec2& q : {on_arc, corner_side, island_side})
    ASSERT_LT(dot(q - c.approach_p0, c.approach_nrm), 0.0) << "the approach line alone leaves it out";
  EXPECT_TRUE(c.contains(g, on_arc, progress(on_arc)));
  EXPECT_TRUE(c.contains(g, corner_side, progress(corner_side)));
  EXPECT_FALSE(c.contains(g, island_side, progress(island_side)));
  // without the arc (exit_arc_width 0) the corridor is the printed one
  cp.exit_arc_width = 0.0;
  const Corridor printed = make_corridor(g, 0, 2, cp, o);
  EXPECT_FALSE(printed.contains(g, on_arc, progress(on_arc)));
}

TEST(CorridorContains, UTurnUsesUnwrappedProgress) {
  const Roundabout& g = etoile();
  const Corridor c = corridor(3, 3);  // Wagram U-turn
  ASSERT_EQ(c.kind, OdKind::Invisible);
  ASSERT_DOUBLE_EQ(c.total, kTwoPi);
  // the same place (80 m at 100 deg, just past the origin axis) early and late in the trip
  const Vec2 p = polar_pt(80.0, 100.0);
  EXPECT_TRUE(c.contains(g, p, deg2rad(10.0)));
  // late in the trip, 10 deg before the exit axis: the approach line from
  // 46 unit(60 deg) to (0, 84) is 63.72 m out at 80 deg, so 60 m is out and 80 m in
  EXPECT_FALSE(c.contains(g, polar_pt(60.0, 80.0), kTwoPi - deg2rad(10.0)));
  EXPECT_TRUE(c.contains(g, polar_pt(80.0, 80.0), kTwoPi - deg2rad(10.0)));
  // same points early in the trip: whole width
  EXPECT_TRUE(c.contains(g, polar_pt(60.0, 80.0), kTwoPi - deg2rad(40.0) - 0.1));
  // the origin's entry half is in only early, the destination's exit half only late
  const Branch& b = g.branch(3);
  const Vec2 entry = 100.0 * b.a + 3.0 * b.n;
  const Vec2 exit = 100.0 * b.a - 3.0 * b.n;
  EXPECT_TRUE(c.contains(g, entry, 0.03));
  EXPECT_FALSE(c.contains(g, entry, kTwoPi + 0.03));
  EXPECT_TRUE(c.contains(g, exit, kTwoPi - 0.03));
  EXPECT_FALSE(c.contains(g, exit, -0.03));
}

// ---------------------------------------------------------------------------
// inner_polyline

bool contains_near(const Corridor& c, Vec2 p, double progress, double tol) {
  if (c.contains(etoile(), p, progress)) return true;
  for (int k = 0; k < 32; ++k) {
    if (c.contains(etoile(), p + tol * unit(k * kPi / 16.0), progress)) return true;
  }
  return false;
}

TEST(CorridorPolyline, EndpointsAndPointsInside) {
  const Roundabout& g = etoile();
  for (int o = 0; o < 12; ++o) {
    for (int d = 0; d < 12; ++d) {
      const Corridor c = corridor(o, d);
      SCOPED_TRACE(g.branch(o).name + " -> " + g.branch(d).name + " (" + to_string(c.kind) + ")");
      const std::vector<Vec2> pl = c.inner_polyline(g);
      ASSERT_GE(pl.size(), 2u);
      EXPECT_NEAR(pl.front().x, kRout * g.branch(o).a.x, 1e-12);
      EXPECT_NEAR(pl.front().y, kRout * g.branch(o).a.y, 1e-12);
      EXPECT_NEAR(pl.back().x, kRout * g.branch(d).a.x, 1e-12);
      EXPECT_NEAR(pl.back().y, kRout * g.branch(d).a.y, 1e-12);
      if (c.kind == OdKind::Visible) {
        // the chord; to a narrow exit (D66) the chord to its axis, then the axis
        const bool tangent = c.chord_end.x != c.p_dest.x || c.chord_end.y != c.p_dest.y;
        EXPECT_EQ(pl.size(), tangent ? 3u : 2u);
      }
      for (size_t i = 0; i < pl.size(); ++i) {
        double pr = progress_of(c, pl[i]);
        if (pr > kTwoPi - 1e-6) pr = 0.0;
        if (i == 0) pr = 0.0;
        if (i + 1 == pl.size()) pr = c.total;
        EXPECT_TRUE(contains_near(c, pl[i], pr, 1e-9))
            << i << " (" << pl[i].x << ", " << pl[i].y << ")";
        // every point lies in the ring (the chord, the arc, or the island circle)
        EXPECT_GE(norm(pl[i]), kRin - 1e-9);
        EXPECT_LE(norm(pl[i]), kRout + 1e-9);
      }
      // interior arc points: next-branch on its arc (moved in from 65 m for the exit
      // loop, D37, D47), invisible on the island
      if (c.kind == OdKind::NextBranch) {
        EXPECT_NEAR(norm(pl[1]), c.arc_radius, 1e-9);
        EXPECT_LE(c.arc_radius, 65.0);  // 65 where the loop stays more than 3 m outside it
        if ((d - o + 12) % 12 == 1) {
          EXPECT_TRUE(c.loops);
          EXPECT_GT(c.arc_radius, 60.0);
        } else {
          // D54: a short OD two branches away; its loop, where it has one, is deeper
          EXPECT_GT(c.arc_radius, model_offsets().inner_radius);
        }
      }
      if (c.kind == OdKind::Invisible) {
        EXPECT_NEAR(norm(pl[1]), kRin, 1e-9);
        EXPECT_NEAR(norm(pl[pl.size() - 2]), kRin, 1e-9);
        // the arc ends phi_b = 30 deg before the destination axis
        const Vec2 last_arc = pl[pl.size() - 2];
        EXPECT_NEAR(
            wrap_pi(std::atan2(last_arc.y, last_arc.x) - (g.branch(d).angle - deg2rad(30.0))), 0.0,
            1e-9);
      }
    }
  }
}

// ---------------------------------------------------------------------------
// boundary_set()


TEST(CorridorBoundarySet, OffsetsByHand) {
  const BodyOffsets o = model_offsets();
  EXPECT_DOUBLE_EQ(o.width, 1.7);
  EXPECT_DOUBLE_EQ(o.length, 4.2);
  EXPECT_DOUBLE_EQ(o.margin, 0.1);
  EXPECT_NEAR(o.line, 0.95, 1e-12);  // w/2 + margin
  EXPECT_NEAR(o.outer, 0.95, 1e-12);
  // side = 46 + 0.85 + 0.1 + 4.2^2 / (8 * 46) = 46.9979348; rho = hypot(side, 4.2)
  EXPECT_NEAR(o.inner_radius, outside_circle_front_radius(kRin, o), 1e-12);
  EXPECT_NEAR(o.inner_radius, 47.185229, 1e-6);
  EXPECT_GE(std::sqrt(o.inner_radius * o.inner_radius - o.length * o.length),
            kRin + 0.5 * o.width + o.margin);
}

TEST(CorridorBoundarySet, IslandOffsetKeepsTheBodyClear) {
  // a body whose front axis point sits on the island constraint's circle and
  // whose heading points into or along the ring (s in [0, pi/2], rear state) keeps
  // at least the margin from the island
  const Roundabout& g = etoile();
  const BodyOffsets o = model_offsets();
  for (double s_deg = 0.0; s_deg <= 90.0; s_deg += 2.5) {
    for (double phi_deg = 0.0; phi_deg < 360.0; phi_deg += 45.0) {
      // rear at radius r_rear with deviation s; solve |rear + L h| = rho for r_rear
      const double s = deg2rad(s_deg);
      // |rear + L h|^2 = r^2 + L^2 - 2 r L sin(s) = rho^2
      const double L = o.length;
      const double r = L * std::sin(s) + std::sqrt(L * L * std::sin(s) * std::sin(s) - L * L +
                                                   o.inner_radius * o.inner_radius);
      const double phi = deg2rad(phi_deg);
      const double theta = phi + 0.5 * kPi + s;
      const Body b{r * unit(phi), theta, o.length, o.width};
      ASSERT_NEAR(norm(b.p + L * unit(theta)), o.inner_radius, 1e-9);
      Vec2 c[4];
      body_corners(b, c);
      EXPECT_GE(point_polygon_distance({0.0, 0.0}, c, 4), kRin + o.margin - 1e-9) << s_deg;
      EXPECT_TRUE(g.body_on_road(b));
    }
  }
}

TEST(CorridorBoundarySet, InvisibleMidRing) {
  const Roundabout& g = etoile();
  const Corridor c = corridor(0, 6);
  const BodyOffsets o = model_offsets();
  const BoundarySet set = boundary_set(g, c, Zone::Ring, 0.5 * kPi, o);
  ASSERT_EQ(set.group_count, 2);
  EXPECT_EQ(set.corner_count, 0);
  // right side: only the offset outer circle
  const ConstraintGroup& right = set.groups[0];
  EXPECT_EQ(right.count, 1);
  EXPECT_TRUE(right.hard);
  EXPECT_FALSE(right.gated);
  EXPECT_EQ(right.member[0].kind, Constraint::Kind::InsideCircle);
  EXPECT_NEAR(right.member[0].radius, kRout - 0.85 - 0.1, 1e-12);
  for (const Vec2 q : {Vec2{60.0, 30.0}, Vec2{0.0, 83.0}, Vec2{-10.0, 70.0}}) {
    EXPECT_NEAR(right.member[0].clearance(q), kRout - 0.85 - 0.1 - norm(q), 1e-12);
    const Vec2 gr = right.member[0].gradient(q);
    EXPECT_NEAR(gr.x, -q.x / norm(q), 1e-12);
    EXPECT_NEAR(gr.y, -q.y / norm(q), 1e-12);
  }
  // left side: the island, radius from the body offsets
  const ConstraintGroup& left = set.groups[1];
  EXPECT_EQ(left.count, 1);
  EXPECT_TRUE(left.hard);
  EXPECT_EQ(left.member[0].kind, Constraint::Kind::OutsideCircle);
  EXPECT_NEAR(left.member[0].radius, outside_circle_front_radius(kRin, o), 1e-12);
  EXPECT_NEAR(left.member[0].clearance(Vec2{0.0, 50.0}), 50.0 - 47.185229, 1e-6);
  const double rho = left.member[0].radius;
  EXPECT_GE(std::sqrt(rho * rho - 4.2 * 4.2), kRin + 0.85 + 0.1);
}

// corridor.mouth_window_deg: the entry mouth bounds a ring vehicle whose front is
// within the window past the origin axis; a wider window keeps it further along
TEST(CorridorBoundarySet, AWiderMouthWindowKeepsTheEntryMouthFurtherAlong) {
  const Roundabout& g = etoile();
  const BodyOffsets o = model_offsets();
  CorridorParams cp = etoile_scenario().params.corridor;
  ASSERT_DOUBLE_EQ(cp.mouth_window_deg, 25.0);
  const double psi = deg2rad(30.0);
  // invisible OD 30 deg into the ring: the outer circle and the island only
  const BoundarySet narrow = boundary_set(g, make_corridor(g, 0, 6, cp, o), Zone::Ring, psi, o);
  EXPECT_EQ(narrow.group_count, 2);
  EXPECT_EQ(narrow.groups[0].count, 1);
  EXPECT_EQ(narrow.corner_count, 0);
  // a 35 deg window: still near the entry, with its edge or the circle, its median and its corner
  cp.mouth_window_deg = 35.0;
  const BoundarySet wide = boundary_set(g, make_corridor(g, 0, 6, cp, o), Zone::Ring, psi, o);
  EXPECT_EQ(wide.group_count, 3);
  EXPECT_EQ(wide.groups[0].count, 2);
  ASSERT_EQ(wide.corner_count, 1);
  EXPECT_NEAR(wide.corners[0].q.y, 13.92, 1e-9);
}

TEST(CorridorBoundarySet, InvisibleNearExitMouth) {
  const Roundabout& g = etoile();
  const Corridor c = corridor(0, 6);
  const BodyOffsets o = model_offsets();
  const BoundarySet set = boundary_set(g, c, Zone::Ring, kPi - deg2rad(10.0), o);
  ASSERT_EQ(set.group_count, 3);
  // right: the exit mouth, the Grande-Armee exit edge y = 11.72 (offset to 10.77)
  // united with the offset outer circle, gated by the edge and the median
  const ConstraintGroup& mouth = set.groups[0];
  EXPECT_TRUE(mouth.gated);
  EXPECT_TRUE(mouth.hard);
  ASSERT_EQ(mouth.count, 2);
  EXPECT_EQ(mouth.member[0].kind, Constraint::Kind::HalfPlane);
  for (const Vec2 q : {Vec2{-90.0, 5.0}, Vec2{-70.0, 12.0}, Vec2{-100.0, 11.0}}) {
    EXPECT_NEAR(mouth.member[0].clearance(q), 11.72 - 0.95 - q.y, 1e-9);
  }
  EXPECT_EQ(mouth.member[1].kind, Constraint::Kind::InsideCircle);
  EXPECT_NEAR(mouth.member[1].radius, 83.05, 1e-12);
  // gate: the exit edge and the exit median y = 0.95
  EXPECT_NEAR(mouth.gate[0].clearance({-90.0, 5.0}), 11.72 - 0.95 - 5.0, 1e-9);
  EXPECT_NEAR(mouth.gate[1].clearance({-90.0, 5.0}), 5.0 - 0.95, 1e-9);
  // left: the exit median and the approach line (reference point, margin offset)
  EXPECT_FALSE(set.groups[1].hard);
  EXPECT_NEAR(set.groups[1].member[0].clearance({-90.0, 5.0}), 5.0 - 0.95, 1e-9);
  const Constraint& appr = set.groups[2].member[0];
  EXPECT_EQ(appr.kind, Constraint::Kind::HalfPlane);
  EXPECT_FALSE(set.groups[2].hard);
  // approach line through (-39.837, 23) and (-84, 0), offset 0.1 m toward the outer circle
  const Vec2 on_line = polar_pt(63.721633, 170.0);
  EXPECT_NEAR(appr.clearance(on_line), -0.1, 1e-5);
  EXPECT_GT(appr.clearance(polar_pt(80.0, 170.0)), 0.0);
  EXPECT_LT(appr.clearance(polar_pt(50.0, 170.0)), 0.0);
  // the exit corner of Grande-Armee: (-sqrt(84^2 - 11.72^2), 11.72) = (-83.1784, 11.72)
  ASSERT_EQ(set.corner_count, 1);
  EXPECT_NEAR(set.corners[0].q.x, -83.178372, 1e-6);
  EXPECT_NEAR(set.corners[0].q.y, 11.72, 1e-9);
  EXPECT_TRUE(set.corners[0].right_side);
  // at 170 deg (past phi_b + 5 deg overlap) the island is no longer a constraint;
  // at 140 deg it is, and the approach line (from 150 - 5 deg) is not yet
  auto count_kind = [](const BoundarySet& b, Constraint::Kind k) {
    int n = 0;
    for (int i = 0; i < b.group_count; ++i)
      n += b.groups[static_cast<size_t>(i)].member[0].kind == k;
    return n;
  };
  EXPECT_EQ(count_kind(set, Constraint::Kind::OutsideCircle), 0);
  const BoundarySet early = boundary_set(g, c, Zone::Ring, kPi - deg2rad(40.0), o);
  EXPECT_EQ(count_kind(early, Constraint::Kind::OutsideCircle), 1);
  EXPECT_EQ(count_kind(early, Constraint::Kind::HalfPlane), 0);
  EXPECT_EQ(early.corner_count, 0);
}

TEST(CorridorBoundarySet, EntryBranchZone) {
  const Roundabout& g = etoile();
  const Corridor c = corridor(0, 6);
  const BodyOffsets o = model_offsets();
  const BoundarySet set = boundary_set(g, c, Zone::EntryBranch, 0.02, o);
  ASSERT_EQ(set.group_count, 2);
  // right: the entry edge y = 13.92 (offset to 12.97) or the outer circle
  const ConstraintGroup& right = set.groups[0];
  EXPECT_TRUE(right.hard);
  EXPECT_FALSE(right.gated);
  ASSERT_EQ(right.count, 2);
  EXPECT_NEAR(right.member[0].clearance({100.0, 5.0}), 13.92 - 0.95 - 5.0, 1e-9);
  EXPECT_NEAR(right.member[1].radius, 83.05, 1e-12);
  // left: the entry median y = 0 offset to y = 0.95; on a branch it separates the
  // two directions and binds as firmly as a road edge (decisions.md D7)
  const ConstraintGroup& left = set.groups[1];
  EXPECT_TRUE(left.hard);
  EXPECT_EQ(left.count, 1);
  EXPECT_EQ(left.member[0].kind, Constraint::Kind::HalfPlane);
  EXPECT_NEAR(left.member[0].clearance({100.0, 5.0}), 5.0 - 0.95, 1e-9);
  EXPECT_NEAR(left.member[0].nrm.x, 0.0, 1e-12);
  EXPECT_NEAR(left.member[0].nrm.y, 1.0, 1e-12);
  // the entry corner (sqrt(84^2 - 13.92^2), 13.92) = (82.8386, 13.92)
  ASSERT_EQ(set.corner_count, 1);
  EXPECT_NEAR(set.corners[0].q.x, 82.838600, 1e-6);
  EXPECT_NEAR(set.corners[0].q.y, 13.92, 1e-9);
  EXPECT_NEAR(norm(set.corners[0].q), kRout, 1e-9);

  // visible ODs raise the entry median to mouth_clearance / tan(total / 2) (the
  // chord then leaves mouth_clearance = 2 m along the axis at that lateral, D12):
  // 0 -> 3, total 90 deg: 2 / tan(45 deg) = 2 m; 0 -> 2, total 57.1 deg:
  // 2 / tan(28.55 deg) = 3.67589 m; or to where the front can turn onto the chord
  // at the planned radius, if further (D54): 2.626 m and 6.762 m
  CorridorParams d12 = etoile_scenario().params.corridor;
  d12.chord_turn_room = false;
  const Corridor c3 = make_corridor(g, 0, 3, d12, model_offsets());
  EXPECT_NEAR(c3.entry_lateral_min, 2.0, 1e-12);
  const BoundarySet s3 = boundary_set(g, c3, Zone::EntryBranch, 0.02, o);
  ASSERT_GE(s3.group_count, 2);
  EXPECT_NEAR(s3.groups[1].member[0].clearance({100.0, 5.0}), 5.0 - 2.0, 1e-9);
  const Corridor c2 = make_corridor(g, 0, 2, d12, model_offsets());
  EXPECT_NEAR(c2.entry_lateral_min, 3.67589, 1e-5);
  // at that lateral the chord is mouth_clearance inside the outer circle along the axis
  const double lat = c2.entry_lateral_min;
  const double chord_x = (kRout * std::cos(0.5 * c2.total) - lat * std::sin(0.5 * c2.total)) /
                         std::cos(0.5 * c2.total);
  EXPECT_NEAR(kRout - chord_x, 2.0, 1e-9);
  EXPECT_NEAR(corridor(0, 3).entry_lateral_min, 2.626, 1e-3);
  EXPECT_NEAR(corridor(0, 2).entry_lateral_min, 6.762, 1e-3);
  EXPECT_DOUBLE_EQ(corridor(0, 6).entry_lateral_min, 0.0);
  EXPECT_DOUBLE_EQ(corridor(0, 1).entry_lateral_min, 0.0);
}

// D51: a leaver's front corner reaches hypot(L, w/2) from its rear axle, which
// the exit-edge bound keeps w/2 + margin inside the edge: past the median of a
// half narrower than hypot(4.2, 0.85) + 0.95 = 5.2351 m. The Etoile's Iena and
// Mac-Mahon (4.40 m) get the difference as an apron at the mouth; a wide exit none
TEST(CorridorBoundarySet, EntryApronOfNarrowExits) {
  const Roundabout& g = etoile();
  const BodyOffsets o = model_offsets();
  const double reach = std::hypot(4.2, 0.85) + 0.95;
  EXPECT_DOUBLE_EQ(entry_apron_clearance(g.branch(0), o), 0.0);  // Champs-Elysees, 13.92 m
  const int iena = 10;
  ASSERT_NEAR(g.branch(iena).exit_width, 4.40, 1e-12);
  EXPECT_NEAR(entry_apron_clearance(g.branch(iena), o), reach - 4.40, 1e-12);
  // capped so that the entry half keeps half its spare width, the slope into the
  // ring (one body length further at the same rate) included
  Branch narrow = g.branch(iena);
  narrow.exit_width = 3.0;
  narrow.entry_width = 3.2;
  EXPECT_NEAR(entry_apron_clearance(narrow, o), 0.5 * (3.2 - 1.9) / 1.25, 1e-12);

  // the apron line: apron + 0.95 from the median at the mouth, 0.95 at 4 body
  // lengths (16.8 m) out, binding as firmly as the median
  const Corridor c = corridor(iena, 3);
  ASSERT_NEAR(c.entry_apron, reach - 4.40, 1e-12);
  const BoundarySet set = boundary_set(g, c, Zone::EntryBranch, 0.02, o);
  const Branch& b = g.branch(iena);
  const ConstraintGroup& apron = set.groups[static_cast<size_t>(set.group_count - 1)];
  EXPECT_TRUE(apron.hard);
  ASSERT_EQ(apron.count, 1);
  const Constraint& line = apron.member[0];
  EXPECT_NEAR(line.clearance(kRout * b.a + (0.95 + c.entry_apron) * b.n), 0.0, 1e-9);
  EXPECT_NEAR(line.clearance((kRout + 16.8) * b.a + 0.95 * b.n), 0.0, 1e-9);
  EXPECT_GT(line.clearance((kRout + 30.0) * b.a + 0.95 * b.n), 0.0);  // the median binds there
  EXPECT_LT(line.clearance(kRout * b.a + 0.95 * b.n), 0.0);
  // switched off, and on a wide exit's entry: the groups of before
  CorridorParams cp = etoile_scenario().params.corridor;
  cp.entry_apron = false;
  EXPECT_DOUBLE_EQ(make_corridor(g, iena, 3, cp, o).entry_apron, 0.0);
  EXPECT_EQ(boundary_set(g, corridor(0, 6), Zone::EntryBranch, 0.02, o).group_count, 2);
}

TEST(CorridorBoundarySet, RingNearEntryAndShortOd) {
  const Roundabout& g = etoile();
  const BodyOffsets o = model_offsets();
  // invisible OD 10 deg into the ring: entry edge or circle, entry median, island
  {
    const BoundarySet set = boundary_set(g, corridor(0, 6), Zone::Ring, deg2rad(10.0), o);
    ASSERT_EQ(set.group_count, 3);
    EXPECT_EQ(set.groups[0].count, 2);
    EXPECT_FALSE(set.groups[0].gated);
    EXPECT_NEAR(set.groups[1].member[0].clearance({70.0, 5.0}), 5.0 - 0.95, 1e-9);
    EXPECT_EQ(set.groups[2].member[0].kind, Constraint::Kind::OutsideCircle);
    ASSERT_EQ(set.corner_count, 1);
    EXPECT_NEAR(set.corners[0].q.y, 13.92, 1e-9);
  }
  // next-branch OD (30.5 deg): both mouths in range at 15 deg
  {
    const Corridor c = corridor(0, 1);
    const BoundarySet set = boundary_set(g, c, Zone::Ring, deg2rad(15.0), o);
    // entry side, exit mouth, entry median, arc, island; no exit-median line across
    // the ring for a looping OD (D47)
    ASSERT_EQ(set.group_count, 5);
    // entry edge or circle, waived through the exit mouth as the mouth is (D47)
    EXPECT_TRUE(set.groups[0].gated);
    EXPECT_TRUE(set.groups[1].gated);  // exit mouth of Friedland
    const Branch& f = g.branch(1);
    const Vec2 q = 90.0 * f.a - 2.0 * f.n;
    EXPECT_NEAR(set.groups[1].member[0].clearance(q), 6.6 - 0.95 - 2.0, 1e-9);
    // the arc: the front keeps sqrt((arc + margin)^2 + sigma^2), so the reference
    // point keeps arc + margin (D47)
    EXPECT_EQ(set.groups[3].member[0].kind, Constraint::Kind::OutsideCircle);
    EXPECT_NEAR(set.groups[3].member[0].radius, std::hypot(c.arc_radius + 0.1, 4.2), 1e-12);
    EXPECT_FALSE(set.groups[3].hard);
    // and the island, hard, should the soft arc give way
    EXPECT_EQ(set.groups[4].member[0].kind, Constraint::Kind::OutsideCircle);
    EXPECT_NEAR(set.groups[4].member[0].radius, o.inner_radius, 1e-12);
    EXPECT_TRUE(set.groups[4].hard);
    ASSERT_EQ(set.corner_count, 2);
    EXPECT_NEAR(norm(set.corners[0].q), kRout, 1e-9);
    EXPECT_NEAR(norm(set.corners[1].q), kRout, 1e-9);
    EXPECT_NEAR(f.lateral(set.corners[1].q), -6.6, 1e-9);
  }
  // visible OD mid-ring: the chord offset by the margin, and the island
  {
    const Corridor c = corridor(0, 3);
    const BoundarySet set = boundary_set(g, c, Zone::Ring, deg2rad(45.0), o);
    ASSERT_EQ(set.group_count, 3);
    EXPECT_EQ(set.corner_count, 0);
    EXPECT_NEAR(set.groups[1].member[0].clearance(polar_pt(70.0, 45.0)),
                70.0 - 84.0 * std::sqrt(0.5) - 0.1, 1e-9);
    EXPECT_EQ(set.groups[2].member[0].kind, Constraint::Kind::OutsideCircle);
  }
  // exit branch: exit edge or circle, and the exit median only; the exit corner
  // stays (the body may still be passing it)
  {
    const BoundarySet set = boundary_set(g, corridor(0, 6), Zone::ExitBranch, kPi, o);
    ASSERT_EQ(set.group_count, 2);
    ASSERT_EQ(set.corner_count, 1);
    EXPECT_NEAR(set.corners[0].q.y, 11.72, 1e-9);
    EXPECT_NEAR(set.groups[0].member[0].clearance({-100.0, 5.0}), 11.72 - 0.95 - 5.0, 1e-9);
    EXPECT_NEAR(set.groups[1].member[0].clearance({-100.0, 5.0}), 5.0 - 0.95, 1e-9);
  }
}

}  // namespace
}  // namespace lanefree
