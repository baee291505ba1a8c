// lanefree command-line interface: run, check, replay.
#include <unistd.h>

#include <atomic>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "lanefree/replay.hpp"
#include "lanefree/run.hpp"
#include "lanefree/scenario_io.hpp"
#include "lanefree/simulation.hpp"
#include "lanefree/version.hpp"

namespace {

// the only process-wide state: set by SIGINT/SIGTERM so a run can abandon its staged files
std::atomic<bool> g_cancel{false};
void on_signal(int) { g_cancel.store(true); }

constexpr int kExitBadInput = 2;
constexpr int kExitAuditFailed = 3;

void print_audit(const lanefree::RunResult& r, const std::string& out_dir, bool replay) {
  const lanefree::Audit& a = r.audit;
  fmt::print("{}\n", lanefree::audit_line(a));
  fmt::print("  hard: trips {} exited {} unfinished {} wrong exits {}, numerical issues {}\n",
             r.trips, r.exited, a.unfinished, a.wrong_exits, a.numerical_issues);
  fmt::print(
      "        collisions {} (pair-steps {}), body off road {} (max depth {:.3f} m), "
      "wrong way {} vehicle-steps\n",
      a.collision_events, a.collision_steps, a.offroad_steps, a.max_offroad_depth,
      a.wrong_way_steps);
  fmt::print("  soft: corridor {}, orientation beyond Theta {} vehicle-steps, missed exits {}\n",
             a.corridor_violations, a.dev_beyond_theta, a.missed_exits);
  fmt::print("  speed range [{:.2f}, {:.2f}] m/s\n", std::isfinite(a.min_speed) ? a.min_speed : 0.0,
             a.max_speed);
  fmt::print("  limit hits: accel {} steer {} speed-cap {}; boundary active {} crossed {}\n", a.accel_limit_hits,
             a.steer_limit_hits, a.speed_cap_hits, a.boundary_active, a.bounds_crossed);
  fmt::print("simulated {:.1f} s in {:.2f} s wall ({:.1f}x real time)\n", r.simulated_seconds, r.wall_seconds,
             r.wall_seconds > 0 ? r.simulated_seconds / r.wall_seconds : 0.0);
  if (r.summary.contains("drain")) {
    const auto& d = r.summary["drain"];
    const std::string how = d["ended_by"].get<std::string>();
    if (how == "empty") {
      fmt::print("ended: network empty {:.1f} s after the last release (t = {:.1f} s)\n",
                 d["drain_time_s"].get<double>(), r.simulated_seconds);
    } else {
      fmt::print("ended: {} at t = {:.1f} s with {} vehicles on the network and {} queued\n",
                 how == "drain_limit" ? "DRAIN LIMIT HIT" : how, r.simulated_seconds,
                 d["on_network_at_end"].get<std::int64_t>(), d["queued_at_end"].get<std::int64_t>());
    }
  }
  fmt::print("outputs: {}/ (trajectories.csv trips.csv macro.csv geometry.json corridors.json summary.json{})\n",
             out_dir, replay ? " replay.html" : "");
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"lanefree: automated vehicles on lane-free roundabouts (Naderi, Papageorgiou et al.)"};
  app.set_version_flag("--version", std::string("lanefree ") + lanefree::kVersion);
  app.require_subcommand(1);

  std::string scenario_path;
  std::string out_dir;
  std::vector<std::string> sets;
  std::string seed;
  bool quiet = false;
  bool strict = false;
  bool no_traj = false;
  auto* run = app.add_subcommand("run", "run a scenario and write its run directory");
  run->add_option("scenario", scenario_path, "scenario file (TOML)")->required();
  run->add_option("--out", out_dir, "run directory (default runs/<scenario name>)");
  run->add_option("--seed", seed, "override simulation.seed");
  run->add_option("--set", sets, "override a parameter: dotted.key=value (repeatable)")->allow_extra_args(false);
  run->add_flag("--quiet", quiet, "no progress and no audit print-out");
  run->add_flag("--strict", strict, "exit with code 3 when the audit fails");
  run->add_flag("--no-trajectories", no_traj, "do not write trajectories.csv");
  bool no_replay = false;
  run->add_flag("--no-replay", no_replay, "do not write replay.html");

  std::string check_path;
  std::vector<std::string> check_sets;
  auto* check = app.add_subcommand("check", "validate a scenario file and describe it");
  check->add_option("scenario", check_path, "scenario file (TOML)")->required();
  check->add_option("--set", check_sets, "override a parameter: dotted.key=value (repeatable)")->allow_extra_args(false);

  std::string replay_dir;
  std::string replay_out;
  std::optional<double> replay_interval;
  auto* replay = app.add_subcommand("replay", "write replay.html for an existing run directory");
  replay
      ->add_option("dir", replay_dir, "run directory (geometry.json, trips.csv, trajectories.csv)")
      ->required();
  replay->add_option("--out", replay_out, "output file (default DIR/replay.html)");
  replay->add_option(
      "--interval", replay_interval,
      "s between frames, a multiple of dt (default: the run's output.replay_interval)");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kExitBadInput;
  }

  if (check->parsed()) {
    try {
      const lanefree::ScenarioDef sc = lanefree::load_scenario(check_path, check_sets);
      const lanefree::Model m(sc);
      int kinds[3] = {0, 0, 0};
      for (const auto& c : m.corridors) ++kinds[static_cast<int>(c.kind)];
      fmt::print("{}: ok\n  scenario '{}': {} branches, {} ODs ({} visible, {} next-branch, {} invisible)\n",
                 check_path, sc.name, m.geometry.branch_count(), m.corridors.size(), kinds[0], kinds[1], kinds[2]);
      fmt::print("  ring {} m to {} m, vehicles {}, dt {} s, duration {:.6g} s\n", sc.geometry.inner_radius,
                 sc.geometry.outer_radius, sc.demand.vehicles.size(), sc.params.simulation.dt,
                 sc.params.simulation.duration);
      if (sc.demand.generate) {
        fmt::print("  generated {} of them over {:.6g} s (last release {:.1f} s), drain limit {:.6g} s\n",
                   sc.demand.vehicles.size() - sc.demand.explicit_count, sc.demand.generate->duration,
                   sc.demand.last_release, sc.demand.generate->drain_limit);
      }
      return 0;
    } catch (const lanefree::ScenarioError& e) {
      std::cerr << "error: " << e.what() << "\n";
      return kExitBadInput;
    }
  }

  if (replay->parsed()) {
    const std::string out = replay_out.empty()
                                ? (std::filesystem::path(replay_dir) / "replay.html").string()
                                : replay_out;
    try {
      const lanefree::ReplayStats st = lanefree::write_replay(replay_dir, out, replay_interval);
      fmt::print("{}: {} frames, {} vehicle-frames, {:.1f} MB\n", out, st.frames, st.vehicle_frames,
                 static_cast<double>(st.bytes) / 1e6);
      return 0;
    } catch (const lanefree::ReplayError& e) {
      std::cerr << "error: " << e.what() << "\n";
      return kExitBadInput;
    } catch (const std::exception& e) {
      std::cerr << "error: " << e.what() << "\n";
      return 1;
    }
  }

  lanefree::ScenarioDef sc;
  try {
    // the seed goes through the scenario checks like any --set (a bad one exits 2)
    if (!seed.empty()) {
      const bool digits = seed.find_first_not_of("0123456789") == std::string::npos;
      if (!digits || seed.size() > 19) {
        std::cerr << "error: --seed: expected an integer in [0, 9223372036854775807], got " << seed << "\n";
        return kExitBadInput;
      }
      sets.push_back("simulation.seed=" + seed);
    }
    sc = lanefree::load_scenario(scenario_path, sets);
  } catch (const lanefree::ScenarioError& e) {
    std::cerr << "error: " << e.what() << "\n";
    return kExitBadInput;
  }
  if (out_dir.empty()) out_dir = "runs/" + sc.name;

  std::signal(SIGINT, on_signal);
  std::signal(SIGTERM, on_signal);
  lanefree::RunOptions opt;
  opt.out_dir = out_dir;
  opt.cancel = &g_cancel;
  opt.write_trajectories = !no_traj;
  opt.write_replay = !no_replay;
  const bool tty = ::isatty(STDERR_FILENO) != 0;
  double last_line = -1e9;
  if (!quiet) {
    opt.progress = [&](double t, double duration, size_t n) {
      if (tty) {
        const int width = 40;
        const int filled = static_cast<int>(width * std::min(1.0, t / duration));
        fmt::print(stderr, "\r[{}{}] {:7.1f} s  {:5} vehicles", std::string(static_cast<size_t>(filled), '#'),
                   std::string(static_cast<size_t>(width - filled), ' '), t, n);
      } else if (t - last_line >= 60.0) {
        fmt::print(stderr, "t = {:.0f} s, {} vehicles on the network\n", t, n);
        last_line = t;
      }
    };
  }
  lanefree::RunResult res;
  try {
    res = lanefree::run_scenario(sc, opt);
  } catch (const std::exception& e) {
    std::cerr << "\nerror: " << e.what() << "\n";
    return 1;
  }
  if (tty && !quiet) fmt::print(stderr, "\n");
  if (res.cancelled) {
    std::cerr << "interrupted: nothing written to " << out_dir << "\n";
    return 130;
  }
  if (!quiet) print_audit(res, out_dir, !no_replay);
  if (strict && !lanefree::audit_passed(res.audit)) return kExitAuditFailed;
  return 0;
}
