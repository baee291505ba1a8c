// Running a scenario to completion and writing its run directory atomically:
// trajectories.csv, trips.csv, geometry.json, corridors.json, summary.json,
// replay.html.
// Column and key meanings are documented in docs/outputs.md.
#pragma once

#include <array>
#include <atomic>
#include <cstdint>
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
  bool gzip_trajectories = false;  // trajectories.csv.gz instead of trajectories.csv
  int threads = 1;  // workers for the per-vehicle stages; the outputs are the same at any count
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

// The audit's verdict has two levels (docs/outputs.md, "audit"). Hard counts are
// failures of the physical bar: a collision, a body off the road, wrong-way travel
// on the ring, a wrong exit, a trip not out, a numerical issue. Soft counts are
// reported but fail nothing: a reference point outside its corridor, an
// orientation beyond its phase's Theta, a missed exit (the vehicle goes round once
// more, D39). Each count is named by its summary.json key; these functions are the
// one place the keys and the levels are spelled.
struct AuditCount {
  const char* key;
  std::int64_t count;
};
std::array<AuditCount, 6> hard_counts(const Audit& a);
std::array<AuditCount, 3> soft_counts(const Audit& a);

// The verdict: every hard count is zero (soft counts do not enter it).
bool audit_passed(const Audit& a);

// The hard counts that fail the verdict, by key (empty when it passes).
std::vector<std::string> audit_failures(const Audit& a);

// The soft counts that are non-zero, by key.
std::vector<std::string> audit_soft_findings(const Audit& a);

// The CLI's one-line verdict: "audit: PASSED", "audit: PASSED (soft: corridor 12,
// orientation beyond Theta 3 vehicle-steps)" or "audit: FAILED (hard:
// collision_events 1; soft: ...)": hard counts by key, soft counts in words.
std::string audit_line(const Audit& a);

// Runs the scenario; on success the run directory holds complete files, on
// failure or cancellation nothing is left under out_dir (a previous run there is kept).
RunResult run_scenario(const ScenarioDef& scenario, const RunOptions& options);

// Writes text to out whole or not at all: a temporary file in out's directory,
// renamed onto out (std::runtime_error "cannot write OUT" on failure, with the
// temporary removed and a previous out kept).
void write_file_atomically(const std::filesystem::path& out, const std::string& text);

nlohmann::json audit_to_json(const Audit& a);

// summary.json's `coordination` (docs/model.md, "Who knows what"): the rules of
// the run that use more than a vehicle's own sensing. `fleet_level`: a stage over
// the whole fleet's planned commands of the same step (D20, D21, D36);
// `previous_step_v2v`: a vehicle uses what a neighbour decided in the last step,
// as it would broadcast it (D19's lift, D34's give-way hold).
nlohmann::json coordination_json(const Params& p);
nlohmann::json geometry_to_json(const ScenarioDef& scenario);

}  // namespace lanefree
