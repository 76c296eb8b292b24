// trunk-fw: the firmware core as the board runs it, on a Linux SocketCAN interface.
//
//   trunk-fw --iface vcan0 --lockstep | --realtime [options]
//
// The node (FirmwareNode) is the unchanged MCU core; this file is its board support: the SocketCAN
// port, the monotonic clock, the control loop and a summary at exit. The firmware is told only what
// the real board would be told: its configuration here (control period, hip torque limit), the
// transition over CAN (HOST_CMD).
//
// Loops:
//   --lockstep  the twin is the time master: the node steps once per SYNC cycle, as soon as the
//               cycle's frames are in (cycle_ready()). While no cycle comes for --silence-ms of wall
//               time, it steps every period on its own, so the watchdogs see the silence and a lost
//               robot leads to Fault (SYNC timeout after 10 such steps). The guard is long because in
//               lockstep a pause is normal (the twin waits at t = 0 for the host's START).
//   --realtime  as on the MCU: a timer every period (clock_nanosleep on CLOCK_MONOTONIC, absolute),
//               frames taken as they come (the RX interrupt), one step() per tick. The tick's phase is
//               trimmed toward --sync-offset-us after each SYNC (a CANopen SYNC consumer's phase lock,
//               at most period/10 per cycle); --sync-offset-us 0 runs the timer free.
//
// SIGTERM / SIGINT end the loop; the summary (state, faults, counters, loop timing) goes to
// --status-file as one JSON object, and one line to stderr. Exit status 0, or 2 for bad options or a
// bus that cannot be opened.
//
// Firmware style (no exceptions, no iostreams, no heap in the loop): statistics are fixed histograms.
#include <cerrno>
#include <cinttypes>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <cstring>

#include "app/firmware_config.hpp"
#include "app/firmware_node.hpp"
#include "hal/linux_clock.hpp"
#include "hal/socketcan_port.hpp"

namespace {

using trunk::fw::CanStatus;
using trunk::fw::FirmwareConfig;
using trunk::fw::FirmwareNode;
using trunk::fw::LinuxClock;
using trunk::fw::SocketCanOpenStatus;
using trunk::fw::SocketCanPort;

constexpr const char* kUsage =
    "usage: trunk-fw --iface IFACE (--lockstep | --realtime) [options]\n"
    "\n"
    "The firmware node on a SocketCAN interface (e.g. vcan0).\n"
    "  --iface IFACE          CAN interface (default vcan0)\n"
    "  --lockstep             step once per SYNC cycle of the twin (deterministic HIL)\n"
    "  --realtime             step on the firmware's own timer, every control period\n"
    "  --control-hz HZ        control rate (default 1000)\n"
    "  --hip-torque-limit NM  hip torque saturation (default: none)\n"
    "  --silence-ms MS        lockstep: step on the wall clock after MS without a cycle (default 1000)\n"
    "  --sync-offset-us US    realtime: put the tick US after SYNC (default: half a period; 0: free)\n"
    "  --time-scale X         realtime: the timer runs X times slower than the wall clock (default 1;\n"
    "                         for emulated machines that cannot keep the real rate)\n"
    "  --status-file FILE     write the summary JSON there at exit\n"
    "  --max-runtime-s S      exit by itself after S seconds (default 0: run until signalled)\n";

volatile std::sig_atomic_t g_stop = 0;
void on_signal(int) { g_stop = 1; }

[[noreturn]] void fail(const char* what, const char* detail) {
  std::fprintf(stderr, "trunk-fw: error: %s%s%s\n", what, detail ? " " : "", detail ? detail : "");
  std::exit(2);
}

bool parse_double(const char* text, double& out) {
  if (text == nullptr || *text == '\0') return false;
  char* end = nullptr;
  errno = 0;
  const double v = std::strtod(text, &end);
  if (*end != '\0' || errno == ERANGE || !std::isfinite(v)) return false;
  out = v;
  return true;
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
  const char* iface = "vcan0";
  bool lockstep = false;
  bool realtime = false;
  double control_hz = 1000.0;
  double hip_torque_limit_Nm = 0.0;
  double silence_ms = 1000.0;
  double sync_offset_us = -1.0;  // < 0: half a period
  double time_scale = 1.0;       // wall µs per firmware µs of the timer
  const char* status_file = nullptr;
  double max_runtime_s = 0.0;
};

Options parse(int argc, char** argv) {
  Options o;
  for (int i = 1; i < argc; ++i) {
    const char* a = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) fail(a, "needs a value");
      return argv[++i];
    };
    auto number = [&](double& out) {
      const char* v = value();
      if (!parse_double(v, out)) fail(a, "needs a finite number");
    };
    if (std::strcmp(a, "--help") == 0 || std::strcmp(a, "-h") == 0) {
      std::fputs(kUsage, stdout);
      std::exit(0);
    } else if (std::strcmp(a, "--iface") == 0) {
      o.iface = value();
    } else if (std::strcmp(a, "--lockstep") == 0) {
      o.lockstep = true;
    } else if (std::strcmp(a, "--realtime") == 0) {
      o.realtime = true;
    } else if (std::strcmp(a, "--control-hz") == 0) {
      number(o.control_hz);
    } else if (std::strcmp(a, "--hip-torque-limit") == 0) {
      number(o.hip_torque_limit_Nm);
      if (!(o.hip_torque_limit_Nm > 0.0)) fail("--hip-torque-limit", "must be > 0 N.m (leave it out for no limit)");
    } else if (std::strcmp(a, "--silence-ms") == 0) {
      number(o.silence_ms);
      if (!(o.silence_ms > 0.0)) fail("--silence-ms", "must be > 0");
    } else if (std::strcmp(a, "--sync-offset-us") == 0) {
      number(o.sync_offset_us);
      if (o.sync_offset_us < 0.0) fail("--sync-offset-us", "must be >= 0");
    } else if (std::strcmp(a, "--time-scale") == 0) {
      number(o.time_scale);
      if (!(o.time_scale >= 1.0 && o.time_scale <= 1000.0)) fail("--time-scale", "must be in 1..1000");
    } else if (std::strcmp(a, "--status-file") == 0) {
      o.status_file = value();
    } else if (std::strcmp(a, "--max-runtime-s") == 0) {
      number(o.max_runtime_s);
      if (o.max_runtime_s < 0.0) fail("--max-runtime-s", "must be >= 0");
    } else {
      fail("unknown option", a);
    }
  }
  if (o.lockstep == o.realtime) fail("give exactly one of --lockstep and --realtime", nullptr);
  if (!(o.control_hz > 0.0)) fail("--control-hz", "must be > 0");
  const double period_us = 1e6 / o.control_hz;
  if (std::fabs(period_us - std::round(period_us)) > 1e-9) fail("--control-hz", "must give a whole number of us");
  return o;
}

struct LoopStats {
  uint64_t ticks = 0;
  uint64_t lockstep_cycles = 0;   // steps on a complete SYNC cycle
  uint64_t silent_steps = 0;      // lockstep: steps on the wall clock (no cycle came)
  uint64_t overruns = 0;          // realtime: ticks that came a whole period late or more
  Histogram tick_late_us;         // realtime: tick time - scheduled time
  Histogram sync_to_step_us;      // lockstep: SYNC arrival (poll) to step; realtime: last SYNC to tick
  Histogram step_us;              // duration of poll + step
};

LoopStats g_stats;  // static: 240 KB of histograms, not on the stack

int64_t wrap_phase(int64_t x, int64_t period) {
  int64_t r = x % period;
  if (r > period / 2) r -= period;
  if (r <= -period / 2) r += period;
  return r;
}

void write_status(const Options& o, const FirmwareNode& node, const LoopStats& s, double wall_s) {
  const trunk::fw::FirmwareTelemetry& t = node.telemetry();
  char line[512];
  std::snprintf(line, sizeof line,
                "trunk-fw: stopped after %.3f s: state %s, faults 0x%04x, %" PRIu64 " cycles, %" PRIu32
                " SYNC, rx rejected %" PRIu32 ", tx failed %" PRIu32 "\n",
                wall_s, trunk::fw::to_string(node.state()), static_cast<unsigned>(t.fault_flags), t.cycle,
                t.sync_frames, t.rx.rejected, t.tx.failed);
  std::fputs(line, stderr);
  if (o.status_file == nullptr) return;
  FILE* f = std::fopen(o.status_file, "w");
  if (f == nullptr) {
    std::fprintf(stderr, "trunk-fw: cannot write %s: %s\n", o.status_file, std::strerror(errno));
    return;
  }
  std::fprintf(f,
               "{\"mode\": \"%s\", \"iface\": \"%s\", \"time_scale\": %g, \"wall_s\": %.6f, \"state\": \"%s\", \"fault_flags\": %u,"
               " \"last_cmd_result\": \"%s\", \"host_commands\": %" PRIu32 ", \"cycles\": %" PRIu64
               ", \"t_us\": %" PRId64 ", \"sync_frames\": %" PRIu32 ", \"sync_gaps\": %" PRIu32
               ", \"status_frames\": %" PRIu32 ", \"emcy_frames\": %" PRIu32 ", \"last_emcy_code\": %u",
               o.lockstep ? "lockstep" : "realtime", o.iface, o.time_scale, wall_s, trunk::fw::to_string(node.state()),
               static_cast<unsigned>(t.fault_flags), trunk::fw::to_string(t.last_cmd_result), t.host_commands, t.cycle,
               t.t_us, t.sync_frames, t.sync_gaps, t.status_frames, t.emcy_frames,
               static_cast<unsigned>(t.last_emcy_code));
  std::fprintf(f,
               ", \"rx\": {\"frames\": %" PRIu32 ", \"accepted\": %" PRIu32 ", \"rejected\": %" PRIu32
               ", \"rejected_dlc\": %" PRIu32 ", \"rejected_e2e\": %" PRIu32 ", \"unknown\": %" PRIu32
               ", \"ignored\": %" PRIu32 ", \"bus_errors\": %" PRIu32 "}, \"tx\": {\"frames\": %" PRIu32
               ", \"failed\": %" PRIu32 "}",
               t.rx.frames, t.rx.accepted, t.rx.rejected, t.rx.rejected_dlc, t.rx.rejected_e2e, t.rx.unknown,
               t.rx.ignored, t.rx.bus_errors, t.tx.frames, t.tx.failed);
  std::fprintf(f,
               ", \"loop\": {\"ticks\": %" PRIu64 ", \"lockstep_cycles\": %" PRIu64 ", \"silent_steps\": %" PRIu64
               ", \"overruns\": %" PRIu64 ", \"tick_late_us\": {\"p50\": %" PRIu64 ", \"p99\": %" PRIu64
               ", \"max\": %" PRIu64 "}, \"sync_to_step_us\": {\"p50\": %" PRIu64 ", \"p99\": %" PRIu64
               ", \"max\": %" PRIu64 "}, \"step_us\": {\"p50\": %" PRIu64 ", \"p99\": %" PRIu64 ", \"max\": %" PRIu64
               "}}}\n",
               s.ticks, s.lockstep_cycles, s.silent_steps, s.overruns, s.tick_late_us.percentile(0.5),
               s.tick_late_us.percentile(0.99), s.tick_late_us.max(), s.sync_to_step_us.percentile(0.5),
               s.sync_to_step_us.percentile(0.99), s.sync_to_step_us.max(), s.step_us.percentile(0.5),
               s.step_us.percentile(0.99), s.step_us.max());
  if (std::fclose(f) != 0) std::fprintf(stderr, "trunk-fw: writing %s failed\n", o.status_file);
}

// The node saw a new SYNC during the last poll().
struct SyncWatch {
  uint32_t last = 0;
  bool fresh(const FirmwareNode& node) {
    const uint32_t n = node.telemetry().sync_frames;
    const bool f = n != last;
    last = n;
    return f;
  }
};

void run_lockstep(const Options& o, FirmwareNode& node, SocketCanPort& port, const LinuxClock& clock,
                  int64_t period_us, uint64_t end_us) {
  const auto silence_us = static_cast<int64_t>(std::llround(o.silence_ms * 1000.0));
  int64_t next_silent_step = static_cast<int64_t>(clock.now_us()) + silence_us;
  SyncWatch sync;
  int64_t sync_at = 0;
  while (g_stop == 0 && (end_us == 0 || clock.now_us() < end_us)) {
    const int64_t now = static_cast<int64_t>(clock.now_us());
    int64_t wait = next_silent_step - now;
    if (wait > 100000) wait = 100000;  // look at the stop flag every 100 ms
    if (wait > 0) port.wait_readable(static_cast<uint32_t>(wait));
    const int64_t t0 = static_cast<int64_t>(clock.now_us());
    node.poll();
    if (sync.fresh(node)) {
      // A cycle is being assembled: no silent step may split it.
      sync_at = t0;
      if (next_silent_step < t0 + silence_us) next_silent_step = t0 + silence_us;
    }
    if (node.cycle_ready()) {
      node.step();
      const int64_t t1 = static_cast<int64_t>(clock.now_us());
      ++g_stats.ticks;
      ++g_stats.lockstep_cycles;
      g_stats.sync_to_step_us.add(t1 - sync_at);
      g_stats.step_us.add(t1 - t0);
      next_silent_step = t1 + silence_us;
    } else if (t0 >= next_silent_step) {
      node.step();
      ++g_stats.ticks;
      ++g_stats.silent_steps;
      next_silent_step += period_us;
    }
  }
}

void run_realtime(const Options& o, FirmwareNode& node, SocketCanPort& port, const LinuxClock& clock,
                  int64_t control_period_us, uint64_t end_us) {
  // The timer's period on the wall clock (the control law keeps the nominal period).
  const auto period_us = static_cast<int64_t>(std::llround(static_cast<double>(control_period_us) * o.time_scale));
  const int64_t offset_us =
      o.sync_offset_us < 0.0 ? period_us / 2 : static_cast<int64_t>(std::llround(o.sync_offset_us * o.time_scale));
  const bool align = o.sync_offset_us != 0.0;
  const int64_t max_trim_us = period_us / 10;
  SyncWatch sync;
  int64_t last_sync = -1;
  int64_t next = static_cast<int64_t>(clock.now_us()) + period_us;
  while (g_stop == 0 && (end_us == 0 || clock.now_us() < end_us)) {
    // Between ticks: take frames as they come (the RX interrupt), remembering when SYNC came.
    for (;;) {
      const int64_t now = static_cast<int64_t>(clock.now_us());
      if (now >= next) break;
      if (port.wait_readable(static_cast<uint32_t>(next - now)) == CanStatus::Ok) {
        node.poll();
        if (sync.fresh(node)) last_sync = static_cast<int64_t>(clock.now_us());
      }
      if (g_stop != 0) return;
    }
    // The tick.
    const int64_t t0 = static_cast<int64_t>(clock.now_us());
    node.poll();
    if (sync.fresh(node)) last_sync = t0;
    node.step();
    const int64_t t1 = static_cast<int64_t>(clock.now_us());
    ++g_stats.ticks;
    g_stats.tick_late_us.add(t0 - next);
    g_stats.step_us.add(t1 - t0);
    if (last_sync >= 0) g_stats.sync_to_step_us.add(t0 - last_sync);
    int64_t scheduled = next + period_us;
    if (align && last_sync >= 0 && t0 - last_sync < 2 * period_us) {
      int64_t err = wrap_phase(last_sync + offset_us - scheduled, period_us);
      err /= 4;
      if (err > max_trim_us) err = max_trim_us;
      if (err < -max_trim_us) err = -max_trim_us;
      scheduled += err;
    }
    if (t1 >= scheduled) {  // a whole period lost: count it and start the schedule afresh
      ++g_stats.overruns;
      scheduled = t1 + period_us;
    }
    next = scheduled;
  }
}

}  // namespace

int main(int argc, char** argv) {
  const Options o = parse(argc, argv);
  FirmwareConfig config;
  config.control_period_us = static_cast<int64_t>(std::llround(1e6 / o.control_hz));
  if (o.hip_torque_limit_Nm > 0.0) config.hip_pd.torque_limit_Nm = static_cast<float>(o.hip_torque_limit_Nm);

  static SocketCanPort port;
  const SocketCanOpenStatus open_status = port.open(o.iface);
  if (open_status != SocketCanOpenStatus::Ok) {
    std::fprintf(stderr, "trunk-fw: error: cannot open CAN interface %s: %s (errno %d)\n", o.iface,
                 trunk::fw::socketcan_open_status_name(open_status), port.last_errno());
    return 2;
  }
  static FirmwareNode node(config, port);
  if (!node.init()) {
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
               o.lockstep ? "lockstep" : "realtime", o.iface, config.control_period_us, o.lockstep ? 1.0 : o.time_scale);
  if (o.lockstep) {
    run_lockstep(o, node, port, clock, config.control_period_us, end_us);
  } else {
    run_realtime(o, node, port, clock, config.control_period_us, end_us);
  }
  write_status(o, node, g_stats, static_cast<double>(clock.now_us() - start_us) * 1e-6);
  port.close();
  return 0;
}
