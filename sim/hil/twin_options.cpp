#include "hil/twin_options.hpp"

#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdlib>
#include <string>

#include "twin_cli_options.hpp"

namespace trunk::sim {

namespace {

const char* kDescription =
    "The Bullet twin as the robot's CAN nodes (hip drive, winch + tension sensor, posture sensors) on a\n"
    "SocketCAN bus, with its LCM interface (ground truth, run result, sim control). Times in s.\n"
    "Give exactly one of --lockstep and --realtime; --ts is required unless --wait-sim-control.\n"
    "Robot and run protocol: the options of trunk-sim run.";

uint32_t to_count(const std::string& option, double v, uint32_t min) {
  if (v != std::floor(v) || v < min || v > 1e9) {
    throw HilOptionError(option + " needs a whole number >= " + std::to_string(min) + ", got '" + cli_number_text(v) +
                         "'");
  }
  return static_cast<uint32_t>(v);
}

// The command line of trunk-twin: the session's options, then the twin's (as trunk-sim run).
struct TwinCommandLine {
  TwinOptions o;
  TwinCliState twin_args;
  bool lockstep = false, realtime = false;
  CLI::App app{kDescription, "trunk-twin"};

  TwinCommandLine() {
    configure_cli(app);
    const std::string session = "session";
    auto number = [&](const std::string& name, const std::string& value_name, std::function<void(double)> set,
                      const std::string& description, double default_value) {
      return add_number_option(app, name, value_name, std::move(set), description)
          ->default_str(cli_number_text(default_value))
          ->group(session);
    };
    auto count = [&](const std::string& name, uint32_t& target, const std::string& description) {
      return number(name, "N", [name, &target](double v) { target = to_count(name, v, 1); }, description, target);
    };
    app.add_option("-c,--channel,--iface", o.iface, "SocketCAN interface (python-can's -c/--channel; --iface the old name)")
        ->type_name("IFACE")->capture_default_str()->group(session);
    app.add_flag("--lockstep", lockstep,
                 "wait for the firmware's commands each cycle (deterministic; = SIL bit for bit)")
        ->group(session);
    app.add_flag("--realtime", realtime, "pace the cycles by the wall clock, zero-order hold of the last command")
        ->group(session);
    count("--drive-timeout-cycles", o.drive_timeout_cycles,
          "drive/winch command timeout: the drive's quick stop after N silent cycles");
    number("--drive-quick-stop-damping", "D",
           [this](double v) {
             if (!(v >= 0.0) || !std::isfinite(v)) {
               throw HilOptionError("--drive-quick-stop-damping must be a finite number >= 0");
             }
             o.drive_quick_stop_damping_Nms_rad = v;
           },
           "the hip drive's quick-stop damping, N.m.s/rad (its fallback; 0: zero torque)",
           o.drive_quick_stop_damping_Nms_rad);
    number("--wait-ms", "MS",
           [this](double v) {
             if (!(v > 0.0)) throw HilOptionError("--wait-ms must be > 0");
             o.wait_ms = v;
           },
           "lockstep: longest wait for one cycle's commands, ms", o.wait_ms);
    number("--start-timeout-s", "S",
           [this](double v) {
             if (!(v > 0.0)) throw HilOptionError("--start-timeout-s must be > 0");
             o.start_timeout_s = v;
           },
           "longest wait at t = 0 for the host's START, s", o.start_timeout_s);
    number("--time-scale", "X",
           [this](double v) {
             if (!(v >= 1.0 && v <= 1000.0)) throw HilOptionError("--time-scale must be in 1..1000");
             o.time_scale = v;
           },
           "realtime: pace the cycles X times slower than the wall clock (1..1000)", o.time_scale);
    number("--start-guard-us", "US",
           [this](double v) {
             if (v < 0.0) throw HilOptionError("--start-guard-us must be >= 0");
             o.start_guard_us = v;
           },
           "lockstep: pause between seeing START and sending SYNC, us", o.start_guard_us);
    number("--listen-ms", "MS",
           [this](double v) {
             if (!(v >= 0.0 && v <= 60000.0)) throw HilOptionError("--listen-ms must be in 0..60000");
             o.listen_ms = v;
           },
           "listen MS before sending anything and refuse the bus if a hip drive, winch or posture sensor "
           "heartbeat is heard (a robot or another twin on it; 0: no check)",
           o.listen_ms);
    app.add_option("--lcm-url", o.lcm_url, "LCM provider (default: LCM_DEFAULT_URL or LCM's own default)")
        ->type_name("URL")
        ->group(session);
    app.add_flag_callback("--no-lcm", [this] { o.lcm = false; }, "no LCM at all")->group(session);
    count("--lcm-decimate", o.lcm_decimate, "publish the ground truth every N cycles (1: every cycle)");
    app.add_flag("--wait-sim-control", o.wait_sim_control,
                 "idle until an LCM sim-control START (a RESET first sets parameters)")
        ->group(session);
    app.add_flag("--json", o.json, "print the run's JSON object (the `trunk-sim run --json` keys + HIL figures)")
        ->group(session);
    app.add_option("--result", o.result_path, "write that JSON object to FILE")->type_name("FILE")->group(session);
    app.add_flag("--lockstep-turns", o.lockstep_turns,
                 "lockstep behind the fault gateway: a turn frame after the cycle's frames, the physics steps when "
                 "the turn comes back (missing commands and a refused START are results, not session failures)")
        ->group(session);
    app.add_option_function<std::vector<std::string>>(
           "--fault",
           [this](const std::vector<std::string>& v) {
             for (const std::string& s : v) o.faults.push_back(faults::parse_fault_spec(s));
           },
           "a plant fault the robot's nodes play (KIND:TARGET[:PARAMS]@START[+DURATION]; bus faults are the "
           "gateway's and ignored here); repeatable")
        ->type_name("SPEC")
        ->multi_option_policy(CLI::MultiOptionPolicy::TakeAll)
        ->group(session);
    add_twin_options(app, o.twin, twin_args);
  }

  TwinCommandLine(const TwinCommandLine&) = delete;  // the options' callbacks point into this object
  TwinCommandLine& operator=(const TwinCommandLine&) = delete;

  TwinOptions parse(const std::vector<std::string>& args) {
    if (!parse_cli(app, with_robot_file(args, twin_args))) std::exit(0);
    if (lockstep == realtime) throw HilOptionError("give exactly one of --lockstep and --realtime");
    o.mode = lockstep ? HilMode::Lockstep : HilMode::Realtime;
    o.mode_given = true;
    if (o.lockstep_turns && o.mode != HilMode::Lockstep) throw HilOptionError("--lockstep-turns needs --lockstep");
    finish_twin_options(o.twin, twin_args);
    o.model = twin_args.model;
    o.have_ts = twin_args.have_ts;
    if (!o.have_ts && !o.wait_sim_control) throw HilOptionError("--ts is required (the transition time Ts in s)");
    if (!o.have_ts) o.twin.ts_s = 1.0;  // until a sim-control RESET gives it
    return o;
  }
};

}  // namespace

const char* hil_mode_name(HilMode mode) { return mode == HilMode::Lockstep ? "lockstep" : "realtime"; }

std::string twin_usage() { return TwinCommandLine().app.help(); }

void apply_model(TwinConfig& config, const std::string& model) {
  config.robot.trunk = TrunkSpec::preset(model);  // throws std::invalid_argument on an unknown name
}

// Every bad option is a HilOptionError, the shared twin options' std::invalid_argument included.
TwinOptions parse_twin_options(const std::vector<std::string>& args) {
  try {
    return TwinCommandLine().parse(args);
  } catch (const HilOptionError&) {
    throw;
  } catch (const std::invalid_argument& e) {
    throw HilOptionError(e.what());
  }
}

}  // namespace trunk::sim
