#include "hil/hil_run.hpp"

#include <cmath>

#include "hil/firmware_status_names.hpp"
#include "hil/stop_signal.hpp"
#include "trunk_can.h"

namespace trunk::sim {

HilRun::HilRun(const TwinOptions& o, fw::LinuxClock& c, ObservingPort& port, BusObserver& obs, LcmLink* lcm,
               SimControlServer& srv, TwinCycle& t)
    : opt(o), clock(c), observer(obs), server(srv), tc(t), port_(port), lcm_(lcm) {
  report.mode = opt.mode;
  report.time_scale = opt.mode == HilMode::Realtime ? opt.time_scale : 1.0;
  report.model = tc.twin().config().robot.trunk.name;
  report.twin = tc.twin().config();
  observer = BusObserver{};
  lcm_at_begin_ = lcm_ ? lcm_->counters() : LcmLinkCounters{};
}

bool HilRun::stopping() const { return stop_signalled() || server.stop_requested(); }

void HilRun::drain() {
  fw::CanFrame f{};
  while (receive(f)) {
  }
}

void HilRun::wait_until(int64_t deadline_us, bool until_commands) {
  while (!stopping() && !(until_commands && tc.commands_complete())) {
    const int64_t t = now();
    if (t >= deadline_us) break;
    server.wait_io(deadline_us - t);
    tc.poll();
  }
}

void HilRun::send_turn() {
  turns_sent_ = port_.turns();
  fw::CanFrame turn{};
  turn.id = fw::kLockstepTurnId;
  (void)port_.send(turn);
}

bool HilRun::wait_turn(int64_t deadline_us) {
  for (;;) {
    tc.poll();  // the commands before the turn, and the turn itself (counted by the port)
    if (port_.turns() > turns_sent_) return true;
    const int64_t t = now();
    if (stopping() || t >= deadline_us) return false;
    server.wait_io(deadline_us - t);
  }
}

void HilRun::send_sync(int64_t t_sync_us) {
  observer.end_cycle();
  observer.begin_cycle(t_sync_us);
  tc.send_cycle_frames();
}

void HilRun::step_and_publish(bool& fw_lost) {
  check_drive(fw_lost);
  tc.step();
  publish_state();
}

void HilRun::publish_state() {
  if (!lcm_ || tc.cycle() % opt.lcm_decimate != 0) return;
  const char* phase = tc.finished() ? "finished" : (tc.twin().time_s() < 0.0 ? "settling" : "running");
  lcm_->publish(make_twin_state(tc.twin(), tc.nodes(), observer.last_hip_torque_cmd_Nm(), phase));
}

void HilRun::fail(const std::string& why) {
  if (report.hil_ok) {
    report.hil_ok = false;
    report.hil_failure = why;
  }
}

std::string HilRun::t_text() const { return "t = " + fixed_text(tc.twin().time_s()) + " s"; }

bool HilRun::check_start_params() {
  const HostStart& s = observer.start();
  if (std::fabs(s.ts_s - tc.twin().config().ts_s) > 5e-4) {
    fail("the host's START has Ts = " + fixed_text(s.ts_s) + " s, the twin runs Ts = " +
         fixed_text(tc.twin().config().ts_s) + " s (the support is removed at the twin's Ts)");
    return false;
  }
  return true;
}

int HilRun::check_start_answer(bool allow_pending) {
  if (!observer.status_after_start()) return 0;
  const uint8_t state = observer.fw_state();
  const uint8_t result = observer.fw_cmd_result();
  if (result != TRUNK_CAN_FW_STATUS_CMD_RESULT_ACCEPTED_CHOICE) {
    fail(std::string("the firmware refused the START: ") + cmd_result_name(result));
    return -1;
  }
  if (allow_pending && state == TRUNK_CAN_FW_STATUS_STATE_IDLE_CHOICE) return 1;
  if (state != TRUNK_CAN_FW_STATUS_STATE_RUNNING_CHOICE) {
    fail(std::string("the firmware accepted the START but is ") + fw_state_name(state) +
         " at the cycle of t = 0 (the START and the SYNC crossed: not in lockstep)");
    return -1;
  }
  return 1;
}

void HilRun::check_drive(bool& fw_lost) {
  if (fw_lost || tc.nodes().hip_state() != DriveState::CommandTimeout) return;
  fw_lost = true;
  report.drive_zero_torque_t_s = tc.twin().time_s();
  if (opt.lockstep_turns) return;  // behind the fault gateway a lost command is the fault's effect: a result
  fail("firmware lost: no HIP_CMD for " + std::to_string(opt.drive_timeout_cycles) +
       " cycles, the hip drive applies zero torque from " + t_text());
  server.status("failed", report.hil_failure);
}

void HilRun::end_report(int64_t t_begin_us, const std::vector<double>& sync_intervals_us,
                        const std::vector<double>& sync_interval_deviations_us) {
  HilReport& r = report;
  observer.end_cycle();
  r.run = tc.twin().result();
  r.cycles = tc.cycle();
  r.wall_s = static_cast<double>(now() - t_begin_us) * 1e-6;
  r.late_frames = observer.late_frames();
  r.missing_frames = observer.missing_frames();
  r.sync_interval_us = percentiles(sync_intervals_us);
  r.sync_interval_deviation_us = percentiles(sync_interval_deviations_us);
  r.response_us = percentiles(observer.response_us());
  r.fw_state_seen = observer.fw_status_seen() ? fw_state_name(observer.fw_state()) : "";
  r.fw_faults_seen = observer.fw_fault_flags();
  r.hb_fw_fault_seen = observer.hb_fw_fault();
  r.bus_frames_rx = observer.frames();
  r.bus_errors = port_.bus_errors();
  r.nodes = tc.nodes().counters();
  if (lcm_) {
    r.lcm_states_published = lcm_->counters().states_published - lcm_at_begin_.states_published;
    r.lcm_publish_failures = lcm_->counters().publish_failures - lcm_at_begin_.publish_failures;
  }
  if (r.stopped) fail("stopped before the end of the run");
}

}  // namespace trunk::sim
