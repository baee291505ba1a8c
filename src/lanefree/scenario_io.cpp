// Scenario loading: TOML text -> overrides merged -> decoded (types, unknown
// keys) -> validated (the supported envelope, ranges, cross-field constraints,
// geometry) -> demand.
// Every failure is one ScenarioError naming where, which key and what was
// expected. Field names live once, in the *_fields lists below, shared by the
// decoder and the JSON writer so the two cannot drift apart.
#include "lanefree/scenario_io.hpp"

#include "lanefree/derived.hpp"

#include <fmt/format.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <exception>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <stdexcept>
#include <sstream>
#include <tuple>
#include <utility>

// debian ships toml++ 3.3 with only toml.h; newer releases also have toml.hpp
#if __has_include(<toml++/toml.hpp>)
#include <toml++/toml.hpp>
#else
#include <toml++/toml.h>
#endif

#include "lanefree/demand.hpp"
#include "lanefree/generator.hpp"
#include "lanefree/math.hpp"
#include "lanefree/param_registry.hpp"
#include "lanefree/replay.hpp"

namespace lanefree {
namespace {

// ---------------------------------------------------------------------------
// field lists, shared by decoding and JSON output (P may be const)

template <class P, class F>
void vehicle_fields(P& p, F& f) {
  f("length", p.length);
  f("width", p.width);
  f("v_max", p.v_max);
  f("F_min", p.F_min);
  f("F_max", p.F_max);
  f("delta_max_deg", p.delta_max_deg);
}

template <class P, class F>
void simulation_fields(P& p, F& f) {
  f("dt", p.dt);
  f("duration", p.duration);
  f("seed", p.seed);
  f("stop_on_collision", p.stop_on_collision);
  f("offroad_tolerance", p.offroad_tolerance);
  f("interaction_tolerance", p.interaction_tolerance);
}

template <class P, class F>
void speed_fields(P& p, F& f) {
  f("v_star", p.v_star);
  f("omega_star", p.omega_star);
}

template <class P, class F>
void straight_phase_fields(P& p, F& f) {
  f("mu1", p.mu1);
  f("mu2", p.mu2);
  f("Theta_deg", p.Theta_deg);
}

template <class P, class F>
void straight_fields(P& p, F& f) {
  f("A", p.A);
  f("epsilon", p.epsilon);
  f("p", p.p);
  f("gamma1_0", p.gamma1_0);
  f("gamma1_v", p.gamma1_v);
  f("gamma2", p.gamma2);
  f("gamma3", p.gamma3);
  f.table("entering", [&](auto& g) { straight_phase_fields(p.entering, g); });
  f.table("exiting", [&](auto& g) { straight_phase_fields(p.exiting, g); });
}

template <class P, class F>
void circular_phase_fields(P& p, F& f) {
  f("gamma2", p.gamma2);
  f("mu2", p.mu2);
  f("Theta_deg", p.Theta_deg);
}

template <class P, class F>
void circular_fields(P& p, F& f) {
  f("A", p.A);
  f("b", p.b);
  f("lambda", p.lambda);
  f("q", p.q);
  f("epsilon", p.epsilon);
  f("p", p.p);
  f("gamma1_0", p.gamma1_0);
  f("gamma1_v", p.gamma1_v);
  f("gamma3", p.gamma3);
  f("mu1", p.mu1);
  f("desired_rate_feedforward", p.desired_rate_feedforward);
  f("yaw_rate_cap", p.yaw_rate_cap);
  f("standstill_orientation", p.standstill_orientation);
  f("entering_reference_governor", p.entering_reference_governor);
  f.table("rotating", [&](auto& g) { circular_phase_fields(p.rotating, g); });
  f.table("entering", [&](auto& g) { circular_phase_fields(p.entering, g); });
  f.table("exiting", [&](auto& g) { circular_phase_fields(p.exiting, g); });
}

template <class P, class F>
void boundary_fields(P& p, F& f) {
  f("kappa", p.kappa);
  f("margin", p.margin);
  f("crossed_blend", p.crossed_blend);
  f("swept_entry_corner", p.swept_entry_corner);
  f("corner_ahead_time", p.corner_ahead_time);
  f("side_neighbours", p.side_neighbours);
  f("side_parallel_deg", p.side_parallel_deg);
}

template <class P, class F>
void corridor_fields(P& p, F& f) {
  f("phi_b_deg", p.phi_b_deg);
  f("alpha_min", p.alpha_min);
  f("alpha_max", p.alpha_max);
  f("next_arc_fraction", p.next_arc_fraction);
  f("mouth_clearance", p.mouth_clearance);
  f("mouth_window_deg", p.mouth_window_deg);
  f("exit_arc_width", p.exit_arc_width);
  f("exit_arc_radius", p.exit_arc_radius);
  f("exit_arc_accel", p.exit_arc_accel);
  f("exit_arc_max_chord_deg", p.exit_arc_max_chord_deg);
  f("next_branch_loop", p.next_branch_loop);
  f("loop_room", p.loop_room);
  f("entry_apron", p.entry_apron);
  f("chord_turn_room", p.chord_turn_room);
  f("chord_to_exit_arc", p.chord_to_exit_arc);
  f("short_od_exit_arc", p.short_od_exit_arc);
  f("loop_steer_share", p.loop_steer_share);
  f("loop_fits_exit", p.loop_fits_exit);
  f("narrow_exit_lap", p.narrow_exit_lap);
  f("leaver_hand_back", p.leaver_hand_back);
  f("missed_exit_lap", p.missed_exit_lap);
  f("entry_half_lap", p.entry_half_lap);
  f("exit_in_mouth", p.exit_in_mouth);
}

template <class P, class F>
void density_fields(P& p, F& f) {
  f("L", p.L);
  f("W", p.W);
  f("eta", p.eta);
  f("sigma_safety", p.sigma_safety);
  f("w_safety", p.w_safety);
  f("lambda_s", p.lambda_s);
  f("lambda_r", p.lambda_r);
  f("sector_upstream_deg", p.sector_upstream_deg);
  f("sector_downstream_deg", p.sector_downstream_deg);
  f("min_desired_speed", p.min_desired_speed);
  f("sector_jam_density", p.sector_jam_density);
  f("entry_stop_line", p.entry_stop_line);
  f("stop_line_margin", p.stop_line_margin);
  f("stop_line_lift", p.stop_line_lift);
}

template <class P, class F>
void policy_fields(P& p, F& f) {
  f("entering_priority", p.entering_priority);
  f("entering_factor", p.entering_factor);
}

template <class P, class F>
void release_fields(P& p, F& f) {
  f("random_lateral", p.random_lateral);
  f("clear_distance", p.clear_distance);
}

template <class P, class F>
void safety_fields(P& p, F& f) {
  f("w_th", p.w_th);
  f("turn_band_speed", p.turn_band_speed);
  f("D_s", p.D_s);
  f("D_s_leader", p.D_s_leader);
  f("leader_from_rear_axle", p.leader_from_rear_axle);
  f("K1", p.K1);
  f("K2", p.K2);
  f("D0_circular", p.D0_circular);
  f("D1_circular", p.D1_circular);
  f("D0_straight", p.D0_straight);
  f("D1_straight", p.D1_straight);
  f("circular_threshold_deg", p.circular_threshold_deg);
  f("guard_horizon", p.guard_horizon);
  f("braking_guard", p.braking_guard);
  f("guard_keeps_median", p.guard_keeps_median);
  f("guard_road_slack", p.guard_road_slack);
  f("leaver_axis_band", p.leaver_axis_band);
  f("mouth_axis_band", p.mouth_axis_band);
  f("guard_lateral_accel", p.guard_lateral_accel);
  f("braking_curve", p.braking_curve);
  f("crossing_priority", p.crossing_priority);
  f("ring_spirals", p.ring_spirals);
  f("heading_skew_deg", p.heading_skew_deg);
  f("max_spiral_deg", p.max_spiral_deg);
  f("give_way_hold", p.give_way_hold);
  f("waited_for_goes", p.waited_for_goes);
  f("deadlock_release", p.deadlock_release);
  f("creep_towards_exit", p.creep_towards_exit);
}

template <class P, class F>
void output_fields(P& p, F& f) {
  f("macro_interval", p.macro_interval);
  f("replay_interval", p.replay_interval);
}

// the parameter sections of the root table, in file order
template <class P, class F>
void param_sections(P& p, F& f) {
  f.table("vehicle", [&](auto& g) { vehicle_fields(p.vehicle, g); });
  f.table("simulation", [&](auto& g) { simulation_fields(p.simulation, g); });
  f.table("speed", [&](auto& g) { speed_fields(p.speed, g); });
  f.table("controller", [&](auto& g) {
    g.table("straight", [&](auto& h) { straight_fields(p.straight, h); });
    g.table("circular", [&](auto& h) { circular_fields(p.circular, h); });
  });
  f.table("boundary", [&](auto& g) { boundary_fields(p.boundary, g); });
  f.table("corridor", [&](auto& g) { corridor_fields(p.corridor, g); });
  f.table("density", [&](auto& g) { density_fields(p.density, g); });
  f.table("safety", [&](auto& g) { safety_fields(p.safety, g); });
  f.table("policy", [&](auto& g) { policy_fields(p.policy, g); });
  f.table("release", [&](auto& g) { release_fields(p.release, g); });
  f.table("output", [&](auto& g) { output_fields(p.output, g); });
}

template <class P, class F>
void branch_fields(P& p, F& f) {
  f("name", p.name);
  f("angle_deg", p.angle_deg);
  f("entry_width", p.entry_width);
  f("exit_width", p.exit_width);
  f("length", p.length);
}

// ---------------------------------------------------------------------------
// error messages

std::string num(double v) { return fmt::format("{}", v); }

// short form for derived bounds (1/length, acos(...)) that have long expansions
std::string approx(double v) { return fmt::format("{:.4g}", v); }

// user text inside a message: bounded and on one line
std::string quote_text(std::string_view s) {
  constexpr std::size_t max_len = 40;
  std::string out;
  for (char c : s) {
    if (out.size() >= max_len) {
      // do not cut a utf-8 sequence in half
      while (!out.empty() && (static_cast<unsigned char>(out.back()) & 0xC0U) == 0x80U)
        out.pop_back();
      if (!out.empty() && (static_cast<unsigned char>(out.back()) & 0x80U) != 0U) out.pop_back();
      out += "...";
      break;
    }
    out += (static_cast<unsigned char>(c) < 0x20U) ? ' ' : c;
  }
  return "\"" + out + "\"";
}

std::string describe(const toml::node& n) {
  if (const auto* s = n.as_string()) return quote_text(s->get());
  if (const auto* i = n.as_integer()) return fmt::format("{}", i->get());
  if (const auto* f = n.as_floating_point()) return num(f->get());
  if (const auto* b = n.as_boolean()) return b->get() ? "true" : "false";
  if (n.is_table()) return "a table";
  if (n.is_array()) return "an array";
  if (n.is_date()) return "a date";
  if (n.is_time()) return "a time";
  if (n.is_date_time()) return "a date-time";
  return "an unsupported value";
}

std::string join(const std::vector<std::string>& items) {
  std::string out;
  for (const auto& s : items) out += (out.empty() ? "" : ", ") + s;
  return out;
}

std::string branch_label(const std::vector<BranchDef>& branches, std::size_t i) {
  if (branches[i].name.empty()) return fmt::format("branch {}", i);
  return fmt::format("branch {} {}", i, quote_text(branches[i].name));
}

std::string index_key(std::string_view array_key, std::size_t i) {
  return fmt::format("{}[{}]", array_key, i);
}

// ---------------------------------------------------------------------------
// where each key came from: file position, or the --set that put it there

class Context {
 public:
  explicit Context(std::string source) : source_(std::move(source)) {}

  const std::string& source() const { return source_; }

  void record(const std::string& key, const toml::node* node) { nodes_[key] = node; }
  bool has(const std::string& key) const { return nodes_.count(key) > 0; }

  void mark_override(const toml::node* node, const std::string& label) {
    overridden_[node] = label;
    labels_.insert(label);
  }
  void note_label(const std::string& label) { labels_.insert(label); }

  // a replaced subtree must not leave stale addresses behind
  void forget(const toml::node& node) {
    overridden_.erase(&node);
    if (const auto* t = node.as_table()) {
      for (auto&& [k, child] : *t) forget(child);
    } else if (const auto* a = node.as_array()) {
      for (const auto& child : *a) forget(child);
    }
  }

  std::optional<std::string> override_label(const toml::node& node) const {
    if (auto it = overridden_.find(&node); it != overridden_.end()) return it->second;
    // nodes inside an inline-table override carry the label as their source path
    const auto& path = node.source().path;
    if (path && labels_.count(*path) > 0) return *path;
    return std::nullopt;
  }

  std::string where(const toml::node& node) const {
    if (auto label = override_label(node)) return *label;
    const auto& b = node.source().begin;
    if (b.line == 0) return source_;
    return fmt::format("{}:{}:{}", source_, b.line, b.column);
  }

  // position of the key, or of the closest enclosing table that exists
  std::string where_key(std::string key) const {
    while (true) {
      if (auto it = nodes_.find(key); it != nodes_.end()) return where(*it->second);
      if (key.empty()) return source_;
      const auto cut = key.find_last_of(".[");
      key = (cut == std::string::npos) ? std::string() : key.substr(0, cut);
    }
  }

  // for errors that involve several keys: a --set among them is the likely
  // culprit; otherwise the first key present (tables are listed first)
  std::string where_any(const std::vector<std::string>& keys) const {
    for (const auto& k : keys) {
      if (auto it = nodes_.find(k); it != nodes_.end()) {
        if (auto label = override_label(*it->second)) return *label;
      }
    }
    for (const auto& k : keys) {
      if (auto it = nodes_.find(k); it != nodes_.end()) return where(*it->second);
    }
    return where_key(keys.front());
  }

  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw ScenarioError(fmt::format("{}: {}", where, what));
  }

  [[noreturn]] void wrong(const std::string& key, const toml::node& n,
                          std::string_view expected) const {
    fail(where(n), fmt::format("key '{}': expected {}, got {}", key, expected, describe(n)));
  }

 private:
  std::string source_;
  std::map<std::string, const toml::node*> nodes_;       // key path -> node
  std::map<const toml::node*, std::string> overridden_;  // node -> "--set key"
  std::set<std::string> labels_;
};

double to_number(const Context& ctx, const std::string& key, const toml::node& n) {
  double v = 0.0;
  if (const auto* i = n.as_integer()) {
    v = static_cast<double>(i->get());
  } else if (const auto* f = n.as_floating_point()) {
    v = f->get();
  } else {
    ctx.wrong(key, n, "a number");
  }
  if (!std::isfinite(v)) ctx.wrong(key, n, "a finite number");
  return v;
}

// ---------------------------------------------------------------------------
// decoding one table: reads the keys it is asked for, rejects the others

class TableReader {
 public:
  TableReader(Context& ctx, const toml::table* table, std::string path)
      : ctx_(ctx), table_(table), path_(std::move(path)) {}

  std::string key_path(std::string_view key) const {
    return path_.empty() ? std::string(key) : fmt::format("{}.{}", path_, key);
  }

  // marks the key as known; the node, or null when the key is absent
  const toml::node* take(std::string_view key) {
    known_.emplace_back(key);
    if (table_ == nullptr) return nullptr;
    const toml::node* n = table_->get(key);
    if (n != nullptr) ctx_.record(key_path(key), n);
    return n;
  }

  void operator()(std::string_view key, double& out) {
    if (const auto* n = take(key)) out = to_number(ctx_, key_path(key), *n);
  }

  void operator()(std::string_view key, std::uint64_t& out) {
    const auto* n = take(key);
    if (n == nullptr) return;
    const auto* i = n->as_integer();
    if (i == nullptr || i->get() < 0) ctx_.wrong(key_path(key), *n, "an integer >= 0");
    out = static_cast<std::uint64_t>(i->get());
  }

  void operator()(std::string_view key, bool& out) {
    const auto* n = take(key);
    if (n == nullptr) return;
    const auto* b = n->as_boolean();
    if (b == nullptr) ctx_.wrong(key_path(key), *n, "true or false");
    out = b->get();
  }

  void operator()(std::string_view key, std::string& out) {
    const auto* n = take(key);
    if (n == nullptr) return;
    const auto* s = n->as_string();
    if (s == nullptr) ctx_.wrong(key_path(key), *n, "a string");
    out = s->get();
  }

  std::optional<double> optional_number(std::string_view key) {
    if (const auto* n = take(key)) return to_number(ctx_, key_path(key), *n);
    return std::nullopt;
  }

  // an absent sub-table reads as all defaults
  template <class Fn>
  void table(std::string_view key, Fn&& fn) {
    const toml::node* n = take(key);
    const toml::table* t = nullptr;
    if (n != nullptr) {
      t = n->as_table();
      if (t == nullptr) ctx_.wrong(key_path(key), *n, "a table");
    }
    TableReader sub(ctx_, t, key_path(key));
    std::forward<Fn>(fn)(sub);
    sub.finish();
  }

  // the elements of an array of tables, each read by fn(reader, index)
  template <class Fn>
  void array_of_tables(std::string_view key, Fn&& fn) {
    const toml::node* n = take(key);
    if (n == nullptr) return;
    const auto* arr = n->as_array();
    if (arr == nullptr) ctx_.wrong(key_path(key), *n, "an array of tables");
    for (std::size_t i = 0; i < arr->size(); ++i) {
      const toml::node& elem = *arr->get(i);
      const std::string elem_key = index_key(key_path(key), i);
      const auto* t = elem.as_table();
      if (t == nullptr) ctx_.wrong(elem_key, elem, "a table");
      ctx_.record(elem_key, t);
      TableReader sub(ctx_, t, elem_key);
      fn(sub, i);
      sub.finish();
    }
  }

  // any key not asked for is a typo or a parameter that does not exist
  void finish() const {
    if (table_ == nullptr) return;
    const toml::key* first = nullptr;
    const toml::node* first_node = nullptr;
    // file keys in file order, then those a --set added
    auto order = [&](const toml::key& k, const toml::node& n) {
      const auto& b = k.source().begin;
      return std::make_tuple(ctx_.override_label(n).has_value(), b.line, b.column);
    };
    for (auto&& [k, n] : *table_) {
      if (std::find(known_.begin(), known_.end(), k.str()) != known_.end()) continue;
      if (first == nullptr || order(k, n) < order(*first, *first_node)) {
        first = &k;
        first_node = &n;
      }
    }
    if (first == nullptr) return;
    // point at the key itself rather than at its value
    std::string where = ctx_.where(*first_node);
    if (!ctx_.override_label(*first_node) && first->source().begin.line > 0) {
      where = fmt::format("{}:{}:{}", ctx_.source(), first->source().begin.line,
                          first->source().begin.column);
    }
    const std::string section = path_.empty() ? "the top level" : fmt::format("[{}]", path_);
    ctx_.fail(where, fmt::format("unknown key '{}': expected one of the keys of {}: {}",
                                 key_path(first->str()), section, join(known_)));
  }

 private:
  Context& ctx_;
  const toml::table* table_;
  std::string path_;
  std::vector<std::string> known_;
};

// ---------------------------------------------------------------------------
// --set overrides

std::string trim(std::string_view s) {
  const auto* ws = " \t\r\n";
  const auto b = s.find_first_not_of(ws);
  if (b == std::string_view::npos) return {};
  const auto e = s.find_last_not_of(ws);
  return std::string(s.substr(b, e - b + 1));
}

struct KeySegment {
  std::string name;
  std::optional<std::size_t> index;  // name[i] picks an element of an array of tables
};

bool bare_key_char(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' ||
         c == '-';
}

std::optional<std::vector<KeySegment>> split_key(const std::string& key) {
  std::vector<KeySegment> segments;
  std::size_t pos = 0;
  while (true) {
    const auto dot = key.find('.', pos);
    std::string part = key.substr(pos, dot == std::string::npos ? std::string::npos : dot - pos);
    KeySegment seg;
    if (const auto br = part.find('['); br != std::string::npos) {
      if (part.back() != ']' || br + 2 > part.size() - 1) return std::nullopt;
      const std::string digits = part.substr(br + 1, part.size() - br - 2);
      if (digits.empty() || digits.size() > 9 ||
          !std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) {
        return std::nullopt;
      }
      seg.index = static_cast<std::size_t>(std::stoul(digits));
      part.resize(br);
    }
    if (part.empty() || !std::all_of(part.begin(), part.end(), bare_key_char)) return std::nullopt;
    seg.name = std::move(part);
    segments.push_back(std::move(seg));
    if (dot == std::string::npos) break;
    pos = dot + 1;
  }
  return segments;
}

// `source` names where the override comes from in messages ("" for a --set)
void apply_override(toml::table& root, const std::string& text, Context& ctx,
                    const std::string& source = {}) {
  const auto eq = text.find('=');
  const std::string key = trim(std::string_view(text).substr(0, eq));
  const std::string label = source.empty()
                                ? fmt::format("--set {}", key.empty() ? trim(text) : key)
                                : fmt::format("{} ({})", source, key);
  if (eq == std::string::npos || key.empty()) {
    ctx.fail(label, fmt::format("expected key=value (e.g. controller.circular.mu1=12), got {}",
                                quote_text(text)));
  }
  const auto segments = split_key(key);
  if (!segments || segments->back().index) {
    ctx.fail(label, fmt::format("expected a dotted key such as controller.circular.mu1 or "
                                "geometry.branches[0].entry_width, got {}",
                                quote_text(key)));
  }
  const std::string value = trim(std::string_view(text).substr(eq + 1));
  ctx.note_label(label);

  // the value is parsed as TOML, so 12, 2.5, true, "text", [..], {..} all work
  toml::table doc;
  try {
    doc = toml::parse("v = " + value, label);
  } catch (const toml::parse_error&) {
    doc = toml::table{};
  }
  toml::node* parsed = doc.get("v");
  if (parsed == nullptr || doc.size() != 1 || value.empty()) {
    ctx.fail(label,
             fmt::format("key '{}': expected a TOML value (a number, true/false, or a quoted "
                         "string), got {}",
                         key, quote_text(value)));
  }

  toml::table* t = &root;
  std::string prefix;
  for (std::size_t s = 0; s + 1 < segments->size(); ++s) {
    const KeySegment& seg = (*segments)[s];
    prefix += (prefix.empty() ? "" : ".") + seg.name;
    toml::node* n = t->get(seg.name);
    if (n == nullptr) {
      if (seg.index)
        ctx.fail(label, fmt::format("key '{}': expected an existing array of tables, got nothing",
                                    prefix));
      auto [it, inserted] = t->insert(seg.name, toml::table{});
      n = &it->second;
      ctx.mark_override(n, label);
    }
    if (seg.index) {
      auto* arr = n->as_array();
      if (arr == nullptr || *seg.index >= arr->size()) {
        ctx.fail(label,
                 fmt::format(
                     "key '{}': expected an array with an element [{}], got {}", prefix, *seg.index,
                     arr == nullptr ? describe(*n) : fmt::format("{} elements", arr->size())));
      }
      prefix = index_key(prefix, *seg.index);
      n = arr->get(*seg.index);
    }
    t = n->as_table();
    if (t == nullptr)
      ctx.fail(label, fmt::format("key '{}': expected a table, got {}", prefix, describe(*n)));
  }

  const std::string& last = segments->back().name;
  if (const toml::node* old = t->get(last)) ctx.forget(*old);
  parsed->visit([&](auto& v) { t->insert_or_assign(last, std::move(v)); });
  ctx.mark_override(t->get(last), label);
}

// the top-level key `method` (D64): a profile's values go over the file's own,
// except for keys a --set gave
void apply_method(toml::table& root, Context& ctx, const std::vector<std::string>& overrides) {
  const toml::node* node = root.get("method");
  if (node == nullptr) return;
  std::string expected;
  for (std::string_view m : method_names())
    expected += fmt::format("{}\"{}\"", expected.empty() ? "" : " or ", m);
  const auto* name = node->as_string();
  if (name == nullptr) ctx.wrong("method", *node, expected);
  const std::string method = name->get();
  const auto known = method_names();
  if (std::find(known.begin(), known.end(), method) == known.end())
    ctx.wrong("method", *node, expected);
  std::set<std::string> given;
  for (const std::string& o : overrides) given.insert(trim(std::string_view(o).substr(0, o.find('='))));
  const std::string source = fmt::format("method = \"{}\"", method);
  for (const ProfileSetting& s : method_settings(method)) {
    const std::string key(s.key);
    if (given.count(key) == 0) apply_override(root, key + "=" + std::string(s.value), ctx, source);
  }
}

// ---------------------------------------------------------------------------
// validation: ranges and cross-field constraints, after decoding

class Checker {
 public:
  explicit Checker(const Context& ctx) : ctx_(ctx) {}

  std::string got(const std::string& key, double v) const {
    return ctx_.has(key) ? num(v) : num(v) + " (the default)";
  }

  // where: keys whose position may be shown (the first present wins, a --set first)
  void require(bool ok, const std::string& key, double v, std::string_view expected,
               std::vector<std::string> where = {}) const {
    if (ok) return;
    if (where.empty()) where.push_back(key);
    ctx_.fail(ctx_.where_any(where),
              fmt::format("key '{}': expected {}, got {}", key, expected, got(key, v)));
  }

  void positive(const std::string& key, double v) const {
    require(v > 0.0, key, v, "a number > 0");
  }
  void non_negative(const std::string& key, double v) const {
    require(v >= 0.0, key, v, "a number >= 0");
  }
  void at_least(const std::string& key, double v, double lo) const {
    require(v >= lo, key, v, fmt::format("a number >= {}", num(lo)));
  }
  void open(const std::string& key, double v, double lo, double hi) const {
    require(v > lo && v < hi, key, v, fmt::format("a number in ({}, {})", num(lo), num(hi)));
  }
  void closed(const std::string& key, double v, double lo, double hi) const {
    require(v >= lo && v <= hi, key, v, fmt::format("a number in [{}, {}]", num(lo), num(hi)));
  }

 private:
  const Context& ctx_;
};

// ---------------------------------------------------------------------------
// the radii and the supported envelope (kEnvelope, docs/envelope.md): geometry
// alone, before any parameter is checked against it

constexpr std::string_view kEnvelopeNote = "the supported envelope, docs/envelope.md";

// a ring width is a difference of two decimal numbers from the text: a width
// written exactly at a bound may come out a few ulp short of it
constexpr double kRingWidthSlack = 1e-9;  // m

// the mouth of a widest half exists on the smallest outer circle, so the
// loader needs no check of half width against outer_radius of its own
static_assert(kEnvelope.half_width_max < kEnvelope.inner_radius_min + kEnvelope.ring_width_min);

void check_envelope(const Context& ctx, const Checker& c, const GeometryDef& g) {
  const Envelope& env = kEnvelope;
  c.require(g.inner_radius >= env.inner_radius_min && g.inner_radius <= env.inner_radius_max,
            "geometry.inner_radius", g.inner_radius,
            fmt::format("a number in [{}, {}] m ({})", num(env.inner_radius_min),
                        num(env.inner_radius_max), kEnvelopeNote));
  c.positive("geometry.outer_radius", g.outer_radius);
  c.require(g.inner_radius < g.outer_radius, "geometry.inner_radius", g.inner_radius,
            fmt::format("a number < geometry.outer_radius ({})", num(g.outer_radius)),
            {"geometry", "geometry.inner_radius", "geometry.outer_radius"});
  const double ring_width = g.outer_radius - g.inner_radius;
  c.require(ring_width >= env.ring_width_min - kRingWidthSlack &&
                ring_width <= env.ring_width_max + kRingWidthSlack,
            "geometry.outer_radius", g.outer_radius,
            fmt::format("a number in [{}, {}] m: geometry.inner_radius ({}) + a ring width in "
                        "[{}, {}] m ({})",
                        num(g.inner_radius + env.ring_width_min),
                        num(g.inner_radius + env.ring_width_max), num(g.inner_radius),
                        num(env.ring_width_min), num(env.ring_width_max), kEnvelopeNote),
            {"geometry.outer_radius", "geometry.inner_radius", "geometry"});

  const auto& bs = g.branches;
  const auto n = static_cast<std::int64_t>(bs.size());
  if (n < env.branches_min || n > env.branches_max) {
    // too many: the first branch beyond the envelope
    std::vector<std::string> where = {"geometry.branches", "geometry"};
    if (n > env.branches_max)
      where.insert(where.begin(),
                   index_key("geometry.branches", static_cast<std::size_t>(env.branches_max)));
    ctx.fail(ctx.where_any(where),
             fmt::format("key 'geometry.branches': expected {} to {} branches "
                         "([[geometry.branches]], {}), got {}",
                         env.branches_min, env.branches_max, kEnvelopeNote, n));
  }
  for (std::size_t i = 0; i < bs.size(); ++i) {
    const std::string k = index_key("geometry.branches", i);
    const BranchDef& b = bs[i];
    for (const auto& [field, width] :
         {std::pair{"entry_width", b.entry_width}, std::pair{"exit_width", b.exit_width}}) {
      const std::string wk = fmt::format("{}.{}", k, field);
      c.require(width >= env.half_width_min && width <= env.half_width_max, wk, width,
                fmt::format("a number in [{}, {}] m ({})", num(env.half_width_min),
                            num(env.half_width_max), kEnvelopeNote),
                {wk, k});
    }
    c.require(b.length >= env.length_min, k + ".length", b.length,
              fmt::format("a number >= {} m ({})", num(env.length_min), kEnvelopeNote),
              {k + ".length", k});
  }
}

// The range each key has on its own, from the registry (param_registry.hpp),
// walked through the same field lists as the decoder, in file order; after a
// key's own range, the constraints that tie it to other keys (`cross`).
class RangeWalker {
 public:
  using Cross = std::map<std::string, std::function<void()>>;
  RangeWalker(const Checker& c, const Cross& cross, std::string path)
      : c_(c), cross_(cross), path_(std::move(path)) {}
  void operator()(std::string_view key, double v) const {
    const std::string k = key_path(key);
    const ParamInfo* info = find_param(k);
    if (info == nullptr) throw std::logic_error("parameter registry: no entry for " + k);
    switch (info->check) {
      case RangeCheck::None: break;
      case RangeCheck::Positive: c_.positive(k, v); break;
      case RangeCheck::NonNegative: c_.non_negative(k, v); break;
      case RangeCheck::Negative: c_.require(v < 0.0, k, v, "a number < 0"); break;
      case RangeCheck::AtLeast: c_.at_least(k, v, info->lo); break;
      case RangeCheck::Open: c_.open(k, v, info->lo, info->hi); break;
      case RangeCheck::Closed: c_.closed(k, v, info->lo, info->hi); break;
    }
    if (const auto it = cross_.find(k); it != cross_.end()) it->second();
  }
  // integers and booleans: their type is their range
  template <class T>
  void operator()(std::string_view, const T&) const {}
  template <class Fn>
  void table(std::string_view key, Fn&& fn) const {
    RangeWalker sub(c_, cross_, key_path(key));
    std::forward<Fn>(fn)(sub);
  }

 private:
  std::string key_path(std::string_view key) const {
    return path_.empty() ? std::string(key) : fmt::format("{}.{}", path_, key);
  }
  const Checker& c_;
  const Cross& cross_;
  std::string path_;
};

// the constraints between keys, each run right after the range of the key it names
RangeWalker::Cross cross_checks(const Checker& c, const Params& p, const GeometryDef& g) {
  RangeWalker::Cross x;
  const auto& v = p.vehicle;
  const auto& s = p.simulation;
  // the ring speed tracking works on (v - v*), so v* must be reachable
  x["speed.v_star"] = [&c, &p, &v] {
    c.require(p.speed.v_star > 0.0 && p.speed.v_star < v.v_max, "speed.v_star", p.speed.v_star,
              fmt::format("a number in (0, vehicle.v_max = {})", num(v.v_max)),
              {"speed.v_star", "vehicle.v_max"});
  };
  x["controller.circular.b"] = [&c, &p, &g] {
    const std::string ck = "controller.circular.";
    const double b_min = 1.0 / (g.inner_radius * g.inner_radius);
    c.require(p.circular.b > b_min, ck + "b", p.circular.b,
              fmt::format("a number > 1/geometry.inner_radius^2 = {}", approx(b_min)),
              {ck + "b", "geometry.inner_radius"});
  };
  // the body front leads the reference point by one length: sigma*kappa < 1
  // keeps it from overshooting the boundary it converges to
  x["boundary.kappa"] = [&c, &p, &v] {
    c.require(v.length * p.boundary.kappa < 1.0, "boundary.kappa", p.boundary.kappa,
              fmt::format("a number < 1/vehicle.length = {} (so the front of the body cannot "
                          "overshoot a boundary)",
                          approx(1.0 / v.length)),
              {"boundary.kappa", "vehicle.length"});
  };
  // the approach line at phi_b must leave the inner circle outward
  x["corridor.phi_b_deg"] = [&c, &p, &g] {
    const double phi_max = rad2deg(std::acos(g.inner_radius / g.outer_radius));
    c.require(
        p.corridor.phi_b_deg > 0.0 && p.corridor.phi_b_deg < phi_max, "corridor.phi_b_deg",
        p.corridor.phi_b_deg,
        fmt::format("a number in (0, acos(inner_radius/outer_radius) = {} deg)", approx(phi_max)),
        {"corridor.phi_b_deg", "geometry.inner_radius", "geometry.outer_radius"});
  };
  x["corridor.alpha_max"] = [&c, &p] {
    c.require(p.corridor.alpha_min <= p.corridor.alpha_max, "corridor.alpha_min",
              p.corridor.alpha_min,
              fmt::format("a number <= corridor.alpha_max ({})", num(p.corridor.alpha_max)),
              {"corridor.alpha_min", "corridor.alpha_max"});
  };
  // only a roundabout with a narrow exit uses the exit arc (D33)
  x["corridor.exit_arc_radius"] = [&c, &p, &g] {
    bool narrow_exit = false;
    for (const BranchDef& b : g.branches) narrow_exit |= b.exit_width < p.corridor.exit_arc_width;
    c.require(!narrow_exit || (p.corridor.exit_arc_radius >= p.vehicle.length &&
                               p.corridor.exit_arc_radius <= 0.25 * g.outer_radius),
              "corridor.exit_arc_radius", p.corridor.exit_arc_radius,
              fmt::format("a radius in [vehicle.length = {}, geometry.outer_radius / 4 = {}] m",
                          num(p.vehicle.length), num(0.25 * g.outer_radius)),
              {"corridor.exit_arc_radius", "vehicle.length", "geometry.outer_radius"});
  };
  x["density.min_desired_speed"] = [&c, &p] {
    const auto& d = p.density;
    c.require(d.min_desired_speed > 0.0 && d.min_desired_speed <= p.speed.v_star,
              "density.min_desired_speed", d.min_desired_speed,
              fmt::format("a number in (0, speed.v_star = {}]", num(p.speed.v_star)));
  };
  x["safety.D_s"] = [&c, &p] {
    const auto& sf = p.safety;
    c.require(sf.D_s_leader > 0.0 || !sf.leader_from_rear_axle || sf.D_s > p.vehicle.length,
              "safety.D_s", sf.D_s,
              fmt::format("a number > vehicle.length ({}): with safety.leader_from_rear_axle a "
                          "leader's gap is D_s - length (or set safety.D_s_leader)",
                          num(p.vehicle.length)),
              {"safety.D_s", "vehicle.length"});
  };
  // macro.csv samples are whole numbers of steps
  x["output.macro_interval"] = [&c, &p, &s] {
    const double steps = p.output.macro_interval / s.dt;
    c.require(p.output.macro_interval > 0.0 && std::round(steps) >= 1.0 &&
                  std::abs(steps - std::round(steps)) <= 1e-9 * std::max(1.0, steps),
              "output.macro_interval", p.output.macro_interval,
              fmt::format("a positive multiple of simulation.dt = {}", num(s.dt)),
              {"output.macro_interval", "simulation.dt"});
  };
  // replay frames are taken every k-th step
  x["output.replay_interval"] = [&c, &p, &s] {
    c.require(replay_interval_steps(s.dt, p.output.replay_interval).has_value(),
              "output.replay_interval", p.output.replay_interval,
              fmt::format("a positive multiple of simulation.dt = {}", num(s.dt)),
              {"output.replay_interval", "simulation.dt"});
  };
  return x;
}

void check_params(const Checker& c, const Params& p, const GeometryDef& g) {
  const RangeWalker::Cross cross = cross_checks(c, p, g);
  const RangeWalker walker(c, cross, "");
  param_sections(p, walker);
}

double wrap_deg(double a) {
  double r = std::fmod(a, 360.0);
  if (r < 0.0) r += 360.0;
  return r >= 360.0 ? 0.0 : r;
}

void check_branches(const Context& ctx, const Checker& c, const GeometryDef& g, const Params& p) {
  const auto& bs = g.branches;
  const double min_width = p.vehicle.width + 2.0 * p.boundary.margin;
  const double r_out = g.outer_radius;
  for (std::size_t i = 0; i < bs.size(); ++i) {
    const std::string k = index_key("geometry.branches", i);
    const BranchDef& b = bs[i];
    for (const auto& [field, width] :
         {std::pair{"entry_width", b.entry_width}, std::pair{"exit_width", b.exit_width}}) {
      const std::string wk = fmt::format("{}.{}", k, field);
      c.require(
          width > min_width, wk, width,
          fmt::format(
              "a number > vehicle.width + 2*boundary.margin = {} (a vehicle must fit in the half)",
              num(min_width)),
          {wk, k, "vehicle.width", "boundary.margin"});
    }
    if (!b.name.empty()) {
      for (std::size_t j = 0; j < i; ++j) {
        if (bs[j].name == b.name) {
          ctx.fail(ctx.where_any({k + ".name", k}),
                   fmt::format("key '{}.name': expected a name not used by another branch, got {} "
                               "(also branch {})",
                               k, quote_text(b.name), j));
        }
      }
    }
  }

  // mouths on the outer circle, in degrees, sorted by axis angle
  struct Mouth {
    std::size_t index;
    double angle, lo, hi;
  };
  std::vector<Mouth> mouths;
  for (std::size_t i = 0; i < bs.size(); ++i) {
    const double a = wrap_deg(bs[i].angle_deg);
    mouths.push_back({i, a, a - rad2deg(std::asin(bs[i].exit_width / r_out)),
                      a + rad2deg(std::asin(bs[i].entry_width / r_out))});
  }
  if (mouths.size() < 2) return;
  std::stable_sort(mouths.begin(), mouths.end(),
                   [](const Mouth& x, const Mouth& y) { return x.angle < y.angle; });
  for (std::size_t m = 0; m < mouths.size(); ++m) {
    const Mouth& a = mouths[m];
    const Mouth& b = mouths[(m + 1) % mouths.size()];
    const double shift = (m + 1 == mouths.size()) ? 360.0 : 0.0;  // the wrap-around pair
    if (a.hi < b.lo + shift) continue;
    // spans on the same turn (b shifted for the wrap-around pair), later branch in the file first
    const std::string span_a = fmt::format("[{}, {}]", approx(a.lo), approx(a.hi));
    const std::string span_b = fmt::format("[{}, {}]", approx(b.lo + shift), approx(b.hi + shift));
    const bool a_later = a.index > b.index;
    const std::size_t later = a_later ? a.index : b.index;
    const std::size_t earlier = a_later ? b.index : a.index;
    const std::string k = index_key("geometry.branches", later);
    const std::string ke = index_key("geometry.branches", earlier);
    ctx.fail(
        ctx.where_any({k, k + ".angle_deg", k + ".entry_width", k + ".exit_width",
                       ke + ".angle_deg", ke + ".entry_width", ke + ".exit_width",
                       "geometry.outer_radius"}),
        fmt::format(
            "key '{}': expected a mouth that does not overlap the mouth of {}, got {} spanning "
            "{} deg against {} deg at the outer circle",
            k, branch_label(bs, earlier), branch_label(bs, later), a_later ? span_a : span_b,
            a_later ? span_b : span_a));
  }
}

// ---------------------------------------------------------------------------
// demand (decoded after the geometry is known, since names refer to branches)

int branch_ref(const Context& ctx, const std::string& key, const toml::node* n,
               const std::string& table_key, const std::vector<BranchDef>& bs) {
  if (n == nullptr) {
    ctx.fail(ctx.where_key(table_key),
             fmt::format("key '{}': expected a branch index or name, got nothing", key));
  }
  if (const auto* i = n->as_integer()) {
    const std::int64_t v = i->get();
    if (v < 0 || v >= static_cast<std::int64_t>(bs.size())) {
      ctx.wrong(key, *n, fmt::format("a branch index in [0, {}] or a branch name", bs.size() - 1));
    }
    return static_cast<int>(v);
  }
  if (const auto* s = n->as_string()) {
    for (std::size_t j = 0; j < bs.size(); ++j) {
      if (!bs[j].name.empty() && bs[j].name == s->get()) return static_cast<int>(j);
    }
    std::vector<std::string> names;
    for (const auto& b : bs) {
      if (!b.name.empty()) names.push_back(quote_text(b.name));
    }
    ctx.wrong(key, *n,
              names.empty()
                  ? std::string("a branch index (no branch has a name)")
                  : fmt::format("a branch index or one of the branch names {}", join(names)));
  }
  ctx.wrong(key, *n, "a branch index (integer) or a branch name (string)");
}

// ---------------------------------------------------------------------------
// [demand.generate]: an OD matrix and a release-rate profile (D30)

// an array of finite numbers >= 0, of exactly `want` elements when want > 0
std::vector<double> read_weights(const Context& ctx, const std::string& key, const toml::node& n,
                                 std::string_view what, std::size_t want) {
  const auto* arr = n.as_array();
  if (arr == nullptr) ctx.wrong(key, n, fmt::format("an array of {}", what));
  if (want > 0 && arr->size() != want)
    ctx.fail(ctx.where(n), fmt::format("key '{}': expected {} {}, got {}", key, want, what, arr->size()));
  std::vector<double> out;
  for (std::size_t i = 0; i < arr->size(); ++i) {
    const toml::node& e = *arr->get(i);
    const std::string ek = index_key(key, i);
    const double v = to_number(ctx, ek, e);
    if (v < 0.0) ctx.wrong(ek, e, "a number >= 0");
    out.push_back(v);
  }
  return out;
}

void read_generate(Context& ctx, const toml::node& node, const GeometryDef& g, const Params& p, DemandDef& out) {
  const std::string key = "demand.generate";
  const auto* t = node.as_table();
  if (t == nullptr) ctx.wrong(key, node, "a table");
  DemandGenerate gen;
  TableReader r(ctx, t, key);
  const Checker c(ctx);
  const toml::node* total = r.take("total");
  if (total == nullptr)
    ctx.fail(ctx.where(node), fmt::format("key '{}.total': expected the number of vehicles, got nothing", key));
  constexpr std::int64_t kMaxTotal = 1000000;
  const auto* ti = total->as_integer();
  if (ti == nullptr || ti->get() < 1 || ti->get() > kMaxTotal)
    ctx.wrong(key + ".total", *total, fmt::format("an integer in [1, {}]", kMaxTotal));
  gen.total = ti->get();
  const toml::node* duration = r.take("duration");
  if (duration == nullptr)
    ctx.fail(ctx.where(node),
             fmt::format("key '{}.duration': expected the release window in s, got nothing", key));
  gen.duration = to_number(ctx, key + ".duration", *duration);
  c.positive(key + ".duration", gen.duration);
  r("interval", gen.interval);
  c.positive(key + ".interval", gen.interval);
  r("drain_limit", gen.drain_limit);
  c.positive(key + ".drain_limit", gen.drain_limit);

  // OD weights: the width product by name, or an explicit matrix
  const std::size_t nb = g.branches.size();
  const toml::node* weights = r.take("weights");
  const toml::node* matrix = r.take("matrix");
  if (weights != nullptr && matrix != nullptr) {
    ctx.fail(ctx.where_any({key + ".matrix", key + ".weights"}),
             fmt::format("key '{}.matrix': expected either {}.weights or {}.matrix, not both", key, key, key));
  }
  if (weights != nullptr) {
    const auto* s = weights->as_string();
    if (s == nullptr || s->get() != "width-product")
      ctx.wrong(key + ".weights", *weights, "\"width-product\" (or an explicit demand.generate.matrix)");
  }
  if (matrix != nullptr) {
    const std::string mk = key + ".matrix";
    const auto* rows = matrix->as_array();
    if (rows == nullptr) ctx.wrong(mk, *matrix, fmt::format("an array of {} rows (one per origin branch)", nb));
    if (rows->size() != nb)
      ctx.fail(ctx.where(*matrix), fmt::format("key '{}': expected {} rows (one per origin branch), got {}", mk,
                                               nb, rows->size()));
    double sum = 0.0;
    for (std::size_t o = 0; o < nb; ++o) {
      gen.matrix.push_back(read_weights(ctx, index_key(mk, o), *rows->get(o),
                                        "numbers (one per destination branch)", nb));
      for (double w : gen.matrix.back()) sum += w;
    }
    if (!(sum > 0.0))
      ctx.fail(ctx.where(*matrix), fmt::format("key '{}': expected at least one weight > 0, got all 0", mk));
  }

  // the profile: one multiplier per interval
  const std::size_t intervals = profile_intervals(gen.duration, gen.interval).size();
  if (const toml::node* prof = r.take("profile")) {
    const std::string pk = key + ".profile";
    const auto* arr = prof->as_array();
    if (arr != nullptr && arr->size() != intervals) {
      ctx.fail(ctx.where(*prof),
               fmt::format("key '{}': expected {} multiplier{} (one per {} s interval of {}.duration = {} s), "
                           "got {}",
                           pk, intervals, intervals == 1 ? "" : "s", num(gen.interval), key, num(gen.duration),
                           arr->size()));
    }
    gen.profile = read_weights(ctx, pk, *prof, "numbers (release-rate multipliers)", 0);
    double sum = 0.0;
    for (double m : gen.profile) sum += m;
    if (!(sum > 0.0))
      ctx.fail(ctx.where(*prof), fmt::format("key '{}': expected at least one multiplier > 0, got all 0", pk));
  } else {
    gen.profile.assign(intervals, 1.0);
  }
  r.finish();

  std::vector<VehicleDemand> drawn = generate_demand(gen, g, p.simulation.seed);
  out.vehicles.insert(out.vehicles.end(), drawn.begin(), drawn.end());
  out.generate = std::move(gen);
}

void read_demand(Context& ctx, const toml::node* node, const GeometryDef& g, const Params& p,
                 DemandDef& out) {
  const toml::table* t = nullptr;
  if (node != nullptr) {
    t = node->as_table();
    if (t == nullptr) ctx.wrong("demand", *node, "a table");
  }
  const Checker c(ctx);
  TableReader r(ctx, t, "demand");
  r.array_of_tables("vehicles", [&](TableReader& v, std::size_t i) {
    const std::string k = index_key("demand.vehicles", i);
    VehicleDemand veh;
    v("release_time", veh.release_time);
    veh.origin = branch_ref(ctx, k + ".origin", v.take("origin"), k, g.branches);
    veh.destination = branch_ref(ctx, k + ".destination", v.take("destination"), k, g.branches);
    veh.lateral = v.optional_number("lateral");
    veh.speed = v.optional_number("speed");
    c.non_negative(k + ".release_time", veh.release_time);
    if (veh.lateral) {
      const double w = g.branches[static_cast<std::size_t>(veh.origin)].entry_width;
      c.closed(k + ".lateral", *veh.lateral, 0.0, w);
    }
    if (veh.speed) {
      c.require(*veh.speed >= 0.0 && *veh.speed <= p.vehicle.v_max, k + ".speed", *veh.speed,
                fmt::format("a number in [0, vehicle.v_max = {}]", num(p.vehicle.v_max)));
    }
    out.vehicles.push_back(veh);
  });
  out.explicit_count = out.vehicles.size();
  if (const toml::node* gn = r.take("generate")) read_generate(ctx, *gn, g, p, out);
  r.finish();
  for (const auto& v : out.vehicles) out.last_release = std::max(out.last_release, v.release_time);
}

// ---------------------------------------------------------------------------

ScenarioDef decode(const toml::table& root, Context& ctx, const std::string& source_name) {
  ScenarioDef def;
  def.source_path = source_name;
  TableReader r(ctx, &root, "");
  r("name", def.name);
  r("method", def.method);
  r.table("geometry", [&](TableReader& g) {
    g("inner_radius", def.geometry.inner_radius);
    g("outer_radius", def.geometry.outer_radius);
    g.array_of_tables("branches", [&](TableReader& b, std::size_t) {
      BranchDef branch;
      branch_fields(branch, b);
      def.geometry.branches.push_back(std::move(branch));
    });
  });
  param_sections(def.params, r);
  const toml::node* demand = r.take("demand");
  r.finish();

  const Checker c(ctx);
  check_envelope(ctx, c, def.geometry);
  // D48: what the scenario leaves out is derived from its geometry before the checks
  resolve_derived(def, [&](const std::string& key) { return ctx.has(key); });
  check_params(c, def.params, def.geometry);
  check_branches(ctx, c, def.geometry, def.params);
  read_demand(ctx, demand, def.geometry, def.params, def.demand);
  if (def.demand.generate) {
    // a generated demand ends the run at its last release + drain_limit at the latest;
    // a simulation.duration given in the file or by --set can only cut it shorter
    const double end = def.demand.last_release + def.demand.generate->drain_limit;
    double& duration = def.params.simulation.duration;
    duration = ctx.has("simulation.duration") ? std::min(duration, end) : end;
  }

  if (def.name.empty()) def.name = std::filesystem::path(source_name).stem().string();
  return def;
}

// ---------------------------------------------------------------------------
// JSON output, through the same field lists

class JsonWriter {
 public:
  template <class T>
  void operator()(std::string_view key, const T& v) {
    json_[std::string(key)] = v;
  }
  template <class Fn>
  void table(std::string_view key, Fn&& fn) {
    JsonWriter sub;
    std::forward<Fn>(fn)(sub);
    json_[std::string(key)] = std::move(sub.json_);
  }
  nlohmann::json& json() { return json_; }

 private:
  nlohmann::json json_ = nlohmann::json::object();
};

}  // namespace

ScenarioDef parse_scenario(std::string_view toml_text, const std::string& source_name,
                           const std::vector<std::string>& overrides) {
  Context ctx(source_name);
  toml::table root;
  try {
    root = toml::parse(toml_text, source_name);
  } catch (const toml::parse_error& e) {
    const auto& b = e.source().begin;
    throw ScenarioError(fmt::format("{}:{}:{}: TOML syntax error: {}", source_name, b.line,
                                    b.column, e.description()));
  }
  try {
    for (const auto& o : overrides) apply_override(root, o, ctx);
    apply_method(root, ctx, overrides);
    return decode(root, ctx, source_name);
  } catch (const ScenarioError&) {
    throw;
  } catch (const std::exception& e) {
    // a safety net: the loader reports, it never lets a library error escape
    throw ScenarioError(fmt::format("{}: cannot read scenario: {}", source_name, e.what()));
  }
}

ScenarioDef load_scenario(const std::string& path, const std::vector<std::string>& overrides) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw ScenarioError(fmt::format("{}: cannot read scenario file: it is a directory", path));
  std::ifstream in(path, std::ios::binary);
  if (!in) throw ScenarioError(fmt::format("{}: cannot open scenario file", path));
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) throw ScenarioError(fmt::format("{}: cannot read scenario file", path));
  return parse_scenario(text.str(), path, overrides);
}

nlohmann::json params_to_json(const Params& params) {
  JsonWriter w;
  param_sections(params, w);
  return std::move(w.json());
}

nlohmann::json scenario_to_json(const ScenarioDef& scenario) {
  JsonWriter w;
  w("name", scenario.name);
  w("source_path", scenario.source_path);
  w("method", scenario.method);
  nlohmann::json branches = nlohmann::json::array();
  for (const auto& b : scenario.geometry.branches) {
    JsonWriter bw;
    branch_fields(b, bw);
    branches.push_back(std::move(bw.json()));
  }
  w.json()["geometry"] = {{"inner_radius", scenario.geometry.inner_radius},
                          {"outer_radius", scenario.geometry.outer_radius},
                          {"branches", std::move(branches)}};
  param_sections(scenario.params, w);
  const DemandDef& dem = scenario.demand;
  nlohmann::json demand = {{"vehicle_count", dem.vehicles.size()},
                           {"explicit_count", dem.explicit_count},
                           {"last_release", dem.last_release}};
  if (dem.generate) {
    const DemandGenerate& g = *dem.generate;
    nlohmann::json gj = {{"total", g.total},
                         {"duration", g.duration},
                         {"interval", g.interval},
                         {"profile", g.profile},
                         {"drain_limit", g.drain_limit}};
    if (g.matrix.empty()) {
      gj["weights"] = "width-product";
    } else {
      gj["matrix"] = g.matrix;
    }
    demand["generate"] = std::move(gj);
  }
  w.json()["demand"] = std::move(demand);
  return std::move(w.json());
}

}  // namespace lanefree
