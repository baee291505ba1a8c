// Running a scenario to completion and writing its run directory atomically:
// trajectories.csv, trips.csv, geometry.json, corridors.json, summary.json,
// replay.html.
// Column and key meanings are documented in docs/outputs.md.
#pragma once

#include <atomic>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lanefree/params.hpp"
#include "lanefree/simulation.hpp"

namespace lanefree {

struct RunOptions {
  std::string out_dir;                          // final run directory
  bool write_trajectories = true;
  bool write_replay = true;  // replay.html (recorded whether or not trajectories are)
  const std::atomic<bool>* cancel = nullptr;    // set asynchronously to abandon the run
  // progress callback: (simulated time, duration, vehicles on the network)
  std::function<void(double, double, size_t)> progress;
};

struct RunResult {
  Audit audit;
  double wall_seconds = 0.0;
  double simulated_seconds = 0.0;
  std::int64_t trips = 0;
  std::int64_t exited = 0;
  nlohmann::json summary;
  bool cancelled = false;
};

// Whether the audit shows the physical bar: no collision, no body off the road,
// no reference point out of its corridor, no orientation beyond its phase's
// Theta, no wrong or missed exit, no numerical issue, every trip out.
bool audit_passed(const Audit& a);

// The counts that fail audit_passed, named as the summary.json keys (empty when it passes).
std::vector<std::string> audit_failures(const Audit& a);

// Runs the scenario; on success the run directory holds complete files, on
// failure or cancellation nothing is left under out_dir (a previous run there is kept).
RunResult run_scenario(const ScenarioDef& scenario, const RunOptions& options);

// Writes text to out whole or not at all: a temporary file in out's directory,
// renamed onto out (std::runtime_error "cannot write OUT" on failure, with the
// temporary removed and a previous out kept).
void write_file_atomically(const std::filesystem::path& out, const std::string& text);

nlohmann::json audit_to_json(const Audit& a);
nlohmann::json geometry_to_json(const ScenarioDef& scenario);

}  // namespace lanefree
