// One HIL run of the twin on a SocketCAN bus: the robot's nodes (TwinCycle) against the firmware
// (trunk-fw, another process), the host's START seen on the bus, LCM ground truth and sim control.
//
// Lockstep (deterministic; the cycle order of the SIL runner):
//   cycle k:  SYNC + sensor frames of boundary k  ->  wait for HIP_CMD and WINCH_CMD of the cycle
//             (at most wait_ms: a cycle without them is reported and steps on the held commands)
//             ->  physics over [t_k, t_k+1) with them.
//   At k = settle_cycles (t = 0) the twin publishes "waiting_start" and sends nothing until the
//   host's HOST_CMD Start is on the bus (start_timeout_s at most), then waits start_guard_us so every
//   node has it before the SYNC: the firmware starts at that SYNC, as in SIL. The firmware's
//   FW_STATUS of that cycle must say Running, else the run ends as refused / not synchronised.
// Real time: each boundary at its wall-clock time (CLOCK_MONOTONIC, absolute): physics of the
//   cycle that ended with the commands received by then (zero-order hold), then the new SYNC and
//   sensor frames. At t = 0 the robot stands: the same frames every period, no physics, until the
//   START; the SYNC after it is t = 0.
// Both: a drive that hears no command for drive_timeout_cycles goes to zero torque (RobotNodes);
//   then the firmware counts as lost: the twin stops waiting, the robot goes on with zero hip torque
//   to the end of the run, and the run is a reported HIL failure.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "hal/socketcan_port.hpp"
#include "hil/bus_observer.hpp"
#include "hil/twin_options.hpp"
#include "nodes/robot_nodes.hpp"
#include "run_monitor.hpp"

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
  std::optional<HostStart> start;     // the host's START, as decoded from the bus
  int64_t start_wait_ms = 0;          // wall time the twin waited at t = 0
  uint64_t late_frames = 0, missing_frames = 0;
  uint64_t lockstep_timeouts = 0;     // cycles stepped without both commands (lockstep)
  uint64_t deadline_misses = 0;       // realtime: boundaries handled a whole period late or more
  Percentiles cycle_time_us, cycle_jitter_us, response_us;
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

std::string report_json(const HilReport& r);

class TwinSession {
 public:
  explicit TwinSession(TwinOptions options);
  ~TwinSession();
  // Runs (one run, or runs on sim control until signalled). Returns the process exit status:
  // 0 every run finished with hil_ok, 1 a run failed as a HIL session, 2 set-up error (message on stderr).
  int run();

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

// Set by the signal handler of main(): ends the session at the next cycle.
void request_stop();

}  // namespace trunk::sim
