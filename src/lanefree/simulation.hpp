// The simulation: an immutable model (scenario, geometry, corridors) and a
// compact mutable world state, advanced by a step that is a list of named stages.
#pragma once

#include <algorithm>
#include <cstdint>
#include <deque>
#include <limits>
#include <map>
#include <memory>
#include <span>
#include <string>
#include <vector>

#include "lanefree/controllers.hpp"
#include "lanefree/corridor.hpp"
#include "lanefree/density.hpp"
#include "lanefree/driver.hpp"
#include "lanefree/geometry.hpp"
#include "lanefree/model.hpp"
#include "lanefree/orientation.hpp"
#include "lanefree/parallel.hpp"
#include "lanefree/params.hpp"
#include "lanefree/safety.hpp"
#include "lanefree/spatial_grid.hpp"
#include "lanefree/vehicle_model.hpp"

namespace lanefree {

// Cold per-trip record (one per vehicle of the demand).
struct Trip {
  int id = 0;
  int origin = 0;
  int destination = 0;
  double release_time = 0.0;
  double lateral = 0.0;  // m from the median at release
  double speed = 0.0;    // m/s at release
  double alpha = 0.0;    // weight of (27)
  bool released = false;
  double entered_time = std::numeric_limits<double>::quiet_NaN();
  double exit_time = std::numeric_limits<double>::quiet_NaN();
  int exit_branch = -1;
  double queued = 0.0;          // s spent waiting at the branch end before release
  double distance = 0.0;        // m driven
  int corridor_violations = 0;  // steps with the reference point outside the corridor
  int offroad_steps = 0;        // steps with the body off the road beyond tolerance
  int missed_exits = 0;         // times it passed its exit on the ring and went round again (D39)
  int wrong_way_steps = 0;      // steps moving against the circulation on the ring
  // a next-branch OD whose loop is tighter than the vehicle can steer goes round
  // once more by plan, as after a missed exit but not counted as one (D52)
  bool planned_lap = false;
  bool lapping() const { return missed_exits > 0 || planned_lap; }  // going round again (D39)
  bool on_planned_lap() const {
    return planned_lap && missed_exits == 0;
  }  // no exit missed since (D52)
};

// Hot, contiguous per-vehicle state of the vehicles now on the network
// (structure of arrays; about 90 bytes per vehicle).
struct WorldState {
  double t = 0.0;
  std::int64_t step = 0;
  std::vector<double> x, y, theta, v;  // state of (1)
  std::vector<double> F, delta;        // controls applied from t to t + dt
  std::vector<double> progress;    // rad, unwrapped counter-clockwise angle from the origin axis
  std::vector<double> s_d;         // rad, desired deviation used this step (ring phases)
  std::vector<double> ref_offset;  // rad, entering hand-over offset added to s_d (decisions.md D5)
  std::vector<double> ref_decay;   // rad per metre driven at which ref_offset returns to 0
  std::vector<Phase> phase;
  std::vector<int> trip;        // index into the trip table
  std::vector<int> leaving_by;  // branch the vehicle is leaving by (-1 until it leaves the ring)
  std::vector<std::uint8_t> in_corridor;  // audit of this step: reference point inside its corridor
  std::vector<double> offroad;            // audit of this step: m the body reaches off the road
  std::vector<double> v_desired;          // adaptive desired speed of this step
  std::vector<int> conflict;              // safety controller conflict kind of this step (0 none)
  std::vector<int> conflict_with;         // and the vehicle id behind it
  std::vector<std::uint8_t>
      line_held;  // this step: an entering vehicle braked for the stop line (D19)
  std::vector<std::uint8_t>
      line_lifted;  // the stop line no longer holds it: a ring vehicle waited on it (D19)
  size_t size() const { return x.size(); }
};

// The project's own audit, accumulated over the run.
struct Audit {
  std::int64_t collision_events = 0;  // pairs that start to overlap
  std::int64_t collision_steps = 0;   // pair-steps spent overlapping
  double max_overlap_depth = 0.0;     // m
  std::int64_t offroad_steps = 0;     // vehicle-steps with the body off the road beyond tolerance
  double max_offroad_depth = 0.0;     // m
  std::int64_t corridor_violations =
      0;  // vehicle-steps with the reference point outside its corridor
  std::int64_t wrong_exits = 0;
  // vehicle-steps moving against the circulation on the ring: a vehicle in a ring
  // phase with its reference point inside the outer circle, v > 0 and the heading
  // more than 105 deg from the counter-clockwise tangent (|s| > pi/2 + 15 deg in
  // (4), wrong_way()); entering and leaving vehicles cross the circulation radially
  std::int64_t wrong_way_steps = 0;
  std::int64_t missed_exits = 0;  // ring vehicles that passed their exit: one more lap (D39)
  std::int64_t planned_laps = 0;  // trips that chose one more lap on the entry branch (D52, D68)
  std::int64_t unfinished = 0;    // filled at the end: trips not out (released or not)
  std::int64_t not_released = 0;
  double max_speed = 0.0;
  double min_speed = std::numeric_limits<double>::infinity();
  std::int64_t accel_limit_hits = 0;  // vehicle-steps with F clipped to [F_min, F_max]
  std::int64_t steer_limit_hits = 0;  // vehicle-steps with delta clipped to +-delta_max
  std::int64_t speed_cap_hits = 0;    // vehicle-steps where F was capped so v stays <= v_max
  std::int64_t boundary_active = 0;  // vehicle-steps where a boundary controller bound the steering
  std::int64_t bounds_crossed = 0;   // vehicle-steps with crossing bounds (D10)
  std::int64_t stopped_in_step = 0;  // vehicle-steps where braking reached v = 0 inside the step
  std::int64_t numerical_issues = 0;  // non-finite controller outputs replaced by safe values
  std::int64_t containment_stops =
      0;  // vehicle-steps braked because the front axle was off the road (D50)
  // orientation deviation from the desired one, per phase (rad)
  double max_dev[5] = {0, 0, 0, 0, 0};
  std::int64_t dev_beyond_theta = 0;  // vehicle-steps with |deviation| > that phase's Theta
  std::int64_t first_collision_step = -1;
  std::int64_t vehicle_steps = 0;
  std::int64_t neighbor_pairs = 0;     // ego-neighbour pairs evaluated by the controllers
  std::int64_t safety_active = 0;      // vehicle-steps where the safety controller lowered F
  std::int64_t deadlock_releases = 0;  // vehicle-steps released from a mutual hold (D20)
  std::int64_t contact_guard_brakes =
      0;  // vehicle-steps braked at F_min by the contact guard (D21)
  std::int64_t stop_lines_lifted =
      0;                       // entering vehicles let past the stop line for a ring vehicle (D19)
  std::vector<int> max_queue;  // per entrance, vehicles waiting at the branch end
  double queue_vehicle_seconds = 0.0;  // total waiting time at the branch ends
};

// One row of output: state at t and the controls applied from t to t + dt.
struct Row {
  int id;
  double x, y, theta, v, F, delta;
  Phase phase;
  double s_d;
  bool in_corridor;
  double offroad;
  double v_desired;   // adaptive desired speed (17)-(20) used this step
  int conflict;       // 0 none, 1 cross-point, 2 leader, 3 contact guard: what F was lowered for
  int conflict_with;  // id of the vehicle behind that conflict, -1 if none
};

// D19: the vehicles held at the stop line (`line_held`, not yet `line_lifted`)
// that a vehicle on the ring slower than `slow` waits on (its `conflict_with`).
// `index_of[id]` is the index in `s` of the vehicle with that id, or -1.
std::vector<size_t> stop_lines_to_lift(const WorldState& s, std::span<const int> index_of,
                                       double slow);

// rad: a heading within this of radial crosses the circulation rather than going
// against it (an entering or leaving vehicle, its nose a little clockwise of radial)
inline constexpr double kRadialTolerance = 15.0 * kPi / 180.0;

// Wrong-way travel, a hard failure of the audit (counted for vehicles in a ring
// phase): moving (v > 0) with the reference point inside the outer circle and the
// heading more than 90 deg + kRadialTolerance from the counter-clockwise tangent,
// i.e. going clockwise at more than sin(15 deg) = 26 % of its speed; or (D73) with
// the reference point beyond it in an entry half and heading out along the branch
// at more than 26 % of its speed.
bool wrong_way(const Roundabout& g, Vec2 p, double theta, double v);

// D38: a vehicle in the exit-branch phase with both axles (reference point p and
// front axle pf) inside the outer circle has turned back onto the ring (e.g. swerved
// round by the braking-path guard at a mouth): it is handed back to the ring.
bool back_on_ring(const Roundabout& g, Vec2 p, Vec2 pf);

// D39: a vehicle on the ring whose reference point (the rear axle) is past its
// destination's axis (`progress` beyond the corridor's `total`) has missed its
// exit. It goes round once more to the same exit: its progress is taken back by
// 2 pi, and for the rest of its trip its corridor is the whole ring.
bool missed_exit(const Corridor& c, double progress);

// D71: a ring vehicle whose front axle is beyond the outer circle's body offset
// inside its destination's mouth (the branch strip, both halves) is leaving by
// it: its exit is not missed while it is there.
bool leaving_by_mouth(const Roundabout& g, int destination, Vec2 pf, const BodyOffsets& off);

// D79: a vehicle whose axis lies in the entry half of `exit`: its rear axle p on
// the entry side of the axis line and its front axle pf more than a body width
// `width` across the median. Leaving so it would drive into the oncoming queue; a
// front less than a body width across is still turning into its own half.
bool axis_in_entry_half(const Branch& exit, Vec2 p, Vec2 pf, double width);

// Speed at which a vehicle released at `p` (lateral `lateral` in the half of branch
// `b`, set speed `v_set`) may start (decisions.md D11): that of
// slower traffic straight ahead of it, and never above what stops it 1 m behind
// any vehicle of its half braking at F_min.
// D11: the lateral positions (m from the median, inside the entry half) from which a
// vehicle of OD (origin, destination) may start: its body and boundary margin inside
// the half, and for a visible OD far enough from the median to reach its chord
// corridor and far enough from the entry edge to turn right after the mouth corner.
LateralRange release_lateral_range(const Model& m, int origin, int destination);

double release_speed(const WorldState& s, const Branch& b, Vec2 p, double lateral, double v_set,
                     const Params& P);

class Simulation {
 public:
  // `threads`: workers for the per-vehicle stages (1: all on the caller); the
  // outputs are the same at every count
  explicit Simulation(std::shared_ptr<const Model> model, int threads = 1);
  int threads() const { return pool_->threads(); }
  // a new count from the next step on (benchmarks time one run at several counts)
  void set_threads(int threads) { pool_ = std::make_unique<WorkerPool>(std::max(1, threads)); }

  // Advance one step; `rows` receives the state of every vehicle at the start of
  // the step with the controls it then applied.
  void step(std::vector<Row>& rows);
  bool finished() const;  // every trip out, or the duration reached, or stopped on collision
  double time() const { return state_.t; }
  const WorldState& state() const { return state_; }
  const std::vector<Trip>& trips() const { return trips_; }
  size_t queued() const;  // vehicles waiting at the branch ends now
  // read-only views for observers (macro.hpp): trips whose release time has come
  // (joined a queue or the road), and the queue now waiting at one entrance
  size_t due() const { return next_release_; }
  size_t queue_length(size_t entrance) const { return queues_[entrance].size(); }
  const Audit& audit() const { return audit_; }
  const Model& model() const { return *model_; }
  // close the books: count unfinished trips
  void finalize();

  // Outside control: the command (F, delta) of vehicle `id` for the next step
  // only, replacing what the controllers decide for it (applied after the whole
  // control stage, before integration; F and delta clipped to the vehicle's
  // limits and F capped so that v stays <= v_max, as the controllers' own). The
  // audit judges the vehicle as any other. A vehicle not on the network at the
  // next step is ignored; a second call for the same id replaces the first.
  void set_command(int id, double F, double delta);

 private:
  // the step's stages
  void release();
  void update_phases();
  void audit_state();
  void control(std::vector<Row>& rows);
  // two slow vehicles that hold each other as leaders: one may creep on (D20)
  template <class Decide>
  std::vector<size_t> release_deadlocks(std::vector<double>& newF, std::vector<double>& newDelta,
                                        Decide&& decide_for);
  // the last stage of control: a vehicle whose commit path meets another's
  // braking or commit path brakes at F_min (D36), or, with
  // safety.braking_guard off, one whose commands bring it into contact within
  // safety.guard_horizon (D21) (`only` empty: every vehicle, else just those)
  void guard_contacts(std::vector<double>& newF, std::vector<double>& newDelta,
                      const std::vector<size_t>& only);
  // an entering vehicle held at the stop line that a slow ring vehicle waits on
  // is let go from the next step on (D19)
  void lift_stop_lines();
  void integrate();
  void remove_finished();
  // the commands of set_command, consumed by the step (rows: that step's rows)
  void apply_outside_commands(std::vector<Row>& rows);

  void add_vehicle(int trip_index);
  void remove_vehicle(size_t i);
  bool release_spot_free(const Trip& t) const;

  std::shared_ptr<const Model> model_;
  std::vector<Trip> trips_;
  std::vector<int> release_order_;  // trip indices by release time
  size_t next_release_ = 0;
  std::vector<std::deque<int>> queues_;  // per entrance: trips due but not yet on the road (FIFO)
  SpatialGrid grid_;
  WorldState state_;
  Audit audit_;
  std::vector<std::uint64_t> overlapping_;  // sorted pair keys overlapping at the last audit
  bool stopped_ = false;
  // what one worker senses for the vehicle it decides for (reused from step to step)
  struct SenseScratch {
    std::vector<int> near;
    std::vector<NeighborObs> neighbors;
    std::vector<MotionObs> obstacles;
    std::vector<Body> bodies;
    std::vector<Quad> corners;  // of `bodies`
  };
  std::vector<SenseScratch> scratch_;  // one per worker
  BrakingPathScratch guard_paths_;     // the braking-path guard's room, reused
  // the control stage's per-vehicle buffers, reused (every slot written each step)
  std::vector<MotionObs> motion_;
  std::vector<NeighborObs> seen_;
  std::vector<Decision> decisions_;
  std::unique_ptr<WorkerPool> pool_;
  std::vector<int> index_of_;  // vehicle id -> index in state_ (-1: not on the network), per step
  std::map<int, Control> outside_;  // set_command: vehicle id -> command for the next step

  // tests put a vehicle where the controllers would not take it (D39's missed exit)
  friend class SimulationProbe;
};

// deterministic uniform draws independent of the standard library's distributions
class SplitMix64 {
 public:
  explicit SplitMix64(std::uint64_t seed) : s_(seed) {}
  std::uint64_t next() {
    std::uint64_t z = (s_ += 0x9E3779B97F4A7C15ULL);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
    return z ^ (z >> 31);
  }
  double uniform() { return static_cast<double>(next() >> 11) * 0x1.0p-53; }

 private:
  std::uint64_t s_;
};

}  // namespace lanefree
