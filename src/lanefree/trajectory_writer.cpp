#include "lanefree/trajectory_writer.hpp"

#include <zlib.h>

#include <cstdio>
#include <iterator>
#include <stdexcept>
#include <utility>

#include <fmt/format.h>

namespace lanefree {

const char* const kTrajectoryHeader =
    "t,id,x,y,theta,v,F,delta,phase,s_d,in_corridor,offroad,v_desired,conflict,conflict_with\n";

namespace {

constexpr const char* kConflictNames[] = {"none", "cross", "leader", "contact"};

// one trajectories.csv line
void format_row(fmt::memory_buffer& buf, double t, const Row& r) {
  fmt::format_to(std::back_inserter(buf),
                 "{:.3f},{},{:.6f},{:.6f},{:.7f},{:.6f},{:.6f},{:.7f},{},{:.6f},{:d},{:.4f},{:.3f},{},{}\n",
                 t, r.id, r.x, r.y, r.theta, r.v, r.F, r.delta, to_string(r.phase), r.s_d,
                 r.in_corridor ? 1 : 0, r.offroad, r.v_desired, kConflictNames[r.conflict],
                 r.conflict_with);
}

}  // namespace

TrajectoryWriter::TrajectoryWriter(const std::filesystem::path& path, bool gzip)
    : path_(path), gzip_(gzip) {
  if (gzip_) {
    // level 1: about as fast as the step loop on one core, a fifth of the plain size
    gzFile f = gzopen(path_.c_str(), "wb1");
    if (f == nullptr) throw std::runtime_error("cannot write " + path_.string());
    gzbuffer(f, 1 << 20);
    file_ = f;
  } else {
    std::FILE* f = std::fopen(path_.c_str(), "wb");
    if (f == nullptr) throw std::runtime_error("cannot write " + path_.string());
    std::setvbuf(f, nullptr, _IOFBF, 1 << 20);
    file_ = f;
  }
  put(kTrajectoryHeader, std::char_traits<char>::length(kTrajectoryHeader));
  current_.reserve(kBatchRows);
  thread_ = std::thread([this] { run(); });
}

TrajectoryWriter::~TrajectoryWriter() {
  if (closed_) return;
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closing_ = true;
    queue_.clear();
  }
  ready_.notify_one();
  room_.notify_all();
  if (thread_.joinable()) thread_.join();
  if (gzip_)
    gzclose(static_cast<gzFile>(file_));
  else
    std::fclose(static_cast<std::FILE*>(file_));
}

void TrajectoryWriter::put(const char* data, std::size_t size) {
  if (failed_ || size == 0) return;
  if (gzip_) {
    if (gzwrite(static_cast<gzFile>(file_), data, static_cast<unsigned>(size)) != static_cast<int>(size))
      failed_ = true;
  } else if (std::fwrite(data, 1, size, static_cast<std::FILE*>(file_)) != size) {
    failed_ = true;
  }
}

void TrajectoryWriter::write(double t, std::span<const Row> rows) {
  for (const Row& r : rows) current_.push_back({t, r});
  if (current_.size() >= kBatchRows) hand_over();
}

void TrajectoryWriter::hand_over() {
  if (current_.empty()) return;
  Batch next;
  {
    std::unique_lock<std::mutex> lock(mutex_);
    room_.wait(lock, [&] { return queue_.size() < kMaxQueued || closing_; });
    queue_.push_back(std::move(current_));
    if (!spare_.empty()) {
      next = std::move(spare_.back());
      spare_.pop_back();
    }
  }
  ready_.notify_one();
  current_ = std::move(next);
  current_.clear();
  current_.reserve(kBatchRows);
}

void TrajectoryWriter::run() {
  fmt::memory_buffer buf;
  for (;;) {
    Batch batch;
    {
      std::unique_lock<std::mutex> lock(mutex_);
      ready_.wait(lock, [&] { return !queue_.empty() || closing_; });
      if (queue_.empty()) return;  // closing, all written
      batch = std::move(queue_.front());
      queue_.pop_front();
    }
    room_.notify_one();
    buf.clear();
    for (const Stamped& s : batch) format_row(buf, s.t, s.row);
    put(buf.data(), buf.size());
    batch.clear();
    std::lock_guard<std::mutex> lock(mutex_);
    spare_.push_back(std::move(batch));
  }
}

void TrajectoryWriter::close() {
  if (closed_) return;
  hand_over();
  {
    std::lock_guard<std::mutex> lock(mutex_);
    closing_ = true;
  }
  ready_.notify_one();
  thread_.join();
  closed_ = true;
  bool ok = !failed_;
  if (gzip_)
    ok = gzclose(static_cast<gzFile>(file_)) == Z_OK && ok;
  else
    ok = std::fclose(static_cast<std::FILE*>(file_)) == 0 && ok;
  if (!ok) throw std::runtime_error("cannot write " + path_.filename().string());
}

}  // namespace lanefree
