#include "lanefree/run.hpp"

#include <unistd.h>

#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>
#include <fmt/ranges.h>

#include "lanefree/macro.hpp"
#include "lanefree/replay.hpp"
#include "lanefree/scenario_io.hpp"
#include "lanefree/trajectory_writer.hpp"
#include "lanefree/version.hpp"

namespace lanefree {

namespace fs = std::filesystem;

std::array<AuditCount, 6> hard_counts(const Audit& a) {
  return {{{"collision_events", a.collision_events},
           {"offroad_vehicle_steps", a.offroad_steps},
           {"wrong_way_vehicle_steps", a.wrong_way_steps},
           {"wrong_exits", a.wrong_exits},
           {"unfinished_trips", a.unfinished},
           {"numerical_issues", a.numerical_issues}}};
}

std::array<AuditCount, 3> soft_counts(const Audit& a) {
  return {{{"corridor_violation_vehicle_steps", a.corridor_violations},
           {"orientation_beyond_theta_vehicle_steps", a.dev_beyond_theta},
           {"missed_exits", a.missed_exits}}};
}

std::vector<std::string> audit_failures(const Audit& a) {
  std::vector<std::string> failed;
  for (const AuditCount& c : hard_counts(a))
    if (c.count != 0) failed.emplace_back(c.key);
  return failed;
}

std::vector<std::string> audit_soft_findings(const Audit& a) {
  std::vector<std::string> found;
  for (const AuditCount& c : soft_counts(a))
    if (c.count != 0) found.emplace_back(c.key);
  return found;
}

bool audit_passed(const Audit& a) { return audit_failures(a).empty(); }

std::string audit_line(const Audit& a) {
  std::vector<std::string> hard;
  for (const AuditCount& c : hard_counts(a))
    if (c.count != 0) hard.push_back(fmt::format("{} {}", c.key, c.count));
  // the soft counts in words; the two vehicle-step counts share their unit
  std::vector<std::string> soft;
  if (a.corridor_violations != 0) soft.push_back(fmt::format("corridor {}", a.corridor_violations));
  if (a.dev_beyond_theta != 0)
    soft.push_back(fmt::format("orientation beyond Theta {}", a.dev_beyond_theta));
  if (!soft.empty()) soft.back() += " vehicle-steps";
  if (a.missed_exits != 0) soft.push_back(fmt::format("missed exits {}", a.missed_exits));
  std::string detail;
  if (!hard.empty()) detail = "hard: " + fmt::format("{}", fmt::join(hard, ", "));
  if (!soft.empty())
    detail += (detail.empty() ? "soft: " : "; soft: ") + fmt::format("{}", fmt::join(soft, ", "));
  return fmt::format("audit: {}{}", hard.empty() ? "PASSED" : "FAILED",
                     detail.empty() ? "" : " (" + detail + ")");
}

nlohmann::json audit_to_json(const Audit& a) {
  nlohmann::json j;
  j["passed"] = audit_passed(a);
  // each count under its own key (as before the split), and again by level
  nlohmann::json hard = nlohmann::json::object(), soft = nlohmann::json::object();
  for (const AuditCount& c : hard_counts(a)) j[c.key] = hard[c.key] = c.count;
  for (const AuditCount& c : soft_counts(a)) j[c.key] = soft[c.key] = c.count;
  j["hard"] = hard;
  j["soft"] = soft;
  j["collision_pair_steps"] = a.collision_steps;
  j["max_overlap_depth_m"] = a.max_overlap_depth;
  j["first_collision_step"] = a.first_collision_step;
  j["max_offroad_depth_m"] = a.max_offroad_depth;
  j["not_released_trips"] = a.not_released;
  j["max_speed_mps"] = a.max_speed;
  j["min_speed_mps"] = std::isfinite(a.min_speed) ? a.min_speed : 0.0;
  j["accel_limit_hits"] = a.accel_limit_hits;
  j["steer_limit_hits"] = a.steer_limit_hits;
  j["speed_cap_hits"] = a.speed_cap_hits;
  j["boundary_active_vehicle_steps"] = a.boundary_active;
  j["bounds_crossed_vehicle_steps"] = a.bounds_crossed;
  j["stopped_in_step"] = a.stopped_in_step;
  j["containment_stop_vehicle_steps"] = a.containment_stops;
  nlohmann::json dev;
  for (int p = 0; p < 5; ++p) dev[to_string(static_cast<Phase>(p))] = rad2deg(a.max_dev[p]);
  j["max_orientation_deviation_deg"] = dev;
  j["vehicle_steps"] = a.vehicle_steps;
  j["neighbor_pairs_evaluated"] = a.neighbor_pairs;
  j["neighbor_pairs_per_step"] = a.vehicle_steps > 0 ? static_cast<double>(a.neighbor_pairs) / static_cast<double>(a.vehicle_steps) : 0.0;
  j["safety_active_vehicle_steps"] = a.safety_active;
  j["deadlock_releases"] = a.deadlock_releases;
  j["stop_lines_lifted"] = a.stop_lines_lifted;
  j["planned_laps"] = a.planned_laps;
  j["contact_guard_brakes"] = a.contact_guard_brakes;
  j["max_queue_per_entrance"] = a.max_queue;
  j["queue_vehicle_seconds"] = a.queue_vehicle_seconds;
  return j;
}

nlohmann::json coordination_json(const Params& p) {
  const SafetyParams& s = p.safety;
  const bool contact_guard = !s.braking_guard && s.guard_horizon > 0.0;
  nlohmann::json fleet = {{"deadlock_release", s.deadlock_release},
                          {"braking_guard", s.braking_guard},
                          {"contact_guard", contact_guard}};
  nlohmann::json v2v = {{"give_way_hold", s.give_way_hold},
                        {"waited_for_goes", s.crossing_priority && s.waited_for_goes},
                        {"stop_line_lift", p.density.entry_stop_line && p.density.stop_line_lift}};
  const bool any = s.deadlock_release || s.braking_guard || contact_guard;
  return {{"fleet_level", std::move(fleet)},
          {"fleet_level_on", any},
          {"previous_step_v2v", std::move(v2v)}};
}

nlohmann::json geometry_to_json(const ScenarioDef& sc) {
  nlohmann::json j;
  j["inner_radius"] = sc.geometry.inner_radius;
  j["outer_radius"] = sc.geometry.outer_radius;
  j["dt"] = sc.params.simulation.dt;
  j["vehicle"] = {{"length", sc.params.vehicle.length}, {"width", sc.params.vehicle.width}};
  nlohmann::json br = nlohmann::json::array();
  for (const BranchDef& b : sc.geometry.branches)
    br.push_back({{"name", b.name},
                  {"angle_deg", b.angle_deg},
                  {"entry_width", b.entry_width},
                  {"exit_width", b.exit_width},
                  {"length", b.length}});
  j["branches"] = br;
  return j;
}

namespace {

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream f(p, std::ios::binary);
  f << text;
  if (!f) throw std::runtime_error("cannot write " + p.string());
}

std::string fmt_opt(double v) { return std::isfinite(v) ? fmt::format("{:.3f}", v) : std::string(); }

nlohmann::json corridors_json(const Model& m) {
  nlohmann::json arr = nlohmann::json::array();
  for (const Corridor& c : m.corridors) {
    nlohmann::json pts = nlohmann::json::array();
    for (const Vec2& p : c.inner_polyline(m.geometry)) pts.push_back({p.x, p.y});
    arr.push_back({{"origin", c.origin},
                   {"destination", c.destination},
                   {"kind", to_string(c.kind)},
                   {"total_angle_deg", rad2deg(c.total)},
                   {"inner", pts}});
  }
  return {{"corridors", arr}};
}

MacroLayout macro_layout(const Model& m) {
  MacroLayout l;
  l.inner_radius = m.geometry.inner_radius();
  l.outer_radius = m.geometry.outer_radius();
  std::vector<double> axes;
  for (int k = 0; k < m.geometry.branch_count(); ++k) axes.push_back(m.geometry.branch(k).angle);
  l.detector_angles = detector_angles(axes);
  return l;
}

// headline numbers of macro.csv for summary.json
nlohmann::json macro_summary(const std::vector<MacroSample>& samples, double interval) {
  nlohmann::json j;
  j["interval_s"] = interval;
  j["samples"] = samples.size();
  double max_ring = 0.0, max_ring_t = 0.0, max_flow = 0.0;
  std::int64_t max_exited = 0;
  nlohmann::json min_speed = nullptr;
  for (const MacroSample& s : samples) {
    if (s.on_ring > max_ring) {
      max_ring = s.on_ring;
      max_ring_t = s.t_start;
    }
    max_flow = std::max(max_flow, s.flow_vph());
    max_exited = std::max(max_exited, s.exited);
    const double v = s.mean_speed();
    if (std::isfinite(v) && (min_speed.is_null() || v < min_speed.get<double>())) min_speed = v;
  }
  j["max_on_roundabout"] = max_ring;
  j["max_on_roundabout_t_start_s"] = max_ring_t;
  j["max_exited_per_sample"] = max_exited;
  j["max_flow_vph"] = max_flow;
  j["min_mean_speed_mps"] = min_speed;
  return j;
}

// A directory that becomes out_dir only when everything in it is complete.
class StagedDir {
 public:
  explicit StagedDir(const fs::path& final_dir) : final_(normalized(final_dir)) {
    const fs::path parent = final_.has_parent_path() ? final_.parent_path() : fs::path(".");
    fs::create_directories(parent);
    stage_ = parent / fmt::format(".{}.partial-{}", final_.filename().string(), ::getpid());
    fs::remove_all(stage_);
    fs::create_directories(stage_);
  }
  ~StagedDir() {
    std::error_code ec;
    if (!committed_) fs::remove_all(stage_, ec);
  }
  StagedDir(const StagedDir&) = delete;
  StagedDir& operator=(const StagedDir&) = delete;
  const fs::path& path() const { return stage_; }
  // "run/", "./run" and "run" are the same directory; "." is the current one
  static fs::path normalized(const fs::path& p) {
    fs::path n = fs::absolute(p).lexically_normal();
    if (!n.has_filename()) n = n.parent_path();
    return n;
  }
  void commit() {
    const fs::path old = final_.string() + fmt::format(".old-{}", ::getpid());
    std::error_code ec;
    if (fs::exists(final_)) fs::rename(final_, old);
    fs::rename(stage_, final_);
    committed_ = true;
    fs::remove_all(old, ec);
  }

 private:
  fs::path final_;
  fs::path stage_;
  bool committed_ = false;
};

}  // namespace

void write_file_atomically(const fs::path& out, const std::string& text) {
  // a temporary file beside the final one, so that the rename stays on one file system
  const fs::path tmp = out.string() + fmt::format(".partial-{}", ::getpid());
  {
    std::ofstream f(tmp, std::ios::binary);
    f << text;
    f.close();
    if (!f) {
      std::error_code ec;
      fs::remove(tmp, ec);
      throw std::runtime_error("cannot write " + out.string());
    }
  }
  std::error_code ec;
  fs::rename(tmp, out, ec);
  if (ec) {
    fs::remove(tmp, ec);
    throw std::runtime_error("cannot write " + out.string());
  }
}

RunResult run_scenario(const ScenarioDef& scenario, const RunOptions& opt) {
  const auto t0 = std::chrono::steady_clock::now();
  auto model = std::make_shared<const Model>(scenario);
  Simulation sim(model, opt.threads);
  StagedDir dir(opt.out_dir);

  // formatted and written on the writer's own thread
  std::optional<TrajectoryWriter> traj;
  if (opt.write_trajectories)
    traj.emplace(dir.path() / (opt.gzip_trajectories ? "trajectories.csv.gz" : "trajectories.csv"),
                 opt.gzip_trajectories);
  std::optional<ReplayRecorder> replay;
  if (opt.write_replay)
    replay.emplace(scenario.params.simulation.dt, scenario.params.output.replay_interval,
                   replay_extent(geometry_to_json(scenario)));
  RunResult res;
  std::vector<Row> rows;
  // the macroscopic observer sees each step's rows, queues and releases (macro.hpp)
  const Params& P = scenario.params;
  const auto entrances = static_cast<std::size_t>(model->geometry.branch_count());
  MacroObserver macro(macro_layout(*model), P.output.macro_interval, P.simulation.dt, entrances);
  std::vector<MacroVehicle> seen;
  std::vector<int> queues(entrances, 0);
  std::size_t due = sim.due();
  const double duration = scenario.params.simulation.duration;
  double next_progress = 0.0;
  while (!sim.finished()) {
    if (opt.cancel && opt.cancel->load()) {
      res.cancelled = true;
      break;
    }
    const double t = sim.time();
    const std::int64_t step = sim.state().step;
    sim.step(rows);
    if (replay) replay->record(step, rows);
    if (traj) traj->write(t, rows);
    seen.clear();
    for (const Row& r : rows) seen.push_back({r.id, r.x, r.y, r.v});
    for (std::size_t k = 0; k < entrances; ++k) queues[k] = static_cast<int>(sim.queue_length(k));
    MacroFrame frame;
    frame.t = t;
    frame.vehicles = seen;
    frame.queues = queues;
    frame.released = static_cast<int>(sim.due() - due);
    frame.exited = static_cast<int>(rows.size() - sim.state().size());  // removal is the step's last stage
    due = sim.due();
    macro.observe(frame);
    if (opt.progress && sim.time() >= next_progress) {
      opt.progress(sim.time(), duration, sim.state().size());
      next_progress = sim.time() + 1.0;
    }
  }
  if (res.cancelled) return res;  // the staged directory is removed (the writer stops unclosed)
  if (traj) traj->close();
  sim.finalize();
  {
    const WorldState& ws = sim.state();
    seen.clear();
    for (std::size_t i = 0; i < ws.size(); ++i)
      seen.push_back({sim.trips()[static_cast<std::size_t>(ws.trip[i])].id, ws.x[i], ws.y[i], ws.v[i]});
    macro.finish(sim.time(), seen);
  }
  write_text(dir.path() / "macro.csv", macro_csv(macro.samples(), macro.layout().detector_angles.size(), entrances));

  // trips.csv
  std::string trips =
      "id,origin,destination,release_time,exit_time,exit_branch,travel_time,distance,alpha,"
      "corridor_violation_steps,offroad_steps,entered_time,queued,lateral,missed_exits\n";
  for (const Trip& t : sim.trips()) {
    const double tt = std::isfinite(t.exit_time) ? t.exit_time - t.release_time : NAN;
    trips += fmt::format("{},{},{},{:.3f},{},{},{},{:.3f},{:.6f},{},{},{},{:.3f},{:.3f},{}\n", t.id,
                         t.origin, t.destination, t.release_time, fmt_opt(t.exit_time),
                         t.exit_branch >= 0 ? std::to_string(t.exit_branch) : "", fmt_opt(tt),
                         t.distance, t.alpha, t.corridor_violations, t.offroad_steps,
                         fmt_opt(t.entered_time), t.queued, t.lateral, t.missed_exits);
    res.exited += t.exit_branch >= 0;
  }
  write_text(dir.path() / "trips.csv", trips);
  write_text(dir.path() / "geometry.json", geometry_to_json(scenario).dump(2) + "\n");
  write_text(dir.path() / "corridors.json", corridors_json(*model).dump() + "\n");

  const auto t1 = std::chrono::steady_clock::now();
  res.audit = sim.audit();
  res.wall_seconds = std::chrono::duration<double>(t1 - t0).count();
  res.simulated_seconds = sim.time();
  res.trips = static_cast<std::int64_t>(sim.trips().size());
  nlohmann::json s;
  s["lanefree_version"] = kVersion;
  s["scenario"] = scenario.name;
  s["scenario_file"] = scenario.source_path;
  s["seed"] = scenario.params.simulation.seed;
  s["simulated_time_s"] = res.simulated_seconds;
  s["trips"] = res.trips;
  s["exited"] = res.exited;
  s["audit"] = audit_to_json(res.audit);
  // how the run ended, and how long the network took to empty after the last release
  {
    const DemandDef& dem = scenario.demand;
    const bool empty = sim.due() == sim.trips().size() && sim.state().size() == 0 && sim.queued() == 0;
    const double t_end = sim.time();
    const bool drain_hit =
        !empty && dem.generate && t_end >= dem.last_release + dem.generate->drain_limit - 1e-9;
    std::string ended_by = "duration";
    if (empty) {
      ended_by = "empty";
    } else if (drain_hit) {
      ended_by = "drain_limit";
    } else if (P.simulation.stop_on_collision && res.audit.collision_events > 0 &&
               t_end < P.simulation.duration - 1e-9) {
      ended_by = "collision";
    }
    nlohmann::json d;
    d["ended_by"] = ended_by;
    d["last_release_s"] = dem.last_release;
    d["drain_limit_s"] = dem.generate ? nlohmann::json(dem.generate->drain_limit) : nlohmann::json(nullptr);
    d["drain_limit_hit"] = drain_hit;
    d["drain_time_s"] = empty ? nlohmann::json(std::max(0.0, t_end - dem.last_release)) : nlohmann::json(nullptr);
    d["on_network_at_end"] = sim.state().size();
    d["queued_at_end"] = sim.queued();
    s["drain"] = d;
  }
  s["macro"] = macro_summary(macro.samples(), P.output.macro_interval);
  s["interaction_cutoff_m"] = model->interaction_cutoff;
  s["coordination"] = coordination_json(P);
  s["parameters"] = scenario_to_json(scenario);
  // D48: the parameters above that the loader derived from the geometry
  nlohmann::json derived = nlohmann::json::object();
  for (const DerivedSetting& d : scenario.derived)
    derived[d.key] = {{"value", d.value}, {"unit", d.unit}, {"rule", d.rule}};
  s["derived_parameters"] = std::move(derived);
  res.summary = s;
  // wall time is the one non-deterministic value: kept apart so that the rest compares byte for byte
  nlohmann::json out = s;
  out["timing"] = {{"wall_time_s", res.wall_seconds},
                   {"threads", sim.threads()},
                   {"real_time_factor", res.wall_seconds > 0 ? res.simulated_seconds / res.wall_seconds : 0.0}};
  write_text(dir.path() / "summary.json", out.dump(2) + "\n");
  if (replay) {
    ReplayInfo info{scenario.name, kVersion, geometry_to_json(scenario), {}, std::nullopt};
    for (const Trip& t : sim.trips()) info.trips.push_back({t.origin, t.destination});
    if (fs::exists(dir.path() / "macro.csv")) info.macro = read_macro_csv(dir.path() / "macro.csv");
    write_text(dir.path() / "replay.html", replay_html(info, *replay));
  }
  dir.commit();
  return res;
}

}  // namespace lanefree
