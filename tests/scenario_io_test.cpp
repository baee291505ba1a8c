// Scenario files: defaults, every section, one clear message per bad input,
// --set overrides, the shipped Etoile scenario, and a little fuzzing.
#include "lanefree/scenario_io.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <random>
#include <sstream>
#include <string>
#include <string_view>
#include <vector>

#include "envelope_cases.hpp"
#include "lanefree/generator.hpp"
#include "temp_dir.hpp"

#if __has_include(<toml++/toml.hpp>)
#include <toml++/toml.hpp>
#else
#include <toml++/toml.h>
#endif

namespace lanefree {
namespace {

// three branches, the fewest the envelope allows: "A" at 0 deg, an unnamed one at
// 120 deg and "B" at 240 deg, in lines 1-9, so a snippet appended starts at line 10,
// inside branch 2 "B" (the radii are dotted keys so that the three fit in 9 lines;
// a snippet before base() must therefore not open a table)
std::string base() {
  return "geometry.inner_radius = 46\n"
         "geometry.outer_radius = 84\n"
         "[[geometry.branches]]\n"
         "name = \"A\"\n"
         "[[geometry.branches]]\n"
         "angle_deg = 120\n"
         "[[geometry.branches]]\n"
         "name = \"B\"\n"
         "angle_deg = 240\n";
}

std::string error_of(const std::string& text, const std::vector<std::string>& overrides = {}) {
  try {
    parse_scenario(text, "bad.toml", overrides);
  } catch (const ScenarioError& e) {
    return e.what();
  }
  ADD_FAILURE() << "no error for:\n" << text;
  return {};
}

bool contains(const std::string& s, std::string_view part) {
  return s.find(part) != std::string::npos;
}

void expect_parts(const std::string& msg, std::initializer_list<std::string_view> parts) {
  for (auto part : parts)
    EXPECT_TRUE(contains(msg, part)) << "missing '" << part << "' in: " << msg;
}

std::string etoile_path() { return std::string(LANEFREE_SOURCE_DIR) + "/scenarios/etoile.toml"; }

using lanefree::testing::read_text;

TEST(ScenarioIo, MinimalFileGetsDefaults) {
  // the fewest branches the envelope allows, each with only the angle that keeps
  // the mouths apart
  const std::string minimal =
      "[[geometry.branches]]\n"
      "[[geometry.branches]]\nangle_deg = 120\n"
      "[[geometry.branches]]\nangle_deg = 240\n";
  const ScenarioDef d = parse_scenario(minimal, "dir/minimal.toml");
  EXPECT_EQ(d.name, "minimal");
  EXPECT_EQ(d.source_path, "dir/minimal.toml");
  const Params defaults;
  EXPECT_EQ(d.geometry.inner_radius, GeometryDef{}.inner_radius);
  EXPECT_EQ(d.geometry.outer_radius, GeometryDef{}.outer_radius);
  ASSERT_EQ(d.geometry.branches.size(), 3U);
  EXPECT_EQ(d.geometry.branches[0].angle_deg, 0.0);
  EXPECT_EQ(d.geometry.branches[0].length, 65.0);
  EXPECT_EQ(d.geometry.branches[0].entry_width, BranchDef{}.entry_width);
  EXPECT_EQ(d.params.simulation.dt, defaults.simulation.dt);
  EXPECT_EQ(d.params.simulation.seed, defaults.simulation.seed);
  EXPECT_EQ(d.params.circular.mu1, defaults.circular.mu1);
  EXPECT_EQ(d.params.circular.rotating.Theta_deg, defaults.circular.rotating.Theta_deg);
  EXPECT_EQ(d.params.straight.exiting.mu2, defaults.straight.exiting.mu2);
  EXPECT_EQ(d.params.speed.v_star, defaults.speed.v_star);
  EXPECT_EQ(d.params.boundary.margin, defaults.boundary.margin);
  EXPECT_TRUE(d.demand.vehicles.empty());
  // the resolved defaults are what the JSON shows
  EXPECT_EQ(scenario_to_json(d)["controller"]["circular"]["mu1"], defaults.circular.mu1);
  // a single branch is the smallest file TOML-wise, and outside the envelope
  expect_parts(error_of("[[geometry.branches]]\n"),
               {"bad.toml:1:1: key 'geometry.branches': expected 3 to 16 branches", "got 1"});
}

TEST(ScenarioIo, FullFileReadsEverySection) {
  const std::string text = R"(
name = "full"
[geometry]
inner_radius = 40
outer_radius = 80.5
[[geometry.branches]]
name = "east"
angle_deg = 0
entry_width = 8
exit_width = 6.5
length = 50
[[geometry.branches]]
name = "west"
angle_deg = 180.0
[[geometry.branches]]
name = "north"
angle_deg = 90
[vehicle]
length = 4
width = 1.8
v_max = 20
F_min = -5
F_max = 1
delta_max_deg = 40
[simulation]
dt = 0.05
duration = 100
seed = 42
stop_on_collision = true
offroad_tolerance = 0.1
[speed]
v_star = 10
omega_star = 0.2
[controller.straight]
A = 0.6
epsilon = 0.2
p = 2
gamma1_0 = 0.03
gamma1_v = 1.2
gamma2 = 5
gamma3 = 8
[controller.straight.entering]
mu1 = 0.4
mu2 = 0.2
Theta_deg = 12
[controller.straight.exiting]
mu1 = 4
mu2 = 8
Theta_deg = 70
[controller.circular]
A = 0.006
b = 1.3
lambda = 20
q = 0.03
epsilon = 0.2
p = 2.5
gamma1_0 = 0.0005
gamma1_v = 0.04
gamma3 = 7
mu1 = 12
[controller.circular.rotating]
gamma2 = 5
mu2 = 30
Theta_deg = 45
[controller.circular.entering]
gamma2 = 3
mu2 = 70
Theta_deg = 60
[controller.circular.exiting]
gamma2 = 2.5
mu2 = 60
Theta_deg = 55
[boundary]
kappa = 0.2
margin = 0.2
[corridor]
phi_b_deg = 25
alpha_min = 0.1
alpha_max = 0.6
next_arc_fraction = 0.4
[density]
L = 70
W = 9
eta = 0.5
sigma_safety = 3
w_safety = 1.5
lambda_s = 1.2
lambda_r = 0.03
[safety]
w_th = 2.5
D_s = 6
K1 = 19
K2 = 8
D0_circular = 4
D1_circular = 5
D0_straight = 9
D1_straight = 7
circular_threshold_deg = 12
[[demand.vehicles]]
release_time = 1.5
origin = "west"
destination = 0
[[demand.vehicles]]
release_time = 2
origin = 0
destination = "west"
lateral = 3
speed = 9.5
)";
  const ScenarioDef d = parse_scenario(text, "full.toml");
  EXPECT_EQ(d.name, "full");
  EXPECT_EQ(d.geometry.inner_radius, 40.0);
  EXPECT_EQ(d.geometry.outer_radius, 80.5);
  ASSERT_EQ(d.geometry.branches.size(), 3U);
  EXPECT_EQ(d.geometry.branches[0].name, "east");
  EXPECT_EQ(d.geometry.branches[0].entry_width, 8.0);
  EXPECT_EQ(d.geometry.branches[0].exit_width, 6.5);
  EXPECT_EQ(d.geometry.branches[0].length, 50.0);
  EXPECT_EQ(d.geometry.branches[1].angle_deg, 180.0);
  EXPECT_EQ(d.geometry.branches[1].length, 65.0);
  EXPECT_EQ(d.geometry.branches[2].name, "north");
  EXPECT_EQ(d.geometry.branches[2].angle_deg, 90.0);
  const Params& p = d.params;
  EXPECT_EQ(p.vehicle.length, 4.0);
  EXPECT_EQ(p.vehicle.width, 1.8);
  EXPECT_EQ(p.vehicle.v_max, 20.0);
  EXPECT_EQ(p.vehicle.F_min, -5.0);
  EXPECT_EQ(p.vehicle.F_max, 1.0);
  EXPECT_EQ(p.vehicle.delta_max_deg, 40.0);
  EXPECT_EQ(p.simulation.dt, 0.05);
  EXPECT_EQ(p.simulation.duration, 100.0);
  EXPECT_EQ(p.simulation.seed, 42U);
  EXPECT_TRUE(p.simulation.stop_on_collision);
  EXPECT_EQ(p.simulation.offroad_tolerance, 0.1);
  EXPECT_EQ(p.speed.v_star, 10.0);
  EXPECT_EQ(p.speed.omega_star, 0.2);
  EXPECT_EQ(p.straight.A, 0.6);
  EXPECT_EQ(p.straight.epsilon, 0.2);
  EXPECT_EQ(p.straight.p, 2.0);
  EXPECT_EQ(p.straight.gamma1_0, 0.03);
  EXPECT_EQ(p.straight.gamma1_v, 1.2);
  EXPECT_EQ(p.straight.gamma2, 5.0);
  EXPECT_EQ(p.straight.gamma3, 8.0);
  EXPECT_EQ(p.straight.entering.mu1, 0.4);
  EXPECT_EQ(p.straight.entering.mu2, 0.2);
  EXPECT_EQ(p.straight.entering.Theta_deg, 12.0);
  EXPECT_EQ(p.straight.exiting.mu1, 4.0);
  EXPECT_EQ(p.straight.exiting.mu2, 8.0);
  EXPECT_EQ(p.straight.exiting.Theta_deg, 70.0);
  EXPECT_EQ(p.circular.A, 0.006);
  EXPECT_EQ(p.circular.b, 1.3);
  EXPECT_EQ(p.circular.lambda, 20.0);
  EXPECT_EQ(p.circular.q, 0.03);
  EXPECT_EQ(p.circular.epsilon, 0.2);
  EXPECT_EQ(p.circular.p, 2.5);
  EXPECT_EQ(p.circular.gamma1_0, 0.0005);
  EXPECT_EQ(p.circular.gamma1_v, 0.04);
  EXPECT_EQ(p.circular.gamma3, 7.0);
  EXPECT_EQ(p.circular.mu1, 12.0);
  EXPECT_EQ(p.circular.rotating.gamma2, 5.0);
  EXPECT_EQ(p.circular.rotating.mu2, 30.0);
  EXPECT_EQ(p.circular.rotating.Theta_deg, 45.0);
  EXPECT_EQ(p.circular.entering.gamma2, 3.0);
  EXPECT_EQ(p.circular.entering.mu2, 70.0);
  EXPECT_EQ(p.circular.entering.Theta_deg, 60.0);
  EXPECT_EQ(p.circular.exiting.gamma2, 2.5);
  EXPECT_EQ(p.circular.exiting.mu2, 60.0);
  EXPECT_EQ(p.circular.exiting.Theta_deg, 55.0);
  EXPECT_EQ(p.boundary.kappa, 0.2);
  EXPECT_EQ(p.boundary.margin, 0.2);
  EXPECT_EQ(p.corridor.phi_b_deg, 25.0);
  EXPECT_EQ(p.corridor.alpha_min, 0.1);
  EXPECT_EQ(p.corridor.alpha_max, 0.6);
  EXPECT_EQ(p.corridor.next_arc_fraction, 0.4);
  EXPECT_EQ(p.density.L, 70.0);
  EXPECT_EQ(p.density.W, 9.0);
  EXPECT_EQ(p.density.eta, 0.5);
  EXPECT_EQ(p.density.sigma_safety, 3.0);
  EXPECT_EQ(p.density.w_safety, 1.5);
  EXPECT_EQ(p.density.lambda_s, 1.2);
  EXPECT_EQ(p.density.lambda_r, 0.03);
  EXPECT_EQ(p.safety.w_th, 2.5);
  EXPECT_EQ(p.safety.D_s, 6.0);
  EXPECT_EQ(p.safety.K1, 19.0);
  EXPECT_EQ(p.safety.K2, 8.0);
  EXPECT_EQ(p.safety.D0_circular, 4.0);
  EXPECT_EQ(p.safety.D1_circular, 5.0);
  EXPECT_EQ(p.safety.D0_straight, 9.0);
  EXPECT_EQ(p.safety.D1_straight, 7.0);
  EXPECT_EQ(p.safety.circular_threshold_deg, 12.0);
  ASSERT_EQ(d.demand.vehicles.size(), 2U);
  const auto& v0 = d.demand.vehicles[0];
  EXPECT_EQ(v0.release_time, 1.5);
  EXPECT_EQ(v0.origin, 1);  // by name
  EXPECT_EQ(v0.destination, 0);
  EXPECT_FALSE(v0.lateral.has_value());
  EXPECT_FALSE(v0.speed.has_value());
  const auto& v1 = d.demand.vehicles[1];
  EXPECT_EQ(v1.origin, 0);
  EXPECT_EQ(v1.destination, 1);
  ASSERT_TRUE(v1.lateral.has_value());
  EXPECT_EQ(*v1.lateral, 3.0);
  ASSERT_TRUE(v1.speed.has_value());
  EXPECT_EQ(*v1.speed, 9.5);

  const auto j = scenario_to_json(d);
  EXPECT_EQ(j["name"], "full");
  EXPECT_EQ(j["source_path"], "full.toml");
  EXPECT_EQ(j["geometry"]["branches"].size(), 3U);
  EXPECT_EQ(j["geometry"]["branches"][0]["exit_width"], 6.5);
  EXPECT_EQ(j["simulation"]["seed"], 42);
  EXPECT_EQ(j["controller"]["straight"]["exiting"]["Theta_deg"], 70.0);
  EXPECT_EQ(j["demand"]["vehicle_count"], 2);
}

TEST(ScenarioIo, SyntaxErrorNamesFileLineColumn) {
  const std::string msg = error_of(base() + "[vehicle]\nlength = \n");
  expect_parts(msg, {"bad.toml:11:", "TOML syntax error", "expected"});
  EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
}

TEST(ScenarioIo, UnknownKeysAnywhere) {
  expect_parts(error_of("speeed = 3\n" + base()),
               {"bad.toml:1:1: unknown key 'speeed'", "expected one of", "geometry"});
  expect_parts(error_of(base() + "[vehicle]\nlenght = 3\n"),
               {"bad.toml:11:1: unknown key 'vehicle.lenght'", "expected", "length"});
  expect_parts(error_of(base() + "[controller.circular.rotating]\nmu1 = 3\n"),
               {"bad.toml:11:1: unknown key 'controller.circular.rotating.mu1'", "expected"});
  expect_parts(error_of(base() + "[controller.sideways]\nmu1 = 3\n"),
               {"bad.toml:10:", "unknown key 'controller.sideways'", "straight, circular"});
  expect_parts(error_of(base() + "width = 3\n"),
               {"bad.toml:10:1: unknown key 'geometry.branches[2].width'", "entry_width"});
  expect_parts(error_of(base() + "[[demand.vehicles]]\norigin = 0\ndestination = 1\ndelay = 2\n"),
               {"bad.toml:13:1: unknown key 'demand.vehicles[0].delay'", "expected"});
  expect_parts(error_of(base() + "[demand]\nod_matrix = 2\n"),
               {"bad.toml:11:1: unknown key 'demand.od_matrix'", "vehicles"});
}

TEST(ScenarioIo, WrongTypes) {
  expect_parts(error_of(base() + "[vehicle]\nlength = \"long\"\n"),
               {"bad.toml:11:10: key 'vehicle.length': expected a number, got \"long\""});
  expect_parts(error_of(base() + "[simulation]\nseed = 1.5\n"),
               {"bad.toml:11:8: key 'simulation.seed': expected an integer >= 0, got 1.5"});
  expect_parts(error_of(base() + "[simulation]\nseed = -1\n"),
               {"bad.toml:11:8: key 'simulation.seed': expected an integer >= 0, got -1"});
  expect_parts(error_of(base() + "[simulation]\nstop_on_collision = 1\n"),
               {"bad.toml:11:21: key 'simulation.stop_on_collision': expected true or false"});
  expect_parts(error_of(base() + "vehicle = 3\n"),
               {"bad.toml:10:", "key 'geometry.branches[2].vehicle'"});  // inside the branch
  expect_parts(error_of("vehicle = 3\n" + base()),
               {"bad.toml:1:11: key 'vehicle': expected a table"});
  expect_parts(error_of("geometry = { branches = 3 }\n"),
               {"bad.toml:1:", "key 'geometry.branches': expected an array of tables, got 3"});
  expect_parts(error_of("geometry = { branches = [1] }\n"),
               {"key 'geometry.branches[0]': expected a table, got 1"});
  expect_parts(error_of(base() + "[[geometry.branches]]\nname = 3\n"),
               {"bad.toml:11:8: key 'geometry.branches[3].name': expected a string, got 3"});
  expect_parts(error_of("name = 3\n" + base()),
               {"bad.toml:1:8: key 'name': expected a string, got 3"});
  expect_parts(error_of(base() + "[speed]\nv_star = 1979-05-27\n"),
               {"bad.toml:11:10: key 'speed.v_star': expected a number, got a date"});
  expect_parts(error_of(base() + "[demand]\nvehicles = 3\n"),
               {"bad.toml:11:12: key 'demand.vehicles': expected an array of tables"});
  expect_parts(error_of(base() + "demand = []\n"), {"key 'geometry.branches[2].demand'"});
  expect_parts(error_of("demand = []\n" + base()),
               {"bad.toml:1:10: key 'demand': expected a table"});
}

TEST(ScenarioIo, NanAndInfRejected) {
  for (const char* v : {"nan", "inf", "-inf", "+nan"}) {
    expect_parts(error_of(base() + "[simulation]\ndt = " + v + "\n"),
                 {"bad.toml:11:6: key 'simulation.dt': expected a finite number"});
  }
  expect_parts(error_of(base() + "[[geometry.branches]]\nangle_deg = inf\n"),
               {"bad.toml:11:13: key 'geometry.branches[3].angle_deg': expected a finite number"});
}

// one key set to a bad value in a section appended after base()
struct RangeCase {
  const char* section;
  const char* key;
  const char* value;
  const char* expected;
};

TEST(ScenarioIo, ValuesOutOfRange) {
  const RangeCase cases[] = {
      {"vehicle", "length", "0", "a number > 0"},
      {"vehicle", "width", "-1", "a number > 0"},
      {"vehicle", "v_max", "0", "a number > 0"},
      {"vehicle", "F_min", "0", "a number < 0"},
      {"vehicle", "F_max", "0", "a number > 0"},
      {"vehicle", "delta_max_deg", "90", "a number in (0, 90)"},
      {"vehicle", "delta_max_deg", "0", "a number in (0, 90)"},
      {"simulation", "dt", "0", "a number > 0"},
      {"simulation", "dt", "-0.1", "a number > 0"},
      {"simulation", "duration", "0", "a number > 0"},
      {"simulation", "offroad_tolerance", "-1", "a number >= 0"},
      {"speed", "v_star", "0", "a number in (0, vehicle.v_max = 25)"},
      {"speed", "v_star", "25", "a number in (0, vehicle.v_max = 25)"},
      {"speed", "omega_star", "0", "a number > 0"},
      {"controller.straight", "A", "0", "a number > 0"},
      {"controller.straight", "epsilon", "0", "a number > 0"},
      {"controller.straight", "p", "0.5", "a number >= 1"},
      {"controller.straight", "gamma1_0", "-0.1", "a number >= 0"},
      {"controller.straight", "gamma1_v", "-0.1", "a number >= 0"},
      {"controller.straight", "gamma2", "0", "a number > 0"},
      {"controller.straight.entering", "mu1", "0", "a number > 0"},
      {"controller.straight.entering", "mu2", "-1", "a number > 0"},
      {"controller.straight.entering", "Theta_deg", "90", "a number in (0, 90)"},
      {"controller.straight.exiting", "Theta_deg", "0", "a number in (0, 90)"},
      {"controller.circular", "A", "0", "a number > 0"},
      {"controller.circular", "b", "0.0004", "a number > 1/geometry.inner_radius^2"},
      {"controller.circular", "lambda", "0", "a number > 0"},
      {"controller.circular", "q", "-0.01", "a number >= 0"},
      {"controller.circular", "epsilon", "0", "a number > 0"},
      {"controller.circular", "p", "0.9", "a number >= 1"},
      {"controller.circular", "gamma1_0", "-1", "a number >= 0"},
      {"controller.circular", "gamma1_v", "-1", "a number >= 0"},
      {"controller.circular", "mu1", "-3", "a number > 0, got -3"},
      {"controller.circular.rotating", "gamma2", "0", "a number > 0"},
      {"controller.circular.rotating", "mu2", "0", "a number > 0"},
      {"controller.circular.rotating", "Theta_deg", "95", "a number in (0, 90)"},
      {"controller.circular.entering", "Theta_deg", "90", "a number in (0, 90)"},
      {"controller.circular.exiting", "mu2", "0", "a number > 0"},
      {"boundary", "kappa", "0", "a number > 0"},
      {"boundary", "kappa", "0.3", "a number < 1/vehicle.length = 0.2381"},
      {"boundary", "margin", "-0.1", "a number >= 0"},
      {"corridor", "phi_b_deg", "0", "acos(inner_radius/outer_radius) = 56.8"},
      {"corridor", "phi_b_deg", "60", "acos(inner_radius/outer_radius) = 56.8"},
      {"corridor", "alpha_min", "-0.1", "a number in [0, 1]"},
      {"corridor", "alpha_max", "1.5", "a number in [0, 1]"},
      {"corridor", "alpha_min", "0.6", "a number <= corridor.alpha_max (0.55)"},
      {"corridor", "next_arc_fraction", "1", "a number in (0, 1)"},
      {"corridor", "next_arc_fraction", "0", "a number in (0, 1)"},
      {"density", "L", "0", "a number > 0"},
      {"density", "W", "0", "a number > 0"},
      {"density", "eta", "1.5", "a number in [0, 1]"},
      {"density", "eta", "-0.5", "a number in [0, 1]"},
      {"density", "sigma_safety", "0", "a number > 0"},
      {"density", "w_safety", "0", "a number > 0"},
      {"density", "lambda_s", "0", "a number > 0"},
      {"density", "lambda_r", "0", "a number > 0"},
      {"safety", "w_th", "0", "a number > 0"},
      {"safety", "D_s", "0", "a number > 0"},
      {"safety", "K1", "0", "a number > 0"},
      {"safety", "K2", "0", "a number > 0"},
      {"safety", "D0_circular", "0", "a number > 0"},
      {"safety", "D1_circular", "0", "a number > 0"},
      {"safety", "D0_straight", "0", "a number > 0"},
      {"safety", "D1_straight", "0", "a number > 0"},
      {"safety", "circular_threshold_deg", "90", "a number in (0, 90)"},
  };
  for (const auto& c : cases) {
    const std::string text = base() + "[" + c.section + "]\n" + c.key + " = " + c.value + "\n";
    const std::string where = "bad.toml:11:" + std::to_string(std::string(c.key).size() + 4) +
                              ": key '" + c.section + "." + c.key + "': expected ";
    const std::string msg = error_of(text);
    expect_parts(msg, {where, c.expected, std::string(", got ") + c.value});
  }
}

// replay frames are every k-th step, so the interval must be a whole number of steps
TEST(ScenarioIo, ReplayIntervalIsAMultipleOfDt) {
  EXPECT_EQ(parse_scenario(base(), "ok.toml").params.output.replay_interval, 0.2);
  EXPECT_EQ(parse_scenario(base() + "[output]\nreplay_interval = 0.5\n", "ok.toml")
                .params.output.replay_interval,
            0.5);
  EXPECT_EQ(parse_scenario(base() + "[output]\nreplay_interval = 0.1\n", "ok.toml")
                .params.output.replay_interval,
            0.1);
  EXPECT_EQ(parse_scenario(base() + "[simulation]\ndt = 0.05\n[output]\nreplay_interval = 0.15\n",
                           "ok.toml")
                .params.output.replay_interval,
            0.15);
  for (const char* bad : {"0.25", "0", "-0.2", "0.05"}) {
    SCOPED_TRACE(bad);
    expect_parts(error_of(base() + "[output]\nreplay_interval = " + bad + "\n"),
                 {"bad.toml:11:19: key 'output.replay_interval': expected a positive multiple of "
                  "simulation.dt = 0.1",
                  std::string("got ") + bad});
  }
  // a --set of dt that breaks the file's interval is named
  expect_parts(error_of(base() + "[output]\nreplay_interval = 0.2\n", {"simulation.dt=0.15"}),
               {"--set simulation.dt: key 'output.replay_interval': expected a positive multiple "
                "of simulation.dt = 0.15"});
  expect_parts(error_of(base(), {"output.replay_interval=true"}),
               {"--set output.replay_interval", "expected a number"});
}

TEST(ScenarioIo, CrossFieldConstraintWithDefaultPointsAtTheOtherKey) {
  // v_star keeps its default 12, the file lowers v_max below it
  expect_parts(error_of(base() + "[vehicle]\nv_max = 10\n"),
               {"bad.toml:11:9: key 'speed.v_star': expected a number in (0, vehicle.v_max = 10)",
                "got 12 (the default)"});
  // a longer vehicle makes the default kappa too large
  expect_parts(
      error_of(base() + "[vehicle]\nlength = 8\n"),
      {"bad.toml:11:10: key 'boundary.kappa': expected a number < 1/vehicle.length = 0.125"});
}

TEST(ScenarioIo, ImpossibleGeometry) {
  // several keys: the [geometry] table
  expect_parts(
      error_of("[geometry]\ninner_radius = 90\nouter_radius = 84\n[[geometry.branches]]\n"),
      {"bad.toml:1:1: key 'geometry.inner_radius': expected a number < geometry.outer_radius (84)",
       "got 90"});
  expect_parts(error_of("[geometry]\ninner_radius = 84\n[[geometry.branches]]\n"),
               {"bad.toml:1:1: key 'geometry.inner_radius'", "expected a number <"});
  expect_parts(
      error_of("[geometry]\ninner_radius = 0\n[[geometry.branches]]\n"),
      {"bad.toml:2:16: key 'geometry.inner_radius': expected a number in [15, 150] m", "got 0"});
  expect_parts(error_of("[geometry]\nouter_radius = -5\n[[geometry.branches]]\n"),
               {"bad.toml:2:16: key 'geometry.outer_radius': expected a number > 0"});
  expect_parts(error_of("[geometry]\ninner_radius = 40\n"),
               {"bad.toml:1:1: key 'geometry.branches': expected 3 to 16 branches", "got 0"});
  expect_parts(error_of(""), {"bad.toml: key 'geometry.branches': expected 3 to 16 branches"});
  expect_parts(error_of("[geometry]\nbranches = []\n"),
               {"bad.toml:2:12: key 'geometry.branches': expected 3 to 16 branches"});

  // a vehicle 3.8 m wide plus two margins (0.1 m) does not fit in a 4 m half
  expect_parts(error_of(base() + "entry_width = 4\n[vehicle]\nwidth = 3.8\n"),
               {"bad.toml:10:15: key 'geometry.branches[2].entry_width'",
                "expected a number > vehicle.width + 2*boundary.margin = 4", "got 4"});
  expect_parts(error_of(base() + "exit_width = 3.5\n[vehicle]\nwidth = 3.5\n"),
               {"bad.toml:10:14: key 'geometry.branches[2].exit_width'", "vehicle.width"});
  // a half as wide as the outer radius has no mouth; the envelope's widest half
  // is narrower than the smallest outer circle, so the envelope says it
  expect_parts(error_of(base() + "exit_width = 84\n"),
               {"bad.toml:10:14: key 'geometry.branches[2].exit_width'",
                "expected a number in [3, 15] m", "got 84"});
  expect_parts(
      error_of(base() + "length = 0\n"),
      {"bad.toml:10:10: key 'geometry.branches[2].length': expected a number >= 30 m", "got 0"});
  expect_parts(error_of(base() + "[[geometry.branches]]\nname = \"A\"\nangle_deg = 90\n"),
               {"bad.toml:11:", "key 'geometry.branches[3].name'", "expected a name not used"});
}

// the supported envelope (docs/envelope.md): every bound, exactly at it and just outside
TEST(ScenarioIo, EnvelopeBoundsLoad) {
  for (const auto& c : lanefree::testing::envelope_at_bounds()) {
    SCOPED_TRACE(c.what);
    EXPECT_NO_THROW(parse_scenario(c.text(), "ok.toml")) << c.text();
  }
  // the tightest corner: the most branches, all halves at the minimum, on the
  // smallest ring. Its narrow exits need an exit arc radius of at most
  // outer_radius / 4 = 6.75 m, below the fixed default of 8 m, hence the --set.
  lanefree::testing::RingSpec corner;
  corner.inner_radius = kEnvelope.inner_radius_min;
  corner.outer_radius = kEnvelope.inner_radius_min + kEnvelope.ring_width_min;
  corner.branches = kEnvelope.branches_max;
  corner.entry_width = corner.exit_width = kEnvelope.half_width_min;
  corner.length = kEnvelope.length_min;
  const ScenarioDef d = parse_scenario(lanefree::testing::ring_toml(corner), "ok.toml",
                                       {"corridor.exit_arc_radius=6"});
  EXPECT_EQ(d.geometry.branches.size(), static_cast<std::size_t>(kEnvelope.branches_max));
  // ring widths of exactly 12 m and 50 m whose radii, read as doubles, differ by
  // a little less and a little more
  lanefree::testing::RingSpec narrow;
  narrow.inner_radius = 15.4;
  narrow.outer_radius = 27.4;
  ASSERT_LT(narrow.outer_radius - narrow.inner_radius, kEnvelope.ring_width_min);
  EXPECT_NO_THROW(parse_scenario(lanefree::testing::ring_toml(narrow), "ok.toml"));
  lanefree::testing::RingSpec wide;
  wide.inner_radius = 15.4;
  wide.outer_radius = 65.4;
  ASSERT_GT(wide.outer_radius - wide.inner_radius, kEnvelope.ring_width_max);
  EXPECT_NO_THROW(parse_scenario(lanefree::testing::ring_toml(wide), "ok.toml"));
}

TEST(ScenarioIo, EnvelopeBoundsJustOutside) {
  for (const auto& c : lanefree::testing::envelope_just_outside()) {
    SCOPED_TRACE(c.what);
    const std::string msg = error_of(c.text());
    expect_parts(msg, {c.position("bad.toml") + ": expected ", c.expected, "the supported envelope",
                       ", got " + c.got});
    EXPECT_EQ(msg.find('\n'), std::string::npos) << msg;
  }
  // a bound broken through a --set, or through the default of the other radius
  expect_parts(
      error_of(base(), {"geometry.inner_radius=10"}),
      {"--set geometry.inner_radius: key 'geometry.inner_radius': expected a number in [15, 150] m",
       "got 10"});
  expect_parts(
      error_of(base(), {"geometry.inner_radius=20"}),
      {"--set geometry.inner_radius: key 'geometry.outer_radius': expected a number in [32, 70] m",
       "geometry.inner_radius (20) + a ring width in [12, 50] m", "got 84"});
  expect_parts(error_of("[geometry]\ninner_radius = 20\n" +
                        base().substr(base().find("[[geometry.branches]]"))),
               {"bad.toml:2:16: key 'geometry.outer_radius': expected a number in [32, 70] m",
                "got 84 (the default)"});
  expect_parts(error_of(base(), {"geometry.branches[1].length=10"}),
               {"--set geometry.branches[1].length: key 'geometry.branches[1].length': expected a "
                "number >= 30 m"});
}

TEST(ScenarioIo, OverlappingMouths) {
  // 7 m halves at R_out 84 span 4.78 deg each side: 9 deg apart overlaps
  std::string msg = error_of(base() + "[[geometry.branches]]\nname = \"C\"\nangle_deg = 9\n");
  expect_parts(msg, {"bad.toml:10:1: key 'geometry.branches[3]'",
                     "expected a mouth that does not overlap", "branch 0 \"A\"", "branch 3 \"C\""});
  // the wrap-around pair: 358 deg against 0 deg
  msg = error_of(base() + "[[geometry.branches]]\nangle_deg = 358\n");
  expect_parts(msg, {"bad.toml:10:1: key 'geometry.branches[3]'", "branch 0 \"A\"", "branch 3 "});
  // unnamed branches are named by index; equal angles mod 360 overlap
  msg = error_of(
      "[[geometry.branches]]\n"
      "[[geometry.branches]]\nangle_deg = 720\n"
      "[[geometry.branches]]\nangle_deg = 180\n");
  expect_parts(msg, {"bad.toml:2:1: key 'geometry.branches[1]'", "mouth of branch 0,",
                     "got branch 1 spanning"});
  // 10 deg apart is clear
  EXPECT_NO_THROW(
      parse_scenario(base() + "[[geometry.branches]]\nname = \"C\"\nangle_deg = 10\n", "ok.toml"));
  EXPECT_NO_THROW(
      parse_scenario(base() + "[[geometry.branches]]\nname = \"C\"\nangle_deg = -10\n", "ok.toml"));
}

TEST(ScenarioIo, Demand) {
  const std::string veh = base() + "[[demand.vehicles]]\n";  // the vehicle's keys start at line 11
  const ScenarioDef d =
      parse_scenario(veh + "origin = \"B\"\ndestination = \"A\"\nlateral = 7\nspeed = 25\n", "ok");
  ASSERT_EQ(d.demand.vehicles.size(), 1U);
  EXPECT_EQ(d.demand.vehicles[0].origin, 2);
  EXPECT_EQ(d.demand.vehicles[0].destination, 0);
  EXPECT_EQ(d.demand.vehicles[0].release_time, 0.0);

  expect_parts(error_of(veh + "origin = \"C\"\ndestination = 0\n"),
               {"bad.toml:11:10: key 'demand.vehicles[0].origin'",
                "expected a branch index or one of the branch names", "\"A\", \"B\"", "got \"C\""});
  expect_parts(
      error_of(veh + "origin = 0\ndestination = 3\n"),
      {"bad.toml:12:15: key 'demand.vehicles[0].destination': expected a branch index in [0, 2]",
       "got 3"});
  expect_parts(error_of(veh + "origin = -1\ndestination = 0\n"),
               {"bad.toml:11:10: key 'demand.vehicles[0].origin'", "got -1"});
  expect_parts(
      error_of(veh + "origin = true\ndestination = 0\n"),
      {"bad.toml:11:10: key 'demand.vehicles[0].origin': expected a branch index", "got true"});
  expect_parts(error_of(veh + "destination = 0\n"),
               {"bad.toml:10:1: key 'demand.vehicles[0].origin': expected a branch index or name, "
                "got nothing"});
  expect_parts(error_of(veh + "origin = 0\ndestination = 1\nrelease_time = -1\n"),
               {"bad.toml:13:16: key 'demand.vehicles[0].release_time': expected a number >= 0"});
  expect_parts(error_of(veh + "origin = 0\ndestination = 1\nrelease_time = inf\n"),
               {"bad.toml:13:16: key 'demand.vehicles[0].release_time': expected a finite number"});
  expect_parts(error_of(veh + "origin = 0\ndestination = 1\nlateral = 7.5\n"),
               {"bad.toml:13:11: key 'demand.vehicles[0].lateral': expected a number in [0, 7]"});
  expect_parts(error_of(veh + "origin = 0\ndestination = 1\nlateral = -0.5\n"),
               {"bad.toml:13:11: key 'demand.vehicles[0].lateral'", "expected"});
  expect_parts(error_of(veh + "origin = 0\ndestination = 1\nspeed = 26\n"),
               {"bad.toml:13:9: key 'demand.vehicles[0].speed': expected a number in [0, "
                "vehicle.v_max = 25]"});
  // unnamed branches: a name cannot match
  expect_parts(error_of("[[geometry.branches]]\n[[geometry.branches]]\nangle_deg = 120\n"
                        "[[geometry.branches]]\nangle_deg = 240\n"
                        "[[demand.vehicles]]\norigin = \"x\"\ndestination = 0\n"),
               {"bad.toml:7:10: key 'demand.vehicles[0].origin'", "no branch has a name"});
}

TEST(ScenarioIo, GeneratedDemand) {
  // line 10: [demand.generate]; its keys from line 11
  const std::string gen = base() + "[demand.generate]\n";
  const ScenarioDef d = parse_scenario(
      gen + "total = 30\nduration = 150\ninterval = 60\nprofile = [1, 2, 2]\ndrain_limit = 100\n",
      "ok.toml");
  ASSERT_TRUE(d.demand.generate.has_value());
  ASSERT_EQ(d.demand.vehicles.size(), 30U);
  EXPECT_EQ(d.demand.explicit_count, 0U);
  EXPECT_TRUE(d.demand.generate->matrix.empty());  // width product
  // shares 60, 120, 60 -> 7.5, 15, 7.5 -> 8, 15, 7 (ties to the earlier interval)
  int per[3] = {0, 0, 0};
  for (const auto& v : d.demand.vehicles)
    ++per[std::min(2, static_cast<int>(v.release_time / 60.0))];
  EXPECT_EQ(per[0], 8);
  EXPECT_EQ(per[1], 15);
  EXPECT_EQ(per[2], 7);
  // no simulation.duration given: the run ends at the last release + drain_limit at the latest
  EXPECT_LT(d.demand.last_release, 150.0);
  EXPECT_DOUBLE_EQ(d.params.simulation.duration, d.demand.last_release + 100.0);
  // a given duration can only cut it shorter, from the file or a --set
  EXPECT_DOUBLE_EQ(
      parse_scenario(gen + "total = 30\nduration = 150\n", "ok", {"simulation.duration=50"})
          .params.simulation.duration,
      50.0);
  EXPECT_DOUBLE_EQ(parse_scenario(base() + "[simulation]\nduration = 1e6\n" +
                                      "[demand.generate]\ntotal = 3\n"
                                      "duration = 10\ndrain_limit = 5\n",
                                  "ok")
                       .params.simulation.duration,
                   parse_scenario(gen + "total = 3\nduration = 10\ndrain_limit = 5\n", "ok")
                       .params.simulation.duration);
  // explicit vehicles keep ids 0.., the generated ones follow in release order
  const ScenarioDef both =
      parse_scenario(base() +
                         "[[demand.vehicles]]\norigin = 0\ndestination = 1\nrelease_time = "
                         "500\n[demand.generate]\ntotal = 4\n"
                         "duration = 10\nmatrix = [[0, 1, 0], [0, 0, 0], [0, 0, 0]]\n",
                     "ok");
  ASSERT_EQ(both.demand.vehicles.size(), 5U);
  EXPECT_EQ(both.demand.explicit_count, 1U);
  EXPECT_EQ(both.demand.vehicles[0].release_time, 500.0);
  EXPECT_DOUBLE_EQ(both.demand.last_release, 500.0);
  for (std::size_t i = 1; i < 5; ++i) {
    EXPECT_EQ(both.demand.vehicles[i].origin, 0);  // the only OD with weight
    EXPECT_EQ(both.demand.vehicles[i].destination, 1);
    EXPECT_LT(both.demand.vehicles[i].release_time, 10.0);
  }
  // the seed draws the demand: same seed same demand, another seed another one
  const std::string g10 = gen + "total = 10\nduration = 60\n";
  const auto a = parse_scenario(g10, "ok", {"simulation.seed=4"}).demand.vehicles;
  const auto b = parse_scenario(g10, "ok", {"simulation.seed=4"}).demand.vehicles;
  const auto c = parse_scenario(g10, "ok", {"simulation.seed=5"}).demand.vehicles;
  EXPECT_EQ(a[3].release_time, b[3].release_time);
  EXPECT_NE(a[3].release_time, c[3].release_time);
  // echoed in the JSON
  const auto j = scenario_to_json(d);
  EXPECT_EQ(j["demand"]["vehicle_count"], 30);
  EXPECT_EQ(j["demand"]["generate"]["weights"], "width-product");
  EXPECT_EQ(j["demand"]["generate"]["profile"].size(), 3U);
  EXPECT_EQ(scenario_to_json(both)["demand"]["generate"]["matrix"][0][1], 1.0);
  // overrides reach the generator, arrays included
  const ScenarioDef o = parse_scenario(gen + "total = 30\nduration = 150\n", "ok",
                                       {"demand.generate.total=12", "demand.generate.duration=120",
                                        "demand.generate.profile=[0, 1]"});
  ASSERT_EQ(o.demand.vehicles.size(), 12U);
  for (const auto& v : o.demand.vehicles) EXPECT_GE(v.release_time, 60.0);
}

TEST(ScenarioIo, GeneratedDemandErrors) {
  const std::string gen = base() + "[demand.generate]\n";
  const std::string ok = "total = 10\nduration = 120\n";  // lines 11, 12; further keys from line 13
  expect_parts(
      error_of(gen + "duration = 120\n"),
      {"bad.toml:10:1: key 'demand.generate.total': expected the number of vehicles, got nothing"});
  expect_parts(error_of(gen + "total = 10\n"),
               {"key 'demand.generate.duration': expected the release window"});
  expect_parts(
      error_of(gen + "total = 0\nduration = 120\n"),
      {"bad.toml:11:9: key 'demand.generate.total': expected an integer in [1, 1000000], got 0"});
  expect_parts(error_of(gen + "total = 2.5\nduration = 120\n"), {"bad.toml:11:9:", "got 2.5"});
  expect_parts(error_of(gen + "total = 10\nduration = -1\n"),
               {"bad.toml:12:12: key 'demand.generate.duration': expected a number > 0, got -1"});
  expect_parts(error_of(gen + ok + "interval = 0\n"),
               {"bad.toml:13:12: key 'demand.generate.interval': expected a number > 0"});
  expect_parts(error_of(gen + ok + "drain_limit = 0\n"),
               {"bad.toml:13:15: key 'demand.generate.drain_limit': expected a number > 0"});
  expect_parts(error_of(gen + ok + "weights = \"uniform\"\n"),
               {"bad.toml:13:11: key 'demand.generate.weights': expected \"width-product\"",
                "got \"uniform\""});
  expect_parts(
      error_of(gen + ok +
               "weights = \"width-product\"\nmatrix = [[1, 1, 1], [1, 1, 1], [1, 1, 1]]\n"),
      {"bad.toml:14:10: key 'demand.generate.matrix': expected either demand.generate.weights or "
       "demand.generate.matrix, not both"});
  // matrix shape and values
  expect_parts(error_of(gen + ok + "matrix = [[1, 1, 1]]\n"),
               {"bad.toml:13:10: key 'demand.generate.matrix': expected 3 rows (one per origin "
                "branch), got 1"});
  expect_parts(error_of(gen + ok + "matrix = [[1, 1, 1], [1], [1, 1, 1]]\n"),
               {"bad.toml:13:22: key 'demand.generate.matrix[1]': expected 3 numbers (one per "
                "destination branch), "
                "got 1"});
  expect_parts(
      error_of(gen + ok + "matrix = [[1, -1, 1], [1, 1, 1], [1, 1, 1]]\n"),
      {"bad.toml:13:15: key 'demand.generate.matrix[0][1]': expected a number >= 0, got -1"});
  expect_parts(error_of(gen + ok + "matrix = [[1, nan, 1], [1, 1, 1], [1, 1, 1]]\n"),
               {"key 'demand.generate.matrix[0][1]': expected a finite number"});
  expect_parts(error_of(gen + ok + "matrix = [[1, \"x\", 1], [1, 1, 1], [1, 1, 1]]\n"),
               {"key 'demand.generate.matrix[0][1]': expected a number, got \"x\""});
  expect_parts(error_of(gen + ok + "matrix = [[0, 0, 0], [0, 0, 0], [0, 0, 0]]\n"),
               {"bad.toml:13:10: key 'demand.generate.matrix': expected at least one weight > 0, "
                "got all 0"});
  expect_parts(error_of(gen + ok + "matrix = 3\n"),
               {"key 'demand.generate.matrix': expected an array of 3 rows"});
  // profile: one multiplier per interval, >= 0, not all 0
  expect_parts(error_of(gen + ok + "profile = [1]\n"),
               {"bad.toml:13:11: key 'demand.generate.profile': expected 2 multipliers (one per 60 "
                "s interval of "
                "demand.generate.duration = 120 s), got 1"});
  expect_parts(error_of(gen + ok + "profile = []\n"),
               {"key 'demand.generate.profile': expected 2 multipliers"});
  expect_parts(
      error_of(gen + ok + "profile = [1, -0.5]\n"),
      {"bad.toml:13:15: key 'demand.generate.profile[1]': expected a number >= 0, got -0.5"});
  expect_parts(error_of(gen + ok + "profile = [0, 0]\n"),
               {"key 'demand.generate.profile': expected at least one multiplier > 0, got all 0"});
  expect_parts(error_of(gen + ok + "profile = 1\n"),
               {"key 'demand.generate.profile': expected an array of numbers"});
  expect_parts(error_of(gen + ok + "flows = [1]\n"),
               {"bad.toml:13:1: unknown key 'demand.generate.flows'", "total, duration, interval"});
  expect_parts(error_of(base() + "[demand]\ngenerate = 3\n"),
               {"key 'demand.generate': expected a table, got 3"});
  // and from --set
  expect_parts(error_of(gen + ok, {"demand.generate.total=-3"}),
               {"--set demand.generate.total: key 'demand.generate.total': expected an integer"});
  expect_parts(
      error_of(gen + ok, {"demand.generate.profile=[1,2,3]"}),
      {"--set demand.generate.profile: key 'demand.generate.profile': expected 2 multipliers"});
}

TEST(ScenarioIo, MacroIntervalIsAMultipleOfTheStep) {
  EXPECT_EQ(
      parse_scenario(base() + "[output]\nmacro_interval = 30\n", "ok").params.output.macro_interval,
      30.0);
  EXPECT_EQ(parse_scenario(base(), "ok").params.output.macro_interval, 60.0);
  EXPECT_NO_THROW(parse_scenario(base() + "[output]\nmacro_interval = 0.3\n",
                                 "ok"));  // 3 steps, through rounding
  expect_parts(error_of(base() + "[output]\nmacro_interval = 0.25\n"),
               {"bad.toml:11:18: key 'output.macro_interval': expected a positive multiple of "
                "simulation.dt = 0.1, "
                "got 0.25"});
  expect_parts(error_of(base() + "[output]\nmacro_interval = 0\n"),
               {"key 'output.macro_interval'"});
  expect_parts(error_of(base(), {"output.macro_interval=0.05"}), {"--set output.macro_interval:"});
}

TEST(ScenarioIo, OverridesApply) {
  const ScenarioDef d = parse_scenario(
      base(), "ok.toml",
      {"controller.circular.mu1=12", "simulation.seed=3", "geometry.outer_radius=90",
       " speed.v_star = 11.5 ", "geometry.branches[1].entry_width=8", "name=\"renamed\"",
       "simulation.stop_on_collision=true", "controller.circular.mu1=13"});
  EXPECT_EQ(d.params.circular.mu1, 13.0);  // the last --set wins
  EXPECT_EQ(d.params.simulation.seed, 3U);
  EXPECT_EQ(d.geometry.outer_radius, 90.0);
  EXPECT_EQ(d.params.speed.v_star, 11.5);
  EXPECT_EQ(d.geometry.branches[1].entry_width, 8.0);
  EXPECT_EQ(d.name, "renamed");
  EXPECT_TRUE(d.params.simulation.stop_on_collision);
  // a whole table as an inline table
  const ScenarioDef e =
      parse_scenario(base(), "ok.toml", {"controller.straight.entering={mu1=1, mu2=2}"});
  EXPECT_EQ(e.params.straight.entering.mu1, 1.0);
  EXPECT_EQ(e.params.straight.entering.mu2, 2.0);
  // a demand vehicle's origin by name
  const ScenarioDef f =
      parse_scenario(base() + "[[demand.vehicles]]\norigin = 0\ndestination = 0\n", "ok.toml",
                     {"demand.vehicles[0].origin=\"B\""});
  EXPECT_EQ(f.demand.vehicles[0].origin, 2);
}

TEST(ScenarioIo, OverrideErrorsNameTheSet) {
  expect_parts(
      error_of(base(), {"controller.circular.mu9=1"}),
      {"--set controller.circular.mu9: unknown key 'controller.circular.mu9'", "expected one of"});
  expect_parts(error_of(base(), {"contoller.circular.mu1=1"}),
               {"--set contoller.circular.mu1: unknown key 'contoller'"});
  expect_parts(error_of(base(), {"controller.circular={mu9=5}"}),
               {"--set controller.circular: unknown key 'controller.circular.mu9'"});
  expect_parts(error_of(base(), {"simulation.seed=1.5"}),
               {"--set simulation.seed: key 'simulation.seed': expected an integer >= 0, got 1.5"});
  expect_parts(error_of(base(), {"vehicle.length=\"long\""}),
               {"--set vehicle.length: key 'vehicle.length': expected a number, got \"long\""});
  expect_parts(error_of(base(), {"controller.circular.mu1=-3"}),
               {"--set controller.circular.mu1: key 'controller.circular.mu1': expected a number > "
                "0, got -3"});
  // an override that breaks a constraint on another key is still named
  expect_parts(error_of(base(), {"geometry.outer_radius=40"}),
               {"--set geometry.outer_radius: key 'geometry.inner_radius': expected a number < "
                "geometry.outer_radius (40)"});
  expect_parts(error_of(base(), {"vehicle.width=6.9"}),
               {"--set vehicle.width: key 'geometry.branches[0].entry_width'", "expected"});
  expect_parts(error_of(base(), {"vehicle.v_max=10"}), {"--set vehicle.v_max: key 'speed.v_star'"});
  expect_parts(error_of(base(), {"geometry.branches[1].angle_deg=5"}),
               {"--set geometry.branches[1].angle_deg: key 'geometry.branches[1]'", "overlap"});
  // malformed
  expect_parts(error_of(base(), {"controller.circular.mu1"}),
               {"--set controller.circular.mu1: expected key=value"});
  expect_parts(error_of(base(), {"=3"}), {"--set =3: expected key=value"});
  expect_parts(error_of(base(), {"controller..mu1=3"}),
               {"--set controller..mu1: expected a dotted key"});
  expect_parts(
      error_of(base(), {"controller.circular.mu1="}),
      {"--set controller.circular.mu1: key 'controller.circular.mu1': expected a TOML value"});
  expect_parts(error_of(base(), {"controller.circular.mu1=abc"}),
               {"--set controller.circular.mu1:", "expected a TOML value", "got \"abc\""});
  expect_parts(error_of(base(), {"controller.circular.mu1=1\nx = 2"}),
               {"--set controller.circular.mu1:", "expected"});
  expect_parts(error_of(base(), {"geometry.branches[5].angle_deg=1"}),
               {"--set geometry.branches[5].angle_deg: key 'geometry.branches'",
                "expected an array with an element [5]"});
  expect_parts(
      error_of(base(), {"geometry.inner_radius.x=1"}),
      {"--set geometry.inner_radius.x: key 'geometry.inner_radius': expected a table, got 46"});
  expect_parts(error_of(base(), {"geometry.branches[0]=1"}),
               {"--set geometry.branches[0]: expected a dotted key"});
}

TEST(ScenarioIo, LoadFromFileAndMissingFile) {
  const auto dir = std::filesystem::temp_directory_path() /
                   ("lanefree_scenario_io_" + std::to_string(std::random_device{}()));
  std::filesystem::create_directories(dir);
  const std::string path = (dir / "two_branches.toml").string();
  {
    std::ofstream out(path);
    out << base() << "[simulation]\nduration = 30\n";
  }
  const ScenarioDef d = load_scenario(path, {"simulation.seed=7"});
  EXPECT_EQ(d.name, "two_branches");
  EXPECT_EQ(d.source_path, path);
  EXPECT_EQ(d.params.simulation.duration, 30.0);
  EXPECT_EQ(d.params.simulation.seed, 7U);
  {
    std::ofstream out(path);
    out << base() << "[simulation]\nduration = -30\n";
  }
  try {
    load_scenario(path);
    ADD_FAILURE() << "no error";
  } catch (const ScenarioError& e) {
    expect_parts(e.what(), {path + ":11:12: key 'simulation.duration': expected a number > 0"});
  }
  std::filesystem::remove_all(dir);

  const std::string missing = (dir / "nope.toml").string();
  try {
    load_scenario(missing);
    ADD_FAILURE() << "no error";
  } catch (const ScenarioError& e) {
    expect_parts(e.what(), {missing, "cannot open"});
  }
}

TEST(ScenarioIo, EtoileLoads) {
  const ScenarioDef d = load_scenario(etoile_path());
  EXPECT_EQ(d.name, "etoile");
  EXPECT_EQ(d.geometry.inner_radius, 46.0);
  EXPECT_EQ(d.geometry.outer_radius, 84.0);
  ASSERT_EQ(d.geometry.branches.size(), 12U);
  EXPECT_EQ(d.geometry.branches[0].name, "Champs-Elysees");
  EXPECT_EQ(d.geometry.branches[0].angle_deg, 0.0);
  EXPECT_EQ(d.geometry.branches[0].entry_width, 13.92);
  EXPECT_EQ(d.geometry.branches[4].entry_width, 8.79);
  EXPECT_EQ(d.geometry.branches[4].exit_width, 4.40);
  EXPECT_EQ(d.geometry.branches[11].angle_deg, 328.8);
  for (const auto& b : d.geometry.branches) EXPECT_EQ(b.length, 65.0);
  EXPECT_TRUE(d.demand.vehicles.empty());

  // the parameters written out in the file are exactly the code's defaults
  auto strip = [](nlohmann::json j) {
    for (const char* k : {"name", "source_path", "geometry", "demand"}) j.erase(k);
    return j;
  };
  EXPECT_EQ(strip(scenario_to_json(d)), strip(scenario_to_json(ScenarioDef{})));
}

// every parameter appears in etoile.toml, so users see all they can tune,
// and every JSON key path is accepted back as a --set
TEST(ScenarioIo, EtoileWritesOutEveryParameter) {
  const toml::table file = toml::parse(read_text(etoile_path()), etoile_path());
  auto j = scenario_to_json(ScenarioDef{});
  for (const char* k : {"name", "source_path", "geometry", "demand"}) j.erase(k);
  std::vector<std::string> overrides;
  const auto flat = j.flatten();  // "/controller/circular/mu1" -> value
  for (auto it = flat.begin(); it != flat.end(); ++it) {
    std::string dotted = it.key().substr(1);
    for (char& c : dotted) {
      if (c == '/') c = '.';
    }
    EXPECT_TRUE(file.at_path(dotted)) << dotted << " is not written out in etoile.toml";
    overrides.push_back(dotted + "=" + it.value().dump());
  }
  EXPECT_GT(overrides.size(), 60U);
  EXPECT_NO_THROW(load_scenario(etoile_path(), overrides));
}

// random byte mutations of a valid file: succeed or throw ScenarioError, nothing else
TEST(ScenarioIo, FuzzedInputNeverCrashes) {
  std::string valid = read_text(etoile_path());
  const auto empty = valid.find("vehicles = []");
  ASSERT_NE(empty, std::string::npos);
  valid.replace(empty, 13,
                "[[demand.vehicles]]\nrelease_time = 1\norigin = \"Foch\"\ndestination = 3\n"
                "lateral = 2\nspeed = 5\n");
  ASSERT_NO_THROW(parse_scenario(valid, "fuzz.toml"));
  std::mt19937 rng(12345);
  const std::string alphabet = "=[]{}\".,#\n 0123456789-+.eEinfatrsu_abcxyz\x01\xff\xc3\xa9";
  int accepted = 0;
  for (int iter = 0; iter < 1500; ++iter) {
    std::string text = valid;
    const int edits = 1 + static_cast<int>(rng() % 4);
    for (int e = 0; e < edits; ++e) {
      const std::size_t pos = rng() % text.size();
      const char c = alphabet[rng() % alphabet.size()];
      switch (rng() % 4) {
        case 0:
          text[pos] = c;
          break;
        case 1:
          text.insert(text.begin() + static_cast<std::ptrdiff_t>(pos), c);
          break;
        case 2:
          text.erase(pos, 1 + rng() % 8);
          break;
        default:
          text[pos] = static_cast<char>(rng() % 256);
          break;
      }
    }
    try {
      parse_scenario(text, "fuzz.toml");
      ++accepted;
    } catch (const ScenarioError& e) {
      EXPECT_TRUE(contains(e.what(), "fuzz.toml")) << e.what();
    }
  }
  // mutations inside comments keep the file valid, so some must pass
  EXPECT_GT(accepted, 0);

  // overrides built from random fragments
  const std::vector<std::string> keys = {"controller.circular.mu1",
                                         "geometry.branches[3].angle_deg",
                                         "demand.vehicles[0].origin",
                                         "x",
                                         "a.b[",
                                         "simulation"};
  const std::vector<std::string> values = {"1",   "-1", "\"Foch\"", "{a=1}", "[1,2]",
                                           "nan", "",   "=",        "[[x]]"};
  // each is applied or rejected with a message that names the --set (never the file)
  int applied = 0, rejected = 0;
  for (int iter = 0; iter < 300; ++iter) {
    const std::string key = keys[rng() % keys.size()];
    const std::string o = key + "=" + values[rng() % values.size()];
    try {
      parse_scenario(valid, "fuzz.toml", {o});
      ++applied;
    } catch (const ScenarioError& e) {
      ++rejected;
      EXPECT_EQ(std::string(e.what()).rfind("--set " + key, 0), 0U) << o << ": " << e.what();
    }
  }
  EXPECT_GT(applied, 0);  // e.g. controller.circular.mu1=1
  EXPECT_GT(rejected, 0);
}

}  // namespace
}  // namespace lanefree
