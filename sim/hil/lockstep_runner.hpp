// The lockstep run (deterministic; the cycle order of the SIL runner), twin_session.hpp's header comment:
//   cycle k:  SYNC + sensor frames of boundary k  ->  wait for HIP_CMD and WINCH_CMD of the cycle (at most
//             wait_ms)  ->  physics over [t_k, t_k+1) with them.
//   At t = 0 it waits for the host's START before the SYNC; the firmware's FW_STATUS of that cycle must
//   say Running.
#pragma once

#include "hil/hil_run.hpp"

namespace trunk::sim {

// Runs to the end of the run (or a failure / stop) and fills run.report.
void run_lockstep(HilRun& run);

}  // namespace trunk::sim
