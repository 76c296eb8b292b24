#include "hil/twin_options.hpp"

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <sstream>

namespace trunk::sim {

namespace {

const char* kUsage = R"(usage: trunk-twin --iface IFACE (--lockstep | --realtime) --ts TS [options]

The Bullet twin as the robot's CAN nodes (hip drive, winch + tension sensor, posture sensors) on a
SocketCAN bus, with its LCM interface (ground truth, run result, sim control). Times in s.

session:
  --iface IFACE           CAN interface (default vcan0)
  --lockstep              wait for the firmware's commands each cycle (deterministic; = SIL bit for bit)
  --realtime              pace the cycles by the wall clock, zero-order hold of the last command
  --drive-timeout-cycles N  drive/winch command timeout: zero torque after N silent cycles (default 5)
  --wait-ms MS            lockstep: longest wait for one cycle's commands (default 500)
  --start-timeout-s S     longest wait at t = 0 for the host's START (default 60)
  --time-scale X          realtime: pace the cycles X times slower than the wall clock (default 1)
  --start-guard-us US     lockstep: pause between seeing START and sending SYNC (default 2000)
  --lcm-url URL           LCM provider (default: LCM_DEFAULT_URL or LCM's own default)
  --no-lcm                no LCM at all
  --lcm-decimate N        publish the ground truth every N cycles (default 1: every cycle)
  --wait-sim-control      idle until an LCM sim-control START (a RESET first sets parameters)
  --json                  print the run's JSON object (the `trunk-sim run --json` keys + HIL figures)
  --result FILE           write that JSON object to FILE
robot and run protocol (as trunk-sim run):
  --model NAME  --links L1,..  --masses M1,..  --head-mass KG  --point-mass-links
  --ts TS (required: the support is removed at Ts, the run ends at 8*Ts + hold)
  --kd KD  --tension-tau TAU  --support MODE  --keep-support  --friction LAW
  --settle S  --hold S  --pitch-limit-deg DEG  --upright-fraction F  --no-stop-at-failure
  --dt S  --dt-support S  --control-hz HZ
)";

double parse_number(const std::string& option, const std::string& text) {
  const char* s = text.c_str();
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(s, &end);
  if (text.empty() || end == s || *end != '\0' || errno == ERANGE) {
    throw HilOptionError(option + " needs a number, got '" + text + "'");
  }
  if (!std::isfinite(v)) throw HilOptionError(option + " must be finite, got '" + text + "'");
  return v;
}

std::vector<double> parse_list(const std::string& option, const std::string& text) {
  std::vector<double> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) out.push_back(parse_number(option, item));
  if (out.empty()) throw HilOptionError(option + " needs a comma-separated list of numbers");
  return out;
}

uint32_t parse_count(const std::string& option, const std::string& text, uint32_t min) {
  const double v = parse_number(option, text);
  if (v != std::floor(v) || v < min || v > 1e9) {
    throw HilOptionError(option + " needs a whole number >= " + std::to_string(min) + ", got '" + text + "'");
  }
  return static_cast<uint32_t>(v);
}

}  // namespace

const char* hil_mode_name(HilMode mode) { return mode == HilMode::Lockstep ? "lockstep" : "realtime"; }
const char* twin_usage() { return kUsage; }

void apply_model(TwinConfig& config, const std::string& model) {
  config.robot.trunk = TrunkSpec::preset(model);  // throws std::invalid_argument on an unknown name
}

TwinOptions parse_twin_options(const std::vector<std::string>& args) {
  TwinOptions o;
  TwinConfig& tw = o.twin;
  std::vector<double> links, masses;
  double head_mass = kHeadMass_kg;
  double control_hz = 1000.0;
  bool point_mass = false;
  bool lockstep = false, realtime = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw HilOptionError(a + " needs a value");
      return args[++i];
    };
    auto number = [&]() { return parse_number(a, value()); };
    if (a == "--help" || a == "-h") {
      std::fputs(kUsage, stdout);
      std::exit(0);
    } else if (a == "--iface") {
      o.iface = value();
    } else if (a == "--lockstep") {
      lockstep = true;
    } else if (a == "--realtime") {
      realtime = true;
    } else if (a == "--drive-timeout-cycles") {
      o.drive_timeout_cycles = parse_count(a, value(), 1);
    } else if (a == "--wait-ms") {
      o.wait_ms = number();
      if (!(o.wait_ms > 0.0)) throw HilOptionError("--wait-ms must be > 0");
    } else if (a == "--start-timeout-s") {
      o.start_timeout_s = number();
      if (!(o.start_timeout_s > 0.0)) throw HilOptionError("--start-timeout-s must be > 0");
    } else if (a == "--time-scale") {
      o.time_scale = number();
      if (!(o.time_scale >= 1.0 && o.time_scale <= 1000.0)) throw HilOptionError("--time-scale must be in 1..1000");
    } else if (a == "--start-guard-us") {
      o.start_guard_us = number();
      if (o.start_guard_us < 0.0) throw HilOptionError("--start-guard-us must be >= 0");
    } else if (a == "--lcm-url") {
      o.lcm_url = value();
    } else if (a == "--no-lcm") {
      o.lcm = false;
    } else if (a == "--lcm-decimate") {
      o.lcm_decimate = parse_count(a, value(), 1);
    } else if (a == "--wait-sim-control") {
      o.wait_sim_control = true;
    } else if (a == "--json") {
      o.json = true;
    } else if (a == "--result") {
      o.result_path = value();
    } else if (a == "--model") {
      o.model = value();
    } else if (a == "--links") {
      links = parse_list(a, value());
    } else if (a == "--masses") {
      masses = parse_list(a, value());
    } else if (a == "--head-mass") {
      head_mass = number();
    } else if (a == "--point-mass-links") {
      point_mass = true;
    } else if (a == "--ts") {
      tw.ts_s = number();
      o.have_ts = true;
    } else if (a == "--kd") {
      tw.trunk_damping_Nms_rad = number();
    } else if (a == "--tension-tau") {
      tw.tension_tau_s = number();
    } else if (a == "--support") {
      tw.support = parse_support_mode(value());
    } else if (a == "--keep-support") {
      tw.remove_support_at_ts = false;
    } else if (a == "--friction") {
      const std::string law = value();
      if (law == "two-branch") {
        tw.contact.friction_law = FrictionLaw::TwoBranch;
      } else if (law == "regularised" || law == "regularized") {
        tw.contact.friction_law = FrictionLaw::Regularised;
      } else {
        throw HilOptionError("--friction must be two-branch or regularised, got '" + law + "'");
      }
    } else if (a == "--settle") {
      tw.settle_s = number();
    } else if (a == "--hold") {
      tw.hold_s = number();
    } else if (a == "--pitch-limit-deg") {
      const double deg = number();
      if (!(deg > 0.0 && deg < 90.0)) throw HilOptionError("--pitch-limit-deg must be in (0, 90)");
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
      control_hz = number();
    } else {
      throw HilOptionError("unknown option '" + a + "' (try: trunk-twin --help)");
    }
  }
  if (lockstep == realtime) throw HilOptionError("give exactly one of --lockstep and --realtime");
  o.mode = lockstep ? HilMode::Lockstep : HilMode::Realtime;
  o.mode_given = true;
  if (!links.empty()) {
    if (masses.empty()) {
      for (double l : links) masses.push_back(l * kTrunkMassPerLength_kg_m);
    }
    tw.robot.trunk.name = "custom";
    tw.robot.trunk.link_length_m = links;
    tw.robot.trunk.link_mass_kg = masses;
    o.model = "custom";
  } else {
    if (!masses.empty()) throw HilOptionError("--masses goes with --links");
    apply_model(tw, o.model);
  }
  tw.robot.head_mass_kg = head_mass;
  tw.robot.trunk_links_point_masses = point_mass;
  if (!o.have_ts && !o.wait_sim_control) throw HilOptionError("--ts is required (the transition time Ts in s)");
  if (!o.have_ts) tw.ts_s = 1.0;  // until a sim-control RESET gives it
  if (!(control_hz > 0.0)) throw HilOptionError("--control-hz must be > 0");
  const double period_us = 1e6 / control_hz;
  if (std::fabs(period_us - std::round(period_us)) > 1e-9) {
    throw HilOptionError("--control-hz must give a whole number of us");
  }
  tw.control_period_s = std::round(period_us) * 1e-6;
  return o;
}

}  // namespace trunk::sim
