#include "controllers/tension_loop.hpp"

#include <cmath>

namespace trunk::fw {

bool TensionLoop::config_valid(const Config& c) {
  return std::isfinite(c.kp) && c.kp >= 0.0f && std::isfinite(c.ki_per_s) && c.ki_per_s >= 0.0f &&
         std::isfinite(c.command_min_N) && std::isfinite(c.command_max_N) &&
         c.command_min_N <= c.command_max_N;
}

TensionLoop::TensionLoop(const Config& config) : config_(config), valid_(config_valid(config)) {
  reset(config_.command_min_N);
}

float TensionLoop::clamp_command(float value_N) const {
  if (value_N < config_.command_min_N) {
    return config_.command_min_N;
  }
  if (value_N > config_.command_max_N) {
    return config_.command_max_N;
  }
  return value_N;
}

bool TensionLoop::reset(float initial_setpoint_N) {
  integral_N_ = 0.0f;
  if (!valid_) {
    previous_setpoint_N_ = 0.0f;
    last_command_N_ = 0.0f;
    return false;
  }
  const bool ok = std::isfinite(initial_setpoint_N);
  const float start_N = ok ? clamp_command(initial_setpoint_N) : config_.command_min_N;
  previous_setpoint_N_ = start_N;
  last_command_N_ = start_N;
  return ok;
}

TensionLoop::Outputs TensionLoop::step(const Inputs& in) {
  Outputs out;
  if (!valid_) {
    out.invalid = true;  // command 0 N
    return out;
  }
  const bool inputs_ok = std::isfinite(in.setpoint_N) && std::isfinite(in.measured_N) &&
                         std::isfinite(in.dt_s) && in.dt_s > 0.0f;
  if (!inputs_ok) {
    out.command_N = last_command_N_;
    out.invalid = true;
    out.integral_N = integral_N_;
    return out;
  }

  const float error_N = clamp_command(previous_setpoint_N_) - in.measured_N;
  const float feedforward_N = in.setpoint_N + config_.kp * error_N;
  const float integral_candidate_N = integral_N_ + config_.ki_per_s * error_N * in.dt_s;
  float command_N = feedforward_N + integral_candidate_N;
  float integral_N = integral_candidate_N;
  const bool drives_high = command_N > config_.command_max_N && error_N > 0.0f;
  const bool drives_low = command_N < config_.command_min_N && error_N < 0.0f;
  const bool integration_dropped = drives_high || drives_low;
  if (integration_dropped) {
    integral_N = integral_N_;  // anti-windup: drop this step's integration
    command_N = feedforward_N + integral_N;
  }
  // Overflow to ±inf (absurd measurement) is caught here and held like any unusable input.
  if (!std::isfinite(command_N) || !std::isfinite(integral_N)) {
    out.command_N = last_command_N_;
    out.invalid = true;
    out.integral_N = integral_N_;
    return out;
  }
  const float clamped_N = clamp_command(command_N);

  integral_N_ = integral_N;
  previous_setpoint_N_ = in.setpoint_N;
  last_command_N_ = clamped_N;

  out.command_N = clamped_N;
  out.saturated = clamped_N != command_N || integration_dropped;
  out.error_N = error_N;
  out.integral_N = integral_N;
  return out;
}

}  // namespace trunk::fw
