// The process's stop request (SIGTERM/SIGINT): set by main()'s signal handler, read by every wait and
// cycle of the session, which then ends at the next cycle.
#pragma once

namespace trunk::sim {

void request_stop();   // async-signal-safe
bool stop_signalled();
// SIGTERM, SIGINT and SIGHUP call request_stop() (main() installs them once, before its session).
void install_stop_handlers();

}  // namespace trunk::sim
