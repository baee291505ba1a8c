// Scenario texts exactly at and just outside each bound of the supported
// envelope (kEnvelope, docs/envelope.md), shared by the loader's tests and the
// CLI's. Every number comes from kEnvelope; the rest of each geometry is well
// inside it.
#pragma once

#include <fmt/format.h>

#include <algorithm>
#include <optional>
#include <string>
#include <vector>

#include "lanefree/generator.hpp"

namespace lanefree::testing {

// a ring of evenly spaced, equal branches; the last branch may differ in one value
struct RingSpec {
  double inner_radius = 46.0;
  double outer_radius = 84.0;
  int branches = 4;
  double entry_width = 7.0;
  double exit_width = 7.0;
  double length = 65.0;
  std::optional<double> last_entry_width, last_exit_width, last_length;
};

// every key written out, one per line
inline std::string ring_toml(const RingSpec& r) {
  std::string out =
      fmt::format("name = \"ring\"\n\n[geometry]\ninner_radius = {}\nouter_radius = {}\n",
                  r.inner_radius, r.outer_radius);
  for (int k = 0; k < r.branches; ++k) {
    const bool last = k + 1 == r.branches;
    out += fmt::format(
        "\n[[geometry.branches]]\nname = \"B{}\"\nangle_deg = {}\n"
        "entry_width = {}\nexit_width = {}\nlength = {}\n",
        k, 360.0 * k / r.branches,
        last ? r.last_entry_width.value_or(r.entry_width) : r.entry_width,
        last ? r.last_exit_width.value_or(r.exit_width) : r.exit_width,
        last ? r.last_length.value_or(r.length) : r.length);
  }
  return out;
}

// 1-based line of the nth (0-based) line of text that equals `line`, or -1
inline int line_number(const std::string& text, const std::string& line, int nth = 0) {
  int no = 1;
  std::size_t at = 0;
  while (at <= text.size()) {
    const std::size_t end = std::min(text.find('\n', at), text.size());
    if (text.compare(at, end - at, line) == 0 && nth-- == 0) return no;
    at = end + 1;
    ++no;
  }
  return -1;
}

struct EnvelopeCase {
  std::string what;  // the bound
  RingSpec ring;
  // when the geometry is outside: the key the message names, a part of what it
  // expects, the value it got, and where it points (the line that equals `at`,
  // its nth occurrence, at column `col`)
  std::string key;
  std::string expected;
  std::string got;
  std::string at;
  int nth = 0;
  int col = 1;

  std::string text() const { return ring_toml(ring); }
  // "file:line:col: key '...': expected ..."
  std::string position(const std::string& file) const {
    return fmt::format("{}:{}:{}: key '{}'", file, line_number(text(), at, nth), col, key);
  }
};

// a bound of the envelope (a half width, say) as the loader writes it
inline std::string envelope_range(double lo, double hi) {
  return fmt::format("a number in [{}, {}] m", lo, hi);
}

// one geometry exactly at each bound; each loads with the default parameters
inline std::vector<EnvelopeCase> envelope_at_bounds() {
  const Envelope& e = kEnvelope;
  std::vector<EnvelopeCase> out;
  auto add = [&](std::string what, RingSpec r) {
    out.push_back({std::move(what), r, "", "", "", "", 0, 1});
  };
  RingSpec r;
  r.inner_radius = e.inner_radius_min;
  r.outer_radius = e.inner_radius_min + 20.0;
  add("inner_radius_min", r);
  r = {};
  r.inner_radius = e.inner_radius_max;
  r.outer_radius = e.inner_radius_max + e.ring_width_max;
  add("inner_radius_max", r);
  r = {};
  r.outer_radius = r.inner_radius + e.ring_width_min;
  add("ring_width_min", r);
  r = {};
  r.outer_radius = r.inner_radius + e.ring_width_max;
  add("ring_width_max", r);
  r = {};
  r.branches = e.branches_min;
  add("branches_min", r);
  r = {};
  r.branches = e.branches_max;
  add("branches_max", r);
  r = {};
  r.last_entry_width = e.half_width_min;
  add("entry_width_min", r);
  r = {};
  r.last_entry_width = e.half_width_max;
  add("entry_width_max", r);
  r = {};
  r.last_exit_width = e.half_width_min;
  add("exit_width_min", r);
  r = {};
  r.last_exit_width = e.half_width_max;
  add("exit_width_max", r);
  r = {};
  r.last_length = e.length_min;
  add("length_min", r);
  return out;
}

// one geometry just outside each bound, all else inside
inline std::vector<EnvelopeCase> envelope_just_outside() {
  const Envelope& e = kEnvelope;
  constexpr double d = 0.01;  // m
  const std::string radius_range = envelope_range(e.inner_radius_min, e.inner_radius_max);
  const std::string half_range = envelope_range(e.half_width_min, e.half_width_max);
  const std::string count =
      fmt::format("expected {} to {} branches", e.branches_min, e.branches_max);
  const std::string length = fmt::format("a number >= {} m", e.length_min);
  std::vector<EnvelopeCase> out;
  auto value_line = [](const char* key, double v) { return fmt::format("{} = {}", key, v); };
  auto value_col = [](const char* key) { return static_cast<int>(std::string(key).size()) + 4; };
  RingSpec r;
  r.inner_radius = e.inner_radius_min - d;
  r.outer_radius = r.inner_radius + 20.0;
  out.push_back({"inner_radius_min", r, "geometry.inner_radius", radius_range,
                 fmt::format("{}", r.inner_radius), value_line("inner_radius", r.inner_radius), 0,
                 value_col("inner_radius")});
  r = {};
  r.inner_radius = e.inner_radius_max + d;
  r.outer_radius = r.inner_radius + 40.0;
  out.push_back({"inner_radius_max", r, "geometry.inner_radius", radius_range,
                 fmt::format("{}", r.inner_radius), value_line("inner_radius", r.inner_radius), 0,
                 value_col("inner_radius")});
  r = {};
  r.outer_radius = r.inner_radius + e.ring_width_min - d;
  out.push_back(
      {"ring_width_min", r, "geometry.outer_radius",
       envelope_range(r.inner_radius + e.ring_width_min, r.inner_radius + e.ring_width_max),
       fmt::format("{}", r.outer_radius), value_line("outer_radius", r.outer_radius), 0,
       value_col("outer_radius")});
  r = {};
  r.outer_radius = r.inner_radius + e.ring_width_max + d;
  out.push_back(
      {"ring_width_max", r, "geometry.outer_radius",
       envelope_range(r.inner_radius + e.ring_width_min, r.inner_radius + e.ring_width_max),
       fmt::format("{}", r.outer_radius), value_line("outer_radius", r.outer_radius), 0,
       value_col("outer_radius")});
  r = {};
  r.branches = e.branches_min - 1;
  out.push_back({"branches_min", r, "geometry.branches", count, fmt::format("{}", r.branches),
                 "[[geometry.branches]]", 0, 1});
  r = {};
  r.branches = e.branches_max + 1;
  // the first branch beyond the envelope
  out.push_back({"branches_max", r, "geometry.branches", count, fmt::format("{}", r.branches),
                 "[[geometry.branches]]", e.branches_max, 1});
  // only the last branch is outside, so the message must name that one
  auto last_branch = [&](const char* what, RingSpec s, const char* field, double v,
                         const std::string& expected) {
    const std::string key = fmt::format("geometry.branches[{}].{}", s.branches - 1, field);
    out.push_back(
        {what, s, key, expected, fmt::format("{}", v), value_line(field, v), 0, value_col(field)});
  };
  r = {};
  r.last_entry_width = e.half_width_min - d;
  last_branch("entry_width_min", r, "entry_width", *r.last_entry_width, half_range);
  r = {};
  r.last_entry_width = e.half_width_max + d;
  last_branch("entry_width_max", r, "entry_width", *r.last_entry_width, half_range);
  r = {};
  r.last_exit_width = e.half_width_min - d;
  last_branch("exit_width_min", r, "exit_width", *r.last_exit_width, half_range);
  r = {};
  r.last_exit_width = e.half_width_max + d;
  last_branch("exit_width_max", r, "exit_width", *r.last_exit_width, half_range);
  r = {};
  r.last_length = e.length_min - d;
  last_branch("length_min", r, "length", *r.last_length, length);
  return out;
}

}  // namespace lanefree::testing
