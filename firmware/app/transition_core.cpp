#include "app/transition_core.hpp"

#include <cmath>

#include "controllers/duration_us.hpp"

namespace trunk::fw {

namespace {
constexpr float kUsToS = 1.0e-6f;

HipPdController::Config return_pd_config(const FirmwareConfig& c) {
  HipPdController::Config pd = c.hip_pd;
  const float limit = c.fault_reaction.return_torque_limit_Nm;
  if (!(pd.torque_limit_Nm > 0.0f) || pd.torque_limit_Nm > limit) pd.torque_limit_Nm = limit;
  return pd;
}
}  // namespace

TransitionCore::TransitionCore(const FirmwareConfig& config)
    : config_(config),
      watchdog_(config.watchdog),
      trajectory_(config.trajectory),
      hip_pd_(config.hip_pd),
      return_pd_(return_pd_config(config)),
      tension_loop_(config.tension_loop),
      monitor_(config.monitor),
      reaction_(config.fault_reaction) {}

FaultPhase TransitionCore::phase_of_last_cycle() const {
  switch (last_state_) {
    case NodeState::Running: {
      int64_t ts_us = 0;
      duration_to_us(sm_.params().ts_s, ts_us);
      return last_t_us_ < ts_us ? FaultPhase::Swing : FaultPhase::AfterSwing;
    }
    case NodeState::Hold:
    case NodeState::Done: return FaultPhase::Upright;
    default: return FaultPhase::Idle;
  }
}

TransitionCore::InitResult TransitionCore::init() {
  InitResult result;
  if (initialized_) return result;
  initialized_ = true;
  result.config_error = check_config(config_, result.calibration_status);
  if (result.config_error == ConfigError::None) {
    calibration_.set(config_.calibration_tension_N, config_.calibration_stiffness_Nm_per_rad,
                     config_.calibration_points);
    const FaultFlags before_init = sm_.fault_flags();  // e.g. a drive that reported a fault already
    sm_ = TransitionStateMachine(config_);
    sm_.boot(before_init);
  } else {
    sm_.boot(kFaultConfigInvalid);
  }
  float tension_N = 0.0f;
  calibration_.tension_for_stiffness(sm_.params().k_high, tension_N);
  tension_loop_.reset(tension_N);
  return result;
}

CmdResult TransitionCore::start(const TransitionStateMachine::Params& params) {
  return sm_.start(params, watchdog_.inputs_live());
}

CmdResult TransitionCore::reset_faults() {
  const CmdResult result = sm_.reset_faults();
  if (result == CmdResult::Accepted) {
    watchdog_.reset();
    monitor_.reset();
    reaction_.reset();
  }
  return result;
}

Commands TransitionCore::step(const SensorSnapshot& sensors) {
  Commands out;
  // 1. Watchdogs.
  if (initialized_) {
    const Watchdog::Outputs wd = watchdog_.step(sensors.arrived);
    if (wd.timed_out != 0u) out.new_faults = sm_.raise_faults(wd.timed_out);
  }

  // 2. The state machine.
  sm_.on_cycle(sensors.sync_after_start);
  NodeState state = sm_.state();
  const TransitionStateMachine::Params& params = sm_.params();
  if (state == NodeState::Running && sm_.t_us() == 0) schedule_ = StiffnessSchedule(params);
  float theta_d_rad = 0.0f;
  if (state == NodeState::Running || state == NodeState::Hold) {
    theta_d_rad = trajectory_.sample(sm_.t_us(), params.ts_s).angle_rad;
  } else if (state == NodeState::Done) {
    theta_d_rad = trajectory_.config().theta_max_rad;
  }

  // 1b. Plausibility of this cycle's readings against the previous cycle's commands.
  // In Fault, a graded reaction that still controls the hip has its readings watched.
  const bool reaction_controls_hip =
      state == NodeState::Fault && reaction_.config().graded && !hip_loop_lost(sm_.fault_flags());
  FaultMonitor::Inputs mi;
  mi.watching = state != NodeState::Boot && (state != NodeState::Fault || reaction_controls_hip);
  mi.dt_s = static_cast<float>(config_.control_period_us) * kUsToS;
  mi.hip_fresh = sensors.arrived.hip_fb_seen;
  mi.hip_angle_rad = sensors.hip_angle_rad;
  mi.hip_velocity_rad_s = sensors.hip_velocity_rad_s;
  mi.hip_angle_invalid = sensors.hip_angle_invalid;
  mi.hip_torque_measured_Nm = sensors.hip_torque_measured_Nm;
  mi.last_hip_enable = have_last_ && last_hip_enable_;
  mi.last_hip_torque_Nm = last_hip_torque_Nm_;
  mi.winch_fresh = sensors.arrived.winch_fb_seen;
  mi.tension_N = sensors.tension_N;
  mi.last_loop_closed = have_last_ && last_loop_closed_;
  mi.last_tension_setpoint_N = last_tension_setpoint_N_;
  mi.last_tension_command_N = last_tension_command_N_;
  mi.drive_command_timeout = sensors.drive_command_timeout;
  mi.winch_command_timeout = sensors.winch_command_timeout;
  const bool finite_inputs = std::isfinite(sensors.tension_N) && std::isfinite(sensors.hip_torque_measured_Nm);
  const FaultMonitor::Outputs mo = monitor_.step(mi);
  FaultFlags detected = mo.detected;
  if (!finite_inputs && mi.watching) detected = static_cast<FaultFlags>(detected | kFaultSensorNonFinite);
  if (initialized_ && detected != 0u) {
    out.new_faults = static_cast<FaultFlags>(out.new_faults | sm_.raise_faults(detected));
    state = sm_.state();
  }

  // 3. Set-points.
  FaultReaction::Outputs reaction{};
  if (state == NodeState::Fault) {
    if (!reaction_.active()) {  // the fault's first cycle (whether it came in an earlier cycle or in this one)
      reaction_.begin(phase_of_last_cycle(), last_t_us_, last_hip_angle_rad_, trajectory_.config().theta_max_rad);
    }
    const float hip_error_rad = mo.hip_usable && have_last_ ? mo.hip_angle_rad - last_theta_d_rad_ : FaultReaction::kNoReading;
    reaction = reaction_.step(sm_.fault_flags(), config_.control_period_us, hip_error_rad);
  }
  out.reaction = reaction.kind;
  const bool safe = state == NodeState::Fault || state == NodeState::Boot;
  const bool controlling = !safe || reaction.hip_controlled;
  out.theta_d_rad = safe ? 0.0f : theta_d_rad;
  out.stiffness_setpoint_Nm_per_rad = params.k_high;
  if (state == NodeState::Running || state == NodeState::Hold) {
    out.stiffness_setpoint_Nm_per_rad = schedule_.stiffness_at(sm_.t_us());
  }
  if (reaction.hip_controlled) {
    out.theta_d_rad = reaction.theta_d_rad;
    if (reaction.finish_clock) {  // the started run's schedules, on the run's clock
      out.theta_d_rad = trajectory_.sample(reaction.finish_t_us, params.ts_s).angle_rad;
      out.stiffness_setpoint_Nm_per_rad = schedule_.stiffness_at(reaction.finish_t_us);
    }
  }

  // 4. Controllers.
  out.hip_enable = controlling;
  out.hip_quick_stop = reaction.quick_stop;
  if (controlling && !mo.hip_usable && have_last_ && last_hip_enable_) {
    out.hip_torque_Nm = last_hip_torque_Nm_;  // degrade: hold, never a stale or implausible reading
    out.hip_held = true;
  } else if (controlling) {
    HipPdController::Inputs in;
    in.angle_rad = mo.hip_angle_rad;
    in.velocity_rad_s = mo.hip_velocity_rad_s;
    in.target_angle_rad = out.theta_d_rad;
    const HipPdController& pd_law = reaction.torque_limit_Nm > 0.0f ? return_pd_ : hip_pd_;
    const HipPdController::Outputs pd = pd_law.step(in);
    out.hip_torque_Nm = pd.torque_Nm;
    out.hip_torque_saturated = pd.saturated;
    out.hip_pd_invalid = pd.invalid;
  }
  out.tension_lookup_clamped = calibration_.tension_for_stiffness(out.stiffness_setpoint_Nm_per_rad,
                                                                  out.tension_setpoint_N) != CalibrationStatus::Ok;
  out.winch_tension_N = out.tension_setpoint_N;
  const bool loop_closed = !safe && sensors.tension_measured;
  if (!loop_closed) {
    tension_loop_.reset(out.tension_setpoint_N);
  } else if (!sensors.arrived.winch_fb_seen && have_last_ && last_loop_closed_) {
    out.winch_tension_N = last_tension_command_N_;  // degrade: no fresh tension, hold the command
  } else {
    TensionLoop::Inputs in;
    in.setpoint_N = out.tension_setpoint_N;
    in.measured_N = sensors.tension_N;
    in.dt_s = static_cast<float>(config_.control_period_us) * kUsToS;
    const TensionLoop::Outputs loop = tension_loop_.step(in);
    out.winch_tension_N = loop.command_N;
    out.tension_saturated = loop.saturated;
  }
  if (state != NodeState::Fault) {
    last_state_ = state;
    last_t_us_ = sm_.t_us();
  }
  if (mo.hip_usable) last_hip_angle_rad_ = mo.hip_angle_rad;
  last_reaction_ = reaction.kind;
  have_last_ = true;
  last_hip_enable_ = out.hip_enable;
  last_theta_d_rad_ = out.theta_d_rad;
  last_hip_torque_Nm_ = out.hip_torque_Nm;
  last_loop_closed_ = loop_closed;
  last_tension_setpoint_N_ = out.tension_setpoint_N;
  last_tension_command_N_ = out.winch_tension_N;
  return out;
}

}  // namespace trunk::fw
