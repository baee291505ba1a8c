// Every tunable of the method as plain structs with defaults and units.
// Defaults are the paper's Appendix E and Section VI.A unless a comment says
// otherwise; docs/decisions.md gives the reason for every departure.
// The TOML key of each field is its name, inside the section named above the
// struct (e.g. [controller.circular] mu1 = 10).
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace lanefree {

// [[geometry.branches]]
struct BranchDef {
  std::string name;          // free text
  double angle_deg = 0.0;    // axis angle, counter-clockwise from +x
  double entry_width = 7.0;  // m, inbound half (counter-clockwise side of the axis)
  double exit_width = 7.0;   // m, outbound half (clockwise side of the axis)
  double length = 65.0;      // m, from the outer circle along the axis
};

// [geometry]
struct GeometryDef {
  double inner_radius = 46.0;  // m, R_in
  double outer_radius = 84.0;  // m, R_out
  std::vector<BranchDef> branches;
};

// [vehicle]
struct VehicleParams {
  double length = 4.2;          // m, sigma (also the wheelbase of the model)
  double width = 1.7;           // m, w
  double v_max = 25.0;          // m/s
  double F_min = -4.0;          // m/s^2
  double F_max = 0.6;           // m/s^2
  double delta_max_deg = 50.0;  // deg, steering limit
};

// [simulation]
struct SimulationParams {
  double dt = 0.1;            // s, sampling period T of (8)
  double duration = 600.0;    // s, hard stop of the run
  std::uint64_t seed = 1;     // random generator seed (alpha draws, demand)
  bool stop_on_collision = false;
  double offroad_tolerance = 0.05;  // m, body-off-road audit tolerance
  // m/s^2: neighbours far enough that their potential (11) could change an
  // acceleration by less than this are not evaluated (decisions.md D18)
  double interaction_tolerance = 0.01;
};

// [speed]
struct SpeedParams {
  double v_star = 12.0;       // m/s, desired speed v*
  double omega_star = 0.143;  // rad/s, desired angular speed w* (scales Phi, G of (14))
};

// Gains that change with the phase of the straight NLFC (9).
struct StraightPhaseGains {
  double mu1 = 0.3;         // 1/s, orientation gain
  double mu2 = 0.1;         // 1/s, speed gain
  double Theta_deg = 10.0;  // deg, max orientation deviation
};

// [controller.straight] with sub-tables [controller.straight.entering] / .exiting
struct StraightNlfcParams {
  double A = 0.5;          // barrier gain of the orientation constraint
  double epsilon = 0.1;    // epsilon of f (12)
  double p = 1.5;          // ellipse shape of (10)
  double gamma1_0 = 0.02;  // gamma1 = gamma1_0 + gamma1_v * v   (11)
  double gamma1_v = 1.1;
  double gamma2 = 4.0;  // m
  double gamma3 = 9.0;  // -
  StraightPhaseGains entering{0.3, 0.1, 10.0};
  StraightPhaseGains exiting{3.0, 7.0, 80.0};
};

struct CircularPhaseGains {
  double gamma2 = 6.0;      // m
  double mu2 = 40.0;        // orientation gain (see docs/decisions.md, D3)
  double Theta_deg = 50.0;  // deg
};

// [controller.circular] with [controller.circular.rotating] / .entering / .exiting
struct CircularNlfcParams {
  double A = 0.005;
  double b = 1.2;         // 1/m^2, must exceed 1/R_in^2
  double lambda = 25.0;   // m, range of the viscous term kappa (16)
  double q = 0.02;        // gain of kappa (16)
  double epsilon = 0.1;   // of f (12)
  double p = 3.0;         // ellipse shape of (15)
  double gamma1_0 = 0.0004;
  double gamma1_v = 0.03;
  double gamma3 = 0.0;    // not printed for the circular NLFC: decisions.md D11
  double mu1 = 10.0;      // 1/s, speed gain (see docs/decisions.md, D3)
  // add the rate of change of s_d along the path to the yaw rate (an extension;
  // false gives the paper's law, which assumes a constant s_d; decisions.md D8)
  bool desired_rate_feedforward = true;
  // a feedback yaw rate that turns the heading toward s_d is capped at |e|/T, so
  // that one step does not overshoot s_d (an extension; false: the law uncapped; D9)
  bool yaw_rate_cap = true;
  // below the steering speed floor (0.5 m/s) the feedback of (13) keeps its
  // orientation term only: the neighbour terms act through 1/a, unbounded as
  // v -> 0, and would set a standing vehicle's wheels at full lock (decisions.md D69)
  bool standstill_orientation = true;
  // while the entering hand-over offset of D5 relaxes, it is raised where needed so
  // that the reference stays within Theta_enter - 5 deg of the vehicle's orientation:
  // a vehicle whose turn a road bound holds is not left beyond Theta (decisions.md
  // D77); false: the offset relaxes with distance alone
  bool entering_reference_governor = true;
  CircularPhaseGains rotating{6.0, 40.0, 50.0};
  CircularPhaseGains entering{3.5, 80.0, 80.0};
  CircularPhaseGains exiting{3.5, 80.0, 80.0};
};

// [boundary] lateral boundary controllers (28)-(34). Each acts on the front of
// the body axis with a first-order approach in path length; as a state feedback
// on (y - y_d, theta) this is (29) with K(v) = [kappa v / sigma, kappa v + v / sigma]
// and closed-loop eigenvalues -kappa v and -v / sigma: real and negative at every
// speed (the printed gains are underdamped; docs/decisions.md D6).
struct BoundaryParams {
  double kappa = 0.15;   // 1/m, approach rate of the body front to a boundary per metre driven
  double margin = 0.10;  // m, extra clearance between body and boundary
  // m: two corridor bounds that cross are blended with weights exp(-clearance /
  // crossed_blend), so the nearer boundary wins by far only when it is nearer by
  // more than a few of these; 0 (default) gives the nearer one alone (decisions.md D46)
  double crossed_blend = 0.0;
  // the corner of an entry mouth bounds a turn by the circle the body side sweeps
  // at the present curvature where that is wider than the first-order rate
  // (decisions.md D53); false: the first-order rate alone
  bool swept_entry_corner = true;
  // s: a road corner bounds the turn from 2 m, or the distance the front covers in
  // this time if longer, ahead of the front (decisions.md D7, D55); 0: 2 m
  double corner_ahead_time = 0.3;
  // vehicles beside the ego bound its boundary controllers by half-planes along
  // their facing side (an askew one by its nearest corner); false: none (D16)
  bool side_neighbours = true;
  // deg: a neighbour whose heading is within this of the ego's is beside it, and the
  // line of its facing side bounds the ego; a more askew one bounds it by its nearest
  // corner, along the ego's heading (D16)
  double side_parallel_deg = 25.0;
};

// [corridor]
struct CorridorParams {
  double phi_b_deg = 30.0;        // deg, invisible-OD approach line (Fig. 5b)
  double alpha_min = 0.2;         // range of the per-vehicle weight alpha of (27)
  double alpha_max = 0.55;
  double next_arc_fraction = 0.5; // next-branch OD: inner arc at R_out - f*(R_out-R_in)
  // visible ODs: radial room (m) between the chord and the outer circle that an
  // entering vehicle's lateral position must leave it at the mouth (decisions.md D12)
  double mouth_clearance = 2.0;
  // deg of ring: the entry mouth's edge, corner and median bound a ring vehicle
  // whose front is less than this past the origin axis, the exit mouth's one whose
  // front is less than this short of the destination axis (boundary_set, D7)
  double mouth_window_deg = 25.0;
  // exits narrower than this (m) are reached on an exit arc (decisions.md D33): (27)
  // aims at the start of a quarter circle of radius exit_arc_radius that ends on the
  // exit half's centre line at the mouth, along the axis; 0 switches it off
  double exit_arc_width = 5.0;
  double exit_arc_radius = 8.0;  // m
  // m/s^2: on the arc the desired speed is at most sqrt(a rho) for the arc's radius
  // rho at the vehicle, and rises by 2 a per metre farther from the mouth
  double exit_arc_accel = 3.0;
  // deg: the steepest chord (mouth point seen from the vehicle, against the axis)
  // whose arc heading, axis + 2 chord, the exit arc asks for; a steeper chord is
  // held here, so that a vehicle near the outer circle keeps across the axis
  // instead of looping inward (D33)
  double exit_arc_max_chord_deg = 45.0;
  // a next-branch OD to such an exit loops into the ring on the circle through the
  // vehicle that reaches the mouth point along the axis, its corridor's inner arc
  // moved in to hold that loop (decisions.md D37); false: (27) alone, as before
  bool next_branch_loop = true;
  // m: a next-branch OD loops in only where the deepest of its loops (from the
  // entry's median point) clears the island's offset radius by this, and its
  // corridor's inner arc lies this far inside that loop (D37, D47)
  double loop_room = 3.0;
  // entering vehicles keep off the median near the mouth of a branch whose exit half
  // is narrower than a leaver's front-corner reach, by a clearance that tapers from
  // the mouth to 4 body lengths out (decisions.md D51); false: the median alone
  bool entry_apron = true;
  // a visible OD's chord is kept only for entering lateral positions from which the
  // front can turn onto it at the planned turn radius (loop_steer_share), else the
  // OD is a short one (decisions.md D54); false: D12's mouth clearance alone
  bool chord_turn_room = true;
  // D66: a visible OD to a narrow exit takes the line from its entry point tangent
  // to the exit arc's circle as its chord, so that the corridor holds the arc (the
  // OD's kind and entry lateral minimum still from the printed chord); false: the
  // chord to the exit's median point
  bool chord_to_exit_arc = true;
  // D67: a short OD to a narrow exit that does not loop in takes the exit arc where
  // the arc starts beyond its entry turn and outside its inner arc
  bool short_od_exit_arc = true;
  // a next-branch loop is driven only where its radius needs at most this share of
  // the steering lock, the rest being the controller's authority to correct; a
  // vehicle whose loop would be tighter goes round once more instead (decisions.md
  // D52); 0 switches the rule off
  double loop_steer_share = 0.7;
  // a short OD's turn into its exit: the exit's corner bounds it by the circle the
  // body side sweeps, a loop's mouth point leaves room for the front's sweep on the
  // tightest loop driven from the entry half, and a loop whose sweep the half cannot
  // hold is not driven (one lap more) (decisions.md D68)
  bool loop_fits_exit = true;
  // a short OD into a narrow exit that neither loops in (D37) nor takes the exit arc
  // (D67) goes round once more, planned on its entry branch as D52's lap, and then
  // reaches the exit on its arc (decisions.md D82); false: (27) alone
  bool narrow_exit_lap = true;
  // a leaver in the exit-branch phase whose axles are both back inside the outer
  // circle is handed back to the ring-exiting phase (decisions.md D38); false: it
  // keeps the exit-branch phase
  bool leaver_hand_back = true;
  // a vehicle on the ring past its destination's axis goes round once more
  // (decisions.md D39); false: (27) keeps aiming at the exit point behind it
  bool missed_exit_lap = true;
  // a leaver whose axis lies in its exit's entry half at the hand-over (rear axle on
  // the entry side of the axis line, front axle more than a body width across) does
  // not drive out into the oncoming queue: it goes round once more (decisions.md D79)
  bool entry_half_lap = true;
  // a vehicle whose front is beyond the outer circle's offset in its destination's
  // mouth is leaving: its exit is not missed there (decisions.md D71)
  bool exit_in_mouth = true;
};

// [density] local density and adaptive desired speed (17)-(20), Appendix C
struct DensityParams {
  double L = 80.0;
  double W = 10.0;
  double eta = 1.0;
  double sigma_safety = 3.5;
  double w_safety = 2.0;
  double lambda_s = 1.3;   // m/s, slope of (17)
  double lambda_r = 0.02;  // rad/s, slope of (19)
  // the ring sector whose density rho_sec slows entering vehicles in (20)
  // (not sized in the paper, D11): from sector_upstream_deg clockwise of the
  // entry axis to sector_downstream_deg beyond the entry mouth, full ring width
  double sector_upstream_deg = 20.0;
  double sector_downstream_deg = 5.0;
  double min_desired_speed = 0.5;  // m/s, floor of the adaptive desired speed
  // jam density of (20) (0: rho_max of (18)); an entering vehicle for which (20)
  // asks no more than min_desired_speed stops before the outer circle (decisions.md D19)
  double sector_jam_density = 0.03;
  bool entry_stop_line = true;
  double stop_line_margin = 1.0;  // m, body front to the outer circle at the stop line
  // a slow ring vehicle whose conflict is a line-held vehicle lifts that vehicle's
  // stop line for good (decisions.md D19); false: lines are never lifted
  bool stop_line_lift = true;
};

// [policy] who has priority where entering and rotating vehicles meet (Section VI.C)
struct PolicyParams {
  bool entering_priority = false;  // false: rotating vehicles first, with (20)
  double entering_factor = 3.0;    // entering priority: potential of entering vehicles as seen by rotating ones
};

// [release] how demand vehicles appear at the branch ends
struct ReleaseParams {
  bool random_lateral = true;   // lateral position drawn uniformly across the entry half (else its centre)
  double clear_distance = 3.0;  // m, free road needed ahead of the released body (else it queues)
};

// [safety] longitudinal safety controller (35)-(38), Appendix D
struct SafetyParams {
  double w_th = 2.0;
  // m/s: above this speed the path band also runs along the arc of the last
  // steering command; slower, the command swings while the vehicle stands (D15)
  double turn_band_speed = 2.5;
  double D_s = 7.0;
  // m, the safety distance kept to a leader (a body in the path corridor heading
  // the ego's way), from the ego's front; D_s stays the one to a cross-point and
  // to an oncoming body. 0: as `leader_from_rear_axle` says (decisions.md D35)
  double D_s_leader = 0.0;
  // with D_s_leader 0: a leader's D_o counts from the ego's rear axle, its
  // position in (1), as (38) prints it, so the gap from the front is D_s - length
  // (D42); false: D_s from the front
  bool leader_from_rear_axle = true;
  double K1 = 20.0;
  double K2 = 9.0;
  double D0_circular = 5.0;
  double D1_circular = 6.0;
  double D0_straight = 10.0;
  double D1_straight = 8.0;
  double circular_threshold_deg = 10.0;
  // s, horizon of the contact guard: commands rolled forward this long must not
  // bring two bodies into contact, else F_min (0: off; decisions.md D21)
  double guard_horizon = 0.5;
  // the guard keeps every vehicle's braking path clear instead (D36): a vehicle
  // whose commit path meets another's braking or commit path brakes at F_min,
  // steering so that its own braking path stays clear where it can
  bool braking_guard = true;
  // a vehicle on a branch counts the median as a road edge in the guard's choice of
  // braking path: a swerve across it meets the other direction nose to nose (D78)
  bool guard_keeps_median = true;
  double guard_road_slack = 0.05;  // m, how far off the road a clear braking path may go (D36)
  // a vehicle in the exit-branch phase looks for oncoming bodies along its exit
  // axis, where it is going, rather than along its heading (D40)
  bool leaver_axis_band = true;
  // the same for a vehicle leaving the ring whose front is within a body length of
  // the outer circle in its exit's strip: an entering body standing in the entry
  // half beyond the median is not its leader (D80)
  bool mouth_axis_band = true;
  // m/s^2, the braking-path guard's swerve turns at most at this lateral
  // acceleration (about what tyres give on a dry road); 0: full lock (D43)
  double guard_lateral_accel = 8.0;
  // (38) is also capped by the constant deceleration that brings the ego to the
  // conflict's speed D_s short of it, once that exceeds |F_min|/2 (D15); false: (38) alone
  bool braking_curve = true;
  // at a cross-point only the vehicle that gives way brakes: by priority class,
  // then the later arrival (D16); false: every cross-point ahead binds the ego, as printed
  bool crossing_priority = true;
  // two vehicles in ring phases are predicted on spirals (constant angle to the
  // circle), a vehicle heading more than heading_skew_deg off s_d along its heading (D34);
  // false: the printed straight lines and circles along the desired orientation
  bool ring_spirals = true;
  // deg: with ring_spirals, a ring vehicle heading more than this off its desired
  // orientation is predicted along its heading, skewed (D34)
  double heading_skew_deg = 30.0;
  // deg: a ring motion more than this off its circle (nearly radial) is predicted
  // on the printed line rather than a spiral (D34)
  double max_spiral_deg = 85.0;
  // a vehicle that gave way at a cross-point keeps giving way while the crossing
  // lasts (D34); false: who yields is decided afresh at every step
  bool give_way_hold = true;
  // D75: the class that gives way at a cross-point (D16) does not give way to a
  // vehicle whose F was lowered for the ego in the last step (false: the class rule alone)
  bool waited_for_goes = true;
  // fleet-level: cycles of slow vehicles holding each other are searched over the
  // whole fleet and one member of each creeps (D20, D38); false: no release
  bool deadlock_release = true;
  // a leaver whose front is in its exit's mouth creeps away from its exit (left, across
  // the median) only when no other creep of its cycle is clear (D84); false: D20's order
  bool creep_towards_exit = true;
};

// [[demand.vehicles]]
struct VehicleDemand {
  double release_time = 0.0;  // s
  int origin = 0;             // branch index
  int destination = 0;        // branch index
  std::optional<double> lateral;  // m from the median inside the entry half (0..entry_width)
  std::optional<double> speed;    // m/s at release
};

// [demand.generate] a demand drawn from an OD matrix and a release-rate profile
// (docs/decisions.md D30); expanded into vehicles when the scenario loads
struct DemandGenerate {
  std::int64_t total = 0;   // vehicles, exactly this many
  double duration = 0.0;    // s, release window [0, duration)
  // OD weights, rows origin, columns destination (branch_count^2 values, U-turns
  // included); empty: entry_width(origin) * exit_width(destination)
  std::vector<std::vector<double>> matrix;
  double interval = 60.0;        // s, length of one profile interval (the last may be shorter)
  std::vector<double> profile;   // release-rate multiplier per interval; empty: 1 everywhere
  double drain_limit = 1200.0;   // s the run may go on after the last release to empty the network
};

struct DemandDef {
  std::vector<VehicleDemand> vehicles;  // explicit vehicles first, then the generated ones
  std::size_t explicit_count = 0;       // how many of vehicles came from [[demand.vehicles]]
  std::optional<DemandGenerate> generate;
  // with [demand.generate]: the run ends at last release + drain_limit at the latest
  // (simulation.duration is resolved to that, or kept if given and earlier)
  double last_release = 0.0;  // s, latest release_time of all vehicles
};

// [output] measurements and files of the run directory besides the fixed ones
struct OutputParams {
  double macro_interval = 60.0;  // s, sample length of macro.csv (a multiple of simulation.dt)
  // s, time between two frames of replay.html; a multiple of simulation.dt
  double replay_interval = 0.2;
};

struct Params {
  VehicleParams vehicle;
  SimulationParams simulation;
  SpeedParams speed;
  StraightNlfcParams straight;
  CircularNlfcParams circular;
  BoundaryParams boundary;
  CorridorParams corridor;
  DensityParams density;
  SafetyParams safety;
  PolicyParams policy;
  ReleaseParams release;
  OutputParams output;
};

// A parameter the loader derived from the geometry and the vehicle because the
// scenario did not give it (docs/decisions.md D48).
struct DerivedSetting {
  std::string key;    // dotted TOML key
  double value = 0.0;
  std::string unit;
  std::string rule;   // how it was derived
};

struct ScenarioDef {
  std::string name;
  // the method (top-level key `method`, the CLI's --profile): "lanefree" (every
  // extension at its default) or "paper" (the paper's method as printed with only
  // the decisions that repair its misprints and gaps; param_registry.hpp, D64)
  std::string method = "lanefree";
  std::string source_path;  // file it was read from ("" when built in code)
  GeometryDef geometry;
  Params params;
  DemandDef demand;
  std::vector<DerivedSetting> derived;  // filled by the loader
};

}  // namespace lanefree
