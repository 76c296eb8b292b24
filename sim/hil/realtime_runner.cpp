#include "hil/realtime_runner.hpp"

#include <cmath>

namespace trunk::sim {

namespace {

constexpr int64_t kStartStatusCycles = 50;  // FW_STATUS must answer the START within this

}  // namespace

void run_realtime(HilRun& run) {
  HilReport& r = run.report;
  TwinCycle& tc = run.tc;
  const int64_t start_cycle = tc.twin().config().settle_cycles();
  const auto period_us =
      static_cast<int64_t>(std::llround(tc.twin().config().control_period_s * 1e6 * run.opt.time_scale));
  std::vector<double> sync_intervals_us, deviation_from_period_us;
  const int64_t t_begin = run.now();
  run.server.status("settling");
  run.drain();
  bool holding = false, started = false, fw_lost = false, first = true, interval_ok = false;
  int64_t start_check_cycles = -1;  // cycles since the START's SYNC while its answer is awaited
  int64_t hold_since = 0;
  int64_t next = run.now();
  int64_t prev = 0;
  for (;;) {
    run.wait_until(next, false);
    if (run.stopping()) {
      r.stopped = true;
      break;
    }
    const int64_t tb = run.now();
    tc.poll();
    if (!first) {
      if (tb - next >= period_us) ++r.deadline_misses;
      if (interval_ok) {
        sync_intervals_us.push_back(static_cast<double>(tb - prev));
        // Real time has a nominal period: an interval's deviation is its timing error against it.
        deviation_from_period_us.push_back(std::fabs(static_cast<double>(tb - prev - period_us)));
      }
      if (!holding) {
        if (tc.commands_complete()) r.last_command_t_s = tc.twin().time_s();
        run.step_and_publish(fw_lost);
        if (tc.finished()) break;
      }
    }
    first = false;
    interval_ok = true;
    if (!started && tc.cycle() == start_cycle) {
      if (!holding) {
        holding = true;
        hold_since = tb;
        run.observer.clear_start();  // only a START sent to this wait counts (as in lockstep)
        run.server.status("waiting_start", "send HOST_CMD Start on " + run.opt.iface);
      }
      if (run.observer.start_seen()) {
        holding = false;
        started = true;
        r.start = run.observer.start();
        r.start_wait_ms = (tb - hold_since) / 1000;
        if (!run.check_start_params()) break;
        start_check_cycles = 0;
        run.server.status("running");
      } else if (tb - hold_since > static_cast<int64_t>(run.opt.start_timeout_s * 1e6)) {
        run.fail("no START from the host within " + fixed_text(run.opt.start_timeout_s, 1) + " s of t = 0");
        break;
      }
    }
    if (start_check_cycles >= 0) {
      const int a = run.check_start_answer(true);
      if (a == 1) {
        start_check_cycles = -1;
      } else if (a < 0) {
        break;
      } else if (++start_check_cycles > kStartStatusCycles) {
        run.fail("no FW_STATUS answered the START within " + std::to_string(kStartStatusCycles) + " cycles");
        break;
      }
    }
    prev = tb;
    run.send_sync(tb);
    next += period_us;
    while (next <= run.now()) next += period_us;  // boundaries missed entirely: skipped, counted above
    run.server.tick();
  }
  run.end_report(t_begin, sync_intervals_us, deviation_from_period_us);
}

}  // namespace trunk::sim
