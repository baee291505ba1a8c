// The real `lanefree` executable: exit codes, one-line error messages that name
// file, line and key, the run directory and its files, determinism, atomic
// replacement, --strict, interruption by SIGINT, the supported envelope, and
// `lanefree generate`.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <gtest/gtest.h>

#include "envelope_cases.hpp"
#include "temp_dir.hpp"

#include <algorithm>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <string_view>
#include <thread>
#include <vector>

#include <nlohmann/json.hpp>

#if __has_include(<toml++/toml.hpp>)
#include <toml++/toml.hpp>
#else
#include <toml++/toml.h>
#endif

namespace {

namespace fs = std::filesystem;
using lanefree::testing::TempDir;
using lanefree::testing::contains;
using lanefree::testing::read_text;
using lanefree::testing::write_text;

// ---------------------------------------------------------------------------
// running the binary, reading its output

fs::path lanefree_bin() {
  if (const char* env = std::getenv("LANEFREE_BIN"); env != nullptr && *env != '\0') return env;
  std::error_code ec;
  const fs::path self = fs::read_symlink("/proc/self/exe", ec);
  return ec ? fs::path("lanefree") : self.parent_path() / "lanefree";
}

int count_lines(std::string_view s) { return static_cast<int>(std::count(s.begin(), s.end(), '\n')); }

std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

std::vector<std::string> lines_of(const std::string& text) {
  std::vector<std::string> out = split(text, '\n');
  if (!out.empty() && out.back().empty()) out.pop_back();
  return out;
}


struct Result {
  int rc = -1;  // exit code, or 128 + signal when killed by one
  std::string out;
  std::string err;
};

// starts lanefree with args in cwd, stdout/stderr to files in cwd; returns the pid
pid_t spawn(const fs::path& cwd, const std::vector<std::string>& args, const std::string& tag) {
  const std::string bin = lanefree_bin().string();
  const std::string out_path = (cwd / (tag + ".stdout")).string();
  const std::string err_path = (cwd / (tag + ".stderr")).string();
  std::vector<std::string> argv_s{bin};
  argv_s.insert(argv_s.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_s) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (::chdir(cwd.c_str()) != 0) ::_exit(120);
    const int o = ::open(out_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    const int e = ::open(err_path.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    if (o < 0 || e < 0) ::_exit(121);
    ::dup2(o, STDOUT_FILENO);
    ::dup2(e, STDERR_FILENO);
    ::close(o);
    ::close(e);
    ::execv(bin.c_str(), argv.data());
    ::_exit(122);
  }
  return pid;
}

int decode_status(int status) {
  if (WIFEXITED(status)) return WEXITSTATUS(status);
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return -1;
}

Result collect(const fs::path& cwd, const std::string& tag, int status) {
  Result r;
  r.rc = decode_status(status);
  r.out = read_text(cwd / (tag + ".stdout"));
  r.err = read_text(cwd / (tag + ".stderr"));
  fs::remove(cwd / (tag + ".stdout"));
  fs::remove(cwd / (tag + ".stderr"));
  return r;
}

Result run(const fs::path& cwd, const std::vector<std::string>& args) {
  const std::string tag = ".cli";
  const pid_t pid = spawn(cwd, args, tag);
  int status = 0;
  if (pid < 0 || ::waitpid(pid, &status, 0) != pid) return {};
  return collect(cwd, tag, status);
}

// names in dir that look like the leftovers of a staged or replaced run directory
std::vector<std::string> leftovers(const fs::path& dir) {
  std::vector<std::string> out;
  if (!fs::exists(dir)) return out;
  for (const auto& e : fs::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (contains(name, ".partial") || contains(name, ".old-")) out.push_back(name);
  }
  return out;
}

std::string repo_path(const std::string& rel) { return std::string(LANEFREE_SOURCE_DIR) + "/" + rel; }

// the [geometry] block of the shipped Etoile scenario (up to, not including, [vehicle])
std::string etoile_geometry() {
  const std::string text = read_text(repo_path("scenarios/etoile.toml"));
  const auto b = text.find("\n[geometry]\n");
  const auto e = text.find("\n[vehicle]\n");
  if (b == std::string::npos || e == std::string::npos || e < b) return {};
  return text.substr(b + 1, e - b);  // ends with the newline before [vehicle]
}

// line number (1-based) of the n-th (0-based) line that equals `line`, or -1
int line_of(const std::string& text, std::string_view line, int nth = 0) {
  const auto ls = lines_of(text);
  for (std::size_t i = 0; i < ls.size(); ++i) {
    if (ls[i] == line && nth-- == 0) return static_cast<int>(i) + 1;
  }
  return -1;
}

std::string replace_once(std::string s, std::string_view from, std::string_view to) {
  const auto at = s.find(from);
  if (at != std::string::npos) s.replace(at, from.size(), to);
  return s;
}

// three lone vehicles, a minute apart: each finishes before the next one starts
std::string small_scenario(const std::string& geometry) {
  return "name = \"small\"\n" + geometry +
         "[simulation]\n"
         "duration = 200.0\n"
         "seed = 7\n"
         "\n"
         "[[demand.vehicles]]\n"
         "release_time = 0.0\n"
         "origin = \"Champs-Elysees\"\n"
         "destination = 6\n"
         "\n"
         "[[demand.vehicles]]\n"
         "release_time = 60.0\n"
         "origin = 3\n"
         "destination = 9\n"
         "\n"
         "[[demand.vehicles]]\n"
         "release_time = 120.0\n"
         "origin = 7\n"
         "destination = 2\n";
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    geometry_ = etoile_geometry();
    ASSERT_FALSE(geometry_.empty()) << "no [geometry] block in scenarios/etoile.toml";
    ASSERT_TRUE(fs::exists(lanefree_bin())) << "lanefree binary not found at " << lanefree_bin();
  }

  // a bad scenario: exit code 2, one line on stderr naming each part, no output left
  void expect_rejected(const std::vector<std::string>& args, std::initializer_list<std::string> parts) {
    const Result r = run(dir_.path(), args);
    EXPECT_EQ(r.rc, 2) << "stderr: " << r.err;
    EXPECT_EQ(count_lines(r.err), 1) << "expected one message, got:\n" << r.err;
    EXPECT_TRUE(r.err.rfind("error: ", 0) == 0) << r.err;
    for (const auto& p : parts) EXPECT_TRUE(contains(r.err, p)) << "missing '" << p << "' in: " << r.err;
    EXPECT_FALSE(fs::exists(dir_ / "out")) << "an output directory was left behind";
    EXPECT_FALSE(fs::exists(dir_ / "runs")) << "a default run directory was created";
    EXPECT_TRUE(leftovers(dir_.path()).empty()) << "stray staging directory: " << leftovers(dir_.path())[0];
  }

  void expect_bad_file(const std::string& name, const std::string& text,
                       std::initializer_list<std::string> parts) {
    write_text(dir_ / name, text);
    expect_rejected({"run", name, "--out", "out"}, parts);
    // check reports the same error in the same way
    expect_rejected({"check", name}, parts);
  }

  std::string geometry_;
  TempDir dir_{"lanefree-cli"};
};

// ---------------------------------------------------------------------------
// basic invocation

TEST_F(Cli, VersionHelpAndUsage) {
  Result r = run(dir_.path(), {"--version"});
  EXPECT_EQ(r.rc, 0);
  EXPECT_TRUE(contains(r.out, "lanefree 0.")) << r.out;
  EXPECT_TRUE(r.out.find_first_of("0123456789") != std::string::npos);

  r = run(dir_.path(), {"--help"});
  EXPECT_EQ(r.rc, 0);
  EXPECT_TRUE(contains(r.out, "run")) << r.out;
  EXPECT_TRUE(contains(r.out, "check")) << r.out;
  EXPECT_TRUE(contains(r.out, "generate")) << r.out;

  r = run(dir_.path(), {"run"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_FALSE(r.err.empty());

  r = run(dir_.path(), {});
  EXPECT_EQ(r.rc, 2) << "no subcommand";

  r = run(dir_.path(), {"run", "x.toml", "--no-such-option"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_FALSE(fs::exists(dir_ / "runs"));
  // a command line CLI11 rejects is one message too
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_TRUE(r.err.rfind("error: ", 0) == 0) << r.err;
  EXPECT_TRUE(contains(r.err, "--no-such-option")) << r.err;

  // a seed that is not a number
  r = run(dir_.path(), {"run", "x.toml", "--seed", "abc"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_TRUE(contains(r.err, "--seed")) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "runs"));
}

TEST_F(Cli, ParamsListsTheRegistry) {
  Result r = run(dir_.path(), {"params"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "controller.circular.mu1")) << r.out;
  EXPECT_TRUE(contains(r.out, "derived: speed.v_star / geometry.outer_radius")) << r.out;
  r = run(dir_.path(), {"params", "--json"});
  EXPECT_EQ(r.rc, 0) << r.err;
  const nlohmann::json j = nlohmann::json::parse(r.out);
  EXPECT_GT(j.size(), 90U);
  EXPECT_EQ(j[0]["key"], "vehicle.length");
  r = run(dir_.path(), {"params", "--markdown"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_EQ(r.out.rfind("| key | unit | range | default | paper | meaning |", 0), 0U) << r.out;
  r = run(dir_.path(), {"params", "--json", "--markdown"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
}

TEST_F(Cli, CheckDescribesEtoile) {
  const Result r = run(dir_.path(), {"check", repo_path("scenarios/etoile.toml")});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "12 branches")) << r.out;
  EXPECT_TRUE(contains(r.out, "144 ODs")) << r.out;
  // D54 makes six ODs two branches away short ones; the radius behind it
  EXPECT_TRUE(contains(r.out, "18 visible, 18 next-branch, 108 invisible")) << r.out;
  EXPECT_TRUE(contains(r.out, "planned turn radius 6.00 m")) << r.out;
  // of the 18 short ODs 14 loop in and 2 take the exit arc (D67)
  EXPECT_TRUE(contains(r.out, "short ODs: 14 loop in to their exit (D37, D47), 2 take its exit arc (D67), 2 (27) alone"))
      << r.out;
  EXPECT_TRUE(r.err.empty()) << r.err;
}

TEST_F(Cli, CheckDescribesTheRushHour) {
  const Result r = run(dir_.path(), {"check", repo_path("scenarios/etoile-rush.toml")});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "vehicles 1600")) << r.out;
  EXPECT_TRUE(contains(r.out, "generated 1600 of them over 1560 s")) << r.out;
  EXPECT_TRUE(contains(r.out, "drain limit 1200 s")) << r.out;
  const Result e = run(dir_.path(), {"check", repo_path("scenarios/etoile-rush-entering.toml")});
  EXPECT_EQ(e.rc, 0) << e.err;
}

// ---------------------------------------------------------------------------
// bad input: exit 2, one message with file, line and key, nothing written

TEST_F(Cli, BadGeneratedDemand) {
  const int line = count_lines(geometry_) + 4;
  expect_bad_file("od.toml", geometry_ + "[demand.generate]\ntotal = 10\nduration = 60\nmatrix = [[1]]\n",
                  {"od.toml:" + std::to_string(line) + ":", "demand.generate.matrix", "expected 12 rows"});
  write_text(dir_ / "ok.toml", geometry_ + "[demand.generate]\ntotal = 10\nduration = 60\n");
  expect_rejected({"run", "ok.toml", "--out", "out", "--set", "demand.generate.profile=[1, 2]"},
                  {"--set demand.generate.profile", "expected 1 multiplier (one per 60 s interval"});
}

TEST_F(Cli, UnknownKey) {
  const int line = count_lines(geometry_) + 2;
  expect_bad_file("unknown.toml", geometry_ + "[vehicle]\nlenght = 4.2\n",
                  {"unknown.toml:" + std::to_string(line) + ":", "vehicle.lenght", "unknown key"});
}

TEST_F(Cli, WrongType) {
  const int line = count_lines(geometry_) + 2;
  expect_bad_file("type.toml", geometry_ + "[vehicle]\nlength = \"long\"\n",
                  {"type.toml:" + std::to_string(line) + ":", "vehicle.length", "expected a number"});
}

TEST_F(Cli, OutOfRange) {
  const int line = count_lines(geometry_) + 2;
  expect_bad_file("range.toml", geometry_ + "[vehicle]\ndelta_max_deg = 95\n",
                  {"range.toml:" + std::to_string(line) + ":", "vehicle.delta_max_deg", "95"});
}

TEST_F(Cli, InnerRadiusNotBelowOuter) {
  const std::string text = replace_once(geometry_, "inner_radius = 46.0", "inner_radius = 90.0");
  ASSERT_NE(text, geometry_);
  write_text(dir_ / "radii.toml", text);
  expect_rejected({"run", "radii.toml", "--out", "out"}, {"radii.toml:", "geometry.inner_radius", "90"});
  // the position is that of [geometry] or of one of the two radii
  const Result r = run(dir_.path(), {"check", "radii.toml"});
  bool at_line = false;
  for (int l : {line_of(text, "[geometry]"), 2, 3})
    at_line = at_line || contains(r.err, "radii.toml:" + std::to_string(l) + ":");
  EXPECT_TRUE(at_line) << r.err;

  // equal radii are rejected too
  write_text(dir_ / "equal.toml", replace_once(geometry_, "inner_radius = 46.0", "inner_radius = 84.0"));
  expect_rejected({"run", "equal.toml", "--out", "out"}, {"equal.toml:", "geometry.inner_radius"});
}

TEST_F(Cli, OverlappingBranchMouths) {
  // Friedland (branch 1) moved next to the Champs-Elysees mouth
  const std::string text = replace_once(geometry_, "angle_deg = 30.5", "angle_deg = 5.0");
  ASSERT_NE(text, geometry_);
  const int line = line_of(text, "[[geometry.branches]]", 1);
  expect_bad_file("overlap.toml", text,
                  {"overlap.toml:" + std::to_string(line) + ":", "geometry.branches[1]", "overlap"});
}

TEST_F(Cli, DesiredSpeedNotBelowMaximum) {
  // the ring speed tracking needs v* < v_max (decisions.md D4)
  const int line = count_lines(geometry_) + 2;
  expect_bad_file("vstar.toml", geometry_ + "[speed]\nv_star = 30.0\n",
                  {"vstar.toml:" + std::to_string(line) + ":", "speed.v_star", "v_max"});
  expect_bad_file("vstar-eq.toml", geometry_ + "[speed]\nv_star = 25.0\n",
                  {"vstar-eq.toml:" + std::to_string(line) + ":", "speed.v_star"});
  // the same constraint reached through the other key
  expect_bad_file("vmax.toml", geometry_ + "[vehicle]\nv_max = 10.0\n",
                  {"vmax.toml:", "speed.v_star", "v_max"});
}

TEST_F(Cli, TomlSyntaxError) {
  const int line = count_lines(geometry_) + 2;
  expect_bad_file("syntax.toml", geometry_ + "[speed]\nv_star = = 3\n",
                  {"syntax.toml:" + std::to_string(line) + ":", "syntax"});
}

TEST_F(Cli, MissingFile) {
  expect_rejected({"run", "missing.toml", "--out", "out"}, {"missing.toml"});
  expect_rejected({"check", "missing.toml"}, {"missing.toml"});
}

TEST_F(Cli, BadSetOverride) {
  write_text(dir_ / "small.toml", small_scenario(geometry_));
  expect_rejected({"run", "small.toml", "--out", "out", "--set", "vehicle.no_such_key=1"},
                  {"--set", "vehicle.no_such_key"});
  expect_rejected({"run", "small.toml", "--out", "out", "--set", "vehicle.length=abc"},
                  {"--set", "vehicle.length"});
  expect_rejected({"run", "small.toml", "--out", "out", "--set", "vehicle.length=-1"},
                  {"--set", "vehicle.length", "-1"});
  expect_rejected({"run", "small.toml", "--out", "out", "--set", "vehicle.length=\"x\""},
                  {"--set", "vehicle.length"});
  expect_rejected({"run", "small.toml", "--out", "out", "--set", "novalue"}, {"--set"});
  expect_rejected({"run", "small.toml", "--out", "out", "--set", "speed.v_star=25"},
                  {"--set", "speed.v_star"});
  expect_rejected({"check", "small.toml", "--set", "vehicle.no_such_key=1"}, {"--set", "vehicle.no_such_key"});
}

TEST_F(Cli, BadSeedOption) {
  write_text(dir_ / "small.toml", small_scenario(geometry_));
  expect_rejected({"run", "small.toml", "--out", "out", "--seed", "-5"}, {"--seed"});
  expect_rejected({"run", "small.toml", "--out", "out", "--seed", "99999999999999999999"}, {"--seed"});
}

TEST_F(Cli, DirectoryAsScenario) {
  fs::create_directories(dir_ / "adir.toml");
  expect_rejected({"run", "adir.toml", "--out", "out"}, {"adir.toml", "cannot"});
}

// ---------------------------------------------------------------------------
// the supported envelope (docs/envelope.md)

TEST_F(Cli, GeometryJustOutsideTheEnvelope) {
  for (const auto& c : lanefree::testing::envelope_just_outside()) {
    SCOPED_TRACE(c.what);
    const std::string name = c.what + ".toml";
    write_text(dir_ / name, c.text());
    expect_rejected({"check", name},
                    {c.position(name) + ": expected ", c.expected, ", got " + c.got});
  }
}

TEST_F(Cli, GeometryAtTheBoundsOfTheEnvelope) {
  for (const auto& c : lanefree::testing::envelope_at_bounds()) {
    SCOPED_TRACE(c.what);
    const std::string name = c.what + ".toml";
    write_text(dir_ / name, c.text());
    const Result r = run(dir_.path(), {"check", name});
    EXPECT_EQ(r.rc, 0) << r.err;
    EXPECT_TRUE(contains(r.out, name + ": ok")) << r.out;
  }
}

// ---------------------------------------------------------------------------
// lanefree generate

// the names in dir
std::vector<std::string> names_in(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.push_back(e.path().filename().string());
  std::sort(out.begin(), out.end());
  return out;
}

TEST_F(Cli, GenerateHelp) {
  const Result r = run(dir_.path(), {"generate", "--help"});
  EXPECT_EQ(r.rc, 0) << r.err;
  for (const char* opt :
       {"--seed N", "--out FILE", "--name NAME", "--demand VEH_PER_MIN", "--duration S"})
    EXPECT_TRUE(contains(r.out, opt)) << opt << " missing in:\n" << r.out;
  EXPECT_TRUE(names_in(dir_.path()).empty());
}

TEST_F(Cli, GenerateToStandardOutputLoads) {
  const Result r = run(dir_.path(), {"generate", "--seed", "3"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_TRUE(names_in(dir_.path()).empty()) << "generate without --out wrote a file";
  EXPECT_EQ(r.out.rfind("# A generated roundabout (lanefree generate --seed 3).", 0), 0U) << r.out;
  EXPECT_FALSE(contains(r.out, "[demand")) << "no --demand, no demand";
  write_text(dir_ / "g.toml", r.out);
  const Result c = run(dir_.path(), {"check", "g.toml"});
  EXPECT_EQ(c.rc, 0) << c.err;
  EXPECT_TRUE(contains(c.out, "scenario 'generated-3'")) << c.out;
  EXPECT_TRUE(contains(c.out, "vehicles 0")) << c.out;
  // seed 1 when none is given
  const Result d = run(dir_.path(), {"generate"});
  ASSERT_EQ(d.rc, 0) << d.err;
  EXPECT_EQ(d.out, run(dir_.path(), {"generate", "--seed", "1"}).out);
  EXPECT_TRUE(contains(d.out, "name = \"generated-1\"")) << d.out;
}

TEST_F(Cli, GenerateOutWritesAFileThatLoads) {
  write_text(dir_ / "g.toml", "an older file, to be replaced\n");
  const Result r = run(dir_.path(), {"generate", "--seed", "5", "--out", "g.toml", "--name", "five",
                                     "--demand", "20", "--duration", "300"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(r.err.empty()) << r.err;
  EXPECT_TRUE(contains(r.out, "g.toml: scenario 'five'")) << r.out;
  EXPECT_EQ(names_in(dir_.path()), std::vector<std::string>{"g.toml"})
      << "a temporary file was left behind";
  const Result c = run(dir_.path(), {"check", "g.toml"});
  EXPECT_EQ(c.rc, 0) << c.err;
  EXPECT_TRUE(contains(c.out, "scenario 'five'")) << c.out;
  // 20 vehicles a minute for 300 s
  EXPECT_TRUE(contains(c.out, "vehicles 100")) << c.out;
  EXPECT_TRUE(contains(c.out, "generated 100 of them over 300 s")) << c.out;
  // --demand alone releases over 1200 s
  ASSERT_EQ(run(dir_.path(), {"generate", "--seed", "5", "--out", "h.toml", "--demand", "3"}).rc,
            0);
  const Result h = run(dir_.path(), {"check", "h.toml"});
  EXPECT_EQ(h.rc, 0) << h.err;
  EXPECT_TRUE(contains(h.out, "generated 60 of them over 1200 s")) << h.out;
}

TEST_F(Cli, GenerateSameSeedSameBytes) {
  const Result a = run(dir_.path(), {"generate", "--seed", "7"});
  const Result b = run(dir_.path(), {"generate", "--seed", "7"});
  ASSERT_EQ(a.rc, 0) << a.err;
  ASSERT_EQ(b.rc, 0) << b.err;
  EXPECT_TRUE(a.out == b.out);
  ASSERT_EQ(run(dir_.path(), {"generate", "--seed", "7", "--out", "seven.toml"}).rc, 0);
  EXPECT_TRUE(read_text(dir_ / "seven.toml") == a.out) << "the file differs from standard output";
  const Result c = run(dir_.path(), {"generate", "--seed", "8"});
  ASSERT_EQ(c.rc, 0) << c.err;
  EXPECT_NE(a.out, c.out);
}

TEST_F(Cli, GenerateBadArgumentsWriteNothing) {
  write_text(dir_ / "keep.toml", "kept\n");
  // one message, exit 2, nothing on standard output, no file, the existing file kept
  auto expect_bad = [&](std::vector<std::string> args, const std::string& part) {
    SCOPED_TRACE(part);
    for (const char* out : {"g.toml", "keep.toml", ""}) {
      std::vector<std::string> a = {"generate"};
      if (*out != '\0') a.insert(a.end(), {"--out", out});
      a.insert(a.end(), args.begin(), args.end());
      const Result r = run(dir_.path(), a);
      EXPECT_EQ(r.rc, 2) << r.err;
      EXPECT_EQ(count_lines(r.err), 1) << r.err;
      EXPECT_TRUE(r.err.rfind("error: ", 0) == 0) << r.err;
      EXPECT_TRUE(contains(r.err, part)) << r.err;
      EXPECT_TRUE(r.out.empty()) << r.out;
      EXPECT_EQ(names_in(dir_.path()), std::vector<std::string>{"keep.toml"});
      EXPECT_EQ(read_text(dir_ / "keep.toml"), "kept\n");
    }
  };
  for (const char* seed :
       {"-1", "abc", "1.5", "", "+3", "0x10", "9223372036854775808", "99999999999999999999"})
    expect_bad({"--seed", seed}, "--seed");
  expect_bad({"--seed"}, "--seed");  // no value (last on the line)
  expect_bad({"--demand", "fast"}, "--demand");
  expect_bad({"--demand", "-1"}, "--demand");
  expect_bad({"--demand", "1e9"}, "--demand");
  expect_bad({"--duration", "600"}, "--duration");
  expect_bad({"--demand", "10", "--duration", "0"}, "--duration");
  expect_bad({"--demand", "10", "--duration", "1e9"}, "--duration");
  expect_bad({"--demand", "nan"}, "--demand");
  expect_bad({"--name", "a\"b"}, "--name");
  expect_bad({"--name", ""}, "--name");
  expect_bad({"--no-such-option"}, "--no-such-option");
  // a place that cannot hold the file
  const Result r = run(dir_.path(), {"generate", "--out", "nowhere/g.toml"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_TRUE(contains(r.err, "--out")) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "nowhere"));
  EXPECT_EQ(run(dir_.path(), {"generate", "--out", "."}).rc, 2);
  EXPECT_EQ(names_in(dir_.path()), std::vector<std::string>{"keep.toml"});
}

// ---------------------------------------------------------------------------
// a valid run and its files

TEST_F(Cli, SmallRunWritesEveryFile) {
  write_text(dir_ / "small.toml", small_scenario(geometry_));
  const Result r = run(dir_.path(), {"run", "small.toml", "--out", "run", "--quiet"});
  ASSERT_EQ(r.rc, 0) << r.err;
  const fs::path run_dir = dir_ / "run";
  for (const char* f : {"trajectories.csv", "trips.csv", "macro.csv", "geometry.json", "corridors.json",
                        "summary.json", "replay.html"})
    EXPECT_TRUE(fs::is_regular_file(run_dir / f)) << f;
  EXPECT_TRUE(leftovers(dir_.path()).empty());

  // trajectories.csv
  const auto traj = lines_of(read_text(run_dir / "trajectories.csv"));
  ASSERT_GE(traj.size(), 2U);
  EXPECT_EQ(traj[0].rfind("t,id,x,y,theta,v,F,delta", 0), 0U) << traj[0];
  const std::size_t ncols = split(traj[0], ',').size();
  std::vector<bool> seen(3, false);
  for (std::size_t i = 1; i < traj.size(); ++i) {
    const auto f = split(traj[i], ',');
    ASSERT_EQ(f.size(), ncols) << traj[i];
    const int id = std::stoi(f[1]);
    ASSERT_TRUE(id >= 0 && id < 3) << traj[i];
    seen[static_cast<std::size_t>(id)] = true;
    for (int c : {2, 3}) {  // x and y to 1 micrometre or better
      const std::string& v = f[static_cast<std::size_t>(c)];
      const auto dot = v.find('.');
      ASSERT_NE(dot, std::string::npos) << traj[i];
      EXPECT_GE(v.size() - dot - 1, 6U) << "column " << c << " of: " << traj[i];
    }
  }
  EXPECT_TRUE(seen[0] && seen[1] && seen[2]);

  // trips.csv: one row per demand vehicle, each out at its destination
  const auto trips = lines_of(read_text(run_dir / "trips.csv"));
  ASSERT_EQ(trips.size(), 4U);
  EXPECT_EQ(trips[0].rfind("id,origin,destination,release_time,exit_time,exit_branch", 0), 0U) << trips[0];
  const int want[3][2] = {{0, 6}, {3, 9}, {7, 2}};
  for (int i = 0; i < 3; ++i) {
    const auto f = split(trips[static_cast<std::size_t>(i) + 1], ',');
    ASSERT_GE(f.size(), 6U);
    EXPECT_EQ(std::stoi(f[0]), i);
    EXPECT_EQ(std::stoi(f[1]), want[i][0]);
    EXPECT_EQ(std::stoi(f[2]), want[i][1]);
    EXPECT_DOUBLE_EQ(std::stod(f[3]), 60.0 * i);
    EXPECT_FALSE(f[4].empty()) << "trip " << i << " did not exit";
    EXPECT_EQ(f[5], f[2]) << "trip " << i << " left by a wrong branch";
  }

  // geometry.json equals the scenario (read independently with toml++)
  const std::string sc_text = read_text(dir_ / "small.toml");
  const toml::table sc = toml::parse(std::string_view(sc_text), std::string_view("small.toml"));
  const auto geo = nlohmann::json::parse(read_text(run_dir / "geometry.json"));
  EXPECT_EQ(geo.at("inner_radius").get<double>(), sc["geometry"]["inner_radius"].value<double>().value());
  EXPECT_EQ(geo.at("outer_radius").get<double>(), sc["geometry"]["outer_radius"].value<double>().value());
  EXPECT_EQ(geo.at("dt").get<double>(), 0.1);  // the default
  EXPECT_EQ(geo.at("vehicle").at("length").get<double>(), 4.2);
  EXPECT_EQ(geo.at("vehicle").at("width").get<double>(), 1.7);
  const toml::array* branches = sc["geometry"]["branches"].as_array();
  ASSERT_NE(branches, nullptr);
  ASSERT_EQ(geo.at("branches").size(), branches->size());
  ASSERT_EQ(branches->size(), 12U);
  for (std::size_t i = 0; i < branches->size(); ++i) {
    const toml::table& b = *branches->get(i)->as_table();
    const auto& g = geo.at("branches").at(i);
    EXPECT_EQ(g.at("name").get<std::string>(), b["name"].value<std::string>().value());
    EXPECT_EQ(g.at("angle_deg").get<double>(), b["angle_deg"].value<double>().value());
    EXPECT_EQ(g.at("entry_width").get<double>(), b["entry_width"].value<double>().value());
    EXPECT_EQ(g.at("exit_width").get<double>(), b["exit_width"].value<double>().value());
    EXPECT_EQ(g.at("length").get<double>(), b["length"].value<double>().value());
  }

  // corridors.json: every OD, with its inner boundary
  const auto cor = nlohmann::json::parse(read_text(run_dir / "corridors.json"));
  ASSERT_TRUE(cor.at("corridors").is_array());
  EXPECT_EQ(cor.at("corridors").size(), 144U);
  for (const auto& c : cor.at("corridors")) {
    EXPECT_TRUE(c.contains("origin") && c.contains("destination") && c.contains("kind") &&
                c.contains("total_angle_deg") && c.contains("inner"));
    EXPECT_GE(c.at("inner").size(), 2U);
  }

  // summary.json
  const auto sum = nlohmann::json::parse(read_text(run_dir / "summary.json"));
  EXPECT_TRUE(sum.at("audit").at("passed").get<bool>()) << sum.at("audit").dump(1);
  EXPECT_EQ(sum.at("seed").get<std::uint64_t>(), 7U);
  EXPECT_EQ(sum.at("trips").get<int>(), 3);
  EXPECT_EQ(sum.at("exited").get<int>(), 3);
  EXPECT_EQ(sum.at("scenario").get<std::string>(), "small");
  ASSERT_TRUE(sum.at("parameters").is_object());
  EXPECT_EQ(sum.at("parameters").at("simulation").at("seed").get<std::uint64_t>(), 7U);
  EXPECT_EQ(sum.at("parameters").at("simulation").at("duration").get<double>(), 200.0);
  EXPECT_EQ(sum.at("parameters").at("vehicle").at("v_max").get<double>(), 25.0);
  EXPECT_TRUE(sum.contains("timing"));
}

TEST_F(Cli, NoTrajectoriesFlag) {
  write_text(dir_ / "small.toml", small_scenario(geometry_));
  const Result r = run(dir_.path(), {"run", "small.toml", "--out", "run", "--quiet", "--no-trajectories"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "run" / "trajectories.csv"));
  EXPECT_TRUE(fs::exists(dir_ / "run" / "trips.csv"));
  EXPECT_TRUE(fs::exists(dir_ / "run" / "summary.json"));
}

TEST_F(Cli, NoReplayFlag) {
  write_text(dir_ / "small.toml", small_scenario(geometry_));
  const Result r = run(dir_.path(), {"run", "small.toml", "--out", "run", "--no-replay"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "run" / "replay.html"));
  EXPECT_TRUE(fs::exists(dir_ / "run" / "trajectories.csv"));
  EXPECT_FALSE(contains(r.out, "replay.html")) << r.out;
  // --no-trajectories alone still gives a replay
  ASSERT_EQ(
      run(dir_.path(), {"run", "small.toml", "--out", "run2", "--quiet", "--no-trajectories"}).rc,
      0);
  EXPECT_TRUE(fs::exists(dir_ / "run2" / "replay.html"));
}

TEST_F(Cli, ReplaySubcommand) {
  write_text(dir_ / "small.toml", small_scenario(geometry_));
  ASSERT_EQ(run(dir_.path(), {"run", "small.toml", "--out", "run", "--quiet"}).rc, 0);
  const std::string written = read_text(dir_ / "run" / "replay.html");
  ASSERT_FALSE(written.empty());

  // the default output replaces DIR/replay.html with the same bytes
  fs::remove(dir_ / "run" / "replay.html");
  Result r = run(dir_.path(), {"replay", "run"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "replay.html")) << r.out;
  EXPECT_TRUE(contains(r.out, "frames")) << r.out;
  EXPECT_TRUE(read_text(dir_ / "run" / "replay.html") == written);

  r = run(dir_.path(), {"replay", "run/", "--out", "coarse.html", "--interval", "1"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_LT(read_text(dir_ / "coarse.html").size(), written.size());

  // missing or bad input: exit 2, one message naming the file, no output
  fs::remove(dir_ / "run" / "trajectories.csv");
  r = run(dir_.path(), {"replay", "run", "--out", "x.html"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_EQ(count_lines(r.err), 1) << r.err;
  EXPECT_TRUE(contains(r.err, "error: run/trajectories.csv: no such file")) << r.err;
  EXPECT_FALSE(fs::exists(dir_ / "x.html"));
  r = run(dir_.path(), {"replay", "run", "--interval", "0.25"});
  EXPECT_EQ(r.rc, 2);
  r = run(dir_.path(), {"replay", "nowhere"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_TRUE(contains(r.err, "nowhere")) << r.err;
  r = run(dir_.path(), {"replay"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_TRUE(leftovers(dir_.path()).empty());
}

TEST_F(Cli, DefaultRunDirectoryIsRunsSlashName) {
  write_text(dir_ / "small.toml", small_scenario(geometry_));
  const Result r = run(dir_.path(), {"run", "small.toml", "--quiet", "--no-trajectories"});
  ASSERT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(fs::exists(dir_ / "runs" / "small" / "summary.json"));
  EXPECT_TRUE(leftovers(dir_ / "runs").empty());
}

// ---------------------------------------------------------------------------
// determinism

std::string summary_without_timing(const fs::path& p) {
  auto j = nlohmann::json::parse(read_text(p));
  j.erase("timing");
  return j.dump(2);
}

TEST_F(Cli, SameScenarioAndSeedGiveIdenticalFiles) {
  write_text(dir_ / "small.toml", small_scenario(geometry_));
  ASSERT_EQ(run(dir_.path(), {"run", "small.toml", "--out", "a", "--quiet"}).rc, 0);
  ASSERT_EQ(run(dir_.path(), {"run", "small.toml", "--out", "b", "--quiet"}).rc, 0);
  ASSERT_EQ(run(dir_.path(), {"run", "small.toml", "--out", "c", "--quiet", "--seed", "7"}).rc, 0);
  ASSERT_EQ(run(dir_.path(), {"run", "small.toml", "--out", "d", "--quiet", "--seed", "8"}).rc, 0);
  for (const char* other : {"b", "c"}) {
    SCOPED_TRACE(other);
    for (const char* f :
         {"trajectories.csv", "trips.csv", "geometry.json", "corridors.json", "replay.html"})
      EXPECT_TRUE(read_text(dir_ / "a" / f) == read_text(dir_ / other / f)) << f << " differs";
    EXPECT_EQ(summary_without_timing(dir_ / "a" / "summary.json"),
              summary_without_timing(dir_ / other / "summary.json"));
  }

  // a different seed draws other alphas
  auto alphas = [&](const char* run_dir) {
    const auto ls = lines_of(read_text(dir_ / run_dir / "trips.csv"));
    const auto head = split(ls.at(0), ',');
    const auto col = static_cast<std::size_t>(std::find(head.begin(), head.end(), "alpha") - head.begin());
    std::vector<std::string> out;
    for (std::size_t i = 1; i < ls.size(); ++i) out.push_back(split(ls[i], ',').at(col));
    return out;
  };
  const auto a = alphas("a");
  const auto d = alphas("d");
  ASSERT_EQ(a.size(), 3U);
  ASSERT_EQ(d.size(), 3U);
  EXPECT_NE(a, d);
  for (std::size_t i = 0; i < a.size(); ++i) EXPECT_NE(a[i], d[i]) << "trip " << i;
  EXPECT_EQ(nlohmann::json::parse(read_text(dir_ / "d" / "summary.json")).at("seed").get<int>(), 8);
}

// ---------------------------------------------------------------------------
// the run directory as a whole

TEST_F(Cli, RerunReplacesRunDirectoryCompletely) {
  write_text(dir_ / "small.toml", small_scenario(geometry_));
  ASSERT_EQ(run(dir_.path(), {"run", "small.toml", "--out", "run", "--quiet"}).rc, 0);
  write_text(dir_ / "run" / "stray.txt", "left from before\n");
  fs::create_directories(dir_ / "run" / "sub");
  write_text(dir_ / "run" / "trips.csv", "garbage\n");
  ASSERT_TRUE(fs::exists(dir_ / "run" / "trajectories.csv"));

  // the second run writes no trajectories: the old file must not survive either
  ASSERT_EQ(run(dir_.path(), {"run", "small.toml", "--out", "run", "--quiet", "--no-trajectories"}).rc, 0);
  EXPECT_FALSE(fs::exists(dir_ / "run" / "stray.txt"));
  EXPECT_FALSE(fs::exists(dir_ / "run" / "sub"));
  EXPECT_FALSE(fs::exists(dir_ / "run" / "trajectories.csv"));
  EXPECT_EQ(read_text(dir_ / "run" / "trips.csv").rfind("id,origin,", 0), 0U);
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir_ / "run")) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  EXPECT_EQ(names, (std::vector<std::string>{"corridors.json", "geometry.json", "macro.csv", "replay.html",
                                             "summary.json", "trips.csv"}));
  EXPECT_TRUE(leftovers(dir_.path()).empty());
}

TEST_F(Cli, BadInputKeepsPreviousRun) {
  write_text(dir_ / "small.toml", small_scenario(geometry_));
  ASSERT_EQ(run(dir_.path(), {"run", "small.toml", "--out", "run", "--quiet"}).rc, 0);
  const std::string before = read_text(dir_ / "run" / "trips.csv");
  const Result r = run(dir_.path(), {"run", "small.toml", "--out", "run", "--set", "vehicle.width=-1"});
  EXPECT_EQ(r.rc, 2);
  EXPECT_EQ(read_text(dir_ / "run" / "trips.csv"), before);
  EXPECT_TRUE(leftovers(dir_.path()).empty());
}

TEST_F(Cli, OutWithTrailingSlash) {
  write_text(dir_ / "small.toml", small_scenario(geometry_));
  for (int i = 0; i < 2; ++i) {  // fresh, then replacing
    const Result r = run(dir_.path(), {"run", "small.toml", "--out", "run/", "--quiet"});
    EXPECT_EQ(r.rc, 0) << r.err;
    EXPECT_TRUE(fs::exists(dir_ / "run" / "summary.json"));
    EXPECT_TRUE(leftovers(dir_.path()).empty());
    EXPECT_TRUE(leftovers(dir_ / "run").empty());
  }
}

TEST_F(Cli, StrictReturns3OnlyWhenTheAuditFails) {
  write_text(dir_ / "small.toml", small_scenario(geometry_));
  // 5 s: no trip can finish, a hard count, so the verdict fails
  Result r = run(dir_.path(), {"run", "small.toml", "--out", "short", "--strict", "--set",
                               "simulation.duration=5"});
  EXPECT_EQ(r.rc, 3) << r.err;
  // the audit line names the hard counts that failed it, as summary.json spells them
  EXPECT_TRUE(contains(r.out, "audit: FAILED (hard: unfinished_trips 3)\n")) << r.out;
  // the run directory is still written, and says why
  auto sum = nlohmann::json::parse(read_text(dir_ / "short" / "summary.json"));
  EXPECT_FALSE(sum.at("audit").at("passed").get<bool>());
  EXPECT_EQ(sum.at("audit").at("unfinished_trips").get<int>(), 3);
  EXPECT_EQ(sum.at("audit").at("hard").at("unfinished_trips").get<int>(), 3);

  r = run(dir_.path(), {"run", "small.toml", "--out", "short", "--quiet", "--set", "simulation.duration=5"});
  EXPECT_EQ(r.rc, 0) << "without --strict a failed audit is not an error";

  r = run(dir_.path(), {"run", "small.toml", "--out", "full", "--strict"});
  EXPECT_EQ(r.rc, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "audit: PASSED\n")) << r.out;

  // a soft count alone (the exiting phase's Theta at 5 deg: the leavers turn out
  // of the ring beyond it) is reported and leaves the verdict passed
  r = run(dir_.path(), {"run", "small.toml", "--out", "soft", "--strict", "--set",
                        "controller.straight.exiting.Theta_deg=5"});
  EXPECT_EQ(r.rc, 0) << r.out << r.err;
  sum = nlohmann::json::parse(read_text(dir_ / "soft" / "summary.json"));
  const auto& audit = sum.at("audit");
  EXPECT_TRUE(audit.at("passed").get<bool>()) << audit.dump(1);
  const auto steps = audit.at("soft").at("orientation_beyond_theta_vehicle_steps").get<int>();
  EXPECT_GT(steps, 0);
  EXPECT_EQ(audit.at("orientation_beyond_theta_vehicle_steps").get<int>(), steps);
  for (const auto& [key, count] : audit.at("hard").items()) EXPECT_EQ(count.get<int>(), 0) << key;
  EXPECT_EQ(audit.at("hard").size(), 6U);
  EXPECT_TRUE(contains(r.out, "audit: PASSED (soft: orientation beyond Theta " +
                                  std::to_string(steps) + " vehicle-steps)\n"))
      << r.out;
  EXPECT_TRUE(leftovers(dir_.path()).empty());
}

// ---------------------------------------------------------------------------
// interruption

TEST_F(Cli, SigintAbandonsTheRun) {
  // one vehicle now and one after ~11.5 days of simulated time: the run lasts
  // minutes (even in Release), so the signal always finds it in the step loop.
  // (scenarios/etoile-each-od.toml finishes in about 0.1 s in Release.)
  write_text(dir_ / "long.toml", "name = \"long\"\n" + geometry_ +
                                     "[simulation]\nduration = 2.0e9\n\n"
                                     "[[demand.vehicles]]\nrelease_time = 0.0\norigin = 0\ndestination = 6\n\n"
                                     "[[demand.vehicles]]\nrelease_time = 1.0e9\norigin = 3\ndestination = 9\n");
  const fs::path runs = dir_ / "runs";
  const pid_t pid = spawn(dir_.path(), {"run", "long.toml", "--out", "runs/long", "--quiet"}, ".long");
  ASSERT_GT(pid, 0);
  // the staging directory appears once the signal handlers are installed
  const std::string partial = ".long.partial-" + std::to_string(pid);
  const auto t0 = std::chrono::steady_clock::now();
  while (!fs::exists(runs / partial) && std::chrono::steady_clock::now() - t0 < std::chrono::seconds(30))
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  EXPECT_TRUE(fs::exists(runs / partial)) << "no staging directory " << partial;
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_EQ(::kill(pid, SIGINT), 0);

  int status = 0;
  bool done = false;
  const auto t1 = std::chrono::steady_clock::now();
  while (std::chrono::steady_clock::now() - t1 < std::chrono::seconds(30)) {
    if (::waitpid(pid, &status, WNOHANG) == pid) {
      done = true;
      break;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  if (!done) {
    ::kill(pid, SIGKILL);
    ::waitpid(pid, &status, 0);
    FAIL() << "lanefree did not stop within 30 s of SIGINT";
  }
  const Result r = collect(dir_.path(), ".long", status);
  EXPECT_EQ(r.rc, 130) << r.err;
  EXPECT_TRUE(contains(r.err, "interrupted")) << r.err;
  EXPECT_FALSE(fs::exists(runs / "long"));
  EXPECT_TRUE(leftovers(runs).empty()) << leftovers(runs)[0];
}

}  // namespace
