#include "twin_cli_options.hpp"

#include <CLI/CLI.hpp>

#include <nlohmann/json.hpp>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "robot_parameters.hpp"

namespace trunk::sim {

namespace {

// Wide enough for "--contact-integration M=implicit" before its description.
constexpr size_t kHelpNameColumn = 36;

// CLI11's help with the usage line first and one blank line (not two) between option groups.
class HelpFormatter : public CLI::Formatter {
 public:
  std::string make_help(const CLI::App* app, std::string name, CLI::AppFormatMode mode) const override {
    return make_usage(app, std::move(name)) + "\n" + make_description(app) + "\n" + make_groups(app, mode);
  }
  std::string make_group(std::string group, bool is_positional, std::vector<const CLI::Option*> opts) const override {
    return CLI::Formatter::make_group(std::move(group), is_positional, std::move(opts)).substr(1);
  }
};

}  // namespace

void configure_cli(CLI::App& app) {
  app.option_defaults()->multi_option_policy(CLI::MultiOptionPolicy::TakeLast);
  app.allow_extras();  // unknown options are reported by parse_cli, in its words
  auto formatter = std::make_shared<HelpFormatter>();
  formatter->column_width(kHelpNameColumn);
  app.formatter(formatter);
  app.set_help_flag("-h,--help", "print this help and exit");
}

bool parse_cli(CLI::App& app, const std::vector<std::string>& args) {
  std::vector<std::string> reversed(args.rbegin(), args.rend());  // CLI11 takes them last first
  try {
    app.parse(reversed);
  } catch (const CLI::CallForHelp&) {
    std::cout << app.help();
    return false;
  } catch (const CLI::ParseError& e) {
    throw std::invalid_argument(e.what());
  }
  const std::vector<std::string> unknown = app.remaining();
  if (!unknown.empty()) {
    throw std::invalid_argument("unknown option '" + unknown.front() + "' (try: " + app.get_name() + " --help)");
  }
  return true;
}

std::string cli_number_text(double v) {
  char text[32];
  const std::to_chars_result written = std::to_chars(text, text + sizeof text, v, std::chars_format::general);
  return std::string(text, written.ptr);
}

double parse_cli_number(const std::string& option, const std::string& text) {
  const char* s = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s, &end);
  if (text.empty() || end == s || *end != '\0' || errno == ERANGE) {
    throw std::invalid_argument(option + " needs a number, got '" + text + "'");
  }
  if (!std::isfinite(v)) throw std::invalid_argument(option + " must be finite, got '" + text + "'");
  return v;
}

std::vector<double> parse_cli_list(const std::string& option, const std::string& text) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(parse_cli_number(option, item));
  if (out.empty()) throw std::invalid_argument(option + " needs a comma-separated list of numbers");
  return out;
}

CLI::Option* add_number_option(CLI::App& app, const std::string& name, const std::string& value_name,
                               std::function<void(double)> set, const std::string& description) {
  auto take = [name, set = std::move(set)](const std::string& text) { set(parse_cli_number(name, text)); };
  return app.add_option_function<std::string>(name, take, description)->type_name(value_name);
}

void add_twin_options(CLI::App& app, TwinConfig& tw, TwinCliState& st) {
  auto kind = [&st](const std::string& name, TwinOptionKind k) { st.kinds[name.substr(2)] = k; };
  auto number = [&app, kind](const std::string& name, const std::string& value_name, double& target,
                             const std::string& description) {
    kind(name, TwinOptionKind::Number);
    return add_number_option(app, name, value_name, [&target](double v) { target = v; }, description)
        ->default_str(cli_number_text(target));
  };
  // A physical parameter of robot_parameters.hpp: its help, and its range checked as it is given.
  auto physical = [&app, kind](const std::string& name, const std::string& value_name, double& target) {
    const RobotParameter& p = *find_robot_parameter(name.substr(2));
    kind(name, TwinOptionKind::Number);
    return add_number_option(app, name, value_name,
                             [&target, &p](double v) {
                               check_robot_parameter(p, v);
                               target = v;
                             },
                             p.help)
        ->default_str(cli_number_text(target));
  };
  auto text = [&app, kind](const std::string& name, const std::string& value_name,
                           std::function<void(const std::string&)> set, const std::string& description) {
    kind(name, TwinOptionKind::Text);
    return app.add_option_function<std::string>(name, std::move(set), description)->type_name(value_name);
  };
  auto list = [&](const std::string& name, const std::string& value_name, std::vector<double>& target,
                  const std::string& description) {
    CLI::Option* o = text(name, value_name, [name, &target](const std::string& s) { target = parse_cli_list(name, s); },
                          description);
    kind(name, TwinOptionKind::List);
    return o;
  };
  auto flag = [&app, kind](const std::string& name, std::function<void()> set, const std::string& description) {
    kind(name, TwinOptionKind::Flag);
    return app.add_flag_callback(name, std::move(set), description);
  };

  const std::string robot = "robot";
  // Read by with_robot_file before parsing (so that the command line wins); here for the help only.
  app.add_option_function<std::string>("--robot-file", [](const std::string&) {},
                                       "a JSON object of these options without dashes, e.g.\n"
                                       "{\"kd\": 12.5, \"contact-stiffness\": 2e4}; the command line wins")
      ->type_name("FILE.json")
      ->group(robot);
  text("--model", "NAME", [&st](const std::string& s) { st.model = s; }, "trunk preset A, B, C or rigid")
      ->default_str(st.model)
      ->group(robot);
  list("--links", "L1,L2,...", st.links_m, "a user trunk: link lengths in m from the hip (replaces --model)")
      ->group(robot);
  list("--masses", "M1,M2,...", st.masses_kg,
       "link masses in kg from the hip, 0.1..1000 each (default: the preset's,\nor " +
           cli_number_text(kTrunkMassPerLength_kg_m) + " kg/m times each --links length)")
      ->group(robot);
  physical("--head-mass", "KG", st.head_mass_kg)->group(robot);
  flag("--point-mass-links", [&st] { st.point_mass_links = true; },
                        "trunk links without rotational inertia (point masses at their centres)")
      ->group(robot);

  const std::string trunk = "trunk and winch";
  kind("--ts", TwinOptionKind::Number);
  add_number_option(app, "--ts", "TS", [&](double v) {
                      tw.ts_s = v;
                      st.have_ts = true;
                    },
                    "transition time Ts in s, required (the support is removed at Ts,\n"
                    "the run ends at 8*Ts + hold)")
      ->group(trunk);
  physical("--kd", "KD", tw.trunk_damping_Nms_rad)->group(trunk);
  physical("--tension-tau", "TAU", tw.tension_tau_s)->group(trunk);
  physical("--disc-stiffness-scale", "S", tw.disc_stiffness_scale)->group(trunk);

  const std::string hip = "hip drive and encoder";
  physical("--hip-drive-delay", "S", tw.hip_drive.delay_s)->group(hip);
  physical("--hip-drive-tau", "S", tw.hip_drive.tau_s)->group(hip);
  physical("--hip-torque-scale", "S", tw.hip_drive.torque_scale)->group(hip);
  physical("--hip-encoder-offset", "RAD", tw.hip_encoder_offset_rad)->group(hip);

  const std::string contacts = "contacts";
  text("--support", "MODE", [&tw](const std::string& s) { tw.support = parse_support_mode(s); },
       "arm+ground, arm, ground, trunk, both or none")
      ->default_str(support_mode_name(tw.support))
      ->group(contacts);
  flag("--keep-support", [&tw] { tw.remove_support_at_ts = false; },
                        "never remove the support (default: removed at t = Ts)")
      ->group(contacts);
  text("--friction", "LAW", [&tw](const std::string& s) { tw.contact.friction_law = parse_friction_law(s); },
       "two-branch or regularised")
      ->default_str(tw.contact.friction_law == FrictionLaw::TwoBranch ? "two-branch" : "regularised")
      ->group(contacts);
  text("--contact-integration", "M",
       [&tw](const std::string& s) { tw.contact_integration = parse_contact_integration(s); },
       "implicit (the contact law at each point's end-of-step velocity),\n"
       "implicit-light (only the trunk's points; the lower body's explicit),\n"
       "implicit-damping, or explicit (needs --dt-support <= 0.0000625)")
      ->default_str(contact_integration_name(tw.contact_integration))
      ->group(contacts);
  text("--trunk-damping", "M",
       [&tw](const std::string& s) { tw.implicit_trunk_damping = parse_trunk_damping("--trunk-damping", s); },
       "how the trunk joints' damping -Kd*rate is stepped: explicit (the rate at the\n"
       "step's start) or implicit (at its end, with the contacts; stable at any Kd)")
      ->default_str(trunk_damping_name(tw.implicit_trunk_damping))
      ->group(contacts);
  physical("--contact-stiffness", "N_M", tw.contact.stiffness_N_m)->group(contacts);
  physical("--contact-damping", "NS_M", tw.contact.damping_Ns_m)->group(contacts);
  physical("--friction-coefficient", "MU", tw.contact.friction_coefficient)->group(contacts);

  const std::string protocol = "run protocol";
  number("--settle", "S", tw.settle_s, "settling time before t = 0, s")->group(protocol);
  number("--hold", "S", tw.hold_s, "simulated time after 8*Ts, s")->group(protocol);
  number("--decide-success", "S", tw.decide_success_s,
         "end a run as a success once, after Ts and t_upright, it has been upright,\n"
         "over its foot and at rest (kinetic energy <= 0.01 J) for S s (0: run to t_end;\n"
         "sweeps use 2)")
      ->group(protocol);
  kind("--pitch-limit-deg", TwinOptionKind::Number);
  add_number_option(app, "--pitch-limit-deg", "DEG",
                    [&tw](double deg) {
                      if (!(deg > 0.0 && deg < 90.0)) {
                        throw std::invalid_argument("--pitch-limit-deg must be in (0, 90)");
                      }
                      tw.lower_body_pitch_limit_rad = deg * kPi / 180.0;
                    },
                    "lower-body pitch in degrees beyond which the run is a fall (default: off)")
      ->group(protocol);
  number("--upright-fraction", "F", tw.upright_head_fraction,
         "head at least F*trunk length above the hip counts as upright")
      ->group(protocol);
  flag("--no-stop-at-failure", [&tw] { tw.stop_at_failure = false; },
                        "keep simulating after a failure (the outcome stays the first failure's)")
      ->group(protocol);

  const std::string integration = "integration";
  number("--dt", "S", tw.dt_s, "physics step after the support is removed, s")->group(integration);
  number("--dt-support", "S", tw.dt_support_s, "physics step while the support is present, s")->group(integration);
  number("--control-hz", "HZ", st.control_hz, "controller rate, Hz; its period must be a multiple of both steps")
      ->group(integration);
}

void finish_twin_options(TwinConfig& tw, TwinCliState& st) {
  const std::vector<double> masses_given = st.masses_kg;  // (defaults from a bad length: their own message)
  if (!st.links_m.empty()) {
    if (st.masses_kg.empty()) {
      for (double l : st.links_m) st.masses_kg.push_back(l * kTrunkMassPerLength_kg_m);
    }
    st.model = "custom";
    tw.robot.trunk.name = "custom";
    tw.robot.trunk.link_length_m = st.links_m;
    tw.robot.trunk.link_mass_kg = st.masses_kg;
  } else {
    tw.robot.trunk = TrunkSpec::preset(st.model);  // std::invalid_argument on an unknown name
    if (!st.masses_kg.empty()) {  // the preset's shape with the real links' masses
      if (st.masses_kg.size() != tw.robot.trunk.link_count()) {
        throw std::invalid_argument("--masses: model " + st.model + " has " +
                                    std::to_string(tw.robot.trunk.link_count()) + " links, got " +
                                    std::to_string(st.masses_kg.size()) + " masses");
      }
      tw.robot.trunk.link_mass_kg = st.masses_kg;
    }
  }
  for (double m : masses_given) {
    if (!(m >= kLinkMassMin_kg && m <= kLinkMassMax_kg)) {
      throw std::invalid_argument("--masses: each link mass must be in [" + cli_number_text(kLinkMassMin_kg) + ", " +
                                  cli_number_text(kLinkMassMax_kg) + "] kg, got " + cli_number_text(m));
    }
  }
  tw.robot.head_mass_kg = st.head_mass_kg;
  tw.robot.trunk_links_point_masses = st.point_mass_links;
  if (!(st.control_hz > 0.0)) throw std::invalid_argument("--control-hz must be > 0");
  const double period_us = 1e6 / st.control_hz;
  if (std::fabs(period_us - std::round(period_us)) > 1e-9) {
    throw std::invalid_argument("--control-hz must give a whole number of us");
  }
  tw.control_period_s = std::round(period_us) * 1e-6;
  // Explicit contact stepping is stable only up to the step its help names: above it the run is made (the
  // invariant runs pin that behaviour) but not silently.
  if (tw.contact_integration == ContactIntegration::Explicit && tw.dt_support_s > kExplicitStableDtSupport_s * (1.0 + 1e-9)) {
    std::cerr << "warning: --contact-integration explicit at --dt-support " << cli_number_text(tw.dt_support_s)
              << " s, above the " << cli_number_text(kExplicitStableDtSupport_s)
              << " s where it is stable: the hand's friction chatters and the result depends on the step\n";
  }
}

namespace {

// A robot file's value for option `key` of `kind` as the option's text ("" for a flag that is false).
std::string robot_file_value(const std::string& where, const std::string& key, TwinOptionKind kind,
                             const nlohmann::json& v) {
  auto bad = [&](const char* want) {
    return std::invalid_argument(where + "'" + key + "' needs " + want + ", got " + v.dump());
  };
  auto number = [&](const nlohmann::json& x) {
    if (!x.is_number()) throw bad(kind == TwinOptionKind::List ? "a list of numbers" : "a number");
    const double d = x.get<double>();
    if (const RobotParameter* p = find_robot_parameter(key)) {
      try {
        check_robot_parameter(*p, d);
      } catch (const std::invalid_argument& e) {
        throw std::invalid_argument(where + e.what());
      }
    }
    return cli_number_text(d);  // the shortest text that reads back as the same double
  };
  switch (kind) {
    case TwinOptionKind::Number: return number(v);
    case TwinOptionKind::Text:
      if (!v.is_string()) throw bad("a string");
      return v.get<std::string>();
    case TwinOptionKind::List: {
      if (!v.is_array() || v.empty()) throw bad("a list of numbers");
      std::string out;
      for (const nlohmann::json& x : v) out += (out.empty() ? "" : ",") + number(x);
      return out;
    }
    case TwinOptionKind::Flag:
      if (!v.is_boolean()) throw bad("true or false");
      return v.get<bool>() ? "true" : "";
  }
  return "";
}

}  // namespace

std::vector<std::string> robot_json_args(const std::string& where, const std::string& json_text,
                                         const TwinCliState& st) {
  nlohmann::json j;
  try {
    j = nlohmann::json::parse(json_text);
  } catch (const nlohmann::json::parse_error& e) {
    throw std::invalid_argument(where + "not valid JSON (at byte " + std::to_string(e.byte) + ")");
  }
  if (!j.is_object()) throw std::invalid_argument(where + "needs a JSON object of option names without dashes");
  std::vector<std::string> out;
  for (const auto& [key, value] : j.items()) {
    if (key == "ts" || key == "robot-file") {
      throw std::invalid_argument(where + "'" + key + "' is not the robot's (give it on the command line)");
    }
    const auto k = st.kinds.find(key);
    if (k == st.kinds.end()) {
      throw std::invalid_argument(where + "unknown key '" + key +
                                  "' (the keys are the twin's long options without dashes: trunk-sim run --help)");
    }
    const std::string text = robot_file_value(where, key, k->second, value);
    if (k->second != TwinOptionKind::Flag) {
      out.push_back("--" + key);
      out.push_back(text);
    } else if (!text.empty()) {
      out.push_back("--" + key);
    }
  }
  return out;
}

std::vector<std::string> with_robot_file(const std::vector<std::string>& args, const TwinCliState& st) {
  std::vector<std::string> rest, from_file;
  bool seen = false;
  for (size_t i = 0; i < args.size(); ++i) {
    std::string path;
    if (args[i] == "--robot-file") {
      if (i + 1 >= args.size()) throw std::invalid_argument("--robot-file needs a file (FILE.json)");
      path = args[++i];
    } else if (args[i].rfind("--robot-file=", 0) == 0) {
      path = args[i].substr(13);
    } else {
      rest.push_back(args[i]);
      continue;
    }
    if (seen) throw std::invalid_argument("--robot-file is given twice");
    seen = true;
    const std::string where = "robot file " + path + ": ";
    std::ifstream f(path);
    if (!f) throw std::invalid_argument(where + "cannot be read");
    std::stringstream text;
    text << f.rdbuf();
    from_file = robot_json_args(where, text.str(), st);
  }
  from_file.insert(from_file.end(), rest.begin(), rest.end());
  return from_file;
}

}  // namespace trunk::sim

