// The method profiles (decisions.md D64): `method = "paper"` (the CLI's --profile
// paper) sets every extension's switch to the paper's value over the scenario
// file's own, a --set of the same key wins over it, and the short shipped
// scenarios run to their end under it with the audit written.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lanefree/generator.hpp"
#include "lanefree/param_registry.hpp"
#include "lanefree/run.hpp"
#include "lanefree/scenario_io.hpp"
#include "lanefree/simulation.hpp"
#include "temp_dir.hpp"

namespace lanefree {
namespace {

std::string scenario(const std::string& name) {
  return std::string(LANEFREE_SOURCE_DIR) + "/scenarios/" + name;
}

// the value of a dotted key in params_to_json
nlohmann::json value_of(const Params& p, const std::string& key) {
  nlohmann::json j = params_to_json(p);
  std::size_t pos = 0;
  while (true) {
    const auto dot = key.find('.', pos);
    j = j.at(key.substr(pos, dot == std::string::npos ? std::string::npos : dot - pos));
    if (dot == std::string::npos) return j;
    pos = dot + 1;
  }
}

TEST(MethodProfile, PaperSetsEverySwitchOverTheFileAndASetWinsOverIt) {
  const auto settings = method_settings("paper");
  ASSERT_FALSE(settings.empty());
  // the rush hour file sets density.sector_jam_density = 0.025 itself
  const ScenarioDef lane = load_scenario(scenario("etoile-rush.toml"));
  ASSERT_EQ(lane.method, "lanefree");
  ASSERT_DOUBLE_EQ(lane.params.density.sector_jam_density, 0.025);
  const ScenarioDef paper = load_scenario(scenario("etoile-rush.toml"), {"method=\"paper\""});
  EXPECT_EQ(paper.method, "paper");
  for (const ProfileSetting& s : settings) {
    SCOPED_TRACE(std::string(s.key));
    EXPECT_EQ(value_of(paper.params, std::string(s.key)), nlohmann::json::parse(s.value));
  }
  EXPECT_DOUBLE_EQ(paper.params.density.sector_jam_density, 0.0);
  EXPECT_FALSE(paper.params.safety.deadlock_release);
  // repairs keep their defaults: the printed leader distance (D42), gamma3 (D11)
  EXPECT_TRUE(paper.params.safety.leader_from_rear_axle);
  EXPECT_EQ(paper.params.circular.gamma3, lane.params.circular.gamma3);
  // a --set wins over the profile, in either order
  for (const auto& sets : {std::vector<std::string>{"method=\"paper\"", "safety.braking_guard=true"},
                           std::vector<std::string>{"safety.braking_guard=true", "method=\"paper\""}}) {
    const ScenarioDef one = load_scenario(scenario("etoile-rush.toml"), sets);
    EXPECT_TRUE(one.params.safety.braking_guard);
    EXPECT_FALSE(one.params.safety.deadlock_release);
  }
  // "lanefree" is the default: the same parameters as no method at all
  const ScenarioDef named = load_scenario(scenario("etoile-rush.toml"), {"method=\"lanefree\""});
  EXPECT_EQ(params_to_json(named.params), params_to_json(lane.params));
  EXPECT_TRUE(method_settings("lanefree").empty());
}

TEST(MethodProfile, AnUnknownMethodIsRejectedNamingTheKey) {
  for (const std::string& bad : {std::string("\"papers\""), std::string("1")}) {
    try {
      load_scenario(scenario("etoile-20.toml"), {"method=" + bad});
      ADD_FAILURE() << "accepted method=" << bad;
    } catch (const ScenarioError& e) {
      EXPECT_NE(std::string(e.what()).find("key 'method': expected \"lanefree\" or \"paper\""),
                std::string::npos)
          << e.what();
    }
  }
}

TEST(MethodProfile, TheRegistryShowsThePaperValueOfEachKeyItSets) {
  int shown = 0;
  for (const ParamRow& r : param_rows()) {
    const ProfileSetting* s = paper_setting(r.key);
    EXPECT_EQ(r.paper, s == nullptr ? "" : std::string(s->value)) << r.key;
    if (s != nullptr) {
      ++shown;
      EXPECT_FALSE(std::string(s->decision).empty()) << r.key;
    }
  }
  EXPECT_EQ(shown, static_cast<int>(method_settings("paper").size()));
}

// the paper's method runs the short shipped scenarios to their end: no crash, the
// audit and the coordination labels written, the method recorded
TEST(MethodProfile, ShortShippedScenariosRunToTheirEndUnderThePaperProfile) {
  for (const std::string name : {"etoile-20.toml", "etoile-each-od.toml"}) {
    SCOPED_TRACE(name);
    const ScenarioDef sc = load_scenario(scenario(name), {"method=\"paper\""});
    testing::TempDir dir;
    RunOptions opt;
    opt.out_dir = (dir / "run").string();
    opt.write_trajectories = false;
    opt.write_replay = false;
    const RunResult res = run_scenario(sc, opt);
    const nlohmann::json s =
        nlohmann::json::parse(testing::read_text(dir / "run" / "summary.json"));
    ASSERT_TRUE(s.contains("audit"));
    EXPECT_TRUE(s["audit"].contains("passed"));
    EXPECT_EQ(s["audit"]["numerical_issues"], 0);
    EXPECT_EQ(s["parameters"]["method"], "paper");
    EXPECT_EQ(s["coordination"]["fleet_level_on"], false);
    EXPECT_EQ(s["audit"]["deadlock_releases"], 0);
    EXPECT_EQ(s["audit"]["contact_guard_brakes"], 0);
    // to the end: the network emptied, or the whole duration simulated
    const bool empty = s["drain"]["ended_by"] == "empty";
    EXPECT_TRUE(empty || res.simulated_seconds >= sc.params.simulation.duration - 1e-6)
        << res.simulated_seconds << " s of " << sc.params.simulation.duration;
  }
}

// summary.json labels the fleet-level rules of a default run (docs/model.md)
TEST(MethodProfile, TheDefaultRunIsLabelledWithItsFleetLevelRules) {
  const Params p;
  const nlohmann::json c = coordination_json(p);
  EXPECT_EQ(c["fleet_level"]["deadlock_release"], true);
  EXPECT_EQ(c["fleet_level"]["braking_guard"], true);
  EXPECT_EQ(c["fleet_level"]["contact_guard"], false);  // superseded by the braking guard
  EXPECT_EQ(c["fleet_level_on"], true);
  Params d21 = p;
  d21.safety.braking_guard = false;
  EXPECT_EQ(coordination_json(d21)["fleet_level"]["contact_guard"], true);
  d21.safety.guard_horizon = 0.0;
  d21.safety.deadlock_release = false;
  EXPECT_EQ(coordination_json(d21)["fleet_level_on"], false);
}

// the audit of a scenario run to its end with overrides, and a digest of its rows
struct Ran {
  Audit audit;
  double digest = 0.0;
};
Ran run_with(const std::string& name, const std::vector<std::string>& sets) {
  Simulation sim(std::make_shared<const Model>(load_scenario(scenario(name), sets)));
  std::vector<Row> rows;
  Ran out;
  while (!sim.finished()) {
    sim.step(rows);
    for (const Row& r : rows) out.digest += r.x * 1e-3 + r.y * 1e-6 + r.v;
  }
  sim.finalize();
  out.audit = sim.audit();
  return out;
}

// the switches of the simulation stages: each off, its stage does nothing
TEST(SimulationSwitches, ReleasesLiftsAndSideNeighboursActOnlyWhileSwitchedOn) {
  // the dense burst's first 400 s have mutual holds released (D20) with the defaults
  const std::string dense = "etoile-dense.toml";
  const std::string t = "simulation.duration=400";
  const Ran on = run_with(dense, {t});
  ASSERT_GT(on.audit.deadlock_releases, 0);
  EXPECT_EQ(run_with(dense, {t, "safety.deadlock_release=false"}).audit.deadlock_releases, 0);
  // stop lines are lifted rarely since leavers at their mouth look along the exit
  // axis (D80): the first lifts of generator seed 103 at 83.4 vehicles a minute
  // (1.5x its capacity) come in its first 210 s (2026-12-18)
  const auto lifted = [](bool lift) {
    ScenarioDef sc = parse_scenario(roundabout_toml("gen-103", generate_roundabout(103), 103, 83.4, 1200.0),
                                    "gen-103.toml");
    sc.params.simulation.duration = 210.0;
    sc.params.density.stop_line_lift = lift;
    Simulation sim(std::make_shared<const Model>(sc));
    std::vector<Row> rows;
    while (!sim.finished()) sim.step(rows);
    sim.finalize();
    return sim.audit().stop_lines_lifted;
  };
  EXPECT_GT(lifted(true), 0);
  EXPECT_EQ(lifted(false), 0);
  // vehicles beside one another bound each other's boundary controllers (D16):
  // without them the burst drives otherwise (in light traffic, etoile-20, they
  // never bind)
  EXPECT_NE(run_with(dense, {t, "boundary.side_neighbours=false"}).digest, on.digest);
}

}  // namespace
}  // namespace lanefree
