// The worker pool, and the promise made of it: every output file of a run is the
// same byte for byte at 1, 2 and 4 threads (summary.json apart from its timing),
// with the trajectories written plain or gzip by the writer thread.
#include "lanefree/parallel.hpp"

#include <gtest/gtest.h>
#include <zlib.h>

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <map>
#include <stdexcept>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "lanefree/run.hpp"
#include "lanefree/scenario_io.hpp"
#include "lanefree/trajectory_writer.hpp"
#include "temp_dir.hpp"

namespace lanefree {
namespace {

using lanefree::testing::read_text;
using lanefree::testing::TempDir;

TEST(WorkerPool, EveryIndexOnceAtEachThreadCount) {
  for (int threads : {1, 2, 4}) {
    WorkerPool pool(threads);
    EXPECT_EQ(pool.threads(), threads);
    for (std::size_t n : {0U, 1U, 3U, 1000U}) {
      std::vector<std::atomic<int>> seen(n);
      std::vector<int> worker(n, -1);
      pool.for_each(n, [&](std::size_t i, int w) {
        seen[i].fetch_add(1);
        worker[i] = w;
      });
      for (std::size_t i = 0; i < n; ++i) {
        EXPECT_EQ(seen[i].load(), 1) << "threads " << threads << " n " << n << " i " << i;
        EXPECT_GE(worker[i], 0);
        EXPECT_LT(worker[i], threads);
      }
    }
  }
}

TEST(WorkerPool, AnExceptionInABodyReachesTheCaller) {
  WorkerPool pool(2);
  EXPECT_THROW(pool.for_each(100, [](std::size_t i, int) {
    if (i == 57) throw std::runtime_error("body");
  }),
               std::runtime_error);
  // and the pool goes on working
  std::atomic<int> count{0};
  pool.for_each(10, [&](std::size_t, int) { count.fetch_add(1); });
  EXPECT_EQ(count.load(), 10);
}

std::string gunzip(const std::filesystem::path& p) {
  gzFile f = gzopen(p.c_str(), "rb");
  if (f == nullptr) return {};
  std::string out;
  char buf[1 << 16];
  int got = 0;
  while ((got = gzread(f, buf, sizeof buf)) > 0) out.append(buf, static_cast<std::size_t>(got));
  gzclose(f);
  return out;
}

// FNV-1a, to name a file's content in a failure message
std::uint64_t fnv1a(const std::string& s) {
  std::uint64_t h = 1469598103934665603ULL;
  for (unsigned char c : s) h = (h ^ c) * 1099511628211ULL;
  return h;
}

// every file of a run directory, summary.json without its timing
std::map<std::string, std::string> outputs(const std::filesystem::path& dir) {
  std::map<std::string, std::string> files;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    std::string text = read_text(e.path());
    if (name == "summary.json") {
      nlohmann::json j = nlohmann::json::parse(text);
      j.erase("timing");
      text = j.dump();
    } else if (name == "trajectories.csv.gz") {
      text = gunzip(e.path());
    }
    files[name] = text;
  }
  return files;
}

TEST(Threads, EveryOutputFileIsTheSameAt1And2And4Threads) {
  // a short rush hour: busy enough for the braking-path guard to act
  const ScenarioDef sc = load_scenario(
      std::string(LANEFREE_SOURCE_DIR) + "/scenarios/etoile-rush.toml",
      {"demand.generate.total=90", "demand.generate.duration=100", "demand.generate.profile=[1, 1]",
       "demand.generate.drain_limit=30"});
  TempDir tmp("lanefree-threads");
  std::map<std::string, std::string> first;
  for (int threads : {1, 2, 4}) {
    RunOptions opt;
    opt.threads = threads;
    opt.out_dir = (tmp / ("t" + std::to_string(threads))).string();
    const RunResult res = run_scenario(sc, opt);
    if (threads == 1) {
      EXPECT_GT(res.audit.contact_guard_brakes, 0) << "the guard's parallel pass was not exercised";
      EXPECT_GT(res.audit.neighbor_pairs, 0);
    }
    const auto files = outputs(opt.out_dir);
    ASSERT_TRUE(files.count("trajectories.csv"));
    EXPECT_EQ(files.size(), 7U);  // trajectories, trips, macro, geometry, corridors, summary, replay
    if (first.empty()) {
      first = files;
      continue;
    }
    for (const auto& [name, text] : first) {
      ASSERT_TRUE(files.count(name)) << name;
      EXPECT_EQ(fnv1a(files.at(name)), fnv1a(text)) << name << " differs at " << threads << " threads";
      EXPECT_TRUE(files.at(name) == text) << name;
    }
  }
  // gzip: the same text in trajectories.csv.gz, at 2 threads
  RunOptions opt;
  opt.threads = 2;
  opt.gzip_trajectories = true;
  opt.out_dir = (tmp / "gz").string();
  run_scenario(sc, opt);
  const auto files = outputs(opt.out_dir);
  ASSERT_TRUE(files.count("trajectories.csv.gz"));
  EXPECT_FALSE(files.count("trajectories.csv"));
  EXPECT_TRUE(files.at("trajectories.csv.gz") == first.at("trajectories.csv"));
  EXPECT_LT(std::filesystem::file_size(tmp / "gz" / "trajectories.csv.gz"),
            first.at("trajectories.csv").size() / 2);
}

TEST(TrajectoryWriter, WritesTheHeaderAndRowsInOrderAcrossBatches) {
  TempDir tmp("lanefree-writer");
  for (bool gz : {false, true}) {
    const auto path = tmp / (gz ? "t.csv.gz" : "t.csv");
    TrajectoryWriter w(path, gz);
    std::vector<Row> rows(5000);
    for (std::size_t i = 0; i < rows.size(); ++i)
      rows[i] = Row{static_cast<int>(i), 1.0, -2.0, 0.5, 3.0, 0.25, -0.125, Phase::Rotating, 0.0,
                    true, 0.0, 12.0, 2, 7};
    for (int step = 0; step < 4; ++step) w.write(0.1 * step, rows);  // more than one batch
    w.close();
    const std::string text = gz ? gunzip(path) : read_text(path);
    ASSERT_EQ(text.rfind(kTrajectoryHeader, 0), 0U);
    std::size_t lines = 0;
    for (char c : text) lines += c == '\n';
    EXPECT_EQ(lines, 1U + 4U * rows.size());
    EXPECT_NE(text.find("\n0.300,4999,1.000000,-2.000000,0.5000000,3.000000,0.250000,-0.1250000,"),
              std::string::npos);
    EXPECT_NE(text.find(",12.000,leader,7\n"), std::string::npos);
  }
}

TEST(TrajectoryWriter, AFileThatCannotBeCreatedIsNamed) {
  TempDir tmp("lanefree-writer");
  try {
    TrajectoryWriter w(tmp / "no-such-dir" / "trajectories.csv", false);
    FAIL() << "no exception";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("trajectories.csv"), std::string::npos);
  }
}

}  // namespace
}  // namespace lanefree
