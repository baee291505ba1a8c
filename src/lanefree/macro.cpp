#include "lanefree/macro.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cassert>
#include <cmath>
#include <iterator>
#include <limits>
#include <numeric>

#include "lanefree/math.hpp"

namespace lanefree {

std::vector<double> detector_angles(std::span<const double> branch_angles_rad) {
  const std::size_t n = branch_angles_rad.size();
  std::vector<double> out(n, 0.0);
  for (std::size_t k = 0; k < n; ++k) {
    const double a = branch_angles_rad[k];
    // the counter-clockwise gap to the nearest other axis (2 pi for a lone branch)
    double gap = 2.0 * kPi;
    for (std::size_t j = 0; j < n; ++j) {
      if (j == k) continue;
      double d = std::fmod(branch_angles_rad[j] - a, 2.0 * kPi);
      if (d < 0.0) d += 2.0 * kPi;
      if (d > 0.0) gap = std::min(gap, d);
    }
    out[k] = wrap_pi(a + 0.5 * gap);
  }
  return out;
}

double MacroSample::mean_speed() const {
  return ring_vehicle_steps > 0 ? speed_sum / static_cast<double>(ring_vehicle_steps)
                                : std::numeric_limits<double>::quiet_NaN();
}

double MacroSample::flow_vph() const {
  if (crossings.empty() || !(length() > 0.0)) return 0.0;
  const double mean =
      static_cast<double>(std::accumulate(crossings.begin(), crossings.end(), std::int64_t{0})) /
      static_cast<double>(crossings.size());
  return mean * 3600.0 / length();
}

int MacroSample::max_queue_any() const {
  return max_queue.empty() ? 0 : *std::max_element(max_queue.begin(), max_queue.end());
}

MacroObserver::MacroObserver(MacroLayout layout, double interval, double dt, std::size_t entrances)
    : layout_(std::move(layout)),
      steps_per_sample_(std::max<std::int64_t>(1, std::llround(interval / dt))),
      dt_(dt),
      entrances_(entrances) {
  assert(dt > 0.0 && interval > 0.0);
  for (const double a : layout_.detector_angles) detector_units_.push_back(unit(a));
}

bool MacroObserver::on_ring(double x, double y) const {
  const double r = std::hypot(x, y);
  return r >= layout_.inner_radius && r <= layout_.outer_radius;
}

void MacroObserver::open_sample(double t) {
  MacroSample s;
  s.t_start = t;
  s.t_end = t;
  s.crossings.assign(layout_.detector_angles.size(), 0);
  s.max_queue.assign(entrances_, 0);
  samples_.push_back(std::move(s));
}

void MacroObserver::move(Track& tr, double x, double y, MacroSample& into) {
  // a detector at angle psi is crossed counter-clockwise when the reference point
  // goes from the clockwise side of its line (p . n < 0, n the left normal of the
  // detector direction u) to the other side (>= 0) at a radius within [R_in, R_out]
  for (std::size_t k = 0; k < layout_.detector_angles.size(); ++k) {
    const Vec2 u = detector_units_[k];
    const Vec2 n = perp(u);
    const Vec2 p0{tr.x, tr.y};
    const Vec2 p1{x, y};
    const double s0 = dot(p0, n);
    const double s1 = dot(p1, n);
    if (!(s0 < 0.0 && s1 >= 0.0)) continue;
    const Vec2 q = p0 + (s0 / (s0 - s1)) * (p1 - p0);
    const double along = dot(q, u);
    if (along >= layout_.inner_radius && along <= layout_.outer_radius) ++into.crossings[k];
  }
  if (!tr.entered && on_ring(x, y)) {
    tr.entered = true;
    ++into.entered;
  }
  tr.x = x;
  tr.y = y;
}

void MacroObserver::observe(const MacroFrame& f) {
  assert(!finished_);
  // the step that led to this frame belongs to the previous frame's sample
  MacroSample* prev = samples_.empty() ? nullptr : &samples_.back();
  const bool new_sample = frame_ % steps_per_sample_ == 0;
  for (const MacroVehicle& mv : f.vehicles) {
    assert(mv.id >= 0);
    const auto id = static_cast<std::size_t>(mv.id);
    if (id >= tracks_.size()) tracks_.resize(id + 1);
    Track& tr = tracks_[id];
    if (tr.frame >= 0 && tr.frame == frame_ - 1 && prev != nullptr) {
      move(tr, mv.x, mv.y, *prev);
    } else {
      // first seen (just put on the road): its position starts the track
      tr.x = mv.x;
      tr.y = mv.y;
    }
    tr.frame = frame_;
  }
  if (new_sample) open_sample(f.t);
  MacroSample& s = samples_.back();
  // a vehicle that appears on the ring counts as entering in this step
  for (const MacroVehicle& mv : f.vehicles) {
    Track& tr = tracks_[static_cast<std::size_t>(mv.id)];
    if (!tr.entered && on_ring(mv.x, mv.y)) {
      tr.entered = true;
      ++s.entered;
    }
  }
  ++s.steps;
  s.t_end = f.t + dt_;
  std::int64_t ring = 0;
  for (const MacroVehicle& mv : f.vehicles) {
    if (!on_ring(mv.x, mv.y)) continue;
    ++ring;
    s.speed_sum += mv.v;
  }
  s.ring_vehicle_steps += ring;
  if (s.steps == 1) s.on_ring_start = ring;
  // running means over the steps of the sample
  const double k = static_cast<double>(s.steps);
  s.on_ring += (static_cast<double>(ring) - s.on_ring) / k;
  s.on_network += (static_cast<double>(f.vehicles.size()) - s.on_network) / k;
  s.exited += f.exited;
  s.released += f.released;
  std::int64_t q = 0;
  for (std::size_t e = 0; e < f.queues.size() && e < s.max_queue.size(); ++e) {
    s.max_queue[e] = std::max(s.max_queue[e], f.queues[e]);
    q += f.queues[e];
  }
  s.queued = q;
  ++frame_;
}

void MacroObserver::finish(double t_end, std::span<const MacroVehicle> vehicles) {
  if (finished_) return;
  finished_ = true;
  if (samples_.empty()) return;
  MacroSample& s = samples_.back();
  for (const MacroVehicle& mv : vehicles) {
    const auto id = static_cast<std::size_t>(mv.id);
    if (id < tracks_.size() && tracks_[id].frame == frame_ - 1) move(tracks_[id], mv.x, mv.y, s);
  }
  s.t_end = std::max(s.t_end, t_end);
}

std::string macro_csv(const std::vector<MacroSample>& samples, std::size_t detectors,
                      std::size_t entrances) {
  std::string out =
      "t_start,t_end,on_roundabout,exited,mean_speed,flow_vph,entered,released,queued,max_queue,on_"
      "network,on_roundabout_start";
  for (std::size_t k = 0; k < detectors; ++k) out += fmt::format(",det_{}", k);
  for (std::size_t e = 0; e < entrances; ++e) out += fmt::format(",max_queue_{}", e);
  out += '\n';
  fmt::memory_buffer buf;
  for (const MacroSample& s : samples) {
    const double v = s.mean_speed();
    fmt::format_to(std::back_inserter(buf),
                   "{:.3f},{:.3f},{:.3f},{},{},{:.3f},{},{},{},{},{:.3f},{}", s.t_start, s.t_end,
                   s.on_ring, s.exited, std::isfinite(v) ? fmt::format("{:.3f}", v) : std::string(),
                   s.flow_vph(), s.entered, s.released, s.queued, s.max_queue_any(), s.on_network,
                   s.on_ring_start);
    for (std::size_t k = 0; k < detectors; ++k)
      fmt::format_to(std::back_inserter(buf), ",{}", k < s.crossings.size() ? s.crossings[k] : 0);
    for (std::size_t e = 0; e < entrances; ++e)
      fmt::format_to(std::back_inserter(buf), ",{}", e < s.max_queue.size() ? s.max_queue[e] : 0);
    buf.push_back('\n');
  }
  out.append(buf.data(), buf.size());
  return out;
}

}  // namespace lanefree
