// replay.html: quantisation of the frames, the embedded data read back, determinism,
// the replay made from a run directory, and the messages for missing or bad files.
#include "lanefree/replay.hpp"

#include <gtest/gtest.h>
#include <zlib.h>

#include <cmath>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <numbers>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "lanefree/run.hpp"
#include "lanefree/scenario_io.hpp"
#include "temp_dir.hpp"

namespace lanefree {
namespace {

namespace fs = std::filesystem;
using lanefree::testing::TempDir;
using lanefree::testing::contains;
using lanefree::testing::read_text;
using lanefree::testing::write_text;

// the JSON document embedded in replay.html
nlohmann::json embedded_data(const std::string& html) {
  const std::string open = "<script id=\"lanefree-data\" type=\"application/json\">";
  const auto b = html.find(open);
  if (b == std::string::npos) return {};
  const auto e = html.find("</script>", b);
  return nlohmann::json::parse(html.substr(b + open.size(), e - b - open.size()));
}

std::string base64_decode(const std::string& s) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    return c == '+' ? 62 : c == '/' ? 63 : -1;
  };
  std::string out;
  std::uint32_t acc = 0;
  int bits = 0;
  for (const char c : s) {
    const int v = value(c);
    if (v < 0) break;  // padding
    acc = (acc << 6) | static_cast<std::uint32_t>(v);
    bits += 6;
    if (bits >= 8) {
      bits -= 8;
      out += static_cast<char>((acc >> bits) & 0xFFU);
    }
  }
  return out;
}

// a zlib stream inflated
std::string inflated(const std::string& z, std::size_t size) {
  std::string out(size, '\0');
  uLongf n = size;
  const int rc = uncompress(reinterpret_cast<Bytef*>(out.data()), &n,
                            reinterpret_cast<const Bytef*>(z.data()), z.size());
  EXPECT_EQ(rc, Z_OK) << "not a zlib stream of " << size << " bytes";
  out.resize(n);
  return out;
}

// one typed array of the replay, as signed 64-bit values
std::vector<std::int64_t> decoded(const nlohmann::json& doc, const std::string& name) {
  const auto& a = doc.at("arrays").at(name);
  const std::string type = a.at("type").get<std::string>();
  const std::size_t size = type == "u8" ? 1 : type == "u32" ? 4 : 2;
  EXPECT_EQ(a.at("encoding"), "deflate") << name;
  const std::string bytes = inflated(base64_decode(a.at("base64").get<std::string>()),
                                     a.at("length").get<std::size_t>() * size);
  EXPECT_EQ(bytes.size(), a.at("length").get<std::size_t>() * size) << name;
  std::vector<std::int64_t> out;
  for (std::size_t i = 0; i + size <= bytes.size(); i += size) {
    std::uint64_t u = 0;
    for (std::size_t k = 0; k < size; ++k)
      u |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes[i + k])) << (8 * k);
    out.push_back(static_cast<std::int64_t>(u));
  }
  if (a.contains("delta")) {
    // each row is the change from the same vehicle's row in the frame before, modulo 2^16
    EXPECT_EQ(a.at("delta"), "vehicle") << name;
    EXPECT_EQ(size, 2U) << name;
    const auto off = decoded(doc, "offsets");
    const auto ids = decoded(doc, "id");
    std::map<std::int64_t, std::pair<std::int64_t, std::size_t>> last;  // id -> frame, row
    for (std::size_t f = 0; f + 1 < off.size(); ++f) {
      for (auto r = static_cast<std::size_t>(off[f]); r < static_cast<std::size_t>(off[f + 1]);
           ++r) {
        const auto it = last.find(ids.at(r));
        if (it != last.end() && it->second.first + 1 == static_cast<std::int64_t>(f))
          out.at(r) = (out.at(r) + out.at(it->second.second)) & 0xFFFF;
        last[ids.at(r)] = {static_cast<std::int64_t>(f), r};
      }
    }
  }
  if (type == "i16") {
    for (auto& v : out) {
      if (v >= 0x8000) v -= 0x10000;
    }
  }
  return out;
}

Row row(int id, double x, double y, double theta, double v, Phase phase = Phase::Rotating,
        bool in_corridor = true, int conflict = 0) {
  Row r{};
  r.id = id;
  r.x = x;
  r.y = y;
  r.theta = theta;
  r.v = v;
  r.phase = phase;
  r.in_corridor = in_corridor;
  r.conflict = conflict;
  r.conflict_with = -1;
  return r;
}

nlohmann::json two_branch_geometry() {
  return {{"inner_radius", 20.0},
          {"outer_radius", 35.0},
          {"dt", 0.1},
          {"vehicle", {{"length", 4.2}, {"width", 1.7}}},
          {"branches",
           {{{"name", "east"},
             {"angle_deg", 0.0},
             {"entry_width", 5.0},
             {"exit_width", 5.0},
             {"length", 50.0}},
            {{"name", "west"},
             {"angle_deg", 180.0},
             {"entry_width", 4.0},
             {"exit_width", 4.0},
             {"length", 50.0}}}}};
}

ScenarioDef etoile20() {
  return load_scenario(std::string(LANEFREE_SOURCE_DIR) + "/scenarios/etoile-20.toml");
}

// ---------------------------------------------------------------------------
// the recorder

TEST(ReplayRecorder, QuantisesToTheStoredUnits) {
  ReplayRecorder rec(0.1, 0.2, 200.0);
  EXPECT_DOUBLE_EQ(rec.position_unit_m(), 0.01);
  const std::vector<Row> rows = {
      row(3, 12.345678, -0.005, std::numbers::pi, 11.234, Phase::RingExiting, false, 2),
      row(7, -149.994999, 0.004999, -1.23456789, 0.0, Phase::EntryBranch, true, 1)};
  rec.record(0, rows);
  ASSERT_EQ(rec.frame_count(), 1U);
  ASSERT_EQ(rec.vehicle_frames(), 2U);
  EXPECT_EQ(rec.ids(), (std::vector<std::uint32_t>{3, 7}));
  EXPECT_EQ(rec.x(),
            (std::vector<std::int16_t>{1235, -14999}));  // to the cm, halves away from zero
  EXPECT_EQ(rec.y(), (std::vector<std::int16_t>{-1, 0}));
  EXPECT_EQ(rec.theta(), (std::vector<std::int16_t>{31416, -12346}));  // 1e-4 rad
  EXPECT_EQ(rec.v(), (std::vector<std::uint16_t>{1123, 0}));           // cm/s
  // phase | in_corridor << 3 | conflict << 4
  EXPECT_EQ(rec.flags(), (std::vector<std::uint8_t>{3 | 2 << 4, 0 | 8 | 1 << 4}));
}

TEST(ReplayRecorder, KeepsEveryKthStepFromStepZero) {
  ReplayRecorder rec(0.1, 0.3, 200.0);
  EXPECT_EQ(rec.interval_steps(), 3);
  const std::vector<Row> none;
  for (std::int64_t step = 0; step <= 13; ++step) {
    // one vehicle from step 4 to step 9, a second from step 6; nobody after step 9
    std::vector<Row> rows;
    if (step >= 4 && step <= 9) rows.push_back(row(0, static_cast<double>(step), 0, 0, 1));
    if (step >= 6 && step <= 9) rows.push_back(row(1, 0, static_cast<double>(step), 0, 1));
    rec.record(step, rows);
  }
  // frames at steps 0, 3, 6, 9: the first two empty, none after the last vehicle
  EXPECT_EQ(rec.frame_count(), 4U);
  EXPECT_EQ(rec.offsets(), (std::vector<std::uint32_t>{0, 0, 0, 2, 4}));
  EXPECT_EQ(rec.x(), (std::vector<std::int16_t>{600, 0, 900, 0}));
  EXPECT_EQ(rec.y(), (std::vector<std::int16_t>{0, 600, 0, 900}));
  // rows must come in time order
  ReplayRow late;
  EXPECT_THROW(rec.add(3, late), ReplayError);
  EXPECT_THROW(rec.add(10, late), ReplayError);  // not a frame step
}

TEST(ReplayRecorder, IntervalMustBeAMultipleOfDt) {
  EXPECT_THROW(ReplayRecorder(0.1, 0.25, 100.0), ReplayError);
  EXPECT_THROW(ReplayRecorder(0.1, 0.0, 100.0), ReplayError);
  EXPECT_THROW(ReplayRecorder(0.1, -0.2, 100.0), ReplayError);
  EXPECT_EQ(ReplayRecorder(0.1, 0.1, 100.0).interval_steps(), 1);
  EXPECT_EQ(ReplayRecorder(0.05, 0.15, 100.0).interval_steps(), 3);
  EXPECT_EQ(replay_interval_steps(0.1, 0.7), 7);
  EXPECT_FALSE(replay_interval_steps(0.1, 0.71));
}

TEST(ReplayRecorder, CoarserUnitForLargerNetworks) {
  EXPECT_DOUBLE_EQ(ReplayRecorder(0.1, 0.2, 327.0).position_unit_m(), 0.01);
  EXPECT_DOUBLE_EQ(ReplayRecorder(0.1, 0.2, 328.0).position_unit_m(), 0.02);
  EXPECT_DOUBLE_EQ(ReplayRecorder(0.1, 0.2, 1000.0).position_unit_m(), 0.05);
  // the Etoile network fits at 1 cm: 84 m + 65 m branches
  const double extent = replay_extent(geometry_to_json(etoile20()));
  EXPECT_GT(extent, 149.0);
  EXPECT_LT(extent, 327.0);
  ReplayRecorder rec(0.1, 0.2, 400.0);
  rec.record(0, std::vector<Row>{row(0, 400.0, -400.0, 0, 1)});
  EXPECT_EQ(rec.x().at(0), 20000);
  EXPECT_EQ(rec.y().at(0), -20000);
}

// ---------------------------------------------------------------------------
// replay.html

TEST(ReplayHtml, TemplateIsSelfContained) {
  const std::string_view t = replay_template();
  ASSERT_GT(t.size(), 1000U);
  EXPECT_EQ(t.find(kReplayDataMarker), t.rfind(kReplayDataMarker));
  EXPECT_NE(t.find(kReplayDataMarker), std::string_view::npos);
  // no server, no network, no CDN
  for (const char* ref :
       {"http:", "https:", "<link", "src=", "@import", "fetch(", "XMLHttpRequest"})
    EXPECT_FALSE(contains(t, ref)) << ref;
  EXPECT_TRUE(contains(t, "window.lanefreeReplay"));
}

TEST(ReplayHtml, DataRoundTrips) {
  ReplayRecorder rec(0.1, 0.2, replay_extent(two_branch_geometry()));
  rec.record(0, std::vector<Row>{row(1, 40.0, 2.5, std::numbers::pi, 12.0, Phase::EntryBranch)});
  rec.record(1, std::vector<Row>{row(1, 39.0, 2.5, 3.0, 12.0)});  // not a frame step
  rec.record(2, std::vector<Row>{row(1, 37.6, 2.51, -3.1, 11.5, Phase::RingEntering, false, 1),
                                 row(0, -45.25, -1.0, 0.0, 3.21, Phase::EntryBranch)});
  ReplayInfo info{"two-arm", "9.9.9", two_branch_geometry(), {{0, 1}, {1, 0}}, std::nullopt};
  const std::string html = replay_html(info, rec);
  EXPECT_FALSE(contains(html, kReplayDataMarker));
  EXPECT_EQ(html.rfind("<!DOCTYPE html>", 0), 0U);

  const nlohmann::json doc = embedded_data(html);
  ASSERT_TRUE(doc.is_object());
  EXPECT_EQ(doc.at("format"), "lanefree-replay");
  EXPECT_EQ(doc.at("format_version"), 2);
  EXPECT_EQ(doc.at("scenario"), "two-arm");
  EXPECT_EQ(doc.at("lanefree_version"), "9.9.9");
  EXPECT_EQ(doc.at("geometry"), two_branch_geometry());
  EXPECT_EQ(doc.at("trips").at("origin"), nlohmann::json({0, 1}));
  EXPECT_EQ(doc.at("trips").at("destination"), nlohmann::json({1, 0}));
  EXPECT_EQ(doc.at("frames").at("count"), 2);
  EXPECT_EQ(doc.at("frames").at("interval_steps"), 2);
  EXPECT_EQ(doc.at("frames").at("dt"), 0.1);
  EXPECT_EQ(doc.at("frames").at("vehicle_frames"), 3);
  EXPECT_EQ(doc.at("units").at("position_m"), 0.01);
  EXPECT_EQ(doc.at("phases").at(1), "ring_entering");
  EXPECT_TRUE(doc.at("macro").is_null());
  EXPECT_EQ(doc.at("arrays").at("id").at("type"), "u16");
  for (const char* k : {"x", "y", "theta", "v"})
    EXPECT_EQ(doc.at("arrays").at(k).at("delta"), "vehicle");
  for (const char* k : {"offsets", "id", "flags"})
    EXPECT_FALSE(doc.at("arrays").at(k).contains("delta"));

  EXPECT_EQ(decoded(doc, "offsets"), (std::vector<std::int64_t>{0, 1, 3}));
  EXPECT_EQ(decoded(doc, "id"), (std::vector<std::int64_t>{1, 1, 0}));
  EXPECT_EQ(decoded(doc, "x"), (std::vector<std::int64_t>{4000, 3760, -4525}));
  EXPECT_EQ(decoded(doc, "y"), (std::vector<std::int64_t>{250, 251, -100}));
  EXPECT_EQ(decoded(doc, "theta"), (std::vector<std::int64_t>{31416, -31000, 0}));
  EXPECT_EQ(decoded(doc, "v"), (std::vector<std::int64_t>{1200, 1150, 321}));
  EXPECT_EQ(decoded(doc, "flags"), (std::vector<std::int64_t>{0 | 8, 1 | 1 << 4, 0 | 8}));
}

TEST(ReplayHtml, UserTextCannotCloseTheScript) {
  nlohmann::json g = two_branch_geometry();
  g["branches"][0]["name"] = "</script><script>alert(1)</script>";
  ReplayInfo info{"<!-- x </script>", "1", g, {{0, 1}}, std::nullopt};
  const ReplayRecorder rec(0.1, 0.2, 100.0);
  const std::string html = replay_html(info, rec);
  EXPECT_FALSE(contains(html, "</script><script>alert"));
  EXPECT_FALSE(contains(html, "<!-- x"));
  const nlohmann::json doc = embedded_data(html);
  EXPECT_EQ(doc.at("scenario"), "<!-- x </script>");
  EXPECT_EQ(doc.at("geometry").at("branches").at(0).at("name"),
            "</script><script>alert(1)</script>");
  EXPECT_EQ(doc.at("frames").at("count"), 0);
}

TEST(ReplayHtml, MacroSeriesAreEmbedded) {
  ReplayMacro m{{"t", "ring_vehicles", "ring_mean_speed"}, {{0.0, 60.0}, {3.0, 5.0}, {10.5, NAN}}};
  ReplayInfo info{"m", "1", two_branch_geometry(), {}, m};
  const nlohmann::json doc = embedded_data(replay_html(info, ReplayRecorder(0.1, 0.2, 100.0)));
  EXPECT_EQ(doc.at("macro").at("columns"),
            nlohmann::json({"t", "ring_vehicles", "ring_mean_speed"}));
  EXPECT_EQ(doc.at("macro").at("values").at(1), nlohmann::json({3.0, 5.0}));
  EXPECT_EQ(doc.at("macro").at("values").at(2).at(0), 10.5);
  EXPECT_TRUE(doc.at("macro").at("values").at(2).at(1).is_null());
}

// ---------------------------------------------------------------------------
// a whole run, and the replay rebuilt from its files

class ReplayRun : public ::testing::Test {
 protected:
  fs::path run(const std::string& name, bool trajectories = true,
               const ScenarioDef& sc = etoile20()) {
    RunOptions opt;
    opt.out_dir = (dir_ / name).string();
    opt.write_trajectories = trajectories;
    run_scenario(sc, opt);
    return dir_ / name;
  }
  TempDir dir_{"lanefree-replay"};
};

TEST_F(ReplayRun, DeterministicAndIndependentOfTrajectories) {
  const fs::path a = run("a");
  const fs::path b = run("b");
  const fs::path c = run("c", false);
  const std::string html = read_text(a / "replay.html");
  ASSERT_GT(html.size(), 10000U);
  EXPECT_TRUE(html == read_text(b / "replay.html")) << "two runs gave different replays";
  EXPECT_FALSE(fs::exists(c / "trajectories.csv"));
  EXPECT_TRUE(html == read_text(c / "replay.html")) << "--no-trajectories changed the replay";

  // every frame is the rows of trajectories.csv at a multiple of 0.2 s, in file order
  const nlohmann::json doc = embedded_data(html);
  const auto offsets = decoded(doc, "offsets");
  const auto ids = decoded(doc, "id");
  const auto xs = decoded(doc, "x");
  std::istringstream traj(read_text(a / "trajectories.csv"));
  std::string line;
  std::getline(traj, line);
  std::size_t k = 0;
  double last_t = 0;
  while (std::getline(traj, line)) {
    const auto c1 = line.find(',');
    const auto c2 = line.find(',', c1 + 1);
    const auto c3 = line.find(',', c2 + 1);
    const double t = std::stod(line.substr(0, c1));
    const long step = std::lround(t / 0.1);
    if (step % 2 != 0) continue;
    last_t = t;
    ASSERT_LT(k, ids.size());
    EXPECT_EQ(ids[k], std::stoi(line.substr(c1 + 1, c2 - c1 - 1))) << line;
    EXPECT_NEAR(static_cast<double>(xs[k]) * 0.01, std::stod(line.substr(c2 + 1, c3 - c2 - 1)),
                0.005 + 1e-9)
        << line;
    const auto frame = static_cast<std::size_t>(step / 2);
    EXPECT_TRUE(static_cast<std::int64_t>(k) >= offsets[frame] &&
                static_cast<std::int64_t>(k) < offsets[frame + 1])
        << line;
    ++k;
  }
  EXPECT_EQ(k, ids.size());
  EXPECT_EQ(doc.at("frames").at("count").get<long>(), std::lround(last_t / 0.2) + 1);
}

TEST_F(ReplayRun, RebuiltFromTheRunDirectoryIsTheSameFile) {
  const fs::path a = run("a");
  const ReplayStats st = write_replay(a, dir_ / "again.html", std::nullopt);
  EXPECT_TRUE(read_text(a / "replay.html") == read_text(dir_ / "again.html"));
  EXPECT_EQ(st.bytes, read_text(a / "replay.html").size());
  EXPECT_GT(st.frames, 100U);
  EXPECT_GT(st.vehicle_frames, st.frames);

  // every other frame with --interval 0.4
  const ReplayStats half = write_replay(a, dir_ / "half.html", 0.4);
  EXPECT_EQ(half.frames, (st.frames + 1) / 2);
  EXPECT_EQ(embedded_data(read_text(dir_ / "half.html")).at("frames").at("interval_steps"), 4);

  // a run with its own interval: the rebuilt replay keeps it (summary.json)
  ScenarioDef sc = etoile20();
  sc.params.output.replay_interval = 0.5;
  const fs::path slow = run("slow", true, sc);
  EXPECT_EQ(embedded_data(read_text(slow / "replay.html")).at("frames").at("interval_steps"), 5);
  write_replay(slow, dir_ / "slow.html", std::nullopt);
  EXPECT_TRUE(read_text(slow / "replay.html") == read_text(dir_ / "slow.html"));
}

TEST_F(ReplayRun, MacroCsvIsPickedUp) {
  const fs::path a = run("a");
  write_text(a / "macro.csv", "t,ring_vehicles,ring_mean_speed\n0,0,\n60,12,9.5\n");
  write_replay(a, a / "replay.html", std::nullopt);
  const nlohmann::json doc = embedded_data(read_text(a / "replay.html"));
  EXPECT_EQ(doc.at("macro").at("columns").at(1), "ring_vehicles");
  EXPECT_EQ(doc.at("macro").at("values").at(0), nlohmann::json({0.0, 60.0}));
  EXPECT_TRUE(doc.at("macro").at("values").at(2).at(0).is_null());
  EXPECT_EQ(doc.at("macro").at("values").at(2).at(1), 9.5);
}

// ---------------------------------------------------------------------------
// missing and malformed files: one message naming file, line and what was expected; no output

class ReplayErrors : public ReplayRun {
 protected:
  void SetUp() override { run_dir_ = run("r"); }

  std::string error_of() {
    const fs::path out = dir_ / "out.html";
    try {
      write_replay(run_dir_, out, std::nullopt);
    } catch (const ReplayError& e) {
      EXPECT_FALSE(fs::exists(out)) << "an output file was left behind";
      for (const auto& entry : fs::directory_iterator(dir_.path()))
        EXPECT_FALSE(contains(entry.path().filename().string(), ".partial")) << entry.path();
      return e.what();
    }
    ADD_FAILURE() << "no error";
    return {};
  }

  // replaces line `n` (1-based) of a file of the run
  void replace_line(const std::string& file, std::size_t n, const std::string& text) {
    std::istringstream in(read_text(run_dir_ / file));
    std::string out;
    std::string line;
    for (std::size_t i = 1; std::getline(in, line); ++i) out += (i == n ? text : line) + "\n";
    write_text(run_dir_ / file, out);
  }

  fs::path run_dir_;
};

TEST_F(ReplayErrors, MissingFiles) {
  fs::remove(run_dir_ / "trajectories.csv");
  std::string e = error_of();
  EXPECT_TRUE(contains(e, "trajectories.csv: no such file")) << e;
  EXPECT_TRUE(contains(e, "--no-trajectories")) << e;
  fs::remove(run_dir_ / "trips.csv");
  e = error_of();
  EXPECT_TRUE(contains(e, "trips.csv: no such file")) << e;
  fs::remove(run_dir_ / "geometry.json");
  e = error_of();
  EXPECT_TRUE(contains(e, "geometry.json: no such file")) << e;
  run_dir_ = dir_ / "nowhere";
  EXPECT_TRUE(contains(error_of(), "nowhere: expected a run directory"));
}

TEST_F(ReplayErrors, BadTrajectories) {
  const std::string original = read_text(run_dir_ / "trajectories.csv");
  // line 2 is the first vehicle at t = 0, a frame; columns t,id,x,y,theta,v,F,delta,phase,...
  ASSERT_EQ(original.substr(original.find('\n') + 1, 6), "0.000,");
  auto with_field = [&](std::size_t column, const std::string& value) {
    write_text(run_dir_ / "trajectories.csv", original);
    std::istringstream in(original);
    std::string header;
    std::string line;
    std::getline(in, header);
    std::getline(in, line);
    std::size_t b = 0;
    for (std::size_t c = 0; c < column; ++c) b = line.find(',', b) + 1;
    const std::size_t e = line.find(',', b);
    replace_line("trajectories.csv", 2, line.substr(0, b) + value + line.substr(e));
  };
  const std::string file = (run_dir_ / "trajectories.csv").string();
  with_field(2, "abc");
  EXPECT_EQ(error_of(), file + ":2: column 'x': expected a number, got \"abc\"");
  with_field(8, "flying");
  EXPECT_TRUE(contains(error_of(), ":2: column 'phase': expected entry_branch, ring_entering"));
  with_field(1, "99");
  EXPECT_TRUE(contains(error_of(), ":2: column 'id': expected an integer in [0, 19], got \"99\""));
  with_field(10, "2");
  EXPECT_TRUE(
      contains(error_of(), ":2: column 'in_corridor': expected an integer in [0, 1], got \"2\""));
  with_field(0, "0.050");
  EXPECT_TRUE(
      contains(error_of(), ":2: column 't': expected a time >= 0 that is a multiple of dt"));
  with_field(0, "-5.000");
  EXPECT_TRUE(contains(error_of(), ":2: column 't'"));
  write_text(run_dir_ / "trajectories.csv", original);
  replace_line("trajectories.csv", 5, "0.000,0,1.0,1.0");
  EXPECT_TRUE(contains(error_of(), file + ":5: expected 15 fields as in the header, got 4"));
  replace_line(
      "trajectories.csv", 1,
      "t,id,x,why,theta,v,F,delta,phase,s_d,in_corridor,offroad,v_desired,conflict,conflict_with");
  EXPECT_TRUE(contains(error_of(), file + ":1: expected a column 'y' in the header"));
  write_text(run_dir_ / "trajectories.csv", "");
  EXPECT_TRUE(contains(error_of(), file + ": expected a header line, got an empty file"));
}

TEST_F(ReplayErrors, RowsOutOfTimeOrder) {
  // the last row moved to the top, after the header
  std::istringstream in(read_text(run_dir_ / "trajectories.csv"));
  std::vector<std::string> lines;
  for (std::string l; std::getline(in, l);) lines.push_back(l);
  std::string text = lines[0] + "\n" + lines[1] + "\n" + lines.back() + "\n";
  for (std::size_t i = 2; i + 1 < lines.size(); ++i) text += lines[i] + "\n";
  write_text(run_dir_ / "trajectories.csv", text);
  EXPECT_TRUE(contains(error_of(), "trajectories.csv:4: column 't': expected a time >="));
}

TEST_F(ReplayErrors, BadTripsAndGeometry) {
  replace_line("trips.csv", 3, "1,0,12,0.000,,,,,,,,,,,");
  EXPECT_TRUE(contains(
      error_of(), "trips.csv:3: column 'destination': expected an integer in [0, 11], got \"12\""));
  replace_line("trips.csv", 3, "5,0,1,0.000,,,,,,,,,,,");
  EXPECT_TRUE(contains(error_of(), "trips.csv:3: column 'id': expected 1 (trips in id order)"));

  const std::string geometry = read_text(run_dir_ / "geometry.json");
  write_text(run_dir_ / "geometry.json", "{\n  \"dt\": 0.1,\n  oops\n}\n");
  EXPECT_TRUE(contains(error_of(), "geometry.json:3: expected JSON")) << error_of();
  auto g = nlohmann::json::parse(geometry);
  g["branches"][2].erase("exit_width");
  write_text(run_dir_ / "geometry.json", g.dump(2));
  EXPECT_TRUE(
      contains(error_of(), "geometry.json: key 'branches[2].exit_width': expected a number > 0"));
  g = nlohmann::json::parse(geometry);
  g["dt"] = "fast";
  write_text(run_dir_ / "geometry.json", g.dump(2));
  EXPECT_TRUE(contains(error_of(), "geometry.json: key 'dt': expected a number > 0"));
}

TEST_F(ReplayErrors, BadMacroAndInterval) {
  write_text(run_dir_ / "macro.csv", "t,ring_vehicles\n0,1\n60,many\n");
  EXPECT_TRUE(contains(
      error_of(),
      "macro.csv:3: column 'ring_vehicles': expected a number or an empty field, got \"many\""));
  fs::remove(run_dir_ / "macro.csv");
  try {
    write_replay(run_dir_, dir_ / "out.html", 0.25);
    ADD_FAILURE() << "no error for --interval 0.25";
  } catch (const ReplayError& e) {
    EXPECT_TRUE(contains(e.what(), "--interval: expected a positive multiple of dt = 0.1"))
        << e.what();
  }
  EXPECT_FALSE(fs::exists(dir_ / "out.html"));
}

TEST_F(ReplayErrors, FailureKeepsAnExistingOutput) {
  write_text(dir_ / "out.html", "previous");
  replace_line("trajectories.csv", 2, "x");
  EXPECT_THROW(write_replay(run_dir_, dir_ / "out.html", std::nullopt), ReplayError);
  EXPECT_EQ(read_text(dir_ / "out.html"), "previous");
}

}  // namespace
}  // namespace lanefree
