// run_scenario in-process with a generated demand: macro.csv against the
// trajectories it summarises, the books of releases and exits, how the run ended
// (network empty or drain limit), and determinism. A short cut of the rush-hour
// scenario (scenarios/etoile-rush.toml) keeps it fast.
#include "lanefree/run.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "lanefree/scenario_io.hpp"
#include "temp_dir.hpp"

namespace lanefree {
namespace {

using lanefree::testing::TempDir;
using lanefree::testing::read_text;

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out(1);
  for (char c : s) {
    if (c == sep) {
      out.emplace_back();
    } else {
      out.back() += c;
    }
  }
  return out;
}

// a CSV as header -> column index, and rows
struct Csv {
  std::vector<std::string> header;
  std::vector<std::vector<std::string>> rows;
  std::size_t col(const std::string& name) const {
    for (std::size_t i = 0; i < header.size(); ++i)
      if (header[i] == name) return i;
    ADD_FAILURE() << "no column " << name;
    return 0;
  }
};

Csv read_csv(const std::filesystem::path& p) {
  Csv c;
  std::istringstream in(read_text(p));
  std::string line;
  std::getline(in, line);
  c.header = split(line, ',');
  while (std::getline(in, line)) c.rows.push_back(split(line, ','));
  return c;
}

std::string fmt_set(const std::string& key, const std::string& value) { return key + "=" + value; }

// the rush-hour scenario cut to `total` vehicles over `window` s
ScenarioDef short_rush(int total, double window, double drain,
                       std::vector<std::string> extra = {}) {
  std::vector<std::string> o = {fmt_set("demand.generate.total", std::to_string(total)),
                                fmt_set("demand.generate.duration", std::to_string(window)),
                                "demand.generate.profile=[0.5, 1]",
                                fmt_set("demand.generate.drain_limit", std::to_string(drain))};
  o.insert(o.end(), extra.begin(), extra.end());
  return load_scenario(std::string(LANEFREE_SOURCE_DIR) + "/scenarios/etoile-rush.toml", o);
}

// the Audit member behind each summary.json key of the two levels
const std::map<std::string, std::int64_t Audit::*> kMember = {
    {"collision_events", &Audit::collision_events},
    {"offroad_vehicle_steps", &Audit::offroad_steps},
    {"wrong_way_vehicle_steps", &Audit::wrong_way_steps},
    {"wrong_exits", &Audit::wrong_exits},
    {"unfinished_trips", &Audit::unfinished},
    {"numerical_issues", &Audit::numerical_issues},
    {"corridor_violation_vehicle_steps", &Audit::corridor_violations},
    {"orientation_beyond_theta_vehicle_steps", &Audit::dev_beyond_theta},
    {"missed_exits", &Audit::missed_exits}};

void set_count(Audit& a, const std::string& key, std::int64_t n) { a.*kMember.at(key) = n; }

const std::vector<std::string> kHard = {"collision_events",        "offroad_vehicle_steps",
                                        "wrong_way_vehicle_steps", "wrong_exits",
                                        "unfinished_trips",        "numerical_issues"};
const std::vector<std::string> kSoft = {"corridor_violation_vehicle_steps",
                                        "orientation_beyond_theta_vehicle_steps", "missed_exits"};

TEST(AuditPassed, EachHardCountAloneFailsTheVerdictAndIsNamed) {
  const Audit clean;
  EXPECT_TRUE(audit_passed(clean));
  EXPECT_TRUE(audit_failures(clean).empty());
  EXPECT_EQ(audit_line(clean), "audit: PASSED");
  // the levels hold exactly these keys, in this order
  std::vector<std::string> hard, soft;
  for (const AuditCount& c : hard_counts(clean)) hard.emplace_back(c.key);
  for (const AuditCount& c : soft_counts(clean)) soft.emplace_back(c.key);
  EXPECT_EQ(hard, kHard);
  EXPECT_EQ(soft, kSoft);

  for (const std::string& key : kHard) {
    SCOPED_TRACE(key);
    Audit a;
    set_count(a, key, 2);
    EXPECT_FALSE(audit_passed(a));
    EXPECT_EQ(audit_failures(a), std::vector<std::string>{key});
    EXPECT_TRUE(audit_soft_findings(a).empty());
    EXPECT_EQ(audit_line(a), "audit: FAILED (hard: " + key + " 2)");
    const nlohmann::json j = audit_to_json(a);
    EXPECT_FALSE(j.at("passed").get<bool>());
    EXPECT_EQ(j.at(key).get<std::int64_t>(), 2) << "the old per-count key stays";
    EXPECT_EQ(j.at("hard").at(key).get<std::int64_t>(), 2);
    EXPECT_EQ(j.at("hard").size(), kHard.size());
    for (const std::string& s : kSoft) EXPECT_EQ(j.at("soft").at(s).get<std::int64_t>(), 0) << s;
  }
}

TEST(AuditPassed, EachSoftCountAloneLeavesItPassedAndIsReported) {
  for (const std::string& key : kSoft) {
    SCOPED_TRACE(key);
    Audit a;
    set_count(a, key, 5);
    EXPECT_TRUE(audit_passed(a));
    EXPECT_TRUE(audit_failures(a).empty());
    EXPECT_EQ(audit_soft_findings(a), std::vector<std::string>{key});
    const nlohmann::json j = audit_to_json(a);
    EXPECT_TRUE(j.at("passed").get<bool>());
    EXPECT_EQ(j.at(key).get<std::int64_t>(), 5);
    EXPECT_EQ(j.at("soft").at(key).get<std::int64_t>(), 5);
    EXPECT_EQ(j.at("soft").size(), kSoft.size());
    for (const std::string& h : kHard) EXPECT_EQ(j.at("hard").at(h).get<std::int64_t>(), 0) << h;
  }
  Audit a;
  a.corridor_violations = 12;
  EXPECT_EQ(audit_line(a), "audit: PASSED (soft: corridor 12 vehicle-steps)");
  a.dev_beyond_theta = 3;
  EXPECT_EQ(audit_line(a),
            "audit: PASSED (soft: corridor 12, orientation beyond Theta 3 vehicle-steps)");
  a.missed_exits = 1;
  EXPECT_EQ(audit_line(a),
            "audit: PASSED (soft: corridor 12, orientation beyond Theta 3 vehicle-steps, missed "
            "exits 1)");
  // with a hard count as well: FAILED, the hard counts first
  a.collision_events = 1;
  a.unfinished = 4;
  EXPECT_EQ(audit_line(a),
            "audit: FAILED (hard: collision_events 1, unfinished_trips 4; soft: corridor 12, "
            "orientation beyond Theta 3 vehicle-steps, missed exits 1)");
  EXPECT_EQ(audit_failures(a), (std::vector<std::string>{"collision_events", "unfinished_trips"}));
  // counted but on neither level: limit hits, safety and boundary activity, not released
  Audit d;
  d.accel_limit_hits = 5;
  d.safety_active = 7;
  d.boundary_active = 3;
  d.bounds_crossed = 2;
  d.collision_steps = 9;  // pair-steps go with collision_events, not on their own
  EXPECT_TRUE(audit_passed(d));
  EXPECT_EQ(audit_line(d), "audit: PASSED");
}

TEST(RunMacro, ShortRushHourBooksAndTrajectoriesAgree) {
  const ScenarioDef sc = short_rush(40, 120.0, 150.0);
  TempDir tmp("lanefree-run");
  RunOptions opt;
  opt.out_dir = (tmp / "run").string();
  const RunResult res = run_scenario(sc, opt);
  const Csv m = read_csv(tmp / "run" / "macro.csv");
  ASSERT_FALSE(m.rows.empty());
  const std::string head = "t_start,t_end,on_roundabout,exited,mean_speed,flow_vph";
  EXPECT_EQ(read_text(tmp / "run" / "macro.csv").rfind(head, 0), 0U);
  EXPECT_EQ(m.header.size(), 12U + 12U + 12U);  // det_0..11 and max_queue_0..11

  // samples tile the run: 60 s each, the last one ends with the run
  const double t_end = res.simulated_seconds;
  EXPECT_EQ(m.rows.size(), static_cast<std::size_t>(std::ceil(t_end / 60.0 - 1e-9)));
  std::int64_t released = 0, exited = 0, entered = 0;
  for (std::size_t i = 0; i < m.rows.size(); ++i) {
    const auto& r = m.rows[i];
    EXPECT_NEAR(std::stod(r[m.col("t_start")]), 60.0 * static_cast<double>(i), 1e-9);
    const double te = std::stod(r[m.col("t_end")]);
    EXPECT_NEAR(te, i + 1 == m.rows.size() ? t_end : 60.0 * static_cast<double>(i + 1), 1e-3);
    released += std::stoll(r[m.col("released")]);
    exited += std::stoll(r[m.col("exited")]);
    entered += std::stoll(r[m.col("entered")]);
    const std::string& v = r[m.col("mean_speed")];
    if (!v.empty()) {
      EXPECT_GE(std::stod(v), 0.0);
      EXPECT_LE(std::stod(v), sc.params.vehicle.v_max);
    }
    EXPECT_GE(std::stod(r[m.col("flow_vph")]), 0.0);
  }
  EXPECT_EQ(released, 40);
  EXPECT_EQ(exited, res.exited);
  EXPECT_GE(entered, exited);
  EXPECT_LE(entered, 40);

  // on_roundabout and mean_speed of the first sample, and on_roundabout_start of
  // the second (the ring count in its first step, t = 60 s), recomputed from
  // trajectories.csv
  const Csv tr = read_csv(tmp / "run" / "trajectories.csv");
  const std::size_t ct = tr.col("t"), cx = tr.col("x"), cy = tr.col("y"), cv = tr.col("v");
  double ring_steps = 0.0, speed = 0.0;
  std::int64_t at_60 = 0;
  for (const auto& r : tr.rows) {
    const double t = std::stod(r[ct]);
    const double rad = std::hypot(std::stod(r[cx]), std::stod(r[cy]));
    if (rad < sc.geometry.inner_radius || rad > sc.geometry.outer_radius) continue;
    if (std::abs(t - 60.0) < 1e-6) ++at_60;
    if (t >= 60.0 - 1e-6) continue;
    ring_steps += 1.0;
    speed += std::stod(r[cv]);
  }
  ASSERT_GT(ring_steps, 0.0);
  EXPECT_NEAR(std::stod(m.rows[0][m.col("on_roundabout")]), ring_steps / 600.0, 1e-3);
  EXPECT_NEAR(std::stod(m.rows[0][m.col("mean_speed")]), speed / ring_steps, 1e-3);
  ASSERT_GE(m.rows.size(), 2U);
  EXPECT_GT(at_60, 0);
  EXPECT_EQ(std::stoll(m.rows[1][m.col("on_roundabout_start")]), at_60);
  EXPECT_EQ(std::stoll(m.rows[0][m.col("on_roundabout_start")]), 0);  // nobody on the ring at t = 0

  // how it ended, in summary.json
  const auto& d = res.summary.at("drain");
  EXPECT_NEAR(d.at("last_release_s").get<double>(), sc.demand.last_release, 1e-12);
  EXPECT_EQ(d.at("drain_limit_s").get<double>(), 150.0);
  const std::string how = d.at("ended_by").get<std::string>();
  if (how == "empty") {
    EXPECT_FALSE(d.at("drain_limit_hit").get<bool>());
    EXPECT_NEAR(d.at("drain_time_s").get<double>(), t_end - sc.demand.last_release, 1e-9);
    EXPECT_EQ(res.exited, 40);
  } else {
    EXPECT_EQ(how, "drain_limit");
    EXPECT_TRUE(d.at("drain_time_s").is_null());
    EXPECT_NEAR(t_end, sc.demand.last_release + 150.0, 0.1 + 1e-9);
  }
  EXPECT_EQ(res.summary.at("macro").at("samples").get<std::size_t>(), m.rows.size());
}

TEST(RunMacro, DrainLimitEndsTheRunAndIsReported) {
  // 5 s after the last release nobody can be out yet: the drain limit must stop the run
  const ScenarioDef sc = short_rush(20, 30.0, 5.0, {"demand.generate.profile=[1]"});
  TempDir tmp("lanefree-run");
  RunOptions opt;
  opt.out_dir = (tmp / "run").string();
  opt.write_trajectories = false;
  const RunResult res = run_scenario(sc, opt);
  const auto& d = res.summary.at("drain");
  EXPECT_EQ(d.at("ended_by").get<std::string>(), "drain_limit");
  EXPECT_TRUE(d.at("drain_limit_hit").get<bool>());
  EXPECT_TRUE(d.at("drain_time_s").is_null());
  EXPECT_GT(d.at("on_network_at_end").get<int>(), 0);
  EXPECT_GE(res.simulated_seconds, sc.demand.last_release + 5.0 - 1e-9);
  EXPECT_LT(res.simulated_seconds, sc.demand.last_release + 5.0 + 0.1 + 1e-9);
  EXPECT_LT(res.exited, 20);
  // an explicit demand ends by its duration, without a drain limit
  ScenarioDef plain = sc;
  plain.demand.generate.reset();
  plain.params.simulation.duration = 10.0;
  opt.out_dir = (tmp / "plain").string();
  const RunResult p = run_scenario(plain, opt);
  EXPECT_EQ(p.summary.at("drain").at("ended_by").get<std::string>(), "duration");
  EXPECT_TRUE(p.summary.at("drain").at("drain_limit_s").is_null());
  EXPECT_FALSE(p.summary.at("drain").at("drain_limit_hit").get<bool>());
}

TEST(RunMacro, MacroCsvIsDeterministic) {
  const ScenarioDef sc =
      short_rush(15, 60.0, 20.0, {"demand.generate.profile=[1]", "output.macro_interval=10"});
  TempDir tmp("lanefree-run");
  RunOptions opt;
  opt.write_trajectories = false;
  opt.out_dir = (tmp / "a").string();
  run_scenario(sc, opt);
  opt.out_dir = (tmp / "b").string();
  run_scenario(sc, opt);
  const std::string a = read_text(tmp / "a" / "macro.csv");
  EXPECT_GT(a.size(), 100U);
  EXPECT_EQ(a, read_text(tmp / "b" / "macro.csv"));
}

}  // namespace
}  // namespace lanefree
