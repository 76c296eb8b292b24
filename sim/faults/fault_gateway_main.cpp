// trunk-fault-gateway: the project's own CAN gateway for HIL fault injection (fault_gateway.hpp).
//
//   trunk-fault-gateway --fw-iface vcan0 --twin-iface vcan1 --fault SPEC ... [--fault-file F]
//                       [--control-hz 1000] [--settle 1] [--result FILE]
//
// Every frame of one bus goes to the other, the faults applied as in SIL; SIGTERM / SIGINT end it, and
// the run's record (faults_injected, the firmware's fault events, counters) goes to --result as one JSON
// object (written to a temporary file, then renamed). Exit 0; 2 for bad options or a bus it cannot open.
#include <CLI/CLI.hpp>
#include <poll.h>

#include <cerrno>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "faults/fault_gateway.hpp"
#include "hal/socketcan_port.hpp"

namespace {

using trunk::fw::CanFrame;
using trunk::fw::CanStatus;
using trunk::fw::SocketCanOpenStatus;
using trunk::fw::SocketCanPort;
namespace faults = trunk::sim::faults;

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

[[noreturn]] void fail(const std::string& message) {
  std::fprintf(stderr, "trunk-fault-gateway: error: %s\n", message.c_str());
  std::exit(2);
}

void open_or_fail(SocketCanPort& port, const std::string& iface) {
  const SocketCanOpenStatus s = port.open(iface.c_str());
  if (s != SocketCanOpenStatus::Ok) {
    fail("cannot open CAN interface " + iface + ": " + trunk::fw::socketcan_open_status_name(s) + " (" +
         std::strerror(port.last_errno()) + ")");
  }
}

// Takes every frame waiting on `port` and hands it on; error frames and foreign frames are skipped.
template <class Handle>
void drain(SocketCanPort& port, Handle&& handle) {
  for (;;) {
    CanFrame f{};
    const CanStatus s = port.receive(f);
    if (s == CanStatus::Ok) {
      handle(f);
    } else if (s != CanStatus::BusError && s != CanStatus::InvalidFrame) {
      return;
    }
  }
}

}  // namespace

int main(int argc, char** argv) {
  std::string fw_iface = "vcan0", twin_iface = "vcan1", result_path;
  double control_hz = 1000.0, settle_s = 1.0;
  std::vector<faults::FaultSpec> specs;
  CLI::App app("The HIL fault gateway: forwards every frame between the firmware's bus and the twin's, with the "
               "faults (sim/faults/fault_spec.hpp) applied as in SIL.",
               "trunk-fault-gateway");
  app.option_defaults()->always_capture_default();
  app.add_option("--fw-iface", fw_iface, "the firmware's SocketCAN interface");
  app.add_option("--twin-iface", twin_iface, "the twin's (and the host's) SocketCAN interface");
  app.add_option_function<std::vector<std::string>>(
         "--fault",
         [&](const std::vector<std::string>& v) {
           for (const std::string& s : v) specs.push_back(faults::parse_fault_spec(s));
         },
         "a fault KIND:TARGET[:PARAMS]@START[+DURATION] (repeatable)")
      ->type_name("SPEC");
  app.add_option_function<std::string>(
         "--fault-file", [&](const std::string& p) { for (auto& f : faults::read_fault_file(p)) specs.push_back(f); },
         "a JSON scenario {\"faults\": [SPEC, ...]}")
      ->type_name("FILE");
  app.add_option("--control-hz", control_hz, "the control rate [Hz] (the twin's)")->check(CLI::PositiveNumber);
  app.add_option("--settle", settle_s, "the twin's settling time before t = 0 [s]")->check(CLI::NonNegativeNumber);
  app.add_option("--result", result_path, "write the run's record there at exit")->type_name("FILE");
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    return 0;
  } catch (const CLI::ParseError& e) {
    fail(e.what());
  } catch (const std::invalid_argument& e) {
    fail(e.what());
  }
  if (fw_iface == twin_iface) fail("--fw-iface and --twin-iface must be two buses");
  faults::FaultGateway::Config config;
  config.faults = specs;
  config.control_period_s = 1.0 / control_hz;
  const double settle_cycles = settle_s / config.control_period_s;
  if (std::fabs(settle_cycles - std::round(settle_cycles)) > 1e-6) fail("--settle must be whole control periods");
  config.settle_cycles = static_cast<int64_t>(std::llround(settle_cycles));

  static SocketCanPort fw_port, twin_port;
  open_or_fail(fw_port, fw_iface);
  open_or_fail(twin_port, twin_iface);
  faults::FaultGateway gateway(fw_port, twin_port, config);

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);
  std::fprintf(stderr, "trunk-fault-gateway: %s <-> %s, %zu fault(s)\n", fw_iface.c_str(), twin_iface.c_str(),
               specs.size());
  pollfd fds[2] = {{twin_port.fd(), POLLIN, 0}, {fw_port.fd(), POLLIN, 0}};
  while (g_stop == 0) {
    const int n = ::poll(fds, 2, 100);
    if (n < 0 && errno != EINTR) fail(std::string("poll: ") + std::strerror(errno));
    // The twin's side first: a cycle's boundary before what the firmware answers to it.
    drain(twin_port, [&](const CanFrame& f) { gateway.from_twin(f); });
    drain(fw_port, [&](const CanFrame& f) { gateway.from_firmware(f); });
  }
  const faults::FaultGateway::Counters& c = gateway.counters();
  std::fprintf(stderr,
               "trunk-fault-gateway: stopped: %llu frames twin->fw (%llu delivered), %llu fw->twin (%llu delivered), "
               "%zu firmware fault event(s)\n",
               static_cast<unsigned long long>(c.from_twin), static_cast<unsigned long long>(c.to_firmware),
               static_cast<unsigned long long>(c.from_firmware), static_cast<unsigned long long>(c.to_twin),
               gateway.firmware_events().size());
  if (!result_path.empty()) {
    const std::string tmp = result_path + ".tmp";
    {
      std::ofstream f(tmp);
      f << gateway.report().dump() << '\n';
      if (!f) fail("cannot write " + tmp);
    }
    if (std::rename(tmp.c_str(), result_path.c_str()) != 0) fail("cannot rename " + tmp + ": " + std::strerror(errno));
  }
  return 0;
}
