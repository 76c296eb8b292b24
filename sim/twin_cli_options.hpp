// The twin's physical parameters as command-line options, one definition for `trunk-sim run` and
// `trunk-twin` (same names, same checks, same help text). Bad values: std::invalid_argument with a
// one-line message naming the option.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include "twin_config.hpp"

namespace trunk::sim {

// What the options collect before the trunk can be built (finish_twin_options).
struct TwinCliState {
  std::string model = "A";  // preset name, or "custom" once --links is given
  std::vector<double> links_m, masses_kg;
  double head_mass_kg = kHeadMass_kg;
  bool point_mass_links = false;
  double control_hz = 1000.0;
  bool have_ts = false;
};

// The help lines of these options.
const char* twin_options_usage();

double parse_cli_number(const std::string& option, const std::string& text);
std::vector<double> parse_cli_list(const std::string& option, const std::string& text);

// If `option` is one of the twin's options: takes its value from next() (when it has one), applies it to
// `config` / `state` and returns true. Returns false for any other option.
bool apply_twin_option(const std::string& option, const std::function<std::string()>& next, TwinConfig& config,
                       TwinCliState& state);

// After the last option: the trunk (preset, or --links with --masses defaulting to 40 kg/m), the head
// mass, the point-mass option and the control period (a whole number of µs).
void finish_twin_options(TwinConfig& config, TwinCliState& state);

}  // namespace trunk::sim
