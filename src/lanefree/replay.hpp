// replay.html: a self-contained animated replay of a run, for any browser.
// Frames are the Rows of every interval_steps-th step, quantised into typed
// arrays, deflated (zlib) and embedded base64 into an HTML template that is
// compiled into the binary. The layout is documented in docs/outputs.md ("replay.html").
#pragma once

#include <cstdint>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <optional>
#include <span>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "lanefree/params.hpp"
#include "lanefree/simulation.hpp"

namespace lanefree {

// what() is the whole user-facing text, e.g.
// "runs/x/trajectories.csv:12: column 'x': expected a number, got \"abc\""
struct ReplayError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// One vehicle in one frame, in the fixed-point units of trajectories.csv
// (x, y, v to 1e-6, theta to 1e-7), so that a replay made during the run and one
// made later from trajectories.csv quantise the same numbers.
struct ReplayRow {
  int id = 0;
  std::int64_t x_e6 = 0, y_e6 = 0;  // m * 1e6
  std::int64_t theta_e7 = 0;        // rad * 1e7
  std::int64_t v_e6 = 0;            // m/s * 1e6
  Phase phase = Phase::EntryBranch;
  bool in_corridor = true;
  int conflict = 0;  // 0 none, 1 cross, 2 leader
};

// The frames of a replay, quantised as they are stored in replay.html:
// x, y int16 in units of position_unit_m(), heading int16 in 1e-4 rad, speed
// uint16 in cm/s, one flags byte (phase | in_corridor << 3 | conflict << 4).
// Frame f is step f * interval_steps(); frames run from step 0 to the last
// frame with a vehicle in it.
class ReplayRecorder {
 public:
  static constexpr double kHeadingUnit = 1e-4;  // rad
  static constexpr double kSpeedUnit = 0.01;    // m/s

  // dt: s per step; interval: s between frames, a multiple of dt;
  // extent: m, bound of |x| and |y| of any reference point (picks the position unit)
  ReplayRecorder(double dt, double interval, double extent);

  // the rows of one step (the state at its start); steps between frames are ignored
  void record(std::int64_t step, std::span<const Row> rows);
  // one row; rows come in step order (ReplayError otherwise)
  void add(std::int64_t step, const ReplayRow& row);
  bool is_frame_step(std::int64_t step) const { return step % interval_steps_ == 0; }

  double dt() const { return dt_; }
  std::int64_t interval_steps() const { return interval_steps_; }
  double position_unit_m() const { return static_cast<double>(position_unit_e6_) * 1e-6; }
  std::size_t frame_count() const { return offsets_.size() - 1; }
  std::size_t vehicle_frames() const { return id_.size(); }

  // the stored arrays (offsets has frame_count() + 1 entries: frame f is rows [offsets[f],
  // offsets[f+1]))
  const std::vector<std::uint32_t>& offsets() const { return offsets_; }
  const std::vector<std::uint32_t>& ids() const { return id_; }
  const std::vector<std::int16_t>& x() const { return x_; }
  const std::vector<std::int16_t>& y() const { return y_; }
  const std::vector<std::int16_t>& theta() const { return theta_; }
  const std::vector<std::uint16_t>& v() const { return v_; }
  const std::vector<std::uint8_t>& flags() const { return flags_; }

 private:
  double dt_;
  std::int64_t interval_steps_;
  std::int64_t position_unit_e6_;  // 1e-6 m per unit of x and y
  std::vector<std::uint32_t> offsets_{0};
  std::vector<std::uint32_t> id_;
  std::vector<std::int16_t> x_, y_, theta_;
  std::vector<std::uint16_t> v_;
  std::vector<std::uint8_t> flags_;
};

struct ReplayTrip {
  int origin = 0;
  int destination = 0;
};

// macro.csv: the first column is the sample time (s), every other column a
// numeric series (empty fields are missing values, NaN)
struct ReplayMacro {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> values;  // values[c][sample]
};

// everything but the frames
struct ReplayInfo {
  std::string scenario;
  std::string lanefree_version;
  nlohmann::json geometry;  // as in geometry.json
  std::vector<ReplayTrip> trips;
  std::optional<ReplayMacro> macro;
};

// m: bound of |x|, |y| of the reference points on this network (geometry.json layout)
double replay_extent(const nlohmann::json& geometry);

// the steps between frames, or nullopt when interval is not a positive multiple of dt
std::optional<std::int64_t> replay_interval_steps(double dt, double interval);

// the HTML template compiled into the binary (src/lanefree/replay_template.html)
std::string_view replay_template();
inline constexpr std::string_view kReplayDataMarker = "@LANEFREE_REPLAY_DATA@";

// the complete replay.html
std::string replay_html(const ReplayInfo& info, const ReplayRecorder& frames);

// reads macro.csv; ReplayError naming file, line and column if it is malformed
ReplayMacro read_macro_csv(const std::filesystem::path& path);

struct ReplayStats {
  std::size_t frames = 0;
  std::size_t vehicle_frames = 0;
  std::size_t bytes = 0;
};

// `lanefree replay`: replay.html of an existing run directory, from geometry.json,
// trips.csv, trajectories.csv and macro.csv (if present). interval defaults to the
// run's output.replay_interval (summary.json), else 0.2 s. The file is written
// whole or not at all; bad or missing input throws ReplayError.
ReplayStats write_replay(const std::filesystem::path& run_dir, const std::filesystem::path& out,
                         std::optional<double> interval);

}  // namespace lanefree
