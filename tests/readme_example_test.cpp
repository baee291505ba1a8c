// The README's own-roundabout example is a scenario that loads and passes the
// audit's verdict, with every vehicle out: what a newcomer copies must work.
#include <gtest/gtest.h>

#include <fstream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "lanefree/run.hpp"
#include "lanefree/scenario_io.hpp"
#include "lanefree/simulation.hpp"

namespace lanefree {
namespace {

std::string readme_toml() {
  std::ifstream in(std::string(LANEFREE_SOURCE_DIR) + "/README.md");
  std::stringstream ss;
  ss << in.rdbuf();
  const std::string s = ss.str();
  const std::string open = "```toml\n";
  const auto a = s.find(open);
  if (a == std::string::npos) return {};
  const auto b = s.find("```", a + open.size());
  return b == std::string::npos ? std::string{} : s.substr(a + open.size(), b - a - open.size());
}

TEST(ReadmeExample, LoadsRunsAndPassesTheVerdict) {
  const std::string text = readme_toml();
  ASSERT_FALSE(text.empty()) << "README.md has a ```toml block";
  ScenarioDef sc;
  ASSERT_NO_THROW(sc = parse_scenario(text, "mine.toml"));
  Simulation sim(std::make_shared<const Model>(sc));
  std::vector<Row> rows;
  while (!sim.finished()) sim.step(rows);
  sim.finalize();
  const Audit& a = sim.audit();
  EXPECT_TRUE(audit_passed(a)) << "hard counts: " << audit_failures(a).size();
  EXPECT_EQ(a.unfinished, 0);
  EXPECT_EQ(a.collision_events, 0);
  EXPECT_EQ(a.offroad_steps, 0);
  EXPECT_EQ(a.wrong_way_steps, 0);
  EXPECT_GT(sim.trips().size(), 0U);
}

}  // namespace
}  // namespace lanefree
