#include "lanefree/param_registry.hpp"

#include <algorithm>
#include <array>
#include <stdexcept>

#include <fmt/format.h>

#include "lanefree/params.hpp"
#include "lanefree/scenario_io.hpp"

namespace lanefree {
namespace {

using R = RangeCheck;

// clang-format off
constexpr std::array kRegistry = {
  // [vehicle]
  ParamInfo{"vehicle.length", "m", R::Positive, 0, 0, "", "body length sigma, also the wheelbase of the model", ""},
  ParamInfo{"vehicle.width", "m", R::Positive, 0, 0, "", "body width w", ""},
  ParamInfo{"vehicle.v_max", "m/s", R::Positive, 0, 0, "", "speed limit", ""},
  ParamInfo{"vehicle.F_min", "m/s^2", R::Negative, 0, 0, "", "strongest braking", ""},
  ParamInfo{"vehicle.F_max", "m/s^2", R::Positive, 0, 0, "", "strongest acceleration", ""},
  ParamInfo{"vehicle.delta_max_deg", "deg", R::Open, 0, 90, "", "steering limit", ""},
  // [simulation]
  ParamInfo{"simulation.dt", "s", R::Positive, 0, 0, "", "sampling period T of (8)", ""},
  ParamInfo{"simulation.duration", "s", R::Positive, 0, 0, "", "hard stop of the run (with [demand.generate]: at most last release + drain_limit)", ""},
  ParamInfo{"simulation.seed", "", R::None, 0, 0, "", "random generator seed (alpha draws, release positions, generated demand)", ""},
  ParamInfo{"simulation.stop_on_collision", "", R::None, 0, 0, "", "end the run at the first collision", ""},
  ParamInfo{"simulation.offroad_tolerance", "m", R::NonNegative, 0, 0, "", "body-off-road audit tolerance", ""},
  ParamInfo{"simulation.interaction_tolerance", "m/s^2", R::Positive, 0, 0, "", "neighbours whose potential (11) could change an acceleration by less are skipped (D18)", ""},
  // [speed]
  ParamInfo{"speed.v_star", "m/s", R::None, 0, 0, "(0, vehicle.v_max)", "desired speed v*", ""},
  ParamInfo{"speed.omega_star", "rad/s", R::Positive, 0, 0, "", "desired angular speed w*, scales Phi and G of (14)", "speed.v_star / geometry.outer_radius"},
  // [controller.straight]
  ParamInfo{"controller.straight.A", "", R::Positive, 0, 0, "", "straight NLFC (9): barrier gain of the orientation constraint", ""},
  ParamInfo{"controller.straight.epsilon", "", R::Positive, 0, 0, "", "epsilon of f (12)", ""},
  ParamInfo{"controller.straight.p", "", R::AtLeast, 1, 0, "", "ellipse shape of (10)", ""},
  ParamInfo{"controller.straight.gamma1_0", "", R::NonNegative, 0, 0, "", "gamma1 = gamma1_0 + gamma1_v v of (11)", ""},
  ParamInfo{"controller.straight.gamma1_v", "s/m", R::NonNegative, 0, 0, "", "speed slope of gamma1 (11)", ""},
  ParamInfo{"controller.straight.gamma2", "m", R::Positive, 0, 0, "", "gamma2 of (11)", ""},
  ParamInfo{"controller.straight.gamma3", "", R::None, 0, 0, "", "gamma3 of (11)", ""},
  ParamInfo{"controller.straight.entering.mu1", "1/s", R::Positive, 0, 0, "", "entry branch: orientation gain", ""},
  ParamInfo{"controller.straight.entering.mu2", "1/s", R::Positive, 0, 0, "", "entry branch: speed gain", ""},
  ParamInfo{"controller.straight.entering.Theta_deg", "deg", R::Open, 0, 90, "", "entry branch: largest orientation deviation", ""},
  ParamInfo{"controller.straight.exiting.mu1", "1/s", R::Positive, 0, 0, "", "exit branch: orientation gain", ""},
  ParamInfo{"controller.straight.exiting.mu2", "1/s", R::Positive, 0, 0, "", "exit branch: speed gain", ""},
  ParamInfo{"controller.straight.exiting.Theta_deg", "deg", R::Open, 0, 90, "", "exit branch: largest orientation deviation", ""},
  // [controller.circular]
  ParamInfo{"controller.circular.A", "", R::Positive, 0, 0, "", "circular NLFC (13): barrier gain", ""},
  ParamInfo{"controller.circular.b", "1/m^2", R::None, 0, 0, "> 1/geometry.inner_radius^2", "b of (15)", ""},
  ParamInfo{"controller.circular.lambda", "m", R::Positive, 0, 0, "", "range of the viscous term kappa (16)", ""},
  ParamInfo{"controller.circular.q", "", R::NonNegative, 0, 0, "", "gain of the viscous term kappa (16)", ""},
  ParamInfo{"controller.circular.epsilon", "", R::Positive, 0, 0, "", "epsilon of f (12) on the ring", ""},
  ParamInfo{"controller.circular.p", "", R::AtLeast, 1, 0, "", "ellipse shape of (15)", ""},
  ParamInfo{"controller.circular.gamma1_0", "", R::NonNegative, 0, 0, "", "gamma1 = gamma1_0 + gamma1_v v on the ring", ""},
  ParamInfo{"controller.circular.gamma1_v", "s/m", R::NonNegative, 0, 0, "", "speed slope of gamma1 on the ring", ""},
  ParamInfo{"controller.circular.gamma3", "", R::None, 0, 0, "", "gamma3 on the ring (not printed in the paper, D11)", ""},
  ParamInfo{"controller.circular.mu1", "1/s", R::Positive, 0, 0, "", "speed gain (D3)", ""},
  ParamInfo{"controller.circular.desired_rate_feedforward", "", R::None, 0, 0, "", "add ds_d/dt to the yaw rate (false: the paper's law, D8)", ""},
  ParamInfo{"controller.circular.standstill_orientation", "", R::None, 0, 0, "", "below 0.5 m/s the feedback of (13) keeps its orientation term only, so a standing vehicle's wheels point to s_d (false: every term, as printed; D69)", ""},
  ParamInfo{"controller.circular.entering_reference_governor", "", R::None, 0, 0, "", "while D5's hand-over offset relaxes, the entering reference stays within Theta_enter - 5 deg of the orientation (false: the offset relaxes with distance alone; D77)", ""},
  ParamInfo{"controller.circular.yaw_rate_cap", "", R::None, 0, 0, "", "a feedback yaw rate toward s_d is capped at |e|/T (false: uncapped, as printed; D9)", ""},
  ParamInfo{"controller.circular.rotating.gamma2", "m", R::Positive, 0, 0, "", "rotating: gamma2", ""},
  ParamInfo{"controller.circular.rotating.mu2", "", R::Positive, 0, 0, "", "rotating: orientation gain (D3)", ""},
  ParamInfo{"controller.circular.rotating.Theta_deg", "deg", R::Open, 0, 90, "", "rotating: largest orientation deviation", ""},
  ParamInfo{"controller.circular.entering.gamma2", "m", R::Positive, 0, 0, "", "entering the ring: gamma2", ""},
  ParamInfo{"controller.circular.entering.mu2", "", R::Positive, 0, 0, "", "entering the ring: orientation gain", ""},
  ParamInfo{"controller.circular.entering.Theta_deg", "deg", R::Open, 0, 90, "", "entering the ring: largest orientation deviation", ""},
  ParamInfo{"controller.circular.exiting.gamma2", "m", R::Positive, 0, 0, "", "leaving the ring: gamma2", ""},
  ParamInfo{"controller.circular.exiting.mu2", "", R::Positive, 0, 0, "", "leaving the ring: orientation gain", ""},
  ParamInfo{"controller.circular.exiting.Theta_deg", "deg", R::Open, 0, 90, "", "leaving the ring: largest orientation deviation", ""},
  // [boundary]
  ParamInfo{"boundary.kappa", "1/m", R::Positive, 0, 0, "< 1/vehicle.length", "approach rate of the body front to a boundary per metre driven (D6)", ""},
  ParamInfo{"boundary.margin", "m", R::NonNegative, 0, 0, "", "extra clearance between body and boundary", ""},
  ParamInfo{"boundary.crossed_blend", "m", R::NonNegative, 0, 0, "", "two crossed corridor bounds blend by exp(-clearance / this); 0: the nearer wins (D46)", ""},
  ParamInfo{"boundary.swept_entry_corner", "", R::None, 0, 0, "", "an entry mouth's corner bounds a turn by the circle the body side sweeps at that curvature, where wider than the first-order rate (D53)", ""},
  ParamInfo{"boundary.corner_ahead_time", "s", R::NonNegative, 0, 0, "", "a road corner bounds the turn from 2 m, or the distance covered in this time if longer, ahead of the front (D55); 0: 2 m", ""},
  ParamInfo{"boundary.side_neighbours", "", R::None, 0, 0, "", "vehicles beside the ego bound its boundary controllers (false: none, as printed; D16)", ""},
  ParamInfo{"boundary.side_parallel_deg", "deg", R::Closed, 0, 180, "", "a neighbour within this of the ego's heading bounds it by the line of its facing side, a more askew one by its nearest corner (D16)", ""},
  // [corridor]
  ParamInfo{"corridor.phi_b_deg", "deg", R::None, 0, 0, "(0, acos(inner_radius/outer_radius))", "approach line of invisible ODs (Fig. 5b)", "min(30, 0.8 acos(inner_radius / outer_radius))"},
  ParamInfo{"corridor.alpha_min", "", R::Closed, 0, 1, "<= corridor.alpha_max", "lower end of the per-vehicle weight alpha of (27)", ""},
  ParamInfo{"corridor.alpha_max", "", R::Closed, 0, 1, "", "upper end of the per-vehicle weight alpha of (27)", ""},
  ParamInfo{"corridor.next_arc_fraction", "", R::Open, 0, 1, "", "next-branch OD: inner arc at R_out - f (R_out - R_in)", ""},
  ParamInfo{"corridor.mouth_clearance", "m", R::NonNegative, 0, 0, "", "visible ODs: room the chord leaves at the mouth for the entering vehicle (D12)", ""},
  ParamInfo{"corridor.mouth_window_deg", "deg", R::Closed, 0, 180, "", "the entry mouth bounds a ring vehicle whose front is less than this past the origin axis, the exit mouth one less than this short of the destination axis (D7)", ""},
  ParamInfo{"corridor.exit_arc_width", "m", R::NonNegative, 0, 0, "", "exits narrower than this are reached on an exit arc; 0: off (D33)", "vehicle.length + vehicle.width"},
  ParamInfo{"corridor.exit_arc_radius", "m", R::None, 0, 0, "[vehicle.length, geometry.outer_radius / 4] where an exit is narrower than exit_arc_width", "radius of the quarter circle that ends on the exit centre line at the mouth (D33)", "min(8, outer_radius / 4)"},
  ParamInfo{"corridor.exit_arc_accel", "m/s^2", R::Positive, 0, 0, "", "desired speed on the exit arc at most sqrt(a rho), rising by 2 a per metre from the mouth", ""},
  ParamInfo{"corridor.exit_arc_max_chord_deg", "deg", R::Closed, 0, 90, "", "steepest chord to the mouth point whose arc heading (axis + 2 chord) the exit arc asks for; a steeper one is held here (D33)", ""},
  ParamInfo{"corridor.next_branch_loop", "", R::None, 0, 0, "", "next-branch ODs to an exit arc loop in to reach it along its axis (D37)", ""},
  ParamInfo{"corridor.loop_room", "m", R::NonNegative, 0, 0, "", "a next-branch OD loops in only where its deepest loop clears the island by this; its inner arc lies this far inside the loop (D37, D47)", ""},
  ParamInfo{"corridor.entry_apron", "", R::None, 0, 0, "", "near the mouth of an exit narrower than a leaver's front-corner reach, entering bodies keep clear of it by a tapered apron (D51)", ""},
  ParamInfo{"corridor.chord_turn_room", "", R::None, 0, 0, "", "a visible OD keeps its chord only for entry positions from which the front can turn onto it at the planned turn radius, else it is a short OD (D54)", ""},
  ParamInfo{"corridor.chord_to_exit_arc", "", R::None, 0, 0, "", "a visible OD to a narrow exit takes the line from its entry point tangent to the exit arc's circle as its chord, its kind and entry lateral minimum kept (false: the chord to the exit's median point; D66)", ""},
  ParamInfo{"corridor.short_od_exit_arc", "", R::None, 0, 0, "", "a short OD to a narrow exit that does not loop in takes the exit arc where it starts beyond the entry turn and outside the inner arc (false: (27) to the exit point; D67)", ""},
  ParamInfo{"corridor.loop_steer_share", "", R::Closed, 0, 1, "", "a next-branch loop is driven only where it needs at most this share of the steering lock, else one lap more (D52); 0: off", ""},
  ParamInfo{"corridor.narrow_exit_lap", "", R::None, 0, 0, "", "a short OD into a narrow exit that neither loops in nor takes the exit arc goes round once more and reaches the exit on its arc (D82); false: (27) alone", ""},
  ParamInfo{"corridor.loop_fits_exit", "", R::None, 0, 0, "", "a short OD turns into its exit within the exit half: swept-circle bound at the exit corner, loop mouth point set for the tightest loop, loops the half cannot hold go round once more (D68)", ""},
  ParamInfo{"corridor.leaver_hand_back", "", R::None, 0, 0, "", "a leaver back inside the outer circle is handed back to the ring-exiting phase (D38)", ""},
  ParamInfo{"corridor.exit_in_mouth", "", R::None, 0, 0, "", "a vehicle with its front beyond the outer circle's offset in its destination's mouth is leaving: its exit is not missed there (D71)", ""},
  ParamInfo{"corridor.missed_exit_lap", "", R::None, 0, 0, "", "a vehicle past its exit on the ring goes round once more (D39)", ""},
  ParamInfo{"corridor.entry_half_lap", "", R::None, 0, 0, "", "a leaver whose axis lies in its exit's entry half at the hand-over (rear axle across the axis line, front more than a body width across) goes round once more (D79)", ""},
  // [density]
  ParamInfo{"density.L", "m", R::Positive, 0, 0, "", "length of the Appendix C density rectangle", ""},
  ParamInfo{"density.W", "m", R::Positive, 0, 0, "", "width of the Appendix C density rectangle", ""},
  ParamInfo{"density.eta", "", R::Closed, 0, 1, "", "eta of Appendix C", ""},
  ParamInfo{"density.sigma_safety", "m", R::Positive, 0, 0, "", "safety length of (18)", ""},
  ParamInfo{"density.w_safety", "m", R::Positive, 0, 0, "", "safety width of (18)", ""},
  ParamInfo{"density.lambda_s", "m/s", R::Positive, 0, 0, "", "slope of (17)", ""},
  ParamInfo{"density.lambda_r", "rad/s", R::Positive, 0, 0, "", "slope of (19)", ""},
  ParamInfo{"density.sector_upstream_deg", "deg", R::Closed, 0, 180, "", "ring sector of (20): from this far clockwise of the entry axis (D11)", ""},
  ParamInfo{"density.sector_downstream_deg", "deg", R::Closed, 0, 180, "", "ring sector of (20): to this far beyond the entry mouth", ""},
  ParamInfo{"density.min_desired_speed", "m/s", R::None, 0, 0, "(0, speed.v_star]", "floor of the adaptive desired speed", ""},
  ParamInfo{"density.sector_jam_density", "", R::Closed, 0, 1, "", "jam density of (20); 0: rho_max of (18) (D19)", ""},
  ParamInfo{"density.entry_stop_line", "", R::None, 0, 0, "", "(20) at its floor: entering vehicles wait before the outer circle (D19)", ""},
  ParamInfo{"density.stop_line_margin", "m", R::NonNegative, 0, 0, "", "body front to the outer circle at that stop line", ""},
  ParamInfo{"density.stop_line_lift", "", R::None, 0, 0, "", "a slow ring vehicle waiting on a line-held one lifts its stop line (D19)", ""},
  // [safety]
  ParamInfo{"safety.w_th", "m", R::Positive, 0, 0, "", "half width of the safety controller's path band (35)-(38)", ""},
  ParamInfo{"safety.turn_band_speed", "m/s", R::NonNegative, 0, 0, "", "above this speed the path band also runs along the arc of the last steering command (D15)", ""},
  ParamInfo{"safety.D_s", "m", R::Positive, 0, 0, "> vehicle.length with leader_from_rear_axle and D_s_leader 0", "safety distance to a cross-point and to an oncoming body", ""},
  ParamInfo{"safety.D_s_leader", "m", R::NonNegative, 0, 0, "", "safety distance kept to a leader, from the front; 0: as leader_from_rear_axle says (D35)", ""},
  ParamInfo{"safety.leader_from_rear_axle", "", R::None, 0, 0, "", "with D_s_leader 0: a leader's D_o from the rear axle, as (38) prints it (D42)", ""},
  ParamInfo{"safety.K1", "1/s^2", R::Positive, 0, 0, "", "gain K1 of (36)", ""},
  ParamInfo{"safety.K2", "1/s", R::Positive, 0, 0, "", "gain K2 of (36)", ""},
  ParamInfo{"safety.D0_circular", "m", R::Positive, 0, 0, "", "ring: D_th(v) = D0 + D1 v", ""},
  ParamInfo{"safety.D1_circular", "s", R::Positive, 0, 0, "", "ring: slope D1 of D_th", ""},
  ParamInfo{"safety.D0_straight", "m", R::Positive, 0, 0, "", "branches: D_th(v) = D0 + D1 v", ""},
  ParamInfo{"safety.D1_straight", "s", R::Positive, 0, 0, "", "branches: slope D1 of D_th", ""},
  ParamInfo{"safety.circular_threshold_deg", "deg", R::Open, 0, 90, "", "below this, motion is classed as circular", ""},
  ParamInfo{"safety.guard_horizon", "s", R::NonNegative, 0, 0, "", "contact guard: predicted contact within this brakes at F_min; 0: off (D21)", ""},
  ParamInfo{"safety.braking_guard", "", R::None, 0, 0, "", "the braking-path guard instead of the contact guard (D36)", ""},
  ParamInfo{"safety.guard_keeps_median", "", R::None, 0, 0, "", "a vehicle on a branch counts the median as a road edge in the guard's choice of braking path (D78)", ""},
  ParamInfo{"safety.guard_road_slack", "m", R::NonNegative, 0, 0, "", "how far off the road a clear braking path may go (D36)", ""},
  ParamInfo{"safety.leaver_axis_band", "", R::None, 0, 0, "", "a leaver looks for oncoming bodies along its exit axis (D40)", ""},
  ParamInfo{"safety.mouth_axis_band", "", R::None, 0, 0, "", "a ring leaver whose front is within a body length of the outer circle in its exit's strip looks for oncoming bodies along its exit axis too (D80)", ""},
  ParamInfo{"safety.guard_lateral_accel", "m/s^2", R::NonNegative, 0, 0, "", "the guard's swerve turns at most at this lateral acceleration; 0: full lock (D43)", ""},
  ParamInfo{"safety.braking_curve", "", R::None, 0, 0, "", "(38) also capped by the constant deceleration that stops short of the conflict (false: (38) alone; D15)", ""},
  ParamInfo{"safety.crossing_priority", "", R::None, 0, 0, "", "at a cross-point only the vehicle that gives way brakes (false: every cross-point ahead binds, as printed; D16)", ""},
  ParamInfo{"safety.ring_spirals", "", R::None, 0, 0, "", "ring crossings predicted on spirals, askew vehicles along their heading (false: the printed lines; D34)", ""},
  ParamInfo{"safety.heading_skew_deg", "deg", R::Closed, 0, 180, "", "with ring_spirals: a ring vehicle heading more than this off its desired orientation is predicted along its heading (D34)", ""},
  ParamInfo{"safety.max_spiral_deg", "deg", R::Open, 0, 90, "", "with ring_spirals: a ring motion more than this off its circle is predicted on the printed line, not a spiral (D34)", ""},
  ParamInfo{"safety.give_way_hold", "", R::None, 0, 0, "", "a give-way at a cross-point holds while the crossing lasts (D34)", ""},
  ParamInfo{"safety.waited_for_goes", "", R::None, 0, 0, "", "the class that gives way at a cross-point does not give way to a vehicle held for it in the last step (V2V; D75)", ""},
  ParamInfo{"safety.deadlock_release", "", R::None, 0, 0, "", "fleet-level: one vehicle of each cycle of slow vehicles holding each other creeps (D20, D38)", ""},
  ParamInfo{"safety.creep_towards_exit", "", R::None, 0, 0, "", "fleet-level, with D20: a leaver whose front is in its exit mouth creeps away from its exit (left lock) only when no other creep of its cycle is clear (D84)", ""},
  // [policy]
  ParamInfo{"policy.entering_priority", "", R::None, 0, 0, "", "false: rotating vehicles first, with (20); true: entering vehicles first", ""},
  ParamInfo{"policy.entering_factor", "", R::AtLeast, 1, 0, "", "entering priority: potential of entering vehicles as seen by rotating ones; 1: the same as everyone's (D63)", ""},
  // [release]
  ParamInfo{"release.random_lateral", "", R::None, 0, 0, "", "lateral release position drawn across the entry half (false: its centre)", ""},
  ParamInfo{"release.clear_distance", "m", R::NonNegative, 0, 0, "", "free road needed ahead of a released body, else it waits in a FIFO queue", ""},
  // [output]
  ParamInfo{"output.macro_interval", "s", R::None, 0, 0, "a positive multiple of simulation.dt", "sample length of macro.csv", ""},
  ParamInfo{"output.replay_interval", "s", R::None, 0, 0, "a positive multiple of simulation.dt", "time between two frames of replay.html", ""},
};
// clang-format on

// The paper profile (D64): every extension off. Repairs of misprints and gaps
// (class a of docs/model.md's table of departures) keep their defaults.
constexpr std::array kPaperProfile = {
  ProfileSetting{"controller.circular.desired_rate_feedforward", "false", "D8"},
  ProfileSetting{"controller.circular.yaw_rate_cap", "false", "D9"},
  ProfileSetting{"controller.circular.standstill_orientation", "false", "D69"},
  ProfileSetting{"controller.circular.entering_reference_governor", "false", "D77"},
  ProfileSetting{"boundary.crossed_blend", "0", "D46"},
  ProfileSetting{"boundary.side_neighbours", "false", "D16"},
  ProfileSetting{"corridor.exit_arc_width", "0", "D33"},
  ProfileSetting{"corridor.next_branch_loop", "false", "D37, D47"},
  ProfileSetting{"corridor.entry_apron", "false", "D51"},
  ProfileSetting{"corridor.loop_steer_share", "0", "D52"},
  ProfileSetting{"corridor.loop_fits_exit", "false", "D68"},
  ProfileSetting{"corridor.narrow_exit_lap", "false", "D82"},
  ProfileSetting{"corridor.chord_turn_room", "false", "D54"},
  ProfileSetting{"corridor.short_od_exit_arc", "false", "D67"},
  ProfileSetting{"corridor.chord_to_exit_arc", "false", "D66"},
  ProfileSetting{"boundary.swept_entry_corner", "false", "D53"},
  ProfileSetting{"boundary.corner_ahead_time", "0", "D55"},
  ProfileSetting{"corridor.leaver_hand_back", "false", "D38"},
  ProfileSetting{"corridor.missed_exit_lap", "false", "D39"},
  ProfileSetting{"corridor.exit_in_mouth", "false", "D71"},
  ProfileSetting{"corridor.entry_half_lap", "false", "D79"},
  ProfileSetting{"density.sector_jam_density", "0", "D19"},
  ProfileSetting{"density.entry_stop_line", "false", "D19"},
  ProfileSetting{"density.stop_line_lift", "false", "D19"},
  ProfileSetting{"safety.D_s_leader", "0", "D35"},
  ProfileSetting{"safety.guard_horizon", "0", "D21"},
  ProfileSetting{"safety.braking_guard", "false", "D36, D41, D43"},
  ProfileSetting{"safety.guard_keeps_median", "false", "D78"},
  ProfileSetting{"safety.leaver_axis_band", "false", "D40, D44"},
  ProfileSetting{"safety.mouth_axis_band", "false", "D80"},
  ProfileSetting{"safety.braking_curve", "false", "D15"},
  ProfileSetting{"safety.crossing_priority", "false", "D16"},
  ProfileSetting{"safety.ring_spirals", "false", "D34"},
  ProfileSetting{"safety.give_way_hold", "false", "D34"},
  ProfileSetting{"safety.waited_for_goes", "false", "D75"},
  ProfileSetting{"safety.deadlock_release", "false", "D20, D38"},
  ProfileSetting{"safety.creep_towards_exit", "false", "D84"},
  ProfileSetting{"policy.entering_factor", "1", "D63"},
};
constexpr std::array<std::string_view, 2> kMethods = {"lanefree", "paper"};

// "a.b" -> value, for every leaf of the loader's JSON of a Params
void flatten(const nlohmann::json& j, const std::string& prefix, std::vector<std::pair<std::string, nlohmann::json>>& out) {
  for (const auto& [k, v] : j.items()) {
    const std::string key = prefix.empty() ? k : prefix + "." + k;
    if (v.is_object()) {
      flatten(v, key, out);
    } else {
      out.emplace_back(key, v);
    }
  }
}

std::string num(double v) { return fmt::format("{}", v); }

}  // namespace

std::span<const ParamInfo> param_registry() { return kRegistry; }

std::span<const std::string_view> method_names() { return kMethods; }

std::span<const ProfileSetting> method_settings(std::string_view method) {
  if (method == "paper") return kPaperProfile;
  return {};
}

const ProfileSetting* paper_setting(std::string_view key) {
  for (const ProfileSetting& s : kPaperProfile)
    if (s.key == key) return &s;
  return nullptr;
}

const ParamInfo* find_param(std::string_view key) {
  const auto it = std::find_if(kRegistry.begin(), kRegistry.end(),
                               [&](const ParamInfo& p) { return p.key == key; });
  return it == kRegistry.end() ? nullptr : &*it;
}

std::string param_range_text(const ParamInfo& p) {
  std::string r;
  switch (p.check) {
    case R::None: break;
    case R::Positive: r = "> 0"; break;
    case R::NonNegative: r = ">= 0"; break;
    case R::Negative: r = "< 0"; break;
    case R::AtLeast: r = ">= " + num(p.lo); break;
    case R::Open: r = fmt::format("({}, {})", num(p.lo), num(p.hi)); break;
    case R::Closed: r = fmt::format("[{}, {}]", num(p.lo), num(p.hi)); break;
  }
  if (!p.range_note.empty()) r += (r.empty() ? "" : "; ") + std::string(p.range_note);
  return r;
}

std::vector<ParamRow> param_rows() {
  std::vector<std::pair<std::string, nlohmann::json>> leaves;
  flatten(params_to_json(Params{}), "", leaves);
  // a field of params.hpp without an entry, or an entry without a field, is a
  // programming error (tested)
  if (leaves.size() != kRegistry.size())
    throw std::logic_error("parameter registry: entries and fields of params.hpp differ");
  std::vector<ParamRow> rows;
  for (const ParamInfo& p : kRegistry) {
    const auto leaf = std::find_if(leaves.begin(), leaves.end(),
                                   [&](const auto& l) { return l.first == p.key; });
    if (leaf == leaves.end())
      throw std::logic_error("parameter registry: no field for " + std::string(p.key));
    const nlohmann::json& value = leaf->second;
    ParamRow row;
    row.key = std::string(p.key);
    row.type = value.is_boolean() ? "boolean"
               : value.is_number_integer() || value.is_number_unsigned() ? "integer"
                                                                          : "number";
    row.unit = std::string(p.unit);
    row.range = param_range_text(p);
    row.meaning = std::string(p.meaning);
    if (const ProfileSetting* ps = paper_setting(p.key)) {
      row.paper = std::string(ps->value);
      row.paper_decision = std::string(ps->decision);
    }
    row.derived = !p.derived_rule.empty();
    if (row.derived) {
      row.default_value = "derived: " + std::string(p.derived_rule);
    } else if (value.is_boolean()) {
      row.default_value = value.get<bool>() ? "true" : "false";
    } else if (value.is_number_float()) {
      row.default_value = num(value.get<double>());
    } else {
      row.default_value = value.dump();
    }
    rows.push_back(std::move(row));
  }
  return rows;
}

std::string params_text() {
  const std::vector<ParamRow> rows = param_rows();
  std::size_t w = 0;
  for (const ParamRow& r : rows) w = std::max(w, r.key.size());
  std::string out;
  for (const ParamRow& r : rows) {
    out += fmt::format("{:<{}}  {}", r.key, w, r.default_value);
    if (!r.unit.empty()) out += " " + r.unit;
    if (!r.range.empty()) out += fmt::format("  range {}", r.range);
    if (!r.paper.empty()) out += fmt::format("  paper {}", r.paper);
    out += fmt::format("\n{:<{}}  {}\n", "", w, r.meaning);
  }
  return out;
}

nlohmann::json params_json() {
  nlohmann::json out = nlohmann::json::array();
  for (const ParamRow& r : param_rows()) {
    out.push_back({{"key", r.key},
                   {"type", r.type},
                   {"unit", r.unit},
                   {"range", r.range},
                   {"default", r.default_value},
                   {"derived", r.derived},
                   {"paper", r.paper},
                   {"paper_decision", r.paper_decision},
                   {"meaning", r.meaning}});
  }
  return out;
}

std::string params_markdown() {
  std::string out =
      "| key | unit | range | default | paper | meaning |\n|---|---|---|---|---|---|\n";
  // a | inside a cell would end it
  auto cell = [](const std::string& s) {
    std::string c;
    for (char ch : s) c += ch == '|' ? std::string("\\|") : std::string(1, ch);
    return c;
  };
  for (const ParamRow& r : param_rows())
    out += fmt::format("| `{}` | {} | {} | {} | {} | {} |\n", r.key, cell(r.unit), cell(r.range),
                       cell(r.default_value),
                       r.paper.empty() ? std::string() : fmt::format("{} ({})", r.paper, r.paper_decision),
                       cell(r.meaning));
  return out;
}

}  // namespace lanefree
