// The parameter registry: one table with every tunable of params.hpp by its
// dotted TOML key, unit, range, default and meaning. The loader checks the
// simple ranges from it (scenario_io.cpp), `lanefree params` prints it, the
// Python module exposes it, and docs/parameters.md is generated from it (a test
// fails when the two disagree). Defaults are not written here: they are read
// from a default-constructed Params through the loader's own field lists, so
// they cannot drift from params.hpp.
#pragma once

#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include <nlohmann/json.hpp>

namespace lanefree {

// The range the loader checks for a key on its own (cross-field constraints,
// e.g. speed.v_star < vehicle.v_max, are checked by code and described by
// ParamInfo::range_note).
enum class RangeCheck {
  None,         // any value of the type
  Positive,     // > 0
  NonNegative,  // >= 0
  Negative,     // < 0
  AtLeast,      // >= lo
  Open,         // (lo, hi)
  Closed,       // [lo, hi]
};

struct ParamInfo {
  std::string_view key;   // dotted TOML key, e.g. "controller.circular.mu1"
  std::string_view unit;  // "" for dimensionless, booleans and integers
  RangeCheck check = RangeCheck::None;
  double lo = 0.0;
  double hi = 0.0;
  // a constraint that involves other keys, checked by the loader's code
  std::string_view range_note;
  std::string_view meaning;
  // non-empty: the default is derived from the geometry and the vehicle when
  // the scenario does not give the key (decisions.md D48); how
  std::string_view derived_rule;
};

// every parameter, in file order (the order of the loader's field lists)
std::span<const ParamInfo> param_registry();

// the entry of a key, or null
const ParamInfo* find_param(std::string_view key);

// the range as text: the simple check and the range note, e.g. "> 0; < 1/vehicle.length"
std::string param_range_text(const ParamInfo& p);

// One row of the table as printed, with the default of a default-constructed
// Params ("derived: RULE" for derived keys) and the value's type.
struct ParamRow {
  std::string key;
  std::string type;  // "number", "integer" or "boolean"
  std::string unit;
  std::string range;
  std::string default_value;
  std::string meaning;
  bool derived = false;
  std::string paper;  // the value of the paper profile, "" where it keeps the default
  std::string paper_decision;  // the decision(s) it switches off there
};
std::vector<ParamRow> param_rows();

// A method profile: the values it gives to keys (decisions.md D64). "lanefree"
// gives none (every default); "paper" switches every extension off. The loader
// applies a profile's values over the scenario file's own, and a --set of the
// same key wins over the profile.
struct ProfileSetting {
  std::string_view key;
  std::string_view value;  // TOML text, as after a --set's '='
  std::string_view decision;
};
// the known method names, "lanefree" first (the default)
std::span<const std::string_view> method_names();
// the settings of a method (empty for "lanefree" and for an unknown name)
std::span<const ProfileSetting> method_settings(std::string_view method);
// the paper profile's setting of a key, or null when it leaves the default
const ProfileSetting* paper_setting(std::string_view key);

// `lanefree params`: aligned text; `--json`: an array of objects; `--markdown`:
// the table of docs/parameters.md
std::string params_text();
nlohmann::json params_json();
std::string params_markdown();

}  // namespace lanefree
