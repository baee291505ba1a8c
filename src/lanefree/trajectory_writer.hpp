// trajectories.csv (or trajectories.csv.gz) written off the simulation's thread:
// the rows of each step are copied into batches that a thread of the writer's
// own formats and writes (plain, or gzip through zlib), so the step loop only
// copies. The bytes are the same as when formatted in the loop.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <exception>
#include <filesystem>
#include <mutex>
#include <span>
#include <string>
#include <thread>
#include <vector>

#include "lanefree/simulation.hpp"

namespace lanefree {

// the header line of trajectories.csv (newline included)
extern const char* const kTrajectoryHeader;

class TrajectoryWriter {
 public:
  // creates (truncates) `path` and writes the header; gzip: a gzip stream of the
  // same text. Throws std::runtime_error naming the file when it cannot be opened.
  TrajectoryWriter(const std::filesystem::path& path, bool gzip);
  // an unclosed writer stops its thread and leaves the file as it is
  ~TrajectoryWriter();
  TrajectoryWriter(const TrajectoryWriter&) = delete;
  TrajectoryWriter& operator=(const TrajectoryWriter&) = delete;

  // the rows of the step that starts at time t, in their order
  void write(double t, std::span<const Row> rows);
  // writes what is left, closes the file and joins the thread; throws
  // std::runtime_error when anything could not be written
  void close();

 private:
  struct Stamped {
    double t;
    Row row;
  };
  using Batch = std::vector<Stamped>;
  static constexpr std::size_t kBatchRows = 8192;  // rows handed over at a time
  static constexpr std::size_t kMaxQueued = 16;    // batches waiting (bounds the memory)

  void hand_over();  // the current batch to the thread (waits while the queue is full)
  void run();        // the writer thread
  void put(const char* data, std::size_t size);  // on the writer thread

  std::filesystem::path path_;
  bool gzip_;
  void* file_ = nullptr;  // std::FILE* or gzFile, used by the writer thread once started
  Batch current_;
  std::mutex mutex_;
  std::condition_variable ready_;  // a batch queued, or closing
  std::condition_variable room_;   // a batch taken
  std::deque<Batch> queue_;        // guarded by mutex_
  std::vector<Batch> spare_;       // emptied batches for reuse, guarded by mutex_
  bool closing_ = false;           // guarded by mutex_
  bool failed_ = false;            // written by the writer thread, read after join
  bool closed_ = false;
  std::thread thread_;
};

}  // namespace lanefree
