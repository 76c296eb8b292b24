#include "hil/twin_options.hpp"

#include <string>

#include "twin_cli_options.hpp"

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
robot and run protocol: the options of trunk-sim run (below); --ts is required
)";

double parse_number(const std::string& option, const std::string& text) {
  try {
    return parse_cli_number(option, text);
  } catch (const std::invalid_argument& e) {
    throw HilOptionError(e.what());
  }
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
const char* twin_usage() {
  static const std::string usage = std::string(kUsage) + twin_options_usage();
  return usage.c_str();
}

void apply_model(TwinConfig& config, const std::string& model) {
  config.robot.trunk = TrunkSpec::preset(model);  // throws std::invalid_argument on an unknown name
}

namespace {

TwinOptions parse(const std::vector<std::string>& args) {
  TwinOptions o;
  TwinConfig& tw = o.twin;
  TwinCliState twin_args;
  bool lockstep = false, realtime = false;
  for (size_t i = 0; i < args.size(); ++i) {
    const std::string& a = args[i];
    auto value = [&]() -> std::string {
      if (i + 1 >= args.size()) throw HilOptionError(a + " needs a value");
      return args[++i];
    };
    auto number = [&]() { return parse_number(a, value()); };
    if (a == "--help" || a == "-h") {
      std::fputs(twin_usage(), stdout);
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
    } else if (apply_twin_option(a, value, tw, twin_args)) {
      // the twin's physical parameters (twin_cli_options.hpp), as trunk-sim run
    } else {
      throw HilOptionError("unknown option '" + a + "' (try: trunk-twin --help)");
    }
  }
  if (lockstep == realtime) throw HilOptionError("give exactly one of --lockstep and --realtime");
  o.mode = lockstep ? HilMode::Lockstep : HilMode::Realtime;
  o.mode_given = true;
  finish_twin_options(tw, twin_args);
  o.model = twin_args.model;
  o.have_ts = twin_args.have_ts;
  if (!o.have_ts && !o.wait_sim_control) throw HilOptionError("--ts is required (the transition time Ts in s)");
  if (!o.have_ts) tw.ts_s = 1.0;  // until a sim-control RESET gives it
  return o;
}

}  // namespace

// Every bad option is a HilOptionError, the shared twin options' std::invalid_argument included.
TwinOptions parse_twin_options(const std::vector<std::string>& args) {
  try {
    return parse(args);
  } catch (const HilOptionError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw HilOptionError(e.what());
  }
}

}  // namespace trunk::sim
