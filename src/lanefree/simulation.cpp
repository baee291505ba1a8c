#include "lanefree/simulation.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <numeric>

#include "lanefree/collision.hpp"
#include "lanefree/orientation.hpp"
#include "lanefree/vehicle_model.hpp"

namespace lanefree {

const char* to_string(Phase p) {
  switch (p) {
    case Phase::EntryBranch: return "entry_branch";
    case Phase::RingEntering: return "ring_entering";
    case Phase::Rotating: return "rotating";
    case Phase::RingExiting: return "ring_exiting";
    case Phase::ExitBranch: return "exit_branch";
  }
  return "?";
}

Model::Model(const ScenarioDef& def)
    : scenario(def),
      geometry(def.geometry),
      offsets(body_offsets(geometry, def.params.vehicle, def.params.boundary)) {
  const int n = geometry.branch_count();
  corridors.reserve(static_cast<size_t>(n * n));
  for (int o = 0; o < n; ++o)
    for (int d = 0; d < n; ++d) corridors.push_back(make_corridor(geometry, o, d, def.params.corridor));
}

namespace {

// m driven over which the entering hand-over offset returns to zero (D5)
constexpr double kEntryRelaxLength = 10.0;

Zone zone_of(Phase p) {
  switch (p) {
    case Phase::EntryBranch: return Zone::EntryBranch;
    case Phase::ExitBranch: return Zone::ExitBranch;
    default: return Zone::Ring;
  }
}

// What one vehicle decides this step: a pure function of the model, its own
// state and its neighbours.
struct Decision {
  double F = 0.0;
  double delta = 0.0;
  double s_d = 0.0;
  double deviation = 0.0;  // orientation error against the phase's desired orientation
  bool accel_clipped = false;
  bool steer_clipped = false;
  bool speed_capped = false;
  bool boundary_active = false;
  bool crossed = false;
  bool numerical = false;
};

struct EgoContext {
  EgoObs obs;
  Phase phase;
  int origin;
  int destination;
  int leaving_by;
  double progress;
  double alpha;
  double ref_offset;  // rad, added to s_d during the entering hand-over
};

Decision decide(const Model& m, const EgoContext& ego, std::span<const NeighborObs> neighbors) {
  const Params& P = m.params();
  const VehicleParams& vp = P.vehicle;
  const Roundabout& g = m.geometry;
  const Corridor& cor = m.corridor(ego.origin, ego.destination);
  const double v_star = P.speed.v_star;
  Decision d;
  NlfcOutput nl;
  switch (ego.phase) {
    case Phase::EntryBranch: {
      const double theta_d = g.branch(ego.origin).angle + kPi;  // inbound along the axis
      nl = straight_nlfc(ego.obs, theta_d, v_star, neighbors, P.straight, P.straight.entering, vp);
      d.deviation = wrap_pi(ego.obs.theta - theta_d);
      break;
    }
    case Phase::ExitBranch: {
      const int b = ego.leaving_by >= 0 ? ego.leaving_by : ego.destination;
      const double theta_d = g.branch(b).angle;
      nl = straight_nlfc(ego.obs, theta_d, v_star, neighbors, P.straight, P.straight.exiting, vp);
      d.deviation = wrap_pi(ego.obs.theta - theta_d);
      break;
    }
    default: {
      const Polar pol = to_polar(ego.obs.x, ego.obs.y, ego.obs.theta);
      const double remaining = std::max(0.0, cor.exit_total - ego.progress);
      d.s_d = desired_deviation(ego.alpha, pol.r, pol.phi, remaining, g.inner_radius(), g.outer_radius()) +
              ego.ref_offset;
      // rate of s_d along the current heading, by a finite difference over one step
      const double dt = P.simulation.dt;
      const double step_len = std::max(ego.obs.v, 0.1) * dt;
      const Vec2 ahead = Vec2{ego.obs.x, ego.obs.y} + step_len * unit(ego.obs.theta);
      const double phi_a = std::atan2(ahead.y, ahead.x);
      const double rem_a = std::max(0.0, remaining - wrap_pi(phi_a - pol.phi));
      const double s_d_ahead =
          desired_deviation(ego.alpha, norm(ahead), phi_a, rem_a, g.inner_radius(), g.outer_radius()) +
          ego.ref_offset;
      const double s_d_rate = wrap_pi(s_d_ahead - d.s_d) / (step_len / std::max(ego.obs.v, 0.1));
      const CircularPhaseGains& gains = ego.phase == Phase::RingEntering ? P.circular.entering
                                        : ego.phase == Phase::Rotating   ? P.circular.rotating
                                                                         : P.circular.exiting;
      nl = circular_nlfc(ego.obs, d.s_d, s_d_rate, v_star, P.speed.omega_star, neighbors, P.circular, gains, vp);
      d.deviation = wrap_pi(pol.s - d.s_d);
      break;
    }
  }
  if (!std::isfinite(nl.F) || !std::isfinite(nl.tan_delta)) {
    d.numerical = true;
    nl.F = std::isfinite(nl.F) ? nl.F : vp.F_min;
    nl.tan_delta = std::isfinite(nl.tan_delta) ? nl.tan_delta : 0.0;
  }
  // boundary controllers bound the curvature, then the input limits apply
  const Vec2 p{ego.obs.x, ego.obs.y};
  const Vec2 pf = p + vp.length * unit(ego.obs.theta);
  const double front_progress = ego.progress + wrap_pi(std::atan2(pf.y, pf.x) - std::atan2(p.y, p.x));
  const BoundarySet set = boundary_set(g, cor, zone_of(ego.phase), front_progress, m.offsets);
  const CurvatureBounds cb = boundary_bounds(ego.obs, set, P.boundary, m.offsets);
  double c = nl.tan_delta / vp.length;
  if (c < cb.lo || c > cb.hi) d.boundary_active = true;
  c = std::clamp(c, cb.lo, cb.hi);
  d.crossed = cb.crossed_hard || cb.crossed_soft;
  const double dmax = deg2rad(vp.delta_max_deg);
  double delta = std::atan(c * vp.length);
  if (std::abs(delta) > dmax) {
    d.steer_clipped = true;
    delta = std::clamp(delta, -dmax, dmax);
  }
  double F = nl.F;
  if (F < vp.F_min || F > vp.F_max) {
    d.accel_clipped = true;
    F = std::clamp(F, vp.F_min, vp.F_max);
  }
  d.F = F;
  d.delta = delta;
  return d;
}

}  // namespace

Simulation::Simulation(std::shared_ptr<const Model> model) : model_(std::move(model)) {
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
    // release position and speed when not given: centre of the entry half at v*
    t.lateral = vd.lateral.value_or(0.5 * bo.entry_width);
    t.speed = vd.speed.value_or(P.speed.v_star);
    t.alpha = P.corridor.alpha_min + (P.corridor.alpha_max - P.corridor.alpha_min) * rng.uniform();
    trips_.push_back(t);
  }
  release_order_.resize(trips_.size());
  std::iota(release_order_.begin(), release_order_.end(), 0);
  std::stable_sort(release_order_.begin(), release_order_.end(), [&](int a, int b) {
    return trips_[static_cast<size_t>(a)].release_time < trips_[static_cast<size_t>(b)].release_time;
  });
}

bool Simulation::finished() const {
  if (stopped_) return true;
  if (state_.t >= model_->params().simulation.duration - 1e-9) return true;
  return next_release_ >= release_order_.size() && state_.size() == 0;
}

void Simulation::step(std::vector<Row>& rows) {
  rows.clear();
  release();
  update_phases();
  audit_state();
  control(rows);
  integrate();
  remove_finished();
}

void Simulation::add_vehicle(int ti) {
  Trip& t = trips_[static_cast<size_t>(ti)];
  const Branch& b = model_->geometry.branch(t.origin);
  const Vec2 p = b.end_along * b.a + t.lateral * b.n;
  t.released = true;
  state_.x.push_back(p.x);
  state_.y.push_back(p.y);
  state_.theta.push_back(wrap_pi(b.angle + kPi));
  state_.v.push_back(t.speed);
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
}

void Simulation::release() {
  while (next_release_ < release_order_.size()) {
    const int ti = release_order_[next_release_];
    if (trips_[static_cast<size_t>(ti)].release_time > state_.t + 1e-9) break;
    add_vehicle(ti);
    ++next_release_;
  }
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
    const Trip& t = trips_[static_cast<size_t>(state_.trip[i])];
    const Corridor& c = m.corridor(t.origin, t.destination);
    const Vec2 p{state_.x[i], state_.y[i]};
    const Vec2 pf = p + sigma * unit(state_.theta[i]);
    const double r = norm(p);
    const double remaining = c.exit_total - state_.progress[i];
    Phase& ph = state_.phase[i];
    const Polar pol = to_polar(p.x, p.y, state_.theta[i]);
    const double s_d = desired_deviation(t.alpha, pol.r, pol.phi, std::max(0.0, remaining), g.inner_radius(), R);
    // branch -> ring hand-over when the front axle (the aura centre) reaches the ring
    if (ph == Phase::EntryBranch && norm(pf) < R) {
      ph = Phase::RingEntering;
      // a radially arriving vehicle can be further than Theta from s_d: the
      // reference starts admissible and relaxes to (27) (decisions.md D5)
      const double e0 = wrap_pi(pol.s - s_d);
      const double excess = std::abs(e0) - (theta_in - deg2rad(5.0));
      if (excess > 0.0) {
        state_.ref_offset[i] = std::copysign(excess, e0);
        state_.ref_decay[i] = excess / kEntryRelaxLength;
      }
    }
    if (ph == Phase::RingEntering) {
      const double e = wrap_pi(pol.s - (s_d + state_.ref_offset[i]));
      if (std::abs(e) <= 0.8 * theta_rot && state_.ref_offset[i] == 0.0)
        ph = remaining <= c.phi_b ? Phase::RingExiting : Phase::Rotating;
    }
    if (ph == Phase::Rotating && remaining <= c.phi_b) ph = Phase::RingExiting;
    if (ph != Phase::EntryBranch && ph != Phase::ExitBranch && r > R) {
      const int b = g.branch_at(p);
      // the own entry mouth is not an exit right after entering (U-turns leave by it later)
      if (b >= 0 && !(b == t.origin && state_.progress[i] < kPi)) {
        ph = Phase::ExitBranch;
        state_.leaving_by[i] = b;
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
  // exact collisions among all pairs; the (39) pre-filter makes this cheap
  std::vector<std::uint64_t> now;
  for (size_t i = 0; i < n; ++i) {
    const Body bi{{state_.x[i], state_.y[i]}, state_.theta[i], vp.length, vp.width};
    for (size_t j = i + 1; j < n; ++j) {
      const Body bj{{state_.x[j], state_.y[j]}, state_.theta[j], vp.length, vp.width};
      if (!collide(bi, bj)) continue;
      const auto a = static_cast<std::uint64_t>(std::min(state_.trip[i], state_.trip[j]));
      const auto b = static_cast<std::uint64_t>(std::max(state_.trip[i], state_.trip[j]));
      now.push_back(a << 32 | b);
      audit_.max_overlap_depth = std::max(audit_.max_overlap_depth, overlap_depth(bi, bj));
    }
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
    const Body b{{state_.x[i], state_.y[i]}, state_.theta[i], vp.length, vp.width};
    const double depth = m.geometry.body_offroad_depth(b);
    audit_.max_offroad_depth = std::max(audit_.max_offroad_depth, depth);
    if (depth > P.simulation.offroad_tolerance) {
      ++audit_.offroad_steps;
      ++t.offroad_steps;
    }
    const Corridor& c = m.corridor(t.origin, t.destination);
    // a vehicle leaving by a wrong branch is out of its corridor by definition
    state_.offroad[i] = depth;
    state_.in_corridor[i] = c.contains(m.geometry, b.p, state_.progress[i]);
    if (!state_.in_corridor[i]) {
      ++audit_.corridor_violations;
      ++t.corridor_violations;
    }
    audit_.max_speed = std::max(audit_.max_speed, state_.v[i]);
    audit_.min_speed = std::min(audit_.min_speed, state_.v[i]);
  }
}

void Simulation::control(std::vector<Row>& rows) {
  const Model& m = *model_;
  const Params& P = m.params();
  const VehicleParams& vp = P.vehicle;
  const size_t n = state_.size();
  // neighbours within the potential's reach (the spatial index comes with many vehicles)
  const double reach = 120.0;
  std::vector<double> newF(n), newDelta(n);
  for (size_t i = 0; i < n; ++i) {
    scratch_neighbors_.clear();
    for (size_t j = 0; j < n; ++j) {
      if (j == i) continue;
      const double dx = state_.x[j] - state_.x[i];
      const double dy = state_.y[j] - state_.y[i];
      if (dx * dx + dy * dy > reach * reach) continue;
      NeighborObs nb;
      nb.xf = state_.x[j] + vp.length * std::cos(state_.theta[j]);
      nb.yf = state_.y[j] + vp.length * std::sin(state_.theta[j]);
      nb.theta = state_.theta[j];
      nb.v = state_.v[j];
      scratch_neighbors_.push_back(nb);
    }
    audit_.neighbor_pairs += static_cast<std::int64_t>(scratch_neighbors_.size());
    const Trip& t = trips_[static_cast<size_t>(state_.trip[i])];
    EgoContext ego{{state_.x[i], state_.y[i], state_.theta[i], state_.v[i]},
                   state_.phase[i],
                   t.origin,
                   t.destination,
                   state_.leaving_by[i],
                   state_.progress[i],
                   t.alpha,
                   state_.ref_offset[i]};
    Decision d = decide(m, ego, scratch_neighbors_);
    // keep v <= v_max within the step (the NLFC guarantees it only in continuous time)
    const double F_cap = (vp.v_max - state_.v[i]) / P.simulation.dt;
    if (d.F > F_cap) {
      d.F = F_cap;
      d.speed_capped = true;
    }
    newF[i] = d.F;
    newDelta[i] = d.delta;
    state_.s_d[i] = d.s_d;
    const int pi = static_cast<int>(state_.phase[i]);
    audit_.max_dev[pi] = std::max(audit_.max_dev[pi], std::abs(d.deviation));
    double theta_max = 0.0;
    switch (state_.phase[i]) {
      case Phase::EntryBranch: theta_max = P.straight.entering.Theta_deg; break;
      case Phase::ExitBranch: theta_max = P.straight.exiting.Theta_deg; break;
      case Phase::RingEntering: theta_max = P.circular.entering.Theta_deg; break;
      case Phase::Rotating: theta_max = P.circular.rotating.Theta_deg; break;
      case Phase::RingExiting: theta_max = P.circular.exiting.Theta_deg; break;
    }
    if (std::abs(d.deviation) > deg2rad(theta_max)) ++audit_.dev_beyond_theta;
    audit_.accel_limit_hits += d.accel_clipped;
    audit_.steer_limit_hits += d.steer_clipped;
    audit_.speed_cap_hits += d.speed_capped;
    audit_.boundary_active += d.boundary_active;
    audit_.bounds_crossed += d.crossed;
    audit_.numerical_issues += d.numerical;
  }
  // two-phase update: every command was computed from the same snapshot
  for (size_t i = 0; i < n; ++i) {
    state_.F[i] = newF[i];
    state_.delta[i] = newDelta[i];
    rows.push_back({trips_[static_cast<size_t>(state_.trip[i])].id, state_.x[i], state_.y[i], state_.theta[i],
                    state_.v[i], state_.F[i], state_.delta[i], state_.phase[i], state_.s_d[i],
                    state_.in_corridor[i] != 0, state_.offroad[i]});
  }
}

void Simulation::integrate() {
  const Params& P = model_->params();
  for (size_t i = 0; i < state_.size(); ++i) {
    StepInfo info;
    const double phi0 = std::atan2(state_.y[i], state_.x[i]);
    const VehicleState s0{state_.x[i], state_.y[i], state_.theta[i], state_.v[i]};
    const VehicleState s1 =
        step_exact(s0, {state_.F[i], state_.delta[i]}, P.vehicle.length, P.simulation.dt, &info);
    audit_.stopped_in_step += info.stopped_in_step;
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
  }
  ++state_.step;
  state_.t = static_cast<double>(state_.step) * P.simulation.dt;
}

void Simulation::remove_finished() {
  const Roundabout& g = model_->geometry;
  for (size_t i = state_.size(); i-- > 0;) {
    if (state_.phase[i] != Phase::ExitBranch) continue;
    const Branch& b = g.branch(state_.leaving_by[i]);
    if (b.along({state_.x[i], state_.y[i]}) < b.end_along) continue;
    Trip& t = trips_[static_cast<size_t>(state_.trip[i])];
    t.exit_time = state_.t;
    t.exit_branch = state_.leaving_by[i];
    if (t.exit_branch != t.destination) ++audit_.wrong_exits;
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
