// The report of one HIL run: what the session measured, its JSON (the keys of `trunk-sim run --json`, then
// the HIL session's) and its LCM TRUNK_RUN_RESULT message.
#pragma once

#include "faults/fault_spec.hpp"

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "hil/bus_observer.hpp"
#include "hil/twin_options.hpp"
#include "trunk_lcm/lcmt_run_result.hpp"
#include "nodes/robot_nodes.hpp"
#include "run_monitor.hpp"
#include "twin_config.hpp"

namespace trunk::sim {

struct Percentiles {
  double p50 = 0.0, p99 = 0.0, max = 0.0;
  size_t count = 0;
};
Percentiles percentiles(std::vector<double> samples);  // nearest rank; all 0 for no samples

struct HilReport {
  RunResult run;
  HilMode mode = HilMode::Lockstep;
  double time_scale = 1.0;   // realtime: wall µs per simulated µs
  std::string model;
  TwinConfig twin;
  int64_t cycles = 0;
  double wall_s = 0.0;
  bool hil_ok = true;
  std::string hil_failure;   // first reason the session did not go as planned
  bool stopped = false;      // ended by SIGTERM/SIGINT or sim-control STOP
  bool lockstep_turns = false;                     // behind the fault gateway
  std::string start_answer;                        // turns: the firmware's answer to the START, as seen
  std::vector<faults::InjectionRecord> plant_faults;  // with --fault: what the nodes played
  bool faulted = false;      // with --fault: the end posture's keys too (run_result_json.hpp)
  std::string drive_state;   // the hip drive's at the end
  std::optional<HostStart> start;     // the host's START, as decoded from the bus
  int64_t start_wait_ms = 0;          // wall time the twin waited at t = 0
  uint64_t late_frames = 0, missing_frames = 0;
  uint64_t lockstep_timeouts = 0;     // cycles stepped without both commands (lockstep)
  uint64_t deadline_misses = 0;       // realtime: boundaries handled a whole period late or more
  Percentiles sync_interval_us;       // wall time from one SYNC to the next (JSON "cycle_time_us")
  // How far each SYNC interval strays (JSON "cycle_jitter_us"), measured against what the mode aims at:
  //   lockstep: |interval - the run's median interval| (no nominal period: the twin steps as soon as the
  //             firmware has answered, so this is the spread of the round trip);
  //   realtime: |interval - the nominal period| (the wall-clock schedule's timing error).
  Percentiles sync_interval_deviation_us;
  Percentiles response_us;            // SYNC -> the later of the cycle's HIP_CMD / WINCH_CMD
  std::optional<double> last_command_t_s;     // twin time of the last cycle with both commands
  std::optional<double> drive_zero_torque_t_s;  // first cycle the drive applied zero torque by its timeout
  // The firmware as seen on the bus (last FW_STATUS, last HB_FW).
  std::string fw_state_seen;
  uint16_t fw_faults_seen = 0;
  bool hb_fw_fault_seen = false;
  uint64_t bus_frames_rx = 0, bus_errors = 0;
  RobotNodesCounters nodes{};
  // This run's LCM traffic (all 0 with --no-lcm): what a logger should hold, and what never left.
  uint64_t lcm_states_published = 0, lcm_publish_failures = 0;
};

// One line of JSON (nlohmann-json): numbers in shortest round-trip form, the START's parameters (floats
// on the bus) as the float's shortest decimal, strings escaped.
std::string report_json(const HilReport& r);

trunk_lcm::lcmt_run_result run_result_message(const HilReport& r);

}  // namespace trunk::sim
