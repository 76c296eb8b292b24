// trunk-twin: the Bullet twin as the robot's CAN nodes on a SocketCAN bus, with its LCM interface.
//   trunk-twin -c vcan0 --lockstep --model A --ts 0.15 [--json] [options]   (trunk-twin --help)
// Exit status: 0 the run finished as a HIL session should, 1 it failed (reported in the JSON and on
// stderr: lost firmware, refused START, timeouts), 2 bad options or no bus.
#include <cstdio>
#include <string>
#include <vector>

#include "hil/twin_session.hpp"

int main(int argc, char** argv) {
  trunk::sim::TwinOptions options;
  try {
    options = trunk::sim::parse_twin_options(std::vector<std::string>(argv + 1, argv + argc));
  } catch (const std::invalid_argument& e) {
    std::fprintf(stderr, "trunk-twin: error: %s\n", e.what());
    return 2;
  }
  trunk::sim::install_stop_handlers();
  try {
    trunk::sim::TwinSession session(options);
    return session.run();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "trunk-twin: run failed: %s\n", e.what());
    return 1;
  }
}
