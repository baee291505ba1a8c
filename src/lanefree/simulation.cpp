#include "lanefree/simulation.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numeric>
#include <stdexcept>

#include "lanefree/collision.hpp"
#include "lanefree/orientation.hpp"
#include "lanefree/vehicle_model.hpp"

namespace lanefree {

namespace {

// m driven over which the entering hand-over offset returns to zero (D5)
constexpr double kEntryRelaxLength = 10.0;
// margin inside Theta_enter at which the entering reference starts and is held (D5, D77):
// one step of the steering's lag at moderate speed
constexpr double kEntryMargin = deg2rad(5.0);

}  // namespace

Simulation::Simulation(std::shared_ptr<const Model> model, int threads)
    : model_(std::move(model)),
      grid_(model_->extent, 20.0),
      pool_(std::make_unique<WorkerPool>(std::max(1, threads))) {
  const ScenarioDef& sc = model_->scenario;
  const Params& P = sc.params;
  SplitMix64 rng(P.simulation.seed);
  const auto& dem = sc.demand.vehicles;
  trips_.reserve(dem.size());
  for (size_t i = 0; i < dem.size(); ++i) {
    const VehicleDemand& vd = dem[i];
    const Branch& bo = model_->geometry.branch(vd.origin);
    Trip t;
    t.id = static_cast<int>(i);
    t.origin = vd.origin;
    t.destination = vd.destination;
    t.release_time = vd.release_time;
    // both draws are made for every trip so that one trip's options never shift another's numbers
    const double u_lat = rng.uniform();
    t.alpha = P.corridor.alpha_min + (P.corridor.alpha_max - P.corridor.alpha_min) * rng.uniform();
    // release position and speed when not given (decisions.md D11)
    const LateralRange lr = release_lateral_range(*model_, vd.origin, vd.destination);
    const double drawn = P.release.random_lateral && lr.hi > lr.lo ? lr.lo + (lr.hi - lr.lo) * u_lat
                                                                   : 0.5 * bo.entry_width;
    t.lateral = vd.lateral.value_or(drawn);
    t.speed = vd.speed.value_or(P.speed.v_star);
    trips_.push_back(t);
  }
  release_order_.resize(trips_.size());
  std::iota(release_order_.begin(), release_order_.end(), 0);
  std::stable_sort(release_order_.begin(), release_order_.end(), [&](int a, int b) {
    return trips_[static_cast<size_t>(a)].release_time <
           trips_[static_cast<size_t>(b)].release_time;
  });
  queues_.resize(static_cast<size_t>(model_->geometry.branch_count()));
  audit_.max_queue.assign(queues_.size(), 0);
}

LateralRange release_lateral_range(const Model& m, int origin, int destination) {
  const Corridor& cor = m.corridor(origin, destination);
  LateralRange r = release_lateral_limits(m.geometry.branch(origin), m.offsets, cor.kind);
  // visible ODs start inside the part of the entry half from which the chord
  // corridor can be reached without clipping the mouth corner (D11)
  r.lo = std::max(r.lo, cor.entry_lateral_min);
  return r;
}

size_t Simulation::queued() const {
  size_t n = 0;
  for (const auto& q : queues_) n += q.size();
  return n;
}

bool Simulation::finished() const {
  if (stopped_) return true;
  if (state_.t >= model_->params().simulation.duration - 1e-9) return true;
  return next_release_ >= release_order_.size() && state_.size() == 0 && queued() == 0;
}

std::vector<size_t> stop_lines_to_lift(const WorldState& s, std::span<const int> index_of,
                                       double slow) {
  // the stop line meters entering vehicles while the sector is jammed; when a slow
  // vehicle on the ring waits on one held there, holding it only keeps the sector
  // jammed, so it goes on and is not stopped at the line again
  std::vector<size_t> out;
  for (size_t a = 0; a < s.size(); ++a) {
    if (s.phase[a] == Phase::EntryBranch || s.v[a] >= slow || s.conflict[a] == 0 ||
        s.conflict_with[a] < 0 || static_cast<size_t>(s.conflict_with[a]) >= index_of.size())
      continue;
    const int b = index_of[static_cast<size_t>(s.conflict_with[a])];
    if (b < 0) continue;
    const size_t bb = static_cast<size_t>(b);
    if (s.line_held[bb] != 0 && s.line_lifted[bb] == 0 &&
        std::find(out.begin(), out.end(), bb) == out.end())
      out.push_back(bb);
  }
  return out;
}

double release_speed(const WorldState& s, const Branch& b, Vec2 p, double lateral, double v_set,
                     const Params& P) {
  double v0 = v_set;
  for (size_t i = 0; i < s.size(); ++i) {
    if (s.phase[i] != Phase::EntryBranch) continue;
    const Vec2 q{s.x[i], s.y[i]};
    const double ahead = dot(q - p, -1.0 * b.a);  // of the new rear, along the inbound axis
    if (ahead <= 0.0 || ahead > 40.0) continue;
    const double off = std::abs(b.lateral(q) - lateral);
    if (off < P.vehicle.width + 1.0) v0 = std::min(v0, s.v[i]);
    // the NLFC may steer it behind a vehicle that is not straight ahead
    if (off < 2.0 * P.vehicle.width + P.safety.w_th) {
      const double gap = std::max(0.0, ahead - P.vehicle.length - 1.0);
      v0 = std::min(v0, std::sqrt(s.v[i] * s.v[i] + 2.0 * std::abs(P.vehicle.F_min) * gap));
    }
  }
  return v0;
}

void Simulation::step(std::vector<Row>& rows) {
  rows.clear();
  release();
  update_phases();
  audit_state();
  control(rows);
  if (!outside_.empty()) apply_outside_commands(rows);
  integrate();
  remove_finished();
}

void Simulation::set_command(int id, double F, double delta) {
  if (!std::isfinite(F) || !std::isfinite(delta))
    throw std::invalid_argument("set_command: F and delta must be finite numbers");
  outside_[id] = {F, delta};
}

void Simulation::apply_outside_commands(std::vector<Row>& rows) {
  const VehicleParams& vp = model_->params().vehicle;
  const double dt = model_->params().simulation.dt;
  const double delta_max = deg2rad(vp.delta_max_deg);
  // rows[i] is vehicle i of the state (control() writes them in that order)
  for (size_t i = 0; i < state_.size(); ++i) {
    const auto it = outside_.find(trips_[static_cast<size_t>(state_.trip[i])].id);
    if (it == outside_.end()) continue;
    const Control c = it->second;
    const double F = std::min(std::clamp(c.F, vp.F_min, vp.F_max), (vp.v_max - state_.v[i]) / dt);
    const double delta = std::clamp(c.delta, -delta_max, delta_max);
    state_.F[i] = rows[i].F = F;
    state_.delta[i] = rows[i].delta = delta;
  }
  outside_.clear();
}

void Simulation::add_vehicle(int ti) {
  Trip& t = trips_[static_cast<size_t>(ti)];
  const Branch& b = model_->geometry.branch(t.origin);
  const Vec2 p = b.end_along * b.a + t.lateral * b.n;
  t.released = true;
  t.entered_time = state_.t;
  const double v0 = release_speed(state_, b, p, t.lateral, t.speed, model_->params());
  state_.x.push_back(p.x);
  state_.y.push_back(p.y);
  state_.theta.push_back(wrap_pi(b.angle + kPi));
  state_.v.push_back(v0);
  state_.F.push_back(0.0);
  state_.delta.push_back(0.0);
  state_.progress.push_back(wrap_pi(std::atan2(p.y, p.x) - b.angle));
  state_.s_d.push_back(0.0);
  state_.ref_offset.push_back(0.0);
  state_.ref_decay.push_back(0.0);
  state_.phase.push_back(Phase::EntryBranch);
  state_.trip.push_back(ti);
  state_.leaving_by.push_back(-1);
  state_.in_corridor.push_back(1);
  state_.offroad.push_back(0.0);
  state_.v_desired.push_back(t.speed);
  state_.conflict.push_back(0);
  state_.conflict_with.push_back(-1);
  state_.line_held.push_back(0);
  state_.line_lifted.push_back(0);
}

void Simulation::remove_vehicle(size_t i) {
  // order-preserving erase keeps outputs in a stable, thread-independent order
  auto erase = [i](auto& vec) { vec.erase(vec.begin() + static_cast<std::ptrdiff_t>(i)); };
  erase(state_.x);
  erase(state_.y);
  erase(state_.theta);
  erase(state_.v);
  erase(state_.F);
  erase(state_.delta);
  erase(state_.progress);
  erase(state_.s_d);
  erase(state_.ref_offset);
  erase(state_.ref_decay);
  erase(state_.phase);
  erase(state_.trip);
  erase(state_.leaving_by);
  erase(state_.in_corridor);
  erase(state_.offroad);
  erase(state_.v_desired);
  erase(state_.conflict);
  erase(state_.line_held);
  erase(state_.line_lifted);
  erase(state_.conflict_with);
}

bool Simulation::release_spot_free(const Trip& t) const {
  // the new body plus clear_distance of road ahead of it must be free of other bodies
  const Params& P = model_->params();
  const Branch& b = model_->geometry.branch(t.origin);
  const Vec2 p = b.end_along * b.a + t.lateral * b.n;
  // from 0.1 m behind the release point (outward along the axis) to clear_distance ahead of the
  // body
  Body probe{p + 0.1 * b.a, wrap_pi(b.angle + kPi),
             P.vehicle.length + P.release.clear_distance + 0.1, P.vehicle.width + 0.2};
  for (size_t i = 0; i < state_.size(); ++i) {
    const Vec2 q{state_.x[i], state_.y[i]};
    if (norm_greater(q - p, 3.0 * (P.vehicle.length + P.release.clear_distance) + P.vehicle.width))
      continue;
    if (bodies_overlap(probe, {q, state_.theta[i], P.vehicle.length, P.vehicle.width}))
      return false;
  }
  return true;
}

void Simulation::release() {
  // due trips join their entrance's queue in release-time order
  while (next_release_ < release_order_.size()) {
    const int ti = release_order_[next_release_];
    const Trip& t = trips_[static_cast<size_t>(ti)];
    if (t.release_time > state_.t + 1e-9) break;
    queues_[static_cast<size_t>(t.origin)].push_back(ti);
    ++next_release_;
  }
  // each queue releases its head while the release spot is free (first in, first out)
  for (size_t k = 0; k < queues_.size(); ++k) {
    auto& q = queues_[k];
    while (!q.empty() && release_spot_free(trips_[static_cast<size_t>(q.front())])) {
      add_vehicle(q.front());
      q.pop_front();
    }
    audit_.max_queue[k] = std::max(audit_.max_queue[k], static_cast<int>(q.size()));
    for (int ti : q) trips_[static_cast<size_t>(ti)].queued += model_->params().simulation.dt;
    audit_.queue_vehicle_seconds += static_cast<double>(q.size()) * model_->params().simulation.dt;
  }
}

bool wrong_way(const Roundabout& g, Vec2 p, double theta, double v) {
  if (v <= 0.0) return false;
  if (dot(p, p) > g.outer_radius() * g.outer_radius()) {
    // D73: beyond the outer circle, in an entry half, heading out along the branch
    const int k = g.branch_at(p);
    if (k < 0) return false;
    const Branch& b = g.branch(k);
    return b.lateral(p) > 0.0 && dot(unit(theta), b.a) > std::sin(kRadialTolerance);
  }
  // (4): s is the heading's deviation from the counter-clockwise tangent; within
  // kRadialTolerance of radial a vehicle crosses the circulation (entering, leaving)
  return std::cos(to_polar(p.x, p.y, theta).s) < -std::sin(kRadialTolerance);
}

bool back_on_ring(const Roundabout& g, Vec2 p, Vec2 pf) {
  return norm(p) < g.outer_radius() && norm(pf) < g.outer_radius();
}

bool missed_exit(const Corridor& c, double progress) { return progress > c.total; }

bool leaving_by_mouth(const Roundabout& g, int destination, Vec2 pf, const BodyOffsets& off) {
  return norm(pf) > g.outer_radius() - off.outer && g.branch(destination).strip_holds(pf);
}

bool axis_in_entry_half(const Branch& exit, Vec2 p, Vec2 pf, double width) {
  return exit.lateral(pf) > width && exit.lateral(p) > 0.0;
}

void Simulation::update_phases() {
  const Model& m = *model_;
  const Roundabout& g = m.geometry;
  const Params& P = m.params();
  const double R = g.outer_radius();
  const double sigma = P.vehicle.length;
  const double theta_rot = deg2rad(P.circular.rotating.Theta_deg);
  const double theta_in = deg2rad(P.circular.entering.Theta_deg);
  for (size_t i = 0; i < state_.size(); ++i) {
    Trip& t = trips_[static_cast<size_t>(state_.trip[i])];
    const Corridor& c = m.corridor(t.origin, t.destination);
    const Vec2 p{state_.x[i], state_.y[i]};
    // D52: on its entry branch, a vehicle whose loop from where its rear axle will
    // cross the outer circle is tighter than it can steer goes round once more;
    // D82: so does a short OD into a narrow exit it has no way into
    if (state_.phase[i] == Phase::EntryBranch && !t.lapping() &&
        (loop_too_tight(m, t.origin, t.destination, p) ||
         narrow_exit_lap(m, t.origin, t.destination))) {
      t.planned_lap = true;
      ++audit_.planned_laps;
      state_.progress[i] -= 2.0 * kPi;
    }
    const bool lapping = t.lapping();
    const Vec2 pf = p + sigma * unit(state_.theta[i]);
    const double remaining = c.exit_total - state_.progress[i];
    Phase& ph = state_.phase[i];
    const Polar pol = to_polar(p.x, p.y, state_.theta[i]);
    // (27) is only needed where the entering phase starts or may end
    const bool entering = ph == Phase::RingEntering || (ph == Phase::EntryBranch && norm(pf) < R);
    const double s_d = entering ? ring_deviation(m, t.alpha, t.origin, t.destination, lapping, p,
                                                 std::max(0.0, remaining))
                                : 0.0;
    // branch -> ring hand-over when the front axle (the aura centre) reaches the ring
    if (ph == Phase::EntryBranch && norm(pf) < R) {
      ph = Phase::RingEntering;
      // a radially arriving vehicle can be further than Theta from s_d: the
      // reference starts admissible and relaxes to (27) (decisions.md D5)
      const double e0 = wrap_pi(pol.s - s_d);
      const double excess = std::abs(e0) - (theta_in - kEntryMargin);
      if (excess > 0.0) {
        state_.ref_offset[i] = std::copysign(excess, e0);
        state_.ref_decay[i] = excess / kEntryRelaxLength;
      }
    }
    if (ph == Phase::RingEntering) {
      // D77: while the offset relaxes it never leaves the reference further than
      // Theta_enter - 5 deg from the vehicle's orientation (a reference governor:
      // a vehicle whose turn a road bound holds is not left beyond Theta)
      if (P.circular.entering_reference_governor && state_.ref_offset[i] != 0.0) {
        const double e_raw = wrap_pi(pol.s - s_d);
        const double need = std::abs(e_raw) - (theta_in - kEntryMargin);
        if (need > std::abs(state_.ref_offset[i]) &&
            std::signbit(e_raw) == std::signbit(state_.ref_offset[i]))
          state_.ref_offset[i] = std::copysign(need, e_raw);
      }
      const double e = wrap_pi(pol.s - (s_d + state_.ref_offset[i]));
      if (std::abs(e) <= 0.8 * theta_rot && state_.ref_offset[i] == 0.0)
        ph = remaining <= c.phi_b ? Phase::RingExiting : Phase::Rotating;
    }
    if (ph == Phase::Rotating && remaining <= c.phi_b) ph = Phase::RingExiting;
    // branch -> ring hand-back (D38): the exit-branch controller and bounds would
    // aim a vehicle that has turned back onto the ring at the axis from behind
    if (P.corridor.leaver_hand_back && ph == Phase::ExitBranch && back_on_ring(g, p, pf)) {
      ph = Phase::RingExiting;
      state_.leaving_by[i] = -1;
    }
    // one lap more to the same exit (D39, D79): progress taken back by 2 pi, counted
    const auto go_round = [&] {
      state_.progress[i] -= 2.0 * kPi;
      ++t.missed_exits;
      ++audit_.missed_exits;
    };
    // D39: past its exit on the ring: round once more to the same exit
    if (P.corridor.missed_exit_lap && zone_of(ph) == Zone::Ring &&
        missed_exit(c, state_.progress[i]) &&
        !(P.corridor.exit_in_mouth && leaving_by_mouth(g, t.destination, pf, m.offsets))) {
      go_round();
      if (ph == Phase::RingExiting) ph = Phase::Rotating;
    }
    // D79: a leaver whose axis lies in its exit's entry half would drive out into
    // the oncoming queue: it has missed its exit. Checked from the moment its front
    // is within the outer circle's offset of the mouth, where the ring's bounds can
    // still turn it back in, and again at the hand-over below
    const auto before_exit = [&] { return c.exit_total - state_.progress[i] < kPi; };
    if (P.corridor.entry_half_lap && zone_of(ph) == Zone::Ring && before_exit() &&
        leaving_by_mouth(g, t.destination, pf, m.offsets) &&
        axis_in_entry_half(g.branch(t.destination), p, pf, P.vehicle.width)) {
      go_round();
      ph = Phase::Rotating;
    }
    // ring -> branch hand-over when the front axle leaves the ring into a branch strip
    if (ph != Phase::EntryBranch && ph != Phase::ExitBranch && norm(pf) > R) {
      const int b = g.branch_at(pf);
      // the own entry mouth is not an exit right after entering (U-turns leave by it later)
      if (b >= 0 && !(b == t.origin && state_.progress[i] < kPi)) {
        // D79 at the hand-over (a front that crossed the offset band in one step)
        const bool across = P.corridor.entry_half_lap && b == t.destination &&
                            axis_in_entry_half(g.branch(b), p, pf, P.vehicle.width);
        if (!across) {
          ph = Phase::ExitBranch;
          state_.leaving_by[i] = b;
        } else if (before_exit()) {
          go_round();
          ph = Phase::Rotating;
        }
      }
    }
  }
}

void Simulation::audit_state() {
  const Model& m = *model_;
  const Params& P = m.params();
  const VehicleParams& vp = P.vehicle;
  const size_t n = state_.size();
  audit_.vehicle_steps += static_cast<std::int64_t>(n);
  // exact collisions: every pair within the (39) distance, found through the grid
  grid_.build(state_.x, state_.y);
  const double d_nc = no_collision_distance(vp.length, vp.width);
  // each vehicle's overlaps with the higher indices in its own slot, joined in index order
  std::vector<std::vector<std::uint64_t>> found(n);
  std::vector<double> depth_of(n, 0.0);
  scratch_.resize(static_cast<size_t>(pool_->threads()));
  // one parallel loop for both: the contact search and the per-vehicle tests
  // (each in its own slots; one barrier less per step, D70)
  std::vector<std::uint8_t> wrong(n, 0);
  pool_->for_each(n, [&](size_t i, int worker) {
    {
      const Trip& t = trips_[static_cast<size_t>(state_.trip[i])];
      const Body b{{state_.x[i], state_.y[i]}, state_.theta[i], vp.length, vp.width};
      state_.offroad[i] = m.geometry.body_offroad_depth(b);
      const Corridor& c = m.corridor(t.origin, t.destination);
      state_.in_corridor[i] =
          c.contains(m.geometry, b.p, state_.progress[i], t.lapping(), t.on_planned_lap());
      wrong[i] = zone_of(state_.phase[i]) == Zone::Ring &&
                 wrong_way(m.geometry, b.p, state_.theta[i], state_.v[i]);
    }
    std::vector<int>& near = scratch_[static_cast<size_t>(worker)].near;
    const Body bi{{state_.x[i], state_.y[i]}, state_.theta[i], vp.length, vp.width};
    grid_.query(state_.x[i], state_.y[i], d_nc + 1e-6, near);
    for (int jj : near) {
      const size_t j = static_cast<size_t>(jj);
      if (j <= i) continue;
      const Body bj{{state_.x[j], state_.y[j]}, state_.theta[j], vp.length, vp.width};
      if (!collide(bi, bj)) continue;
      const auto a = static_cast<std::uint64_t>(std::min(state_.trip[i], state_.trip[j]));
      const auto b = static_cast<std::uint64_t>(std::max(state_.trip[i], state_.trip[j]));
      found[i].push_back(a << 32 | b);
      depth_of[i] = std::max(depth_of[i], overlap_depth(bi, bj));
    }
  });
  std::vector<std::uint64_t> now;
  for (size_t i = 0; i < n; ++i) {
    now.insert(now.end(), found[i].begin(), found[i].end());
    audit_.max_overlap_depth = std::max(audit_.max_overlap_depth, depth_of[i]);
  }
  std::sort(now.begin(), now.end());
  for (std::uint64_t k : now) {
    ++audit_.collision_steps;
    if (!std::binary_search(overlapping_.begin(), overlapping_.end(), k)) {
      ++audit_.collision_events;
      if (audit_.first_collision_step < 0) audit_.first_collision_step = state_.step;
    }
  }
  overlapping_.swap(now);
  if (!overlapping_.empty() && P.simulation.stop_on_collision) stopped_ = true;

  for (size_t i = 0; i < n; ++i) {
    Trip& t = trips_[static_cast<size_t>(state_.trip[i])];
    const double depth = state_.offroad[i];
    audit_.max_offroad_depth = std::max(audit_.max_offroad_depth, depth);
    if (depth > P.simulation.offroad_tolerance) {
      ++audit_.offroad_steps;
      ++t.offroad_steps;
    }
    // a vehicle leaving by a wrong branch is out of its corridor by definition
    if (!state_.in_corridor[i]) {
      ++audit_.corridor_violations;
      ++t.corridor_violations;
    }
    if (wrong[i] != 0) {
      ++audit_.wrong_way_steps;
      ++t.wrong_way_steps;
    }
    audit_.max_speed = std::max(audit_.max_speed, state_.v[i]);
    audit_.min_speed = std::min(audit_.min_speed, state_.v[i]);
  }
}

void Simulation::control(std::vector<Row>& rows) {
  const Model& m = *model_;
  const Params& P = m.params();
  const VehicleParams& vp = P.vehicle;
  const Roundabout& g = m.geometry;
  const size_t n = state_.size();
  const double sigma = vp.length;
  const double dt = P.simulation.dt;

  // sense (1): every vehicle's desired orientation and motion class, from one snapshot
  // (kept from step to step, each slot written afresh by the worker that takes it:
  // nothing is cleared here on the caller's thread for the workers to fetch)
  std::vector<MotionObs>& motion = motion_;
  std::vector<NeighborObs>& seen = seen_;  // each vehicle as its neighbours see it (weight 1)
  motion.resize(n);
  seen.resize(n);
  std::vector<double> s_d(n, 0.0), s_d_rate(n, 0.0);
  std::vector<double> centre_phi(n, std::numeric_limits<double>::quiet_NaN());
  const double circ_thr = deg2rad(P.safety.circular_threshold_deg);
  pool_->for_each(n, [&](size_t i, int) {
    const Trip& t = trips_[static_cast<size_t>(state_.trip[i])];
    const Corridor& cor = m.corridor(t.origin, t.destination);
    const Vec2 p{state_.x[i], state_.y[i]};
    const Phase ph = state_.phase[i];
    MotionObs& mo = motion[i];
    mo = MotionObs{};
    mo.id = t.id;
    mo.curvature = std::tan(state_.delta[i]) / sigma;
    mo.p = p;
    mo.front = p + sigma * unit(state_.theta[i]);
    mo.theta = state_.theta[i];
    mo.v = state_.v[i];
    mo.entering = ph == Phase::EntryBranch || ph == Phase::RingEntering;
    mo.leaving = ph == Phase::ExitBranch;
    if (ph == Phase::RingExiting) {
      const Branch& exit = g.branch(t.destination);
      mo.at_exit_mouth = norm(mo.front) > g.outer_radius() - sigma && exit.strip_holds(mo.front);
      mo.exit_axis = exit.angle;
    }
    // the state still holds last step's conflicts here
    if (state_.conflict[i] == static_cast<int>(ConflictKind::CrossPoint))
      mo.yields_to = state_.conflict_with[i];
    if (state_.conflict[i] != 0) mo.held_by = state_.conflict_with[i];
    if (zone_of(ph) == Zone::Ring) {
      const Polar pol = to_polar(p.x, p.y, state_.theta[i]);
      const double remaining = std::max(0.0, cor.exit_total - state_.progress[i]);
      const bool lapping = t.lapping();
      s_d[i] = ring_deviation(m, t.alpha, t.origin, t.destination, lapping, p, remaining) +
               state_.ref_offset[i];
      // rate of s_d along the current heading, by a finite difference over one step (D8)
      const double step_len = std::max(state_.v[i], 0.1) * dt;
      const Vec2 ahead = p + step_len * unit(state_.theta[i]);
      const double phi_a = std::atan2(ahead.y, ahead.x);
      const double rem_a = std::max(0.0, remaining - wrap_pi(phi_a - pol.phi));
      const double s_d_ahead =
          ring_deviation(m, t.alpha, t.origin, t.destination, lapping, ahead, rem_a) +
          state_.ref_offset[i];
      s_d_rate[i] = wrap_pi(s_d_ahead - s_d[i]) / dt;
      mo.theta_d = pol.phi + 0.5 * kPi + s_d[i];
      mo.circular = std::abs(s_d[i]) < circ_thr;
      mo.on_ring = true;
      // a vehicle still heading well off its desired orientation (e.g. just
      // entering) moves along its heading for now (D34)
      skew_along_heading_when_askew(mo, P.safety);
    } else {
      const int b = ph == Phase::EntryBranch
                        ? t.origin
                        : (state_.leaving_by[i] >= 0 ? state_.leaving_by[i] : t.destination);
      mo.theta_d = ph == Phase::EntryBranch ? g.branch(b).angle + kPi : g.branch(b).angle;
      mo.circular = false;
    }
    // what the safety controller and the NLFC of every neighbour use of it, once
    mo = with_derived(mo, vp);
    // the polar angle of the body centre of a ring vehicle between the circles, for
    // sense (2) (NaN: in no sector)
    if (zone_of(ph) == Zone::Ring) {
      const Vec2 centre = p + 0.5 * sigma * mo.h;
      const double r2 = dot(centre, centre);
      if (r2 >= g.inner_radius() * g.inner_radius() && r2 <= g.outer_radius() * g.outer_radius())
        centre_phi[i] = std::atan2(centre.y, centre.x);
    }
    NeighborObs nb;
    nb.xf = mo.front.x;
    nb.yf = mo.front.y;
    nb.theta = state_.theta[i];
    nb.v = state_.v[i];
    seen[i] = with_polar(nb);
  });
  // sense (2): density of the ring sector ahead of each entrance, for (20)
  std::vector<double> rho_sec(m.sectors.size(), 0.0);
  for (size_t i = 0; i < n; ++i) {
    if (std::isnan(centre_phi[i])) continue;
    for (size_t k = 0; k < m.sectors.size(); ++k)
      if (m.sectors[k].holds_angle(centre_phi[i])) rho_sec[k] += vp.length * vp.width;
  }
  for (size_t k = 0; k < m.sectors.size(); ++k) rho_sec[k] /= m.sectors[k].area;

  // control: each vehicle decides from the snapshot (grid built by the audit stage)
  std::vector<double> newF(n), newDelta(n);
  scratch_.resize(static_cast<size_t>(pool_->threads()));
  const double density_reach = P.density.L + P.density.W + 2.0 * sigma;
  // sense (3) and decide for vehicle i with a worker's scratch; `ignore` (an index
  // or n) is left out of its obstacles
  auto sense_and_decide_with = [&](SenseScratch& sc, size_t i, size_t ignore) {
    std::vector<int>& near = sc.near;
    std::vector<NeighborObs>& neighbors = sc.neighbors;
    std::vector<MotionObs>& obstacles = sc.obstacles;
    std::vector<Body>& bodies = sc.bodies;
    std::vector<Quad>& corners = sc.corners;
    const Trip& t = trips_[static_cast<size_t>(state_.trip[i])];
    const bool ring = zone_of(state_.phase[i]) == Zone::Ring;
    // the safety controller's vicinity (it keeps leaders out to D_s + 2 sigma + 2 m)
    const double d_th = std::max(ring ? P.safety.D0_circular + P.safety.D1_circular * state_.v[i]
                                      : P.safety.D0_straight + P.safety.D1_straight * state_.v[i],
                                 P.safety.D_s + 2.0 * sigma + 2.0);
    const double reach = std::max({m.interaction_cutoff + 2.0 * sigma, d_th, density_reach});
    grid_.query(state_.x[i], state_.y[i], reach, near);
    neighbors.clear();
    obstacles.clear();
    bodies.clear();
    corners.clear();
    const Vec2 fi = motion[i].front;
    for (int jj : near) {
      const size_t j = static_cast<size_t>(jj);
      if (j == i) continue;
      const Vec2 pj{state_.x[j], state_.y[j]};
      if (norm_at_most(motion[j].front - fi, m.interaction_cutoff)) {
        NeighborObs nb = seen[j];
        // entering priority: rotating vehicles see entering ones with an amplified potential
        if (P.policy.entering_priority && motion[j].entering && !motion[i].entering)
          nb.weight = P.policy.entering_factor;
        neighbors.push_back(nb);
      }
      const Vec2 rel = pj - motion[i].p;
      if (j != ignore && norm_less(rel, d_th)) obstacles.push_back(motion[j]);
      if (norm_less(rel, density_reach)) {
        bodies.push_back({pj, state_.theta[j], vp.length, vp.width});
        corners.push_back({{motion[j].corners[0], motion[j].corners[1], motion[j].corners[2],
                            motion[j].corners[3]}});
      }
    }
    EgoContext ego{{state_.x[i], state_.y[i], state_.theta[i], state_.v[i]},
                   state_.phase[i],
                   t.origin,
                   t.destination,
                   state_.leaving_by[i],
                   state_.progress[i],
                   t.lapping(),
                   s_d[i],
                   s_d_rate[i],
                   rho_sec[static_cast<size_t>(t.origin)],
                   state_.line_lifted[i] != 0,
                   motion[i],
                   t.on_planned_lap()};
    Decision d = decide(m, ego, {neighbors, obstacles, bodies, corners});
    // keep v <= v_max within the step (the NLFC guarantees it only in continuous time)
    const double F_cap = (vp.v_max - state_.v[i]) / dt;
    if (d.F > F_cap) {
      d.F = F_cap;
      d.speed_capped = true;
    }
    return d;
  };
  // the decisions, each in its own slot; the books are kept afterwards in index order
  std::vector<Decision>& decisions = decisions_;
  decisions.resize(n);
  std::vector<std::int64_t> pairs(n);
  pool_->for_each(n, [&](size_t i, int worker) {
    SenseScratch& sc = scratch_[static_cast<size_t>(worker)];
    decisions[i] = sense_and_decide_with(sc, i, n);
    pairs[i] = static_cast<std::int64_t>(sc.neighbors.size());
  });
  // the mutual-hold release (sequential) decides again with the first scratch
  auto sense_and_decide = [&](size_t i, size_t ignore) {
    return sense_and_decide_with(scratch_[0], i, ignore);
  };
  for (size_t i = 0; i < n; ++i) {
    const Decision& d = decisions[i];
    audit_.neighbor_pairs += pairs[i];
    newF[i] = d.F;
    newDelta[i] = d.delta;
    state_.s_d[i] = s_d[i];
    state_.v_desired[i] = d.v_desired;
    state_.conflict[i] = d.conflict;
    state_.conflict_with[i] = d.conflict_with;
    state_.line_held[i] = d.line_held;
    const int pi = static_cast<int>(state_.phase[i]);
    audit_.max_dev[pi] = std::max(audit_.max_dev[pi], std::abs(d.deviation));
    double theta_max = 0.0;
    // clang-format off
    switch (state_.phase[i]) {
      case Phase::EntryBranch: theta_max = P.straight.entering.Theta_deg; break;
      case Phase::ExitBranch: theta_max = P.straight.exiting.Theta_deg; break;
      case Phase::RingEntering: theta_max = P.circular.entering.Theta_deg; break;
      case Phase::Rotating: theta_max = P.circular.rotating.Theta_deg; break;
      case Phase::RingExiting: theta_max = P.circular.exiting.Theta_deg; break;
    }
    // clang-format on
    if (std::abs(d.deviation) > deg2rad(theta_max)) ++audit_.dev_beyond_theta;
    audit_.accel_limit_hits += d.accel_clipped;
    audit_.steer_limit_hits += d.steer_clipped;
    audit_.speed_cap_hits += d.speed_capped;
    audit_.boundary_active += d.boundary_active;
    audit_.bounds_crossed += d.crossed;
    audit_.safety_active += d.safety_active;
    audit_.numerical_issues += d.numerical;
    audit_.containment_stops += d.contained;
  }
  guard_contacts(newF, newDelta, {});
  // vehicle id -> index, for the stages that follow a conflict to its vehicle
  index_of_.assign(trips_.size(), -1);
  for (size_t i = 0; i < n; ++i)
    index_of_[static_cast<size_t>(trips_[static_cast<size_t>(state_.trip[i])].id)] =
        static_cast<int>(i);
  const std::vector<size_t> released = P.safety.deadlock_release
                                           ? release_deadlocks(newF, newDelta, sense_and_decide)
                                           : std::vector<size_t>{};
  if (!released.empty())
    guard_contacts(newF, newDelta, released);  // a released creep is checked too
  if (P.density.stop_line_lift) lift_stop_lines();
  // two-phase update: every command was computed from the same snapshot
  for (size_t i = 0; i < n; ++i) {
    state_.F[i] = newF[i];
    state_.delta[i] = newDelta[i];
    rows.push_back({trips_[static_cast<size_t>(state_.trip[i])].id, state_.x[i], state_.y[i],
                    state_.theta[i], state_.v[i], state_.F[i], state_.delta[i], state_.phase[i],
                    state_.s_d[i], state_.in_corridor[i] != 0, state_.offroad[i],
                    state_.v_desired[i], state_.conflict[i], state_.conflict_with[i]});
  }
}

namespace {
// the `conflict` code of a vehicle braked by the contact guard (D21)
constexpr int kContactConflict = 3;
// who goes first when two vehicles hold each other (decisions.md D20): leaving
// vehicles make room, rotating ones come next, entering ones last
int release_rank(Phase p) {
  switch (p) {
    case Phase::RingExiting:
    case Phase::ExitBranch:
      return 2;
    case Phase::Rotating:
      return 1;
    default:
      return 0;
  }
}
}  // namespace

template <class Decide>
std::vector<size_t> Simulation::release_deadlocks(std::vector<double>& newF,
                                                  std::vector<double>& newDelta,
                                                  Decide&& decide_for) {
  std::vector<size_t> released;
  std::vector<int> near;
  std::vector<Body> thirds;
  const Model& m = *model_;
  const VehicleParams& vp = m.params().vehicle;
  const double dt = m.params().simulation.dt;
  const size_t n = state_.size();
  constexpr double kSlow = 1.0;     // m/s, both below this: the pair is stuck
  constexpr double kCreep = 2.0;    // m/s, speed cap of a released vehicle
  constexpr double kHorizon = 1.5;  // s, its path must stay clear of the other for this long
  constexpr double kClear = 0.2;    // m, by at least this
  constexpr int kLeader = static_cast<int>(ConflictKind::Leader);
  constexpr int kCross = static_cast<int>(ConflictKind::CrossPoint);
  // a vehicle is held by the obstacle its safety limit (leader or cross-point) or
  // the contact guard names
  auto held = [&](size_t a) {
    const int c = state_.conflict[a];
    return (c == kLeader || c == kCross || c == kContactConflict) && state_.conflict_with[a] >= 0;
  };
  const std::vector<int>& index_of = index_of_;
  // try to let `a` move on without `b` in its obstacles: a creep whose path over
  // the horizon keeps clear of b's body
  // D84: a leaver whose front is in its exit's mouth creeps away from its exit
  // (its left lock, across the median) only when no other creep of its cycle is
  // clear: the cycle is tried twice, the left locks of such leavers held back to
  // the second round
  auto leaving_in_mouth = [&](size_t a) {
    const Phase ph = state_.phase[a];
    if (ph != Phase::RingExiting && ph != Phase::ExitBranch) return false;
    const Trip& t = trips_[static_cast<size_t>(state_.trip[a])];
    const Vec2 pf = Vec2{state_.x[a], state_.y[a]} + vp.length * unit(state_.theta[a]);
    return leaving_by_mouth(m.geometry, t.destination, pf, m.offsets);
  };
  auto try_release = [&](size_t a, size_t b, bool second_round) {
    const bool hold_left = m.params().safety.creep_towards_exit && leaving_in_mouth(a);
    if (second_round && !hold_left) return false;  // tried in full in the first round
    Decision d = decide_for(a, b);
    // the NLFC's own F still feels b's potential at contact range: the creep
    // accelerates as far as the safety law for the other obstacles lets it
    d.F = std::min({vp.F_max, d.F_bound, (kCreep - state_.v[a]) / dt});
    const Body now_b{{state_.x[b], state_.y[b]}, state_.theta[b], vp.length, vp.width};
    // the decided steering first, then a creep at full lock to the right or to
    // the left (turning out of the other's way), which must keep the body on the
    // road; each kept clear of b's body grown by a clearance, the largest of the
    // ladder that the two have now and the path keeps
    const double dmax = deg2rad(vp.delta_max_deg);
    // (D84: a held-back leaver has its decided steering and right lock in the
    // first round, its left lock in the second)
    const double all[3] = {d.delta, -dmax, dmax};
    const std::span<const double> both(all);
    const std::span<const double> tries = !hold_left     ? both
                                          : second_round ? both.subspan(2)
                                                         : both.first(2);
    // the braking-path guard checks the creep again against everybody: its first
    // step, braked to rest, must not touch a third vehicle where it stands
    // (else the guard stops it, and the release is tried again for ever)
    grid_.query(state_.x[a], state_.y[a], no_collision_distance(vp.length, vp.width) + 1.0, near);
    thirds.clear();
    for (int jj : near) {
      const size_t j = static_cast<size_t>(jj);
      if (j != a && j != b)
        thirds.push_back({{state_.x[j], state_.y[j]}, state_.theta[j], vp.length, vp.width});
    }
    const VehicleState s_a{state_.x[a], state_.y[a], state_.theta[a], state_.v[a]};
    const auto on_road = [&](const Body& body) { return m.geometry.body_on_road(body); };
    const int chosen =
        choose_creep(s_a, d.F, tries, now_b, thirds, on_road, vp, dt, kCreep, kHorizon, kClear);
    if (chosen < 0) return false;
    d.delta = tries[chosen];
    newF[a] = d.F;
    newDelta[a] = d.delta;
    state_.conflict[a] = d.conflict;
    state_.conflict_with[a] = d.conflict_with;
    ++audit_.deadlock_releases;
    released.push_back(a);
    return true;
  };
  // the vehicle that holds a while a is slow, or n
  auto holder = [&](size_t a) -> size_t {
    if (!held(a) || state_.v[a] >= kSlow) return n;
    const int jj = index_of[static_cast<size_t>(state_.conflict_with[a])];
    return jj < 0 ? n : static_cast<size_t>(jj);
  };
  // cycles of holds: two vehicles holding each other, or a ring of any length (a
  // standing queue closed round the island is one, D20). Each cycle is taken up
  // from its first vehicle, following the holders as they are after the releases
  // made so far in this step; a walk that joins a cycle not through i stops after
  // n holders
  std::vector<size_t> cycle;
  for (size_t i = 0; i < n; ++i) {
    cycle.assign(1, i);
    size_t j = holder(i);
    while (j != n && j != i && cycle.size() < n) {
      cycle.push_back(j);
      j = holder(j);
    }
    if (j != i || cycle.size() < 2) continue;
    if (*std::min_element(cycle.begin(), cycle.end()) != i) continue;  // each cycle once
    // leaving vehicles first, then rotating, then entering; lower id first among equals
    std::sort(cycle.begin(), cycle.end(), [&](size_t a, size_t b) {
      const int ra = release_rank(state_.phase[a]);
      const int rb = release_rank(state_.phase[b]);
      if (ra != rb) return ra > rb;
      return trips_[static_cast<size_t>(state_.trip[a])].id <
             trips_[static_cast<size_t>(state_.trip[b])].id;
    });
    bool done = false;
    for (size_t a : cycle)
      if ((done = try_release(a, holder(a), false))) break;
    if (!done)
      for (size_t a : cycle)
        if (try_release(a, holder(a), true)) break;
  }
  return released;
}

void Simulation::lift_stop_lines() {
  constexpr double kSlow = 1.0;  // m/s, as for D20
  for (size_t b : stop_lines_to_lift(state_, index_of_, kSlow)) {
    state_.line_lifted[b] = 1;
    ++audit_.stop_lines_lifted;
  }
}

void Simulation::guard_contacts(std::vector<double>& newF, std::vector<double>& newDelta,
                                const std::vector<size_t>& only) {
  // last line of defence: a vehicle that would leave itself no clear braking
  // path (D36), or whose commands would bring its body within 5 cm of another's
  // over the horizon (D21, with the braking guard off), brakes at F_min this step
  const Model& m = *model_;
  const VehicleParams& vp = m.params().vehicle;
  const double dt = m.params().simulation.dt;
  const double horizon = m.params().safety.guard_horizon;
  const bool braking = m.params().safety.braking_guard;
  if (horizon <= 0.0 && !braking) return;
  constexpr double kClear = 0.05;  // m
  const size_t n = state_.size();
  std::vector<VehicleState> states(n);
  std::vector<Control> commands(n);
  for (size_t i = 0; i < n; ++i) {
    states[i] = {state_.x[i], state_.y[i], state_.theta[i], state_.v[i]};
    commands[i] = {newF[i], newDelta[i]};
  }
  std::vector<int> hit;
  std::vector<double> brake_steer;
  if (braking) {
    // on the road as the audit counts it; a contact is worse than a small excursion
    const double tol = m.params().simulation.offroad_tolerance;
    // D78: on a branch the median bounds the braking path too, as a road edge: a
    // swerve across it meets the other direction's traffic nose to nose
    const bool keep_median = m.params().safety.guard_keeps_median;
    const auto depth = [&](size_t i, const Body& b) {
      const double road = m.geometry.body_offroad_depth(b);
      const Phase ph = state_.phase[i];
      if (!keep_median || (ph != Phase::EntryBranch && ph != Phase::ExitBranch)) return road;
      const Trip& t = trips_[static_cast<size_t>(state_.trip[i])];
      const int br = ph == Phase::EntryBranch
                         ? t.origin
                         : (state_.leaving_by[i] >= 0 ? state_.leaving_by[i] : t.destination);
      return std::max(road, median_depth(m.geometry, br, ph == Phase::EntryBranch, b));
    };
    hit = braking_path_contacts(states, commands, state_.delta, grid_, vp, dt, kClear, only, depth,
                                tol, m.params().safety.guard_road_slack, &brake_steer,
                                m.params().safety.guard_lateral_accel, pool_.get(), &guard_paths_);
  } else {
    const int steps = std::max(1, static_cast<int>(std::lround(horizon / dt)));
    hit = predicted_contacts(states, commands, grid_, vp, dt, steps, kClear, only);
  }
  for (size_t i = 0; i < n; ++i) {
    if (hit[i] < 0) continue;
    // D36: a vehicle flagged brakes on a clear braking path where it has one
    const bool steer = braking && state_.v[i] > 0.0 && newDelta[i] != brake_steer[i];
    if (newF[i] > vp.F_min || steer) {
      newF[i] = vp.F_min;
      if (steer) newDelta[i] = brake_steer[i];
      state_.conflict[i] = kContactConflict;
      state_.conflict_with[i] =
          trips_[static_cast<size_t>(state_.trip[static_cast<size_t>(hit[i])])].id;
      ++audit_.contact_guard_brakes;
    }
  }
}

void Simulation::integrate() {
  const Params& P = model_->params();
  // each vehicle (and its own trip) on the workers; the count joined afterwards
  const size_t n = state_.size();
  std::vector<std::uint8_t> stopped(n, 0);
  pool_->for_each(n, [&](size_t i, int) {
    StepInfo info;
    const double phi0 = std::atan2(state_.y[i], state_.x[i]);
    const VehicleState s0{state_.x[i], state_.y[i], state_.theta[i], state_.v[i]};
    const VehicleState s1 =
        step_exact(s0, {state_.F[i], state_.delta[i]}, P.vehicle.length, P.simulation.dt, &info);
    stopped[i] = info.stopped_in_step;
    const double moved = std::hypot(s1.x - s0.x, s1.y - s0.y);
    trips_[static_cast<size_t>(state_.trip[i])].distance += moved;
    if (state_.ref_offset[i] != 0.0) {
      const double left = std::abs(state_.ref_offset[i]) - state_.ref_decay[i] * moved;
      state_.ref_offset[i] = left > 0.0 ? std::copysign(left, state_.ref_offset[i]) : 0.0;
    }
    state_.x[i] = s1.x;
    state_.y[i] = s1.y;
    state_.theta[i] = wrap_pi(s1.theta);
    state_.v[i] = s1.v;
    state_.progress[i] += wrap_pi(std::atan2(s1.y, s1.x) - phi0);
  });
  for (size_t i = 0; i < n; ++i) audit_.stopped_in_step += stopped[i];
  ++state_.step;
  state_.t = static_cast<double>(state_.step) * P.simulation.dt;
}

void Simulation::remove_finished() {
  const Roundabout& g = model_->geometry;
  for (size_t i = state_.size(); i-- > 0;) {
    const Vec2 p{state_.x[i], state_.y[i]};
    Trip& t = trips_[static_cast<size_t>(state_.trip[i])];
    int out_by = -1;
    bool wrong = false;
    if (state_.phase[i] == Phase::ExitBranch) {
      const Branch& b = g.branch(state_.leaving_by[i]);
      if (b.along(p) >= b.end_along) out_by = state_.leaving_by[i];
      wrong = out_by != t.destination;
    } else if (state_.phase[i] != Phase::EntryBranch) {
      // D73: a vehicle in a ring phase that has reached a branch's end (it turned
      // back out through a mouth and drove up the branch) leaves the network there,
      // by a wrong exit whatever the branch: the network has no other way out
      const int k = g.branch_at(p);  // -1 on the ring, at once
      if (k >= 0 && g.branch(k).along(p) >= g.branch(k).end_along) out_by = k;
      wrong = true;
    }
    if (out_by < 0) continue;
    t.exit_time = state_.t;
    t.exit_branch = out_by;
    if (wrong) ++audit_.wrong_exits;
    remove_vehicle(i);
  }
}

void Simulation::finalize() {
  audit_.unfinished = 0;
  audit_.not_released = 0;
  for (const Trip& t : trips_) {
    if (t.exit_branch < 0) ++audit_.unfinished;
    if (!t.released) ++audit_.not_released;
  }
}

}  // namespace lanefree
