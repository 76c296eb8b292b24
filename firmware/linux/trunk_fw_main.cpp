// trunk-fw: the firmware core as the board runs it, on a Linux SocketCAN interface.
//
//   trunk-fw -c vcan0 --lockstep | --realtime [options]     (--help lists them)
//
// The node (FirmwareNode) is the unchanged MCU core and CycleRunner (app/cycle_runner.hpp) the loop
// that steps it; this file is the board support: the options, the SocketCAN port and its wait, the
// monotonic clock, loop statistics and a summary at exit. The firmware is told only what the real
// board would be told: its configuration here (control period, hip torque limit), the transition
// over CAN (HOST_CMD).
//
//   --lockstep  the twin is the time master: a step per SYNC cycle; after --silence-ms of wall time
//               without a cycle, a step every period so the watchdogs see the silence (SYNC timeout
//               after 10 such steps). The guard is long because in lockstep a pause is normal (the
//               twin waits at t = 0 for the host's START).
//   --lockstep-turns  lockstep behind the HIL fault gateway (sim/faults/fault_gateway.hpp): a step per
//               turn frame the gateway passes on after a cycle's frames, and a turn frame back after the
//               step's frames (with faults a cycle cannot be told by its frames: a dropped HIP_FB, a
//               silent drive); no step on the clock.
//   --realtime  as on the MCU: a tick every period (times --time-scale), phase-locked toward
//               --sync-offset-us after SYNC (0: the timer runs free).
//
// SIGTERM / SIGINT end the loop; the summary (state, faults, counters, loop timing) goes to
// --status-file as one JSON object, and one line to stderr. Exit status 0, or 2 for bad options or a
// bus that cannot be opened or must not be used (down, or a controller without the DBC's bit rate: the
// line names the command that fixes it, can_link.hpp).
//
// A host program (CLI11 and nlohmann-json may throw); the loop itself allocates nothing: statistics
// are fixed histograms.
#include <CLI/CLI.hpp>
#include <net/if.h>
#include <nlohmann/json.hpp>
#include <sys/ioctl.h>

#include <algorithm>
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <functional>
#include <string>

#include "app/cycle_runner.hpp"
#include "app/firmware_config.hpp"
#include "linux/key_file.hpp"
#include "app/firmware_node.hpp"
#include "can_link.hpp"
#include "hal/linux_clock.hpp"
#include "hal/lockstep_turn.hpp"
#include "hal/socketcan_port.hpp"
#include "trunk_can_meta.hpp"

namespace {

using trunk::fw::CanLink;
using trunk::fw::CycleRunner;
using trunk::fw::FirmwareConfig;
using trunk::fw::FirmwareNode;
using trunk::fw::LinuxClock;
using trunk::fw::SocketCanOpenStatus;
using trunk::fw::SocketCanPort;

// The firmware's port behind the fault gateway: a turn frame is taken out of the stream and ends what
// one poll() sees (the cycle's frames); answer() steps past it and sends the turn back.
class TurnPort final : public trunk::fw::CanPort {
 public:
  explicit TurnPort(trunk::fw::CanPort& inner) : inner_(inner) {}
  trunk::fw::CanStatus send(const trunk::fw::CanFrame& frame) override { return inner_.send(frame); }
  trunk::fw::CanStatus receive(trunk::fw::CanFrame& out) override {
    if (turn_) return trunk::fw::CanStatus::WouldBlock;
    const trunk::fw::CanStatus s = inner_.receive(out);
    if (s == trunk::fw::CanStatus::Ok && out.id == trunk::fw::kLockstepTurnId) {
      turn_ = true;
      ++turns_;
      return trunk::fw::CanStatus::WouldBlock;
    }
    return s;
  }
  bool turn() const { return turn_; }
  void answer() {
    turn_ = false;
    trunk::fw::CanFrame t{};
    t.id = trunk::fw::kLockstepTurnId;
    (void)inner_.send(t);
  }
  uint64_t turns() const { return turns_; }

 private:
  trunk::fw::CanPort& inner_;
  bool turn_ = false;
  uint64_t turns_ = 0;
};

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

[[noreturn]] void fail(const std::string& message) {
  std::fprintf(stderr, "trunk-fw: error: %s\n", message.c_str());
  std::exit(2);
}

// Microsecond histogram with 1 µs bins up to kBins - 1 µs and one overflow bin; exact max.
class Histogram {
 public:
  static constexpr uint32_t kBins = 20000;
  void add(int64_t us) {
    if (us < 0) us = 0;
    const uint64_t u = static_cast<uint64_t>(us);
    ++bins_[u < kBins ? u : kBins];
    ++count_;
    if (u > max_) max_ = u;
  }
  uint64_t count() const { return count_; }
  uint64_t max() const { return max_; }
  // Smallest value v with at least q of the samples <= v (the overflow bin reports the max).
  uint64_t percentile(double q) const {
    if (count_ == 0) return 0;
    const auto need = static_cast<uint64_t>(std::ceil(q * static_cast<double>(count_)));
    uint64_t seen = 0;
    for (uint32_t i = 0; i < kBins; ++i) {
      seen += bins_[i];
      if (seen >= need && seen > 0) return i;
    }
    return max_;
  }

 private:
  uint32_t bins_[kBins + 1] = {};
  uint64_t count_ = 0;
  uint64_t max_ = 0;
};

struct Options {
  std::string iface = "vcan0";
  bool lockstep = false;
  bool lockstep_turns = false;
  bool realtime = false;
  double control_hz = 1000.0;
  double hip_torque_limit_Nm = 0.0;  // 0: none
  double silence_ms = 1000.0;
  double sync_offset_us = -1.0;  // < 0: half a period
  double time_scale = 1.0;       // wall µs per firmware µs of the timer
  std::string status_file;       // empty: none
  double max_runtime_s = 0.0;
  std::string key_file;          // the robot's key, or:
  bool test_key = false;         // the published test key (SIL/HIL twins only)
  double arm_window_s = 10.0;
};

// A finite number satisfying `ok`, else the option's error `what`.
CLI::Validator number_check(std::function<bool(double)> ok, const std::string& what) {
  return CLI::Validator(
      [ok, what](std::string& text) -> std::string {
        double v = 0.0;
        if (!CLI::detail::lexical_cast(text, v) || !std::isfinite(v)) return "needs a finite number";
        return ok(v) ? std::string() : what;
      },
      "");
}

Options parse(int argc, char** argv) {
  Options o;
  CLI::App app("The firmware node on a SocketCAN interface (e.g. vcan0).", "trunk-fw");
  app.option_defaults()->always_capture_default();
  app.add_option("-c,--channel,--iface", o.iface, "SocketCAN interface (python-can's -c/--channel; --iface the old name)");
  auto* lockstep = app.add_flag("--lockstep", o.lockstep, "step once per SYNC cycle of the twin (deterministic HIL)");
  auto* realtime = app.add_flag("--realtime", o.realtime, "step on the firmware's own timer, every control period");
  auto* turns = app.add_flag("--lockstep-turns", o.lockstep_turns,
                             "lockstep behind the HIL fault gateway: step once per turn frame, answer with one");
  lockstep->excludes(realtime);
  turns->excludes(realtime);
  turns->excludes(lockstep);
  app.add_option("--control-hz", o.control_hz, "control rate [Hz]")
      ->check(number_check([](double v) { return v > 0.0; }, "must be > 0"));
  app.add_option("--hip-torque-limit", o.hip_torque_limit_Nm, "hip torque saturation [N.m] (default: none)")
      ->default_str("")
      ->check(number_check([](double v) { return v > 0.0; }, "must be > 0 N.m (leave it out for no limit)"));
  app.add_option("--silence-ms", o.silence_ms, "lockstep: step on the wall clock after MS without a cycle")
      ->check(number_check([](double v) { return v > 0.0; }, "must be > 0"));
  app.add_option("--sync-offset-us", o.sync_offset_us, "realtime: put the tick US after SYNC (default: half a period; 0: free)")
      ->default_str("")
      ->check(number_check([](double v) { return v >= 0.0; }, "must be >= 0"));
  app.add_option("--time-scale", o.time_scale,
                 "realtime: the timer runs X times slower than the wall clock (for emulated machines)")
      ->check(number_check([](double v) { return v >= 1.0 && v <= 1000.0; }, "must be in 1..1000"));
  app.add_option("--status-file", o.status_file, "write the summary JSON there at exit");
  app.add_option("--max-runtime-s", o.max_runtime_s, "exit by itself after S seconds (0: run until signalled)")
      ->check(number_check([](double v) { return v >= 0.0; }, "must be >= 0"));
  auto* key_file = app.add_option("--key-file", o.key_file,
                                  "the robot's 128-bit key: one line of 32 hex digits, mode 600 (./trunk keygen)");
  auto* test_key = app.add_flag("--test-key", o.test_key,
                                "the published test key (for the twin in HIL; never a robot's): FW_AUTH says so");
  key_file->excludes(test_key);
  app.add_option("--arm-window-s", o.arm_window_s, "an arming lapses after S seconds without its command")
      ->check(number_check([](double v) { return v > 0.0 && v <= 600.0; }, "must be in (0, 600]"));
  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp&) {
    std::fputs(app.help().c_str(), stdout);
    std::exit(0);
  } catch (const CLI::ParseError& e) {
    fail(e.what());
  }
  if (o.lockstep_turns) o.lockstep = true;
  if (o.lockstep == o.realtime) fail("give exactly one of --lockstep, --lockstep-turns and --realtime");
  if (o.key_file.empty() && !o.test_key) {
    fail("no key: give --key-file FILE (the robot's, from ./trunk keygen) or --test-key (a simulated robot)");
  }
  const double period_us = 1e6 / o.control_hz;
  if (std::fabs(period_us - std::round(period_us)) > 1e-9) fail("--control-hz: must give a whole number of us");
  return o;
}

// The runner's step timings as histograms (with the runner's counters: the loop's summary).
struct LoopStats final : CycleRunner::Observer {
  Histogram tick_late_us;     // realtime: tick time - scheduled time
  Histogram sync_to_step_us;  // lockstep: SYNC arrival (poll) to step; realtime: last SYNC to tick
  Histogram step_us;          // duration of poll + step

  void on_step(const CycleRunner::StepTiming& t) override {
    if (t.kind == CycleRunner::StepKind::SilentStep) return;
    step_us.add(t.step_us);
    if (t.kind == CycleRunner::StepKind::Tick) tick_late_us.add(t.tick_late_us);
    if (t.after_sync) sync_to_step_us.add(t.sync_to_step_us);
  }
};

LoopStats g_stats;  // static: 240 KB of histograms, not on the stack

nlohmann::ordered_json percentiles(const Histogram& h) {
  return {{"p50", h.percentile(0.5)}, {"p99", h.percentile(0.99)}, {"max", h.max()}};
}

void write_status(const Options& o, const FirmwareNode& node, const CycleRunner::Counters& c, double wall_s) {
  const trunk::fw::FirmwareTelemetry& t = node.telemetry();
  char line[512];
  std::snprintf(line, sizeof line,
                "trunk-fw: stopped after %.3f s: state %s, faults 0x%04x, %" PRIu64 " cycles, %" PRIu32
                " SYNC, rx rejected %" PRIu32 ", tx failed %" PRIu32 "\n",
                wall_s, trunk::fw::to_string(node.state()), static_cast<unsigned>(t.fault_flags), t.cycle,
                t.sync_frames, t.rx.rejected, t.tx.failed);
  std::fputs(line, stderr);
  if (o.status_file.empty()) return;
  nlohmann::ordered_json j;
  j["mode"] = o.lockstep_turns ? "lockstep-turns" : (o.lockstep ? "lockstep" : "realtime");
  j["iface"] = o.iface;
  j["time_scale"] = o.time_scale;
  j["wall_s"] = wall_s;
  j["state"] = trunk::fw::to_string(node.state());
  j["fault_flags"] = t.fault_flags;
  j["fault_reaction"] = trunk::fw::to_string(t.reaction);
  j["last_cmd_result"] = trunk::fw::to_string(t.last_cmd_result);
  j["host_commands"] = t.host_commands;
  j["cycles"] = t.cycle;
  j["t_us"] = t.t_us;
  j["sync_frames"] = t.sync_frames;
  j["sync_gaps"] = t.sync_gaps;
  j["status_frames"] = t.status_frames;
  j["emcy_frames"] = t.emcy_frames;
  j["last_emcy_code"] = t.last_emcy_code;
  j["auth"] = {{"test_key", t.auth.test_key},   {"armed", t.auth.armed},
               {"freshness", t.auth.freshness}, {"verified", t.auth.verified},
               {"failed", t.auth.failed},       {"stale", t.auth.stale},
               {"missing", t.auth.missing},     {"locked_out", t.auth.locked_out},
               {"rejected", t.auth.rejected}};
  j["rx"] = {{"frames", t.rx.frames},         {"accepted", t.rx.accepted},
             {"rejected", t.rx.rejected},     {"rejected_dlc", t.rx.rejected_dlc},
             {"rejected_e2e", t.rx.rejected_e2e}, {"unknown", t.rx.unknown},
             {"ignored", t.rx.ignored},       {"bus_errors", t.rx.bus_errors},
             {"host_cmd_too_fast", t.rx.host_cmd_too_fast}};
  j["hip_held_cycles"] = t.hip_held_cycles;
  j["monitor"] = {{"hip_rejected", t.monitor.hip_rejected},
                  {"hip_stuck", t.monitor.hip_stuck},
                  {"torque_mismatch", t.monitor.torque_mismatch},
                  {"tension_mismatch", t.monitor.tension_mismatch},
                  {"command_link", t.monitor.command_link}};
  j["tx"] = {{"frames", t.tx.frames}, {"failed", t.tx.failed}};
  j["loop"] = {{"ticks", c.ticks},
               {"lockstep_cycles", c.lockstep_cycles},
               {"silent_steps", c.silent_steps},
               {"overruns", c.overruns},
               {"tick_late_us", percentiles(g_stats.tick_late_us)},
               {"sync_to_step_us", percentiles(g_stats.sync_to_step_us)},
               {"step_us", percentiles(g_stats.step_us)}};
  std::ofstream f(o.status_file);
  f << j.dump() << '\n';
  f.close();
  if (!f) std::fprintf(stderr, "trunk-fw: cannot write %s: %s\n", o.status_file.c_str(), std::strerror(errno));
}

// What to do about a SocketCAN open failure, in the words of the machine it happened on.
const char* open_failure_hint(SocketCanOpenStatus status, int err) {
  switch (status) {
    case SocketCanOpenStatus::NoCanSupport:
      return "this kernel has no SocketCAN: the can and can-raw modules are missing";
    case SocketCanOpenStatus::NoSuchInterface:
      return "no interface of that name in this network namespace: ip link show";
    case SocketCanOpenStatus::PermissionDenied:
      return "permission denied";
    default:
      return std::strerror(err);
  }
}

// Whether the interface is administratively up (a down one binds, then fails every send): the check when
// ip cannot be asked.
bool interface_is_up(int fd, const std::string& iface) {
  ifreq req{};
  std::strncpy(req.ifr_name, iface.c_str(), IFNAMSIZ - 1);
  if (ioctl(fd, SIOCGIFFLAGS, &req) != 0) return true;  // unknown: let the port report what happens
  return (req.ifr_flags & IFF_UP) != 0;
}

// The runner's schedule from the options, on the wall clock.
CycleRunner::Config runner_config(const Options& o, int64_t control_period_us) {
  CycleRunner::Config c;
  if (o.lockstep) {
    c.mode = CycleRunner::Mode::Lockstep;
    c.period_us = control_period_us;
    c.silence_us = static_cast<int64_t>(std::llround(o.silence_ms * 1000.0));
  } else {
    c.mode = CycleRunner::Mode::Realtime;
    // The timer's period on the wall clock (the control law keeps the nominal period).
    c.period_us = static_cast<int64_t>(std::llround(static_cast<double>(control_period_us) * o.time_scale));
    c.phase_lock = o.sync_offset_us != 0.0;
    c.sync_offset_us =
        o.sync_offset_us < 0.0 ? c.period_us / 2 : static_cast<int64_t>(std::llround(o.sync_offset_us * o.time_scale));
  }
  return c;
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  FirmwareConfig config;
  config.control_period_us = static_cast<int64_t>(std::llround(1e6 / o.control_hz));
  if (o.hip_torque_limit_Nm > 0.0) config.hip_pd.torque_limit_Nm = static_cast<float>(o.hip_torque_limit_Nm);
  // HOST_CMD's minimum interval, in cycles of this rate. In lockstep the cycle clock stands still while
  // the twin waits for the host (its commands then all fall in one cycle): the interval cannot be
  // measured there, so the check runs on the board's own timer only (real time).
  config.host_cmd_min_interval_cycles =
      o.lockstep ? 0u
                 : static_cast<uint32_t>(trunk::can::meta::kHostCmd.min_interval_ms * 1000 / config.control_period_us);

  // The arming window in cycles of the firmware's time (in lockstep it stands still while the twin waits,
  // as the interval above does; silent steps after --silence-ms move it on).
  config.arm_window_cycles = static_cast<uint32_t>(std::max<long long>(
      1, std::llround(o.arm_window_s * 1e6 / static_cast<double>(config.control_period_us))));
  if (!o.key_file.empty()) {
    std::string error;
    if (!trunk::fw::read_key_file(o.key_file, config.auth.key, error)) {
      std::fprintf(stderr, "trunk-fw: error: %s\n", error.c_str());
      return 2;
    }
  }

  static SocketCanPort port;
  const SocketCanOpenStatus open_status = port.open(o.iface.c_str());
  if (open_status != SocketCanOpenStatus::Ok) {
    std::fprintf(stderr, "trunk-fw: error: cannot open CAN interface %s: %s (%s)\n", o.iface.c_str(),
                 trunk::fw::socketcan_open_status_name(open_status), open_failure_hint(open_status, port.last_errno()));
    return 2;
  }
  // ip's facts when it is there (a controller's bit rate: a fresh adapter has none and cannot come up),
  // else the interface's flags alone.
  CanLink link;
  if (!trunk::fw::read_can_link(o.iface, link)) {
    link = CanLink{};
    link.name = o.iface;
    link.up = interface_is_up(port.fd(), o.iface);
  }
  const std::string why = trunk::fw::can_link_refusal(link, trunk::can::meta::kBitrate_bps);
  if (!why.empty()) {
    std::fprintf(stderr, "trunk-fw: error: CAN interface %s\n", why.c_str());
    return 2;
  }
  static TurnPort turn_port(port);
  static FirmwareNode node(config, o.lockstep_turns ? static_cast<trunk::fw::CanPort&>(turn_port) : port);
  uint32_t boot_nonce = 0;
  if (!trunk::fw::os_boot_nonce(boot_nonce)) {
    std::fprintf(stderr, "trunk-fw: error: the OS gave no random boot nonce (getrandom: %s)\n", std::strerror(errno));
    return 2;
  }
  if (o.test_key) {
    std::fputs("trunk-fw: note: the published test key is in use (a simulated robot only)\n", stderr);
  }
  if (!node.init(boot_nonce)) {
    std::fprintf(stderr, "trunk-fw: the configuration is invalid (%s): the node stays in Fault\n",
                 trunk::fw::to_string(node.telemetry().config_error));
  }

  struct sigaction sa {};
  sa.sa_handler = on_signal;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGTERM, &sa, nullptr);
  sigaction(SIGINT, &sa, nullptr);

  const LinuxClock clock;
  const uint64_t start_us = clock.now_us();
  const uint64_t end_us =
      o.max_runtime_s > 0.0 ? start_us + static_cast<uint64_t>(std::llround(o.max_runtime_s * 1e6)) : 0;
  std::fprintf(stderr, "trunk-fw: %s on %s, period %" PRId64 " us, time scale %g\n",
               o.lockstep ? "lockstep" : "realtime", o.iface.c_str(), config.control_period_us,
               o.lockstep ? 1.0 : o.time_scale);
  CycleRunner runner(runner_config(o, config.control_period_us), node, clock, &g_stats);
  constexpr uint64_t kStopCheck_us = 100000;  // look at the stop flag at least every 100 ms
  const auto stop = [&] { return g_stop != 0 || (end_us != 0 && clock.now_us() >= end_us); };
  if (o.lockstep_turns) {
    while (!stop()) {
      port.wait_readable(static_cast<uint32_t>(kStopCheck_us));
      node.poll();
      while (turn_port.turn()) {
        node.step();
        turn_port.answer();
        node.poll();
      }
    }
    write_status(o, node, runner.counters(), static_cast<double>(clock.now_us() - start_us) * 1e-6);
    port.close();
    return 0;
  }
  runner.run(
      [&](uint64_t deadline_us) {
        const uint64_t now = clock.now_us();
        if (deadline_us <= now) return;
        const uint64_t wait_us = deadline_us - now;
        port.wait_readable(static_cast<uint32_t>(wait_us < kStopCheck_us ? wait_us : kStopCheck_us));
      },
      [&] { return g_stop != 0 || (end_us != 0 && clock.now_us() >= end_us); });
  write_status(o, node, runner.counters(), static_cast<double>(clock.now_us() - start_us) * 1e-6);
  port.close();
  return 0;
}
