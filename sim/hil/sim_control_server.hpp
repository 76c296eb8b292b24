// The twin's side of LCM sim control: takes RESET (parameters), START and STOP on TRUNK_SIM_CONTROL and
// publishes the session's state on TRUNK_HIL_STATUS (on every change, and every kStatusPeriod_us while
// nothing changes). Without LCM (--no-lcm) it only prints the state changes on stderr.
//
// During a run (begin_run .. end_run) a STOP ends the run at the next cycle; RESET and START are refused
// and said so in the status.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "hal/linux_clock.hpp"
#include "hil/lcm_link.hpp"
#include "hil/twin_options.hpp"
#include "sil/twin_cycle.hpp"

namespace trunk::sim {

inline constexpr int64_t kStatusPeriod_us = 100000;  // TRUNK_HIL_STATUS while nothing changes

class SimControlServer {
 public:
  // lcm: null without LCM. can_fd: the CAN socket, whose frames also end wait_io(). accepts_control: the
  // twin was started with --wait-sim-control; without it every sim-control command is ignored (said once
  // in the status), STOP included: a twin nobody asked to be remote-controlled is not.
  SimControlServer(LcmLink* lcm, int can_fd, HilMode mode, const fw::LinuxClock& clock, bool accepts_control);

  // The session's state ("idle", "settling", "waiting_start", "running", "finished", "stopped",
  // "failed") and a message; printed when either changed, published always.
  void status(const std::string& state, const std::string& message = "");
  const std::string& state() const { return state_; }

  // Every cycle: sim control, and the status every kStatusPeriod_us.
  void tick();
  // Waits until the CAN socket or LCM has something, or timeout_us passed; handles sim control.
  void wait_io(int64_t timeout_us);

  // The run whose cycle and time the status reports (after end_run still, until the next begin_run).
  void begin_run(const TwinCycle& run);
  void end_run() { in_run_ = false; }
  bool stop_requested() const { return stop_requested_; }  // a STOP during the current run

  // Between runs: applies each RESET to `config` (a refused one is said in the status and changes
  // nothing) until a START. False if the process was asked to stop first.
  bool wait_for_start(TwinConfig& config);

 private:
  void handle_control();
  void publish_status();
  int64_t now() const { return static_cast<int64_t>(clock_.now_us()); }

  LcmLink* lcm_;
  int can_fd_;
  HilMode mode_;
  const fw::LinuxClock& clock_;
  const TwinCycle* run_ = nullptr;
  bool in_run_ = false;
  bool accepts_control_;
  bool told_ignored_ = false;
  bool stop_requested_ = false;
  std::optional<trunk_lcm::lcmt_sim_control> pending_reset_;
  bool pending_start_ = false;
  std::string state_, message_;
  int64_t status_sent_us_ = 0;
};

// A sim-control RESET's parameters onto `config` (NaN / "" keep the value), validated; throws
// std::invalid_argument for a config the twin cannot run.
void apply_reset(TwinConfig& config, const trunk_lcm::lcmt_sim_control& reset);
// v with `digits` decimals: the numbers of the session's status and failure messages.
std::string fixed_text(double v, int digits = 3);

// Ts must be a multiple of HOST_CMD's 1 ms resolution (the host's START carries it); throws otherwise.
void check_ts_grid(const TwinConfig& config);

}  // namespace trunk::sim
