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
//
// The parts: hil_report.hpp (the report, its JSON and LCM message), sim_control_server.hpp (LCM sim
// control and status), hil_run.hpp (what a run's cycles share), lockstep_runner.hpp, realtime_runner.hpp.
#pragma once

#include <memory>

#include "hil/hil_report.hpp"
#include "hil/stop_signal.hpp"  // request_stop(), for main()'s signal handler
#include "hil/twin_options.hpp"

namespace trunk::sim {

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

}  // namespace trunk::sim
