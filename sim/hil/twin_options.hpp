// trunk-twin's command line: the twin's physical parameters (the same option names as
// `trunk-sim run`; the firmware's own parameters — K_low, K_high, the hip torque limit — are not
// here: they reach the firmware over CAN or as its own options) and the HIL session's options.
// Bad options: HilOptionError with a one-line message. Parsed with CLI11 (twin_cli_options.hpp).
#pragma once

#include <cstdint>
#include <stdexcept>
#include <string>
#include <vector>

#include "faults/fault_spec.hpp"
#include "hil/bus_listen.hpp"
#include "robot_constants.hpp"
#include "twin_config.hpp"

namespace trunk::sim {

struct HilOptionError : std::invalid_argument {
  using std::invalid_argument::invalid_argument;
};

enum class HilMode { Lockstep, Realtime };
const char* hil_mode_name(HilMode mode);

struct TwinOptions {
  TwinConfig twin{};
  std::string model = "A";  // the trunk's name for reports
  bool have_ts = false;

  std::string iface = "vcan0";
  HilMode mode = HilMode::Lockstep;
  bool mode_given = false;
  uint32_t drive_timeout_cycles = 5;   // the drive's and the winch's command timeout (RobotNodes)
  double drive_quick_stop_damping_Nms_rad = kDriveQuickStopDamping_Nms_rad;  // the drive's fallback; 0 = zero torque
  double wait_ms = 500.0;              // lockstep: longest wait for a cycle's commands
  double start_timeout_s = 60.0;       // longest wait at t = 0 for the host's START
  double time_scale = 1.0;             // realtime: wall µs per simulated µs (emulated machines)
  double start_guard_us = 2000.0;      // lockstep: START seen -> SYNC, so every node has the START first
  double listen_ms = kDefaultListenWindow_ms;  // listen before sending: refuse a bus with a robot node (0: don't)
  std::string lcm_url;                 // "" = LCM's default (LCM_DEFAULT_URL or its built-in)
  bool lcm = true;
  uint32_t lcm_decimate = 1;           // publish the state every N cycles
  bool wait_sim_control = false;       // idle until LCM sim control START (RESET first to change parameters)
  bool json = false;
  std::string result_path;
  // Behind the fault gateway (sim/faults/fault_gateway.hpp): lockstep by turn frames, and the plant
  // faults the robot's nodes play (bus faults are the gateway's; they are listed here for the record).
  bool lockstep_turns = false;
  std::vector<faults::FaultSpec> faults;
};

// argv[1..] (no program name), `--opt value` or `--opt=value`. --help prints the usage and exits 0.
TwinOptions parse_twin_options(const std::vector<std::string>& args);
std::string twin_usage();  // the generated help: every option with its unit and default

// Applies a trunk preset name ("A", "B", "C", "rigid") to the config.
void apply_model(TwinConfig& config, const std::string& model);

}  // namespace trunk::sim
