#include "twin_cli_options.hpp"

#include <CLI/CLI.hpp>

#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdlib>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>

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
  auto number = [&app](const std::string& name, const std::string& value_name, double& target,
                       const std::string& description) {
    return add_number_option(app, name, value_name, [&target](double v) { target = v; }, description)
        ->default_str(cli_number_text(target));
  };
  auto text = [&app](const std::string& name, const std::string& value_name,
                     std::function<void(const std::string&)> set, const std::string& description) {
    return app.add_option_function<std::string>(name, std::move(set), description)->type_name(value_name);
  };
  auto list = [&](const std::string& name, const std::string& value_name, std::vector<double>& target,
                  const std::string& description) {
    return text(name, value_name, [name, &target](const std::string& s) { target = parse_cli_list(name, s); },
                description);
  };

  const std::string robot = "robot";
  text("--model", "NAME", [&st](const std::string& s) { st.model = s; }, "trunk preset A, B, C or rigid")
      ->default_str(st.model)
      ->group(robot);
  list("--links", "L1,L2,...", st.links_m, "a user trunk: link lengths in m from the hip (replaces --model)")
      ->group(robot);
  list("--masses", "M1,M2,...", st.masses_kg,
       "its link masses in kg (default: " + cli_number_text(kTrunkMassPerLength_kg_m) + " kg/m times each length)")
      ->group(robot);
  number("--head-mass", "KG", st.head_mass_kg, "head point mass, kg")->group(robot);
  app.add_flag_callback("--point-mass-links", [&st] { st.point_mass_links = true; },
                        "trunk links without rotational inertia (point masses at their centres)")
      ->group(robot);

  const std::string trunk = "trunk and winch";
  add_number_option(app, "--ts", "TS", [&](double v) {
                      tw.ts_s = v;
                      st.have_ts = true;
                    },
                    "transition time Ts in s, required (the support is removed at Ts,\n"
                    "the run ends at 8*Ts + hold)")
      ->group(trunk);
  number("--kd", "KD", tw.trunk_damping_Nms_rad, "trunk joint damping, N.m.s/rad")->group(trunk);
  number("--tension-tau", "TAU", tw.tension_tau_s, "winch first-order lag time constant in s (0: ideal)")->group(trunk);

  const std::string contacts = "contacts";
  text("--support", "MODE", [&tw](const std::string& s) { tw.support = parse_support_mode(s); },
       "arm+ground, arm, ground, trunk, both or none")
      ->default_str(support_mode_name(tw.support))
      ->group(contacts);
  app.add_flag_callback("--keep-support", [&tw] { tw.remove_support_at_ts = false; },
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

  const std::string protocol = "run protocol";
  number("--settle", "S", tw.settle_s, "settling time before t = 0, s")->group(protocol);
  number("--hold", "S", tw.hold_s, "simulated time after 8*Ts, s")->group(protocol);
  number("--decide-success", "S", tw.decide_success_s,
         "end a run as a success once, after Ts and t_upright, it has been upright,\n"
         "over its foot and at rest (kinetic energy <= 0.01 J) for S s (0: run to t_end;\n"
         "sweeps use 2)")
      ->group(protocol);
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
  app.add_flag_callback("--no-stop-at-failure", [&tw] { tw.stop_at_failure = false; },
                        "keep simulating after a failure (the outcome stays the first failure's)")
      ->group(protocol);

  const std::string integration = "integration";
  number("--dt", "S", tw.dt_s, "physics step after the support is removed, s")->group(integration);
  number("--dt-support", "S", tw.dt_support_s, "physics step while the support is present, s")->group(integration);
  number("--control-hz", "HZ", st.control_hz, "controller rate, Hz; its period must be a multiple of both steps")
      ->group(integration);
}

void finish_twin_options(TwinConfig& tw, TwinCliState& st) {
  if (!st.links_m.empty()) {
    if (st.masses_kg.empty()) {
      for (double l : st.links_m) st.masses_kg.push_back(l * kTrunkMassPerLength_kg_m);
    }
    st.model = "custom";
    tw.robot.trunk.name = "custom";
    tw.robot.trunk.link_length_m = st.links_m;
    tw.robot.trunk.link_mass_kg = st.masses_kg;
  } else {
    if (!st.masses_kg.empty()) throw std::invalid_argument("--masses goes with --links");
    tw.robot.trunk = TrunkSpec::preset(st.model);  // std::invalid_argument on an unknown name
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

}  // namespace trunk::sim
