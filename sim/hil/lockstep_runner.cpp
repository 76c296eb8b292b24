#include "hil/lockstep_runner.hpp"

#include <algorithm>
#include <cmath>

#include "hil/firmware_status_names.hpp"
#include "trunk_can_meta.hpp"

namespace trunk::sim {

namespace {

// Waits at t = 0 for the host's START (frames are observed, not given to the nodes).
bool wait_for_start(HilRun& run) {
  HilReport& r = run.report;
  // Only a START sent to this wait counts: one seen while settling (an attacker's, refused by the firmware)
  // is no trigger of t = 0.
  run.observer.clear_start();
  run.server.status("waiting_start", "send HOST_CMD Start on " + run.opt.iface);
  const int64_t t0 = run.now();
  const auto deadline = t0 + static_cast<int64_t>(run.opt.start_timeout_s * 1e6);
  fw::CanFrame f{};
  while (!run.observer.start_seen()) {
    if (run.stopping()) {
      r.stopped = true;
      return false;
    }
    const int64_t t = run.now();
    if (t >= deadline) {
      run.fail("no START from the host within " + fixed_text(run.opt.start_timeout_s, 1) + " s of t = 0");
      return false;
    }
    run.server.wait_io(std::min<int64_t>(deadline - t, kStatusPeriod_us));
    while (run.receive(f)) {
      if (f.id == can::meta::kHipCmd.frame_id || f.id == can::meta::kWinchCmd.frame_id) {
        run.fail("the firmware stepped while the twin waited at t = 0 (its lockstep --silence-ms is shorter than "
                 "the wait): not in lockstep");
      }
    }
    run.server.tick();
  }
  r.start = run.observer.start();
  r.start_wait_ms = (run.now() - t0) / 1000;
  return run.check_start_params();
}

}  // namespace

void run_lockstep(HilRun& run) {
  HilReport& r = run.report;
  TwinCycle& tc = run.tc;
  const int64_t start_cycle = tc.twin().config().settle_cycles();
  const auto wait_us = static_cast<int64_t>(run.opt.wait_ms * 1000.0);
  std::vector<double> sync_intervals_us;
  const int64_t t_begin = run.now();
  run.server.status("settling");
  run.drain();
  bool started = false, fw_lost = false, have_interval = false;
  int64_t last_sync = 0;
  while (!tc.finished()) {
    if (run.stopping()) {
      r.stopped = true;
      break;
    }
    const int64_t k = tc.cycle();
    const bool start_cycle_now = k == start_cycle && !started;
    if (start_cycle_now) {
      if (!wait_for_start(run)) break;
      if (run.opt.start_guard_us > 0.0) {
        run.clock.sleep_until_us(run.clock.now_us() + static_cast<uint64_t>(run.opt.start_guard_us));
      }
      started = true;
      have_interval = false;  // the wait for the host is no cycle time
      run.server.status("running");
    }
    const int64_t t_sync = run.now();
    if (have_interval) sync_intervals_us.push_back(static_cast<double>(t_sync - last_sync));
    have_interval = true;
    last_sync = t_sync;
    run.send_sync(t_sync);
    if (run.opt.lockstep_turns) {
      // Behind the fault gateway: the firmware's answer is complete when the turn comes back.
      run.send_turn();
      if (run.wait_turn(t_sync + wait_us)) {
        if (tc.commands_complete()) r.last_command_t_s = tc.twin().time_s();
      } else if (!run.stopping()) {
        ++r.lockstep_timeouts;
        run.fail("no lockstep turn back from the fault gateway within " + fixed_text(run.opt.wait_ms, 0) +
                 " ms of the SYNC at " + run.t_text() + " (cycle " + std::to_string(k) + ")");
        break;
      }
    } else {
    tc.poll();
    if (!fw_lost) {
      run.wait_until(t_sync + wait_us, true);
      if (tc.commands_complete()) {
        r.last_command_t_s = tc.twin().time_s();
      } else if (!run.stopping()) {
        ++r.lockstep_timeouts;
        run.fail("no HIP_CMD/WINCH_CMD within " + fixed_text(run.opt.wait_ms, 0) + " ms of the SYNC at " +
                 run.t_text() + " (cycle " + std::to_string(k) + ")");
      }
    }
    }
    if (start_cycle_now && run.opt.lockstep_turns) {
      // With faults a refused or unanswered START is a result (as in SIL), not a session failure.
      r.start_answer = run.observer.status_after_start()
                           ? std::string(cmd_result_name(run.observer.fw_cmd_result())) + ", " +
                                 fw_state_name(run.observer.fw_state())
                           : "not answered";
    } else if (start_cycle_now && run.check_start_answer(false) != 1) {
      if (r.hil_failure.empty()) run.fail("no FW_STATUS answered the START in the cycle of t = 0");
      break;
    }
    run.step_and_publish(fw_lost);
    run.server.tick();
  }
  // Lockstep has no nominal period (each cycle waits for the firmware's answer): an interval's deviation
  // is from the run's median interval.
  const double median_us = percentiles(sync_intervals_us).p50;
  std::vector<double> deviation_from_median_us;
  for (double c : sync_intervals_us) deviation_from_median_us.push_back(std::fabs(c - median_us));
  run.end_report(t_begin, sync_intervals_us, deviation_from_median_us);
}

}  // namespace trunk::sim
