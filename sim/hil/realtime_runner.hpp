// The real-time run, twin_session.hpp's header comment: each boundary at its wall-clock time
// (CLOCK_MONOTONIC, absolute, period = control period x time_scale): physics of the cycle that ended with
// the commands received by then (zero-order hold), then the new SYNC and sensor frames. At t = 0 the robot
// stands (the same frames every period, no physics) until the START; the SYNC after it is t = 0.
#pragma once

#include "hil/hil_run.hpp"

namespace trunk::sim {

// Runs to the end of the run (or a failure / stop) and fills run.report.
void run_realtime(HilRun& run);

}  // namespace trunk::sim
