// lanefree command-line interface: run, check, replay, generate, params.
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <charconv>
#include <cmath>
#include <csignal>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <limits>
#include <optional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <fmt/format.h>

#include "lanefree/generator.hpp"
#include "lanefree/param_registry.hpp"
#include "lanefree/parallel.hpp"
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

// A whole number in [0, max] written in decimal digits only
std::optional<std::uint64_t> parse_count(const std::string& s, std::uint64_t max) {
  std::uint64_t v = 0;
  const char* end = s.data() + s.size();
  const auto [p, ec] = std::from_chars(s.data(), end, v);
  if (s.empty() || s.front() == '+' || ec != std::errc() || p != end || v > max)
    return std::nullopt;
  return v;
}

// A finite decimal number, nothing after it
std::optional<double> parse_number(const std::string& s) {
  double v = 0.0;
  const char* end = s.data() + s.size();
  const auto [p, ec] = std::from_chars(s.data(), end, v);
  if (s.empty() || ec != std::errc() || p != end || !std::isfinite(v)) return std::nullopt;
  return v;
}

struct GenerateArgs {
  std::string seed = "1";
  std::string out;
  std::optional<std::string> name;
  std::optional<std::string> demand;
  std::optional<std::string> duration;
};

// `lanefree generate`: every argument is checked before anything is written
int run_generate(const GenerateArgs& a) {
  auto bad = [](const std::string& what) {
    std::cerr << "error: " << what << "\n";
    return kExitBadInput;
  };
  // the range of simulation.seed, so that the same number can be given to `run --seed`
  constexpr auto kSeedMax = static_cast<std::uint64_t>(std::numeric_limits<std::int64_t>::max());
  const std::optional<std::uint64_t> seed = parse_count(a.seed, kSeedMax);
  if (!seed)
    return bad(fmt::format("--seed: expected an integer in [0, {}], got {}", kSeedMax, a.seed));
  const std::string name = a.name.value_or(fmt::format("generated-{}", *seed));
  const bool name_ok = !name.empty() && std::none_of(name.begin(), name.end(), [](char c) {
    const auto u = static_cast<unsigned char>(c);
    return u < 0x20U || u == 0x7FU || c == '"' || c == '\\';
  });
  if (!name_ok)
    return bad(fmt::format(
        "--name: expected a non-empty name without quotes, backslashes or control characters, "
        "got \"{}\"",
        name));
  double demand = 0.0;
  if (a.demand) {
    const std::optional<double> d = parse_number(*a.demand);
    if (!d || *d < 0.0)
      return bad(
          fmt::format("--demand: expected vehicles a minute, a number >= 0, got {}", *a.demand));
    demand = *d;
  }
  double duration = 0.0;
  if (a.duration) {
    if (demand <= 0.0) return bad("--duration: expected only with a --demand > 0, got no demand");
    // at most a day: the generated demand is cut into 60 s intervals, one entry each
    constexpr double kMaxDuration = 86400.0;
    const std::optional<double> d = parse_number(*a.duration);
    if (!d || *d <= 0.0 || *d > kMaxDuration)
      return bad(fmt::format("--duration: expected s, a number in (0, {}], got {}", kMaxDuration,
                             *a.duration));
    duration = *d;
  } else if (demand > 0.0) {
    duration = 1200.0;
  }
  // the loader's bound on demand.generate.total, which is this rounded
  constexpr double kMaxVehicles = 1e6;
  const double vehicles = demand * duration / 60.0;
  if (vehicles >= kMaxVehicles + 0.5)
    return bad(fmt::format(
        "--demand: expected at most {} vehicles in all (--demand x --duration / 60 s), got {:.0f}",
        kMaxVehicles, vehicles));
  if (!a.out.empty()) {
    const std::filesystem::path out(a.out);
    const std::filesystem::path dir =
        out.has_parent_path() ? out.parent_path() : std::filesystem::path(".");
    std::error_code ec;
    if (!std::filesystem::is_directory(dir, ec) || std::filesystem::is_directory(out, ec) ||
        !out.has_filename())
      return bad(fmt::format("--out: expected a file in an existing directory, got {}", a.out));
  }

  const lanefree::GeometryDef g = lanefree::generate_roundabout(*seed);
  const std::string text = lanefree::roundabout_toml(name, g, *seed, demand, duration);
  if (a.out.empty()) {
    std::fwrite(text.data(), 1, text.size(), stdout);
    return 0;
  }
  try {
    lanefree::write_file_atomically(a.out, text);
  } catch (const std::exception& e) {
    std::cerr << "error: " << e.what() << "\n";
    return 1;
  }
  // the radii as the file holds them (roundabout_toml writes them to 0.1 m)
  fmt::print("{}: scenario '{}': {} branches, ring {:.1f} m to {:.1f} m{}\n", a.out, name,
             g.branches.size(), g.inner_radius, g.outer_radius,
             demand > 0.0 ? fmt::format(", {} vehicles a minute for {} s", demand, duration)
                          : std::string());
  return 0;
}

// --profile NAME as the override method="NAME"; false (after one line on stderr)
// for an unknown name
bool add_profile(const std::string& profile, std::vector<std::string>& sets) {
  if (profile.empty()) return true;
  const auto names = lanefree::method_names();
  if (std::find(names.begin(), names.end(), profile) == names.end()) {
    std::string known;
    for (std::string_view n : names) known += fmt::format("{}{}", known.empty() ? "" : " or ", n);
    std::cerr << fmt::format("error: --profile: expected {}, got {}\n", known, profile);
    return false;
  }
  sets.push_back(fmt::format("method=\"{}\"", profile));
  return true;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"lanefree: automated vehicles on lane-free roundabouts (Naderi, Papageorgiou et al.)"};
  app.set_version_flag("--version", std::string("lanefree ") + lanefree::kVersion);
  app.require_subcommand(1);
  // a bad command line is one line on stderr, like every other bad input
  app.failure_message([](const CLI::App*, const CLI::Error& e) {
    return fmt::format("error: {} (see --help)\n", e.what());
  });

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
  std::string profile;
  run->add_option("--profile", profile,
                  "the method: lanefree (default) or paper (every extension off; --set wins over it)");
  run->add_flag("--quiet", quiet, "no progress and no audit print-out");
  run->add_flag("--strict", strict, "exit with code 3 when the audit fails");
  run->add_flag("--no-trajectories", no_traj, "do not write trajectories.csv");
  bool no_replay = false;
  run->add_flag("--no-replay", no_replay, "do not write replay.html");
  int threads = lanefree::hardware_threads();
  run->add_option("--threads", threads,
                  "worker threads for the per-vehicle stages (default: the machine's cores); "
                  "the outputs are the same at every count")
      ->check(CLI::Range(1, 256));
  bool gzip = false;
  run->add_flag("--gzip", gzip, "write trajectories.csv.gz (gzip, the same columns) instead of trajectories.csv");

  std::string check_path;
  std::vector<std::string> check_sets;
  auto* check = app.add_subcommand("check", "validate a scenario file and describe it");
  check->add_option("scenario", check_path, "scenario file (TOML)")->required();
  check->add_option("--set", check_sets, "override a parameter: dotted.key=value (repeatable)")->allow_extra_args(false);
  std::string check_profile;
  check->add_option("--profile", check_profile, "the method: lanefree (default) or paper");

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

  bool params_json = false;
  bool params_markdown = false;
  auto* params = app.add_subcommand(
      "params", "list every parameter with its unit, range, default and meaning");
  params->add_flag("--json", params_json, "as a JSON array of objects");
  params->add_flag("--markdown", params_markdown, "as the table of docs/parameters.md");

  GenerateArgs gen;
  auto* generate = app.add_subcommand(
      "generate",
      "write a roundabout drawn from a seed inside the supported envelope (docs/envelope.md)");
  generate
      ->add_option("--seed", gen.seed,
                   "seed of the draw, an integer >= 0 (default 1): same seed, same file")
      ->type_name("N");
  generate->add_option("--out", gen.out, "scenario file to write (default: standard output)")
      ->type_name("FILE");
  generate->add_option("--name", gen.name, "scenario name (default generated-<seed>)")
      ->type_name("NAME");
  generate
      ->add_option(
          "--demand", gen.demand,
          "add a generated demand of this many vehicles a minute, OD weights entry width x exit "
          "width (default 0: no demand)")
      ->type_name("VEH_PER_MIN");
  generate
      ->add_option("--duration", gen.duration,
                   "s over which the --demand is released (default 1200)")
      ->type_name("S");

  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int rc = app.exit(e);
    return rc == 0 ? 0 : kExitBadInput;
  }

  if (check->parsed()) {
    if (!add_profile(check_profile, check_sets)) return kExitBadInput;
    try {
      const lanefree::ScenarioDef sc = lanefree::load_scenario(check_path, check_sets);
      const lanefree::Model m(sc);
      int kinds[3] = {0, 0, 0};
      int looping = 0, on_arc = 0;  // short ODs that loop in (D37, D47), that take the exit arc (D67)
      for (const auto& c : m.corridors) {
        ++kinds[static_cast<int>(c.kind)];
        if (c.kind == lanefree::OdKind::NextBranch) {
          looping += c.loops;
          on_arc += c.exit_arc;
        }
      }
      fmt::print("{}: ok\n  scenario '{}': {} branches, {} ODs ({} visible, {} next-branch, {} invisible)\n",
                 check_path, sc.name, m.geometry.branch_count(), m.corridors.size(), kinds[0], kinds[1], kinds[2]);
      fmt::print("  ring {} m to {} m, vehicles {}, dt {} s, duration {:.6g} s\n", sc.geometry.inner_radius,
                 sc.geometry.outer_radius, sc.demand.vehicles.size(), sc.params.simulation.dt,
                 sc.params.simulation.duration);
      for (const lanefree::DerivedSetting& d : sc.derived)
        fmt::print("  derived {} = {:.6g} {} ({})\n", d.key, d.value, d.unit, d.rule);
      if (m.offsets.turn_radius > 0.0)
        fmt::print("  planned turn radius {:.2f} m (vehicle.length / tan(corridor.loop_steer_share * "
                   "vehicle.delta_max_deg); loops and chords tighter than it are not planned, D52, D54)\n",
                   m.offsets.turn_radius);
      if (kinds[1] > 0)
        fmt::print("  short ODs: {} loop in to their exit (D37, D47), {} take its exit arc (D67), {} (27) alone\n",
                   looping, on_arc, kinds[1] - looping - on_arc);
      if (sc.method != "lanefree")
        fmt::print("  method {}: {} keys set by its profile (lanefree params)\n", sc.method,
                   lanefree::method_settings(sc.method).size());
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

  if (generate->parsed()) return run_generate(gen);

  if (params->parsed()) {
    if (params_json && params_markdown) {
      std::cerr << "error: --json and --markdown: expected one of them, got both\n";
      return kExitBadInput;
    }
    if (params_json) {
      fmt::print("{}\n", lanefree::params_json().dump(2));
    } else {
      fmt::print("{}", params_markdown ? lanefree::params_markdown() : lanefree::params_text());
    }
    return 0;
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
    if (!add_profile(profile, sets)) return kExitBadInput;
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
  opt.threads = threads;
  opt.gzip_trajectories = gzip;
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
