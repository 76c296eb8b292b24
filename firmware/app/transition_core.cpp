#include "app/transition_core.hpp"

namespace trunk::fw {

namespace {
constexpr float kUsToS = 1.0e-6f;
}  // namespace

TransitionCore::TransitionCore(const FirmwareConfig& config)
    : config_(config),
      watchdog_(config.watchdog),
      trajectory_(config.trajectory),
      hip_pd_(config.hip_pd),
      tension_loop_(config.tension_loop) {}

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
  if (result == CmdResult::Accepted) watchdog_.reset();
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
  const NodeState state = sm_.state();
  const TransitionStateMachine::Params& params = sm_.params();
  if (state == NodeState::Running && sm_.t_us() == 0) schedule_ = StiffnessSchedule(params);

  // 3. Set-points.
  const bool safe = state == NodeState::Fault || state == NodeState::Boot;
  out.theta_d_rad = 0.0f;
  out.stiffness_setpoint_Nm_per_rad = params.k_high;
  if (state == NodeState::Running || state == NodeState::Hold) {
    out.theta_d_rad = trajectory_.sample(sm_.t_us(), params.ts_s).angle_rad;
    out.stiffness_setpoint_Nm_per_rad = schedule_.stiffness_at(sm_.t_us());
  } else if (state == NodeState::Done) {
    out.theta_d_rad = trajectory_.config().theta_max_rad;
  }

  // 4. Controllers.
  out.hip_enable = !safe;
  if (!safe) {
    HipPdController::Inputs in;
    in.angle_rad = sensors.hip_angle_rad;
    in.velocity_rad_s = sensors.hip_velocity_rad_s;
    in.target_angle_rad = out.theta_d_rad;
    const HipPdController::Outputs pd = hip_pd_.step(in);
    out.hip_torque_Nm = pd.torque_Nm;
    out.hip_torque_saturated = pd.saturated;
    out.hip_pd_invalid = pd.invalid;
  }
  out.tension_lookup_clamped = calibration_.tension_for_stiffness(out.stiffness_setpoint_Nm_per_rad,
                                                                  out.tension_setpoint_N) != CalibrationStatus::Ok;
  out.winch_tension_N = out.tension_setpoint_N;
  if (safe || !sensors.tension_measured) {
    tension_loop_.reset(out.tension_setpoint_N);
  } else {
    TensionLoop::Inputs in;
    in.setpoint_N = out.tension_setpoint_N;
    in.measured_N = sensors.tension_N;
    in.dt_s = static_cast<float>(config_.control_period_us) * kUsToS;
    const TensionLoop::Outputs loop = tension_loop_.step(in);
    out.winch_tension_N = loop.command_N;
    out.tension_saturated = loop.saturated;
  }
  return out;
}

}  // namespace trunk::fw
