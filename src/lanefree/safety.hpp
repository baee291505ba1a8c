// Longitudinal safety controller (Section V.B, Appendix D): an upper limit F_s on
// the acceleration that keeps a safety distance to the nearest conflict point.
#pragma once

#include <functional>
#include <memory>
#include <span>
#include <vector>

#include "lanefree/math.hpp"
#include "lanefree/params.hpp"
#include "lanefree/spatial_grid.hpp"
#include "lanefree/vehicle_model.hpp"

namespace lanefree {

class WorkerPool;

// What the safety controller knows of a vehicle (ego or obstacle).
struct MotionObs {
  int id = 0;
  Vec2 p;              // reference point (rear axle)
  Vec2 front;          // front of the body axis
  double theta = 0.0;  // heading
  double v = 0.0;
  double theta_d = 0.0;  // desired orientation (rad): the direction of a skewed motion
  bool circular =
      false;  // motion class: circular (|s_d| below the threshold, on the ring) or skewed
  bool entering = false;  // still entering (entry branch or ring entering phase)
  bool leaving = false;   // in the exit-branch phase: theta_d is the exit axis
  // D80: leaving the ring with its front in its exit's mouth (within a body length
  // of the outer circle, in the exit branch's strip): exit_axis is that branch's axis
  bool at_exit_mouth = false;
  double exit_axis = 0.0;  // rad, with at_exit_mouth
  // in a ring phase: a skewed motion keeps its angle to the circle (a spiral, D34)
  bool on_ring = false;
  int yields_to = -1;  // id of the vehicle it gave way to at a cross-point in the last step
  int held_by = -1;    // id of the vehicle its F was lowered for in the last step (any conflict)
  // 1/m, of the rear-axle path under the last steering command: tan(delta) / sigma
  double curvature = 0.0;
  // derived once per vehicle and step by with_derived() (the sense stage): the
  // same values that safety_limit computes on the spot where `derived` is false
  bool derived = false;
  Vec2 h;                    // unit(theta)
  double front_r = 0.0;      // norm(front)
  double front_phi = 0.0;    // atan2(front.y, front.x)
  double front_log_r = 0.0;  // log(front_r)
  double ring_s = 0.0;      // angle to the counter-clockwise circle through the front (0: circular)
  double tan_ring_s = 0.0;  // tan(ring_s)
  Vec2 corners[4];          // of the body at p (body_corners)
  double corner_r[4] = {0.0, 0.0, 0.0, 0.0};    // their norms
  double corner_phi[4] = {0.0, 0.0, 0.0, 0.0};  // and polar angles
};

// `m` with its derived part filled, for a body of vp.length x vp.width
MotionObs with_derived(MotionObs m, const VehicleParams& vp);

// D34, with sp.ring_spirals: a ring vehicle whose heading m.theta is more than
// sp.heading_skew_deg off its desired orientation m.theta_d (one still turning in
// from the entry, say) moves along its heading for now: it becomes skewed along
// m.theta. Otherwise `m` is left as it is.
void skew_along_heading_when_askew(MotionObs& m, const SafetyParams& sp);

enum class ConflictKind { None, CrossPoint, Leader };

struct SafetyResult {
  double F_s = 1e9;  // m/s^2, upper limit on the acceleration
  double D_o = 1e9;  // m, distance from the ego's front to the conflict point
  ConflictKind kind = ConflictKind::None;
  int obstacle = -1;  // id of the vehicle that defines the conflict
};

// Cross-point of two skewed motions (35)-(36); false when parallel.
bool skewed_cross_point(Vec2 pi, double theta_i, Vec2 pj, double theta_j, Vec2& out);
// Crossings of a circle of radius r about the origin with a line (46)-(48); returns the number of
// roots.
int circle_line_crossings(double r, Vec2 p, double theta, Vec2 out[2]);

// Cross-point of two motions on the ring (decisions.md D34). A motion that keeps
// the angle s to the counter-clockwise circle through its front runs on a
// logarithmic spiral, r = r0 exp(-tan(s) (phi - phi0)): a straight line in
// (phi, ln r). A circular motion (s = 0) is a horizontal one. The crossing must lie
// ahead of both fronts, less than half a turn on. `s_i`, `s_j` in (-pi/2, pi/2).
bool ring_cross_point(Vec2 front_i, double s_i, Vec2 front_j, double s_j, Vec2& out);

// The safety limit for `ego`; `obstacles` excludes the ego. `ring` selects the
// circular (D0, D1) thresholds, `outer_radius` bounds where cross-points count,
// `rotating_priority` decides who yields at a crossing (decisions.md D16).
SafetyResult safety_limit(const MotionObs& ego, std::span<const MotionObs> obstacles,
                          const SafetyParams& sp, const VehicleParams& vp, bool ring,
                          double outer_radius, bool rotating_priority);

// Contact guard (decisions.md D21): every vehicle's commands are rolled forward
// `steps` sampling periods with (8), everybody else doing the same. For each
// vehicle in `which` (all when empty) that moves or is about to, the index of a
// vehicle whose body its own would come within `clearance` of (where that one
// is now, or where it will be at the same step), else -1. Pairs already in
// contact are skipped (the audit has them). `grid` indexes the current
// reference points; neighbours are looked up within the distance two bodies
// can close over the horizon.
std::vector<int> predicted_contacts(std::span<const VehicleState> states,
                                    std::span<const Control> commands, const SpatialGrid& grid,
                                    const VehicleParams& vp, double dt, int steps, double clearance,
                                    std::span<const size_t> which);

// A creep of a standing or slow vehicle (decisions.md D20): does its first step
// under `first`, then braking at F_min with the same steering until it stands,
// bring its body into contact with one of `others` that it does not touch now?
bool creep_touches(const VehicleState& s, Control first, const VehicleParams& vp, double dt,
                   std::span<const Body> others);

// The creep of a vehicle released from its holder (decisions.md D20): the index of
// the first of `tries` (steering angles) whose path from `s`, at F (capped so that
// the speed stays under creep_speed) for `horizon` s, keeps clear of `holder` by a
// clearance, the largest of the ladder clearance x {1, 1/2, 1/4, 1/10, 1/20, 1/50,
// 1/100, 0} that the two have now; every try but the first must keep the body
// `on_road`, and none may touch one of `thirds` in its first step braked to rest
// (creep_touches). -1 when none does, or when F < kMinCreepAccel: such a creep
// does not move (a vehicle standing D_s behind a second holder has F = 0), and the
// next vehicle of its cycle is to be tried instead (D38). The last rung, 0, lets
// two bodies that already stand within a millimetre move apart (D38).
constexpr double kMinCreepAccel = 0.1;  // m/s^2
int choose_creep(const VehicleState& s, double F, std::span<const double> tries, const Body& holder,
                 std::span<const Body> thirds, const std::function<bool(const Body&)>& on_road,
                 const VehicleParams& vp, double dt, double creep_speed, double horizon,
                 double clearance);

// Braking-path guard (decisions.md D36), the stop-in-time form of the contact
// guard. A vehicle's braking path is the one it follows braking at F_min with
// its wheels held where they are (`wheels`, last step's steering) until it
// stands; its commit path applies its command for one step, then brakes so with
// the command's steering. For each vehicle in `which` (all when empty) that moves
// or is about to, the index of a vehicle whose braking path or commit path its
// commit path would come within a clearance of at the same step (bodies at rest
// stay where they stopped), else -1. A vehicle flagged keeps to a braking path:
// if every vehicle does, no two paths that were clear of each other at one step
// meet at a later one. Pairs already in contact are skipped. The clearance
// grows with the pair's speed, from 0 at rest to `clearance` at 2 m/s.
// With `brake_steer`, the steering each flagged vehicle should brake with: the
// command's, its wheels', straight or full lock, the first whose braking path is
// clear and goes no deeper off the road (`offroad_depth` of the vehicle's index
// and a body of its path) than `road_tolerance`.
// Clear of what the others will do: an unflagged vehicle's commit path, a
// flagged one's braking path (its wheels' until it has chosen, then its
// choice); flagged vehicles choose in index order, and one with no such path
// waits until all others have chosen. Then: the first clear one within
// `road_slack`; else the one on the road that meets another's path latest, or,
// where that meeting is imminent (within 2 path steps), the one that meets
// latest among those at most 0.3 m off the road; else the wheels'; and a pick
// that meets another at once gives way to the shallowest path that does not
// (D41). With `max_lateral_accel` > 0 "full lock" is the steering that turns at
// that lateral acceleration at the vehicle's speed, if less than delta_max (D43).
// The room of the guard's paths, kept from call to call so that once a run has
// warmed up a step allocates no path (pass one per simulation; opaque).
class BrakingPathScratch {
 public:
  BrakingPathScratch();
  ~BrakingPathScratch();
  BrakingPathScratch(BrakingPathScratch&&) noexcept;
  BrakingPathScratch& operator=(BrakingPathScratch&&) noexcept;
  struct Paths;
  std::unique_ptr<Paths> paths;
};

std::vector<int> braking_path_contacts(
    std::span<const VehicleState> states, std::span<const Control> commands,
    std::span<const double> wheels, const SpatialGrid& grid, const VehicleParams& vp, double dt,
    double clearance, std::span<const size_t> which,
    const std::function<double(size_t, const Body&)>& offroad_depth = {},
    double road_tolerance = 0.0, double road_slack = 0.0,
    std::vector<double>* brake_steer = nullptr, double max_lateral_accel = 0.0,
    WorkerPool* pool = nullptr, BrakingPathScratch* scratch = nullptr);

}  // namespace lanefree
