// One HIL run's shared pieces, for the two runners (lockstep_runner.hpp, realtime_runner.hpp): the bus,
// the twin's nodes, sim control, the report being filled, and the steps of a cycle written once —
// wait (for a time, or for the cycle's commands), SYNC, step and publish — plus the START's checks.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "hal/linux_clock.hpp"
#include "hil/bus_observer.hpp"
#include "hil/hil_report.hpp"
#include "hil/lcm_link.hpp"
#include "hil/observing_port.hpp"
#include "hil/sim_control_server.hpp"
#include "hil/twin_options.hpp"
#include "sil/twin_cycle.hpp"

namespace trunk::sim {

class HilRun {
 public:
  // Starts the report of a run of `tc`; every reference outlives the run. lcm: null without LCM.
  HilRun(const TwinOptions& opt, fw::LinuxClock& clock, ObservingPort& port, BusObserver& observer, LcmLink* lcm,
         SimControlServer& server, TwinCycle& tc);

  const TwinOptions& opt;
  fw::LinuxClock& clock;
  BusObserver& observer;
  SimControlServer& server;
  TwinCycle& tc;
  HilReport report;

  int64_t now() const { return static_cast<int64_t>(clock.now_us()); }
  bool stopping() const;  // signalled, or a sim-control STOP

  // ---- The cycle ----
  // Reads and drops what is on the bus (right before the first SYNC: no answer to it).
  void drain();
  // One frame from the bus, observed but not given to the nodes; false if none is waiting.
  bool receive(fw::CanFrame& frame) { return port_.receive(frame) == fw::CanStatus::Ok; }
  // Polls the nodes until now() >= deadline_us, the process stops, or (until_commands) the cycle's
  // HIP_CMD and WINCH_CMD have both arrived.
  void wait_until(int64_t deadline_us, bool until_commands);
  // Lockstep turns: sends the turn after the cycle's frames; waits until it comes back (true) or the
  // deadline (false).
  void send_turn();
  bool wait_turn(int64_t deadline_us);
  // Closes the observer's cycle and opens the next at t_sync_us; sends SYNC and the sensor frames.
  void send_sync(int64_t t_sync_us);
  // The drive's timeout check, the twin's physics over the cycle, the ground truth on LCM.
  void step_and_publish(bool& fw_lost);

  // ---- Checks and the report ----
  void fail(const std::string& why);  // records the first reason the session did not go as planned
  // The START's parameters against the twin's (false: recorded as a failure).
  bool check_start_params();
  // The firmware's answer to the START: 1 = started, 0 = not answered yet, -1 = refused / not started
  // (failure recorded). allow_pending: real time, where the firmware may answer (Idle, start pending)
  // before the SYNC that starts it; in lockstep its answer comes in the cycle of t = 0 and must say Running.
  int check_start_answer(bool allow_pending);
  // Fills the report's totals at the end of the run.
  void end_report(int64_t t_begin_us, const std::vector<double>& sync_intervals_us,
                  const std::vector<double>& sync_interval_deviations_us);
  std::string t_text() const;  // "t = 0.123 s", the twin's time

 private:
  void check_drive(bool& fw_lost);
  void publish_state();

  ObservingPort& port_;
  LcmLink* lcm_;
  LcmLinkCounters lcm_at_begin_;  // the link's counters when this run began
  uint64_t turns_sent_ = 0;       // the port's turn count when the last turn went out
};

}  // namespace trunk::sim
