// The twin's physical parameters as command-line options (CLI11), one definition for `trunk-sim run` and
// `trunk-twin` (same names, same checks, same help), and what the twin's programs share in parsing:
// `--opt value` and `--opt=value`, the last of a repeated option wins, help generated with each
// option's unit and default. Bad options and values: std::invalid_argument with a one-line message
// naming the option.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <vector>

#include "twin_config.hpp"

namespace CLI {
class App;
class Option;
}  // namespace CLI

namespace trunk::sim {

// How a twin option takes its value: what a robot file's JSON value for it must be.
enum class TwinOptionKind { Number, Text, List, Flag };

// What the options collect before the trunk can be built (finish_twin_options).
struct TwinCliState {
  std::map<std::string, TwinOptionKind> kinds;  // every twin option by its long name without dashes
  std::string model = "A";  // preset name, or "custom" once --links is given
  std::vector<double> links_m, masses_kg;
  double head_mass_kg = kHeadMass_kg;
  bool point_mass_links = false;
  double control_hz = 1000.0;
  bool have_ts = false;
};

// The twin programs' common settings for a new app (before its options are added).
void configure_cli(CLI::App& app);

// Parses `args` (no program name) into `app`. Returns false after printing the help on stdout (--help).
// Throws std::invalid_argument with one line for an unknown option, a missing value or a bad value.
bool parse_cli(CLI::App& app, const std::vector<std::string>& args);

// "1000", "0.0005": a default as the help shows it (shortest round-trip form).
std::string cli_number_text(double v);

double parse_cli_number(const std::string& option, const std::string& text);  // finite, the whole text
std::vector<double> parse_cli_list(const std::string& option, const std::string& text);

// An option taking one number (parse_cli_number), handed to `set` when given.
CLI::Option* add_number_option(CLI::App& app, const std::string& name, const std::string& value_name,
                               std::function<void(double)> set, const std::string& description);

// The twin's options, in the help groups robot, trunk and winch, contacts, run protocol, integration.
// Parsing writes into `config` and `state`, which must outlive the parse.
void add_twin_options(CLI::App& app, TwinConfig& config, TwinCliState& state);

// `args` with a robot file's options in place of `--robot-file FILE.json` (or `--robot-file=FILE`): the
// JSON object's keys are the twin's long options without their dashes ({"kd": 12.5, "masses": [10, 10],
// "keep-support": true}), each value of the option's kind (`state.kinds`, filled by add_twin_options), the
// physical parameters inside their ranges (robot_parameters.hpp). They go first: an option also given on
// the command line wins (the last of a repeated option wins). std::invalid_argument with one line naming
// the file for an unreadable file, bad JSON, an unknown key (or "ts", which is the run's, not the
// robot's), a wrong type or a value out of range.
std::vector<std::string> with_robot_file(const std::vector<std::string>& args, const TwinCliState& state);
// A robot file's text (its JSON object) as options, with the same checks; `where` starts its messages.
std::vector<std::string> robot_json_args(const std::string& where, const std::string& json_text,
                                         const TwinCliState& state);

// After the last option: the trunk (preset, its link masses replaced by --masses if given; or --links with
// --masses defaulting to 40 kg/m), the head
// mass, the point-mass option and the control period (a whole number of µs).
void finish_twin_options(TwinConfig& config, TwinCliState& state);

}  // namespace trunk::sim
