#include "app/transition_state_machine.hpp"

#include <cmath>

#include "controllers/duration_us.hpp"

namespace trunk::fw {

namespace {
constexpr int64_t kBlendEnd = kBlendEnd_Ts;  // the schedule ends at 8·Ts

// Relative slack at the range limits: a limit value sent on the bus (e.g. Ts raw 60000 × 0.001)
// decodes in float to a hair above it (60.0000038 s). Far below the wire's resolution (1 ms,
// 0.1 N·m/rad), so no value the host can actually send beyond a limit gets in.
constexpr float kLimitSlack = 1.0e-6f;

bool finite_nonneg(float x) { return std::isfinite(x) && x >= 0.0f; }

// The stiffness range of the configured table (calibration_points checked by the caller).
float table_k_min(const FirmwareConfig& c) { return c.calibration_stiffness_Nm_per_rad[0]; }
float table_k_max(const FirmwareConfig& c) { return c.calibration_stiffness_Nm_per_rad[c.calibration_points - 1]; }

// x in [lo, hi] up to the slack; then x is put exactly inside (it differs by rounding only).
bool accept_in_range(float& x, float lo, float hi) {
  if (x < lo - std::fabs(lo) * kLimitSlack || x > hi + std::fabs(hi) * kLimitSlack) return false;
  x = x < lo ? lo : (x > hi ? hi : x);
  return true;
}
}  // namespace

const char* to_string(NodeState state) {
  switch (state) {
    case NodeState::Boot: return "Boot";
    case NodeState::Idle: return "Idle";
    case NodeState::Running: return "Running";
    case NodeState::Hold: return "Hold";
    case NodeState::Done: return "Done";
    case NodeState::Fault: return "Fault";
  }
  return "?";
}

const char* to_string(CmdResult result) {
  switch (result) {
    case CmdResult::Accepted: return "Accepted";
    case CmdResult::TsOutOfRange: return "TsOutOfRange";
    case CmdResult::KLowOutOfRange: return "KLowOutOfRange";
    case CmdResult::KHighOutOfRange: return "KHighOutOfRange";
    case CmdResult::NotFinite: return "NotFinite";
    case CmdResult::WrongState: return "WrongState";
    case CmdResult::UnknownCommand: return "UnknownCommand";
    case CmdResult::TooFast: return "TooFast";
    case CmdResult::NotArmed: return "NotArmed";
    case CmdResult::AuthFailed: return "AuthFailed";
    case CmdResult::AuthStale: return "AuthStale";
    case CmdResult::AuthMissing: return "AuthMissing";
    case CmdResult::AuthLockedOut: return "AuthLockedOut";
  }
  return "?";
}

bool TransitionStateMachine::config_valid(const FirmwareConfig& c) {
  if (c.calibration_points < 2 || c.calibration_points > CalibrationTable::kMaxPoints) return false;
  const float k_min = table_k_min(c);
  const float k_max = table_k_max(c);
  int64_t us = 0;
  return c.control_period_us > 0 && duration_to_us(c.hold_s, us) && finite_nonneg(c.ts_min_s) &&
         c.ts_min_s > 0.0f && duration_to_us(c.ts_max_s, us) && c.ts_min_s <= c.ts_max_s && finite_nonneg(k_min) &&
         std::isfinite(k_max) && k_min <= k_max && std::isfinite(c.k_high_default_Nm_per_rad) &&
         c.k_high_default_Nm_per_rad >= k_min && c.k_high_default_Nm_per_rad <= k_max;
}

TransitionStateMachine::TransitionStateMachine(const FirmwareConfig& config)
    : control_period_us_(config.control_period_us),
      ts_min_s_(config.ts_min_s),
      ts_max_s_(config.ts_max_s),
      config_ok_(config_valid(config)) {
  if (config_ok_) {
    k_min_Nm_per_rad_ = table_k_min(config);
    k_max_Nm_per_rad_ = table_k_max(config);
    duration_to_us(config.hold_s, hold_us_);
    params_ = Params{config.k_high_default_Nm_per_rad, config.k_high_default_Nm_per_rad, 1.0f};
  }
}

void TransitionStateMachine::boot(FaultFlags config_faults) {
  if (state_ != NodeState::Boot) return;
  if (!config_ok_) config_faults = static_cast<FaultFlags>(config_faults | kFaultConfigInvalid);
  if (config_faults != 0u) {
    raise_faults(config_faults);
  } else {
    state_ = NodeState::Idle;
  }
}

CmdResult TransitionStateMachine::start(const Params& p, bool inputs_live) {
  if (state_ != NodeState::Idle || start_pending_ || !inputs_live) return CmdResult::WrongState;
  if (!std::isfinite(p.k_low) || !std::isfinite(p.k_high) || !std::isfinite(p.ts_s)) return CmdResult::NotFinite;
  Params accepted = p;
  if (!accept_in_range(accepted.ts_s, ts_min_s_, ts_max_s_)) return CmdResult::TsOutOfRange;
  if (!accept_in_range(accepted.k_low, k_min_Nm_per_rad_, k_max_Nm_per_rad_)) {
    return CmdResult::KLowOutOfRange;
  }
  if (!accept_in_range(accepted.k_high, k_min_Nm_per_rad_, k_max_Nm_per_rad_)) {
    return CmdResult::KHighOutOfRange;
  }
  pending_params_ = accepted;
  start_pending_ = true;
  return CmdResult::Accepted;
}

CmdResult TransitionStateMachine::reset_faults() {
  if (state_ != NodeState::Fault && state_ != NodeState::Done) return CmdResult::WrongState;
  if ((faults_ & kFaultsNotResettable) != 0u) return CmdResult::WrongState;
  faults_ = 0;
  state_ = NodeState::Idle;
  t_us_ = 0;
  return CmdResult::Accepted;
}

FaultFlags TransitionStateMachine::raise_faults(FaultFlags flags) {
  const FaultFlags fresh = static_cast<FaultFlags>(flags & ~faults_);
  if (flags == 0u) return 0u;
  faults_ = static_cast<FaultFlags>(faults_ | flags);
  state_ = NodeState::Fault;
  start_pending_ = false;
  return fresh;
}

void TransitionStateMachine::on_cycle(bool sync_after_start) {
  if (state_ == NodeState::Idle && start_pending_ && sync_after_start) {
    params_ = pending_params_;
    start_pending_ = false;
    int64_t ts_us = 0;
    duration_to_us(params_.ts_s, ts_us);  // validated in start()
    running_end_us_ = kBlendEnd * ts_us;
    hold_end_us_ = running_end_us_ + hold_us_;
    t_us_ = 0;
    state_ = NodeState::Running;
    update_phase();  // hold = 0 and a zero-length run are impossible (Ts ≥ ts_min > 0), but be exact
    return;
  }
  if (state_ == NodeState::Running || state_ == NodeState::Hold || state_ == NodeState::Done) {
    t_us_ += control_period_us_;
    update_phase();
  }
}

void TransitionStateMachine::update_phase() {
  if (t_us_ >= hold_end_us_) {
    state_ = NodeState::Done;
  } else if (t_us_ >= running_end_us_) {
    state_ = NodeState::Hold;
  } else {
    state_ = NodeState::Running;
  }
}

}  // namespace trunk::fw
