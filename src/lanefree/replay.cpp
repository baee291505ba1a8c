#include "lanefree/replay.hpp"

#include <fmt/format.h>
#include <zlib.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <sstream>

#include "lanefree/run.hpp"  // write_file_atomically
#include "lanefree/version.hpp"

namespace lanefree {

namespace fs = std::filesystem;

namespace {

// ---------------------------------------------------------------------------
// fixed-point numbers, as trajectories.csv prints them

constexpr std::int64_t kMaxFixed = 1'000'000'000'000'000'000;  // 1e18

// "-12.345678" with `decimals` digits kept (more are rounded half away from zero)
std::optional<std::int64_t> parse_fixed(std::string_view s, int decimals) {
  bool neg = false;
  std::size_t i = 0;
  if (i < s.size() && (s[i] == '-' || s[i] == '+')) {
    neg = s[i] == '-';
    ++i;
  }
  std::int64_t value = 0;
  int digits = 0;
  int frac = -1;  // digits seen after the point, -1 before it
  bool round_up = false;
  for (; i < s.size(); ++i) {
    const char c = s[i];
    if (c == '.' && frac < 0) {
      frac = 0;
      continue;
    }
    if (c < '0' || c > '9') return std::nullopt;
    ++digits;
    if (frac >= decimals) {
      if (frac == decimals) round_up = c >= '5';
      ++frac;
      continue;
    }
    if (value > (std::numeric_limits<std::int64_t>::max() - 9) / 10) return std::nullopt;
    value = value * 10 + (c - '0');
    if (frac >= 0) ++frac;
  }
  if (digits == 0) return std::nullopt;
  for (int f = std::max(frac, 0); f < decimals; ++f) {
    if (value > std::numeric_limits<std::int64_t>::max() / 10) return std::nullopt;
    value *= 10;
  }
  if (value > kMaxFixed) return std::nullopt;  // far beyond any network, and safe to round
  if (round_up) ++value;
  return neg ? -value : value;
}

// the value trajectories.csv prints for v with `decimals` digits, as an integer
std::int64_t fixed_of(double v, int decimals) {
  if (!std::isfinite(v)) return 0;
  std::array<char, 64> buf{};
  const auto r = fmt::format_to_n(buf.data(), buf.size() - 1, "{:.{}f}", v, decimals);
  return parse_fixed(std::string_view(buf.data(), std::min(r.size, buf.size() - 1)), decimals)
      .value_or(0);
}

// a / b rounded half away from zero (b > 0)
std::int64_t div_round(std::int64_t a, std::int64_t b) {
  return a >= 0 ? (a + b / 2) / b : -((-a + b / 2) / b);
}

template <class T>
T clamp_to(std::int64_t v) {
  return static_cast<T>(
      std::clamp<std::int64_t>(v, std::numeric_limits<T>::min(), std::numeric_limits<T>::max()));
}

// ---------------------------------------------------------------------------
// encoding

constexpr int kZlibLevel = 6;

template <class T>
std::string little_endian_bytes(const std::vector<T>& values) {
  std::string out;
  out.reserve(values.size() * sizeof(T));
  for (const T v : values) {
    using U = std::make_unsigned_t<T>;
    const auto u = static_cast<std::uint64_t>(static_cast<U>(v));
    for (std::size_t b = 0; b < sizeof(T); ++b) out += static_cast<char>((u >> (8 * b)) & 0xFFU);
  }
  return out;
}

std::string base64(std::string_view bytes) {
  static constexpr char kAlphabet[] =
      "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  auto byte = [&](std::size_t k) {
    return static_cast<std::uint32_t>(static_cast<unsigned char>(bytes[k]));
  };
  for (; i + 2 < bytes.size(); i += 3) {
    const std::uint32_t n = byte(i) << 16 | byte(i + 1) << 8 | byte(i + 2);
    for (int s = 18; s >= 0; s -= 6) out += kAlphabet[(n >> s) & 63U];
  }
  if (i + 1 == bytes.size()) {
    const std::uint32_t n = byte(i) << 16;
    out += kAlphabet[(n >> 18) & 63U];
    out += kAlphabet[(n >> 12) & 63U];
    out += "==";
  } else if (i + 2 == bytes.size()) {
    const std::uint32_t n = byte(i) << 16 | byte(i + 1) << 8;
    out += kAlphabet[(n >> 18) & 63U];
    out += kAlphabet[(n >> 12) & 63U];
    out += kAlphabet[(n >> 6) & 63U];
    out += '=';
  }
  return out;
}

// a zlib stream (RFC 1950, what DecompressionStream('deflate') reads) at a fixed level: no
// time or OS in it, so the same bytes (and zlib) give the same stream
std::string zlib_compress(std::string_view bytes) {
  z_stream z{};
  if (deflateInit2(&z, kZlibLevel, Z_DEFLATED, 15, 8, Z_DEFAULT_STRATEGY) != Z_OK)
    throw std::runtime_error("zlib: deflateInit2 failed");
  std::string out;
  std::array<char, 1 << 16> buf{};
  constexpr std::size_t kChunk = 1U << 30;  // avail_in is 32 bits
  std::size_t pos = 0;
  int rc = Z_OK;
  while (rc == Z_OK) {
    if (z.avail_in == 0 && pos < bytes.size()) {
      const std::size_t n = std::min(kChunk, bytes.size() - pos);
      // zlib's input is not const but is only read
      z.next_in = reinterpret_cast<Bytef*>(const_cast<char*>(bytes.data() + pos));
      z.avail_in = static_cast<uInt>(n);
      pos += n;
    }
    z.next_out = reinterpret_cast<Bytef*>(buf.data());
    z.avail_out = static_cast<uInt>(buf.size());
    rc = deflate(&z, pos < bytes.size() ? Z_NO_FLUSH : Z_FINISH);
    out.append(buf.data(), buf.size() - z.avail_out);
    if (rc == Z_BUF_ERROR) rc = Z_OK;  // no progress possible this round: more input or output
  }
  deflateEnd(&z);
  if (rc != Z_STREAM_END) throw std::runtime_error("zlib: deflate failed");
  return out;
}

template <class T>
nlohmann::json typed_array(const char* type, const std::vector<T>& values) {
  return {{"type", type},
          {"length", values.size()},
          {"encoding", "deflate"},
          {"base64", base64(zlib_compress(little_endian_bytes(values)))}};
}

// for each row, the row of the same vehicle in the frame before (-1: none)
std::vector<std::int64_t> previous_rows(const ReplayRecorder& rec) {
  const auto& off = rec.offsets();
  const auto& ids = rec.ids();
  std::vector<std::int64_t> prev(ids.size(), -1);
  std::vector<std::int64_t> last_row;
  std::vector<std::int64_t> last_frame;
  for (std::size_t f = 0; f + 1 < off.size(); ++f) {
    for (std::size_t r = off[f]; r < off[f + 1]; ++r) {
      const std::size_t id = ids[r];
      if (id >= last_row.size()) {
        last_row.resize(id + 1, -1);
        last_frame.resize(id + 1, -2);
      }
      if (last_frame[id] + 1 == static_cast<std::int64_t>(f)) prev[r] = last_row[id];
      last_row[id] = static_cast<std::int64_t>(r);
      last_frame[id] = static_cast<std::int64_t>(f);
    }
  }
  return prev;
}

// a 16-bit array with each row minus the same vehicle's row in the frame before (modulo 2^16),
// which deflates to about half: standing or steadily moving vehicles repeat small numbers
template <class T>
nlohmann::json vehicle_delta_array(const char* type, const std::vector<T>& values,
                                   const std::vector<std::int64_t>& prev) {
  static_assert(sizeof(T) == 2);
  std::vector<T> d(values.size());
  for (std::size_t r = 0; r < values.size(); ++r) {
    const auto p = prev[r];
    d[r] = p < 0 ? values[r]
                 : static_cast<T>(static_cast<std::uint16_t>(
                       static_cast<std::uint16_t>(values[r]) -
                       static_cast<std::uint16_t>(values[static_cast<std::size_t>(p)])));
  }
  nlohmann::json a = typed_array(type, d);
  a["delta"] = "vehicle";
  return a;
}

// JSON inside <script>: no "</script>" or "<!--" can come out of user text
std::string script_safe(const std::string& json) {
  std::string out;
  out.reserve(json.size());
  for (const char c : json) {
    if (c == '<')
      out += "\\u003c";
    else
      out += c;
  }
  return out;
}

// ---------------------------------------------------------------------------
// reading the run directory

std::string read_file(const fs::path& p, std::string_view why) {
  std::error_code ec;
  if (!fs::exists(p, ec)) throw ReplayError(fmt::format("{}: no such file ({})", p.string(), why));
  if (fs::is_directory(p, ec))
    throw ReplayError(fmt::format("{}: expected a file, got a directory", p.string()));
  std::ifstream in(p, std::ios::binary);
  if (!in) throw ReplayError(fmt::format("{}: cannot open", p.string()));
  std::ostringstream s;
  s << in.rdbuf();
  if (in.bad()) throw ReplayError(fmt::format("{}: cannot read", p.string()));
  return s.str();
}

std::string quoted(std::string_view s) {
  constexpr std::size_t max_len = 40;
  std::string out;
  for (const char c : s.substr(0, max_len)) out += static_cast<unsigned char>(c) < 0x20U ? ' ' : c;
  return "\"" + out + (s.size() > max_len ? "...\"" : "\"");
}

// a CSV file read line by line, with the columns of its header by name
class CsvReader {
 public:
  CsvReader(const fs::path& path, std::string text) : path_(path.string()), text_(std::move(text)) {
    if (!next())
      throw ReplayError(fmt::format("{}: expected a header line, got an empty file", path_));
    for (std::size_t i = 0; i < fields_.size(); ++i) header_[std::string(fields_[i])] = i;
    width_ = fields_.size();
  }

  // the index of a column the file must have
  std::size_t column(const std::string& name) const {
    const auto it = header_.find(name);
    if (it == header_.end()) {
      throw ReplayError(fmt::format("{}:1: expected a column '{}' in the header", path_, name));
    }
    return it->second;
  }
  std::optional<std::size_t> optional_column(const std::string& name) const {
    const auto it = header_.find(name);
    return it == header_.end() ? std::nullopt : std::optional<std::size_t>(it->second);
  }
  std::vector<std::string> header() const {
    std::vector<std::string> out(width_);
    for (const auto& [name, i] : header_) out[i] = name;
    return out;
  }

  // the next data line; false at the end of the file
  bool next() {
    while (pos_ < text_.size()) {
      const std::size_t end = std::min(text_.find('\n', pos_), text_.size());
      std::string_view line(text_.data() + pos_, end - pos_);
      pos_ = end + 1;
      ++line_;
      if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
      if (line.empty()) continue;
      fields_.clear();
      std::size_t b = 0;
      while (true) {
        const std::size_t c = line.find(',', b);
        fields_.push_back(
            line.substr(b, c == std::string_view::npos ? std::string_view::npos : c - b));
        if (c == std::string_view::npos) break;
        b = c + 1;
      }
      if (width_ > 0 && fields_.size() != width_)
        fail(fmt::format("expected {} fields as in the header, got {}", width_, fields_.size()));
      return true;
    }
    return false;
  }

  std::string_view field(std::size_t i) const { return fields_[i]; }
  std::size_t line() const { return line_; }

  [[noreturn]] void fail(const std::string& what) const {
    throw ReplayError(fmt::format("{}:{}: {}", path_, line_, what));
  }
  [[noreturn]] void wrong(std::size_t col, std::string_view expected) const {
    fail(fmt::format("column '{}': expected {}, got {}", header().at(col), expected,
                     quoted(fields_[col])));
  }

  std::int64_t fixed(std::size_t col, int decimals) const {
    const auto v = parse_fixed(fields_[col], decimals);
    if (!v) wrong(col, "a number");
    return *v;
  }
  std::int64_t integer(std::size_t col, std::int64_t lo, std::int64_t hi) const {
    std::int64_t v = 0;
    const std::string_view s = fields_[col];
    const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
    if (r.ec != std::errc() || r.ptr != s.data() + s.size() || v < lo || v > hi)
      wrong(col, fmt::format("an integer in [{}, {}]", lo, hi));
    return v;
  }

 private:
  std::string path_;
  std::string text_;
  std::size_t pos_ = 0;
  std::size_t line_ = 0;
  std::size_t width_ = 0;
  std::vector<std::string_view> fields_;
  std::map<std::string, std::size_t> header_;
};

// geometry.json, checked for what the replay draws
nlohmann::json read_geometry(const fs::path& path) {
  const std::string text = read_file(path, "written by every lanefree run");
  nlohmann::json g;
  try {
    g = nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    const auto upto = std::min<std::size_t>(e.byte, text.size());
    const auto line =
        1 + std::count(text.begin(), text.begin() + static_cast<std::ptrdiff_t>(upto), '\n');
    throw ReplayError(fmt::format("{}:{}: expected JSON: {}", path.string(), line, e.what()));
  }
  auto fail = [&](const std::string& key, std::string_view expected) -> void {
    throw ReplayError(fmt::format("{}: key '{}': expected {}", path.string(), key, expected));
  };
  auto positive = [&](const nlohmann::json& obj, const std::string& key, const std::string& label) {
    if (!obj.is_object() || !obj.contains(key) || !obj.at(key).is_number() ||
        !(obj.at(key).get<double>() > 0.0))
      fail(label, "a number > 0");
  };
  if (!g.is_object()) fail("", "a JSON object");
  positive(g, "inner_radius", "inner_radius");
  positive(g, "outer_radius", "outer_radius");
  if (g.at("inner_radius").get<double>() >= g.at("outer_radius").get<double>())
    fail("inner_radius", "a number < outer_radius");
  positive(g, "dt", "dt");
  if (!g.contains("vehicle")) fail("vehicle", "an object with length and width");
  positive(g.at("vehicle"), "length", "vehicle.length");
  positive(g.at("vehicle"), "width", "vehicle.width");
  if (!g.contains("branches") || !g.at("branches").is_array() || g.at("branches").empty())
    fail("branches", "a non-empty array");
  for (std::size_t i = 0; i < g.at("branches").size(); ++i) {
    const auto& b = g.at("branches").at(i);
    const std::string k = fmt::format("branches[{}]", i);
    if (!b.is_object()) fail(k, "an object");
    if (!b.contains("angle_deg") || !b.at("angle_deg").is_number())
      fail(k + ".angle_deg", "a number");
    if (b.contains("name") && !b.at("name").is_string()) fail(k + ".name", "a string");
    for (const char* f : {"entry_width", "exit_width", "length"}) positive(b, f, k + "." + f);
  }
  return g;
}

std::vector<ReplayTrip> read_trips(const fs::path& path, int branches) {
  CsvReader csv(path, read_file(path, "written by every lanefree run"));
  const std::size_t c_id = csv.column("id");
  const std::size_t c_o = csv.column("origin");
  const std::size_t c_d = csv.column("destination");
  std::vector<ReplayTrip> trips;
  while (csv.next()) {
    const auto n = static_cast<std::int64_t>(trips.size());
    if (csv.integer(c_id, 0, std::numeric_limits<std::int32_t>::max()) != n)
      csv.wrong(c_id, fmt::format("{} (trips in id order)", n));
    ReplayTrip t;
    t.origin = static_cast<int>(csv.integer(c_o, 0, branches - 1));
    t.destination = static_cast<int>(csv.integer(c_d, 0, branches - 1));
    trips.push_back(t);
  }
  return trips;
}

std::optional<Phase> phase_of(std::string_view name) {
  for (int p = 0; p < 5; ++p) {
    if (name == to_string(static_cast<Phase>(p))) return static_cast<Phase>(p);
  }
  return std::nullopt;
}

void read_trajectories(const fs::path& path, std::size_t trips, ReplayRecorder& rec) {
  CsvReader csv(
      path, read_file(path,
                      "a run made with --no-trajectories has no trajectories.csv: its replay.html "
                      "was written by the run"));
  const std::size_t c_t = csv.column("t");
  const std::size_t c_id = csv.column("id");
  const std::size_t c_x = csv.column("x");
  const std::size_t c_y = csv.column("y");
  const std::size_t c_th = csv.column("theta");
  const std::size_t c_v = csv.column("v");
  const std::size_t c_ph = csv.column("phase");
  const std::size_t c_in = csv.column("in_corridor");
  const auto c_cf = csv.optional_column("conflict");
  const double dt = rec.dt();
  std::int64_t last_step = -1;
  std::vector<std::int64_t> seen(trips, -1);  // last step each vehicle had a row at
  while (csv.next()) {
    // t has 3 decimals: the step it names must print as that t
    const std::int64_t t_ms = csv.fixed(c_t, 3);
    const double t = static_cast<double>(t_ms) * 1e-3;
    const std::int64_t step = std::llround(t / dt);
    if (t_ms < 0 || std::abs(static_cast<double>(step) * dt - t) > 0.0006)
      csv.wrong(c_t, fmt::format("a time >= 0 that is a multiple of dt = {}", dt));
    if (step < last_step)
      csv.wrong(c_t, fmt::format("a time >= {:.3f} (rows in time order)",
                                 static_cast<double>(last_step) * dt));
    last_step = step;
    if (!rec.is_frame_step(step)) continue;
    ReplayRow r;
    r.id = static_cast<int>(csv.integer(c_id, 0, static_cast<std::int64_t>(trips) - 1));
    if (seen[static_cast<std::size_t>(r.id)] == step)
      csv.wrong(c_id, fmt::format("one row per vehicle and time (vehicle {} twice at t = {:.3f})",
                                  r.id, t));
    seen[static_cast<std::size_t>(r.id)] = step;
    r.x_e6 = csv.fixed(c_x, 6);
    r.y_e6 = csv.fixed(c_y, 6);
    r.theta_e7 = csv.fixed(c_th, 7);
    r.v_e6 = csv.fixed(c_v, 6);
    const auto ph = phase_of(csv.field(c_ph));
    if (!ph) csv.wrong(c_ph, "entry_branch, ring_entering, rotating, ring_exiting or exit_branch");
    r.phase = *ph;
    r.in_corridor = csv.integer(c_in, 0, 1) == 1;
    if (c_cf) {
      const std::string_view cf = csv.field(*c_cf);
      if (cf == "none")
        r.conflict = 0;
      else if (cf == "cross")
        r.conflict = 1;
      else if (cf == "leader")
        r.conflict = 2;
      else if (cf == "contact")
        r.conflict = 3;
      else
        csv.wrong(*c_cf, "none, cross, leader or contact");
    }
    rec.add(step, r);
  }
}

}  // namespace

// ---------------------------------------------------------------------------

std::optional<std::int64_t> replay_interval_steps(double dt, double interval) {
  if (!(dt > 0.0) || !std::isfinite(interval)) return std::nullopt;
  const double steps = std::round(interval / dt);
  if (steps < 1.0 || steps > 1e12 ||
      std::abs(steps * dt - interval) > 1e-9 * std::max(1.0, interval))
    return std::nullopt;
  return static_cast<std::int64_t>(steps);
}

double replay_extent(const nlohmann::json& g) {
  const double r_out = g.at("outer_radius").get<double>();
  double far = r_out;
  for (const auto& b : g.at("branches")) {
    const double half =
        std::max(b.at("entry_width").get<double>(), b.at("exit_width").get<double>());
    far = std::max(far, std::hypot(r_out + b.at("length").get<double>(), half));
  }
  // a reference point can be a step past the end line, and the body reaches a length beyond it
  return far + g.at("vehicle").at("length").get<double>() + 5.0;
}

ReplayRecorder::ReplayRecorder(double dt, double interval, double extent) : dt_(dt) {
  const auto steps = replay_interval_steps(dt, interval);
  if (!steps)
    throw ReplayError(
        fmt::format("replay interval {} s: expected a positive multiple of dt = {}", interval, dt));
  interval_steps_ = *steps;
  // the finest of 1, 2, 5 cm ... 1 m that holds the network in int16
  static constexpr std::array<std::int64_t, 7> kUnits{10000,  20000,  50000,  100000,
                                                      200000, 500000, 1000000};
  position_unit_e6_ = kUnits.back();
  for (const std::int64_t u : kUnits) {
    if (32767.0 * static_cast<double>(u) * 1e-6 >= extent) {
      position_unit_e6_ = u;
      break;
    }
  }
}

void ReplayRecorder::record(std::int64_t step, std::span<const Row> rows) {
  if (!is_frame_step(step)) return;
  for (const Row& r : rows) {
    ReplayRow q;
    q.id = r.id;
    q.x_e6 = fixed_of(r.x, 6);
    q.y_e6 = fixed_of(r.y, 6);
    q.theta_e7 = fixed_of(r.theta, 7);
    q.v_e6 = fixed_of(r.v, 6);
    q.phase = r.phase;
    q.in_corridor = r.in_corridor;
    q.conflict = r.conflict;
    add(step, q);
  }
}

void ReplayRecorder::add(std::int64_t step, const ReplayRow& r) {
  if (step < 0 || !is_frame_step(step))
    throw ReplayError(fmt::format("step {}: not a replay frame", step));
  const auto frame = static_cast<std::size_t>(step / interval_steps_);
  if (frame + 1 < frame_count())
    throw ReplayError(fmt::format("step {}: frames must come in time order", step));
  while (frame_count() < frame + 1) offsets_.push_back(offsets_.back());
  id_.push_back(static_cast<std::uint32_t>(std::max(r.id, 0)));
  x_.push_back(clamp_to<std::int16_t>(div_round(r.x_e6, position_unit_e6_)));
  y_.push_back(clamp_to<std::int16_t>(div_round(r.y_e6, position_unit_e6_)));
  theta_.push_back(clamp_to<std::int16_t>(div_round(r.theta_e7, 1000)));
  v_.push_back(clamp_to<std::uint16_t>(div_round(r.v_e6, 10000)));
  flags_.push_back(
      static_cast<std::uint8_t>(static_cast<unsigned>(r.phase) | (r.in_corridor ? 8U : 0U) |
                                (static_cast<unsigned>(std::clamp(r.conflict, 0, 3)) << 4)));
  offsets_.back() = static_cast<std::uint32_t>(id_.size());
}

std::string replay_html(const ReplayInfo& info, const ReplayRecorder& rec) {
  nlohmann::json doc;
  doc["format"] = "lanefree-replay";
  doc["format_version"] = 2;
  doc["scenario"] = info.scenario;
  doc["lanefree_version"] = info.lanefree_version;
  doc["geometry"] = info.geometry;
  nlohmann::json origin = nlohmann::json::array();
  nlohmann::json destination = nlohmann::json::array();
  for (const ReplayTrip& t : info.trips) {
    origin.push_back(t.origin);
    destination.push_back(t.destination);
  }
  doc["trips"] = {{"origin", origin}, {"destination", destination}};
  doc["frames"] = {{"count", rec.frame_count()},
                   {"dt", rec.dt()},
                   {"interval_steps", rec.interval_steps()},
                   {"vehicle_frames", rec.vehicle_frames()}};
  doc["units"] = {{"position_m", rec.position_unit_m()},
                  {"heading_rad", ReplayRecorder::kHeadingUnit},
                  {"speed_mps", ReplayRecorder::kSpeedUnit}};
  nlohmann::json phases = nlohmann::json::array();
  for (int p = 0; p < 5; ++p) phases.push_back(to_string(static_cast<Phase>(p)));
  doc["phases"] = phases;
  doc["conflicts"] = {"none", "cross", "leader", "contact"};
  const bool wide_ids = info.trips.size() > 65536;
  nlohmann::json arrays;
  arrays["offsets"] = typed_array("u32", rec.offsets());
  if (wide_ids) {
    arrays["id"] = typed_array("u32", rec.ids());
  } else {
    std::vector<std::uint16_t> ids(rec.ids().begin(), rec.ids().end());
    arrays["id"] = typed_array("u16", ids);
  }
  const std::vector<std::int64_t> prev = previous_rows(rec);
  arrays["x"] = vehicle_delta_array("i16", rec.x(), prev);
  arrays["y"] = vehicle_delta_array("i16", rec.y(), prev);
  arrays["theta"] = vehicle_delta_array("i16", rec.theta(), prev);
  arrays["v"] = vehicle_delta_array("u16", rec.v(), prev);
  arrays["flags"] = typed_array("u8", rec.flags());
  doc["arrays"] = arrays;
  if (info.macro) {
    doc["macro"] = {{"columns", info.macro->columns}, {"values", info.macro->values}};
  } else {
    doc["macro"] = nullptr;
  }

  const std::string_view tpl = replay_template();
  const auto at = tpl.find(kReplayDataMarker);
  if (at == std::string_view::npos)
    throw std::logic_error("replay template without its data marker");
  std::string out;
  const std::string data = script_safe(doc.dump());
  out.reserve(tpl.size() + data.size());
  out.append(tpl.substr(0, at));
  out.append(data);
  out.append(tpl.substr(at + kReplayDataMarker.size()));
  return out;
}

ReplayMacro read_macro_csv(const fs::path& path) {
  CsvReader csv(path, read_file(path, "optional"));
  ReplayMacro m;
  m.columns = csv.header();
  m.values.resize(m.columns.size());
  while (csv.next()) {
    for (std::size_t c = 0; c < m.columns.size(); ++c) {
      const std::string_view s = csv.field(c);
      double v = std::numeric_limits<double>::quiet_NaN();
      if (!s.empty()) {
        const auto r = std::from_chars(s.data(), s.data() + s.size(), v);
        if (r.ec != std::errc() || r.ptr != s.data() + s.size() || !std::isfinite(v))
          csv.wrong(c, c == 0 ? "a time in s" : "a number or an empty field");
      } else if (c == 0) {
        csv.wrong(c, "a time in s");
      }
      m.values[c].push_back(v);
    }
  }
  return m;
}

ReplayStats write_replay(const fs::path& run_dir, const fs::path& out,
                         std::optional<double> interval) {
  std::error_code ec;
  if (!fs::is_directory(run_dir, ec))
    throw ReplayError(fmt::format("{}: expected a run directory", run_dir.string()));
  ReplayInfo info;
  info.geometry = read_geometry(run_dir / "geometry.json");
  const int branches = static_cast<int>(info.geometry.at("branches").size());
  info.trips = read_trips(run_dir / "trips.csv", branches);
  fs::path name = fs::absolute(run_dir).lexically_normal();
  if (!name.has_filename()) name = name.parent_path();
  info.scenario = name.filename().string();
  info.lanefree_version = kVersion;
  double every = 0.2;  // the default of output.replay_interval
  // summary.json is optional: the name, version and replay interval of the run
  const fs::path summary_path = run_dir / "summary.json";
  if (fs::exists(summary_path, ec)) {
    nlohmann::json s;
    try {
      s = nlohmann::json::parse(read_file(summary_path, "optional"));
    } catch (const nlohmann::json::parse_error& e) {
      throw ReplayError(fmt::format("{}: expected JSON: {}", summary_path.string(), e.what()));
    }
    if (s.is_object()) {
      if (s.contains("scenario") && s.at("scenario").is_string())
        info.scenario = s.at("scenario").get<std::string>();
      if (s.contains("lanefree_version") && s.at("lanefree_version").is_string())
        info.lanefree_version = s.at("lanefree_version").get<std::string>();
      const auto ptr = nlohmann::json::json_pointer("/parameters/output/replay_interval");
      if (s.contains(ptr) && s.at(ptr).is_number()) every = s.at(ptr).get<double>();
    }
  }
  const double dt = info.geometry.at("dt").get<double>();
  if (interval) {
    if (!replay_interval_steps(dt, *interval))
      throw ReplayError(fmt::format(
          "--interval: expected a positive multiple of dt = {} s (geometry.json), got {}", dt,
          *interval));
    every = *interval;
  } else if (!replay_interval_steps(dt, every)) {
    throw ReplayError(
        fmt::format("{}: key 'parameters.output.replay_interval': expected a positive multiple of "
                    "dt = {} s (geometry.json), got {}",
                    summary_path.string(), dt, every));
  }
  ReplayRecorder rec(dt, every, replay_extent(info.geometry));
  read_trajectories(run_dir / "trajectories.csv", info.trips.size(), rec);
  if (fs::exists(run_dir / "macro.csv", ec)) info.macro = read_macro_csv(run_dir / "macro.csv");
  const std::string html = replay_html(info, rec);
  write_file_atomically(out, html);
  return {rec.frame_count(), rec.vehicle_frames(), html.size()};
}

}  // namespace lanefree
