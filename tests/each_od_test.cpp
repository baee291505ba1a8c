// The foundation scenario: every one of the 144 Etoile ODs driven by a lone
// vehicle (scenarios/etoile-each-od.toml), run in-process, and the physical bar
// checked from the audit, trips.csv and every row of trajectories.csv.
#include <unistd.h>

#include <gtest/gtest.h>

#include "temp_dir.hpp"

#include <cmath>
#include <filesystem>
#include <fstream>
#include <set>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "lanefree/math.hpp"
#include "lanefree/run.hpp"
#include "lanefree/scenario_io.hpp"

namespace lanefree {
namespace {

namespace fs = std::filesystem;
using lanefree::testing::TempDir;

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  std::istringstream in(s);
  while (std::getline(in, cur, sep)) out.push_back(cur);
  if (!s.empty() && s.back() == sep) out.emplace_back();
  return out;
}

std::size_t column(const std::vector<std::string>& header, const std::string& name) {
  for (std::size_t i = 0; i < header.size(); ++i)
    if (header[i] == name) return i;
  ADD_FAILURE() << "no column " << name;
  return 0;
}


// One test, so that the 8600 s of simulated time run once per ctest invocation
// (gtest_discover_tests starts a process per test).
TEST(EachOd, AllOdsPassTheAudit) {
  const TempDir dir("lanefree-each-od");
  const ScenarioDef sc = load_scenario(std::string(LANEFREE_SOURCE_DIR) + "/scenarios/etoile-each-od.toml");
  RunOptions opt;
  opt.out_dir = (dir.path() / "run").string();
  const RunResult res = run_scenario(sc, opt);
  ASSERT_FALSE(res.cancelled);
  const fs::path run = dir.path() / "run";
  const VehicleParams& vp = sc.params.vehicle;
  EXPECT_EQ(sc.params.simulation.offroad_tolerance, 0.05) << "the scenario default";

  {
    SCOPED_TRACE("audit");
    const Audit& a = res.audit;
    EXPECT_EQ(res.trips, 144);
    EXPECT_EQ(res.exited, 144);
    EXPECT_EQ(a.collision_events, 0);
    EXPECT_EQ(a.collision_steps, 0);
    EXPECT_EQ(a.offroad_steps, 0) << "max depth " << a.max_offroad_depth << " m";
    EXPECT_EQ(a.corridor_violations, 0);
    EXPECT_EQ(a.wrong_exits, 0);
    EXPECT_EQ(a.unfinished, 0);
    EXPECT_EQ(a.not_released, 0);
    EXPECT_EQ(a.numerical_issues, 0);
    EXPECT_EQ(a.dev_beyond_theta, 0);
    EXPECT_LE(a.max_speed, vp.v_max);
    EXPECT_GE(a.min_speed, 0.0);
    EXPECT_TRUE(audit_passed(a));
  }

  {
    SCOPED_TRACE("summary.json");
    std::ifstream in(run / "summary.json");
    ASSERT_TRUE(in.good());
    const auto s = nlohmann::json::parse(in);
    const auto& a = s.at("audit");
    EXPECT_TRUE(a.at("passed").get<bool>());
    EXPECT_EQ(s.at("trips").get<int>(), 144);
    EXPECT_EQ(s.at("exited").get<int>(), 144);
    for (const char* k : {"collision_events", "offroad_vehicle_steps", "corridor_violation_vehicle_steps",
                          "wrong_exits", "unfinished_trips", "not_released_trips", "numerical_issues",
                          "orientation_beyond_theta_vehicle_steps"})
      EXPECT_EQ(a.at(k).get<std::int64_t>(), 0) << k;
    EXPECT_LE(a.at("max_speed_mps").get<double>(), vp.v_max);
    EXPECT_GE(a.at("min_speed_mps").get<double>(), 0.0);
  }

  {
    SCOPED_TRACE("trips.csv");
    std::ifstream in(run / "trips.csv");
    ASSERT_TRUE(in.good());
    std::string line;
    ASSERT_TRUE(std::getline(in, line));
    const auto h = split(line, ',');
    const std::size_t c_o = column(h, "origin"), c_d = column(h, "destination"),
                      c_x = column(h, "exit_branch"), c_t = column(h, "exit_time");
    std::set<std::pair<int, int>> ods;
    int rows = 0;
    while (std::getline(in, line)) {
      const auto f = split(line, ',');
      ASSERT_EQ(f.size(), h.size()) << line;
      ++rows;
      ods.insert({std::stoi(f[c_o]), std::stoi(f[c_d])});
      EXPECT_FALSE(f[c_t].empty()) << "unfinished: " << line;
      EXPECT_EQ(f[c_x], f[c_d]) << "wrong exit: " << line;
    }
    EXPECT_EQ(rows, 144);
    EXPECT_EQ(ods.size(), 144U) << "every OD exactly once";
  }

  {
    SCOPED_TRACE("trajectories.csv");
    const double dmax = deg2rad(vp.delta_max_deg);
    std::ifstream in(run / "trajectories.csv");
    ASSERT_TRUE(in.good());
    std::string line;
    ASSERT_TRUE(std::getline(in, line));
    const auto h = split(line, ',');
    const std::size_t c_v = column(h, "v"), c_F = column(h, "F"), c_delta = column(h, "delta"),
                      c_in = column(h, "in_corridor"), c_off = column(h, "offroad");
    // v and F are printed to 6 decimals, delta to 7
    constexpr double kTol = 1e-6, kTolDelta = 1e-7;
    std::int64_t rows = 0, bad = 0;
    while (std::getline(in, line)) {
      const auto f = split(line, ',');
      if (f.size() != h.size()) {
        ADD_FAILURE() << "malformed row: " << line;
        break;
      }
      ++rows;
      const double v = std::stod(f[c_v]), F = std::stod(f[c_F]), delta = std::stod(f[c_delta]);
      const bool ok = std::isfinite(v) && std::isfinite(F) && std::isfinite(delta) && v >= -kTol &&
                      v <= vp.v_max + kTol && F >= vp.F_min - kTol && F <= vp.F_max + kTol &&
                      std::abs(delta) <= dmax + kTolDelta && f[c_in] == "1" &&
                      std::stod(f[c_off]) <= sc.params.simulation.offroad_tolerance;
      if (!ok && ++bad <= 5) ADD_FAILURE() << "row out of limits: " << line;
    }
    EXPECT_EQ(bad, 0);
    EXPECT_GT(rows, 0);
    EXPECT_EQ(rows, res.audit.vehicle_steps) << "one row per vehicle-step";
  }
}

}  // namespace
}  // namespace lanefree
