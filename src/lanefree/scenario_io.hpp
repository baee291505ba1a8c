// Reading scenario files (TOML) into ScenarioDef, with every parameter
// checked, and writing the resolved scenario back out as JSON.
#pragma once

#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

#include "lanefree/params.hpp"

namespace lanefree {

// what() is the whole user-facing text, e.g.
// "etoile.toml:12:7: key 'controller.circular.mu1': expected a number > 0, got -3"
struct ScenarioError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// overrides are "dotted.key=value" strings (the CLI's --set), merged into the
// file before decoding so that they go through the same checks.
ScenarioDef load_scenario(const std::string& path, const std::vector<std::string>& overrides = {});
ScenarioDef parse_scenario(std::string_view toml_text, const std::string& source_name,
                           const std::vector<std::string>& overrides = {});

// the parameter sections of a Params in the TOML layout (nested objects)
nlohmann::json params_to_json(const Params& params);

// fully resolved parameters in the TOML layout, geometry, and the demand size
nlohmann::json scenario_to_json(const ScenarioDef& scenario);

}  // namespace lanefree
