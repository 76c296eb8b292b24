#include "twin_cli_options.hpp"

#include <cerrno>
#include <cmath>
#include <cstdlib>
#include <sstream>
#include <stdexcept>

namespace trunk::sim {

const char* twin_options_usage() {
  return R"(robot:
  --model NAME            trunk preset A, B, C or rigid (default A)
  --links L1,L2,...       a user trunk: link lengths in m from the hip (replaces --model)
  --masses M1,M2,...      its link masses in kg (default: 40 kg/m times each length)
  --head-mass KG          head point mass (default 5)
  --point-mass-links      trunk links without rotational inertia (point masses at their centres)
trunk and winch:
  --ts TS                 transition time Ts (the support is removed at Ts, the run ends at 8*Ts + hold)
  --kd KD                 trunk joint damping, N.m.s/rad (default 10)
  --tension-tau TAU       winch first-order lag time constant (default 0: ideal)
contacts:
  --support MODE          arm+ground (default), arm, ground, trunk, both, none
  --keep-support          never remove the support (default: removed at t = Ts)
  --friction LAW          two-branch (default) or regularised
  --contact-integration M implicit (default: the contact law at each point's end-of-step velocity),
                          implicit-damping, or explicit (needs --dt-support <= 0.0000625)
run protocol:
  --settle S              settling time before t = 0 (default 1.0)
  --hold S                simulated time after 8*Ts (default 2.0)
  --pitch-limit-deg DEG   lower-body pitch beyond which the run is a fall (default: off)
  --upright-fraction F    head at least F*trunk length above the hip counts as upright (default 0.8)
  --no-stop-at-failure    keep simulating after a failure (the outcome stays the first failure's)
integration:
  --dt S                  physics step after the support is removed (default 0.0005)
  --dt-support S          physics step while the support is present (default 0.0005)
  --control-hz HZ         controller rate (default 1000); its period must be a multiple of both steps
)";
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

bool apply_twin_option(const std::string& a, const std::function<std::string()>& next, TwinConfig& tw,
                       TwinCliState& st) {
  auto number = [&]() { return parse_cli_number(a, next()); };
  if (a == "--model") {
    st.model = next();
  } else if (a == "--links") {
    st.links_m = parse_cli_list(a, next());
  } else if (a == "--masses") {
    st.masses_kg = parse_cli_list(a, next());
  } else if (a == "--head-mass") {
    st.head_mass_kg = number();
  } else if (a == "--point-mass-links") {
    st.point_mass_links = true;
  } else if (a == "--ts") {
    tw.ts_s = number();
    st.have_ts = true;
  } else if (a == "--kd") {
    tw.trunk_damping_Nms_rad = number();
  } else if (a == "--tension-tau") {
    tw.tension_tau_s = number();
  } else if (a == "--support") {
    tw.support = parse_support_mode(next());
  } else if (a == "--keep-support") {
    tw.remove_support_at_ts = false;
  } else if (a == "--friction") {
    tw.contact.friction_law = parse_friction_law(next());
  } else if (a == "--contact-integration") {
    tw.contact_integration = parse_contact_integration(next());
  } else if (a == "--settle") {
    tw.settle_s = number();
  } else if (a == "--hold") {
    tw.hold_s = number();
  } else if (a == "--pitch-limit-deg") {
    const double deg = number();
    if (!(deg > 0.0 && deg < 90.0)) throw std::invalid_argument("--pitch-limit-deg must be in (0, 90)");
    tw.lower_body_pitch_limit_rad = deg * kPi / 180.0;
  } else if (a == "--upright-fraction") {
    tw.upright_head_fraction = number();
  } else if (a == "--no-stop-at-failure") {
    tw.stop_at_failure = false;
  } else if (a == "--dt") {
    tw.dt_s = number();
  } else if (a == "--dt-support") {
    tw.dt_support_s = number();
  } else if (a == "--control-hz") {
    st.control_hz = number();
  } else {
    return false;
  }
  return true;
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
}

}  // namespace trunk::sim
