#pragma once
// String-tension loop: PI with feed-forward, commanding the winch's tension set-point.
//
// The tension sensor's reading of cycle k reflects the command of cycle k−1, so the error compares
// the measurement with the PREVIOUS cycle's set-point, itself clamped to what can be commanded:
//
//   r(k)   = clamp(sp(k−1), command_min_N, command_max_N)                  [N]
//   e(k)   = r(k) − meas(k)                                                [N]
//   I(k)   = I(k−1) + ki·e(k)·dt        (skipped when it would drive a saturated command further)
//   u(k)   = sp(k) + kp·e(k) + I(k)                                        [N]
//   cmd(k) = clamp(u(k), command_min_N, command_max_N)
//   saturated = the clamp acted or the integration was dropped (the loop is at a limit)
//
// kp dimensionless, ki in 1/s, dt in s, I kept in N. Anti-windup by conditional integration: the
// step's integration is dropped if the command is saturated high and e > 0, or saturated low and
// e < 0 (the integrator still unwinds when e points back into range).
// With an ideal winch (meas(k) = cmd(k−1)) and set-points inside the command range, e ≡ 0 and
// cmd(k) = sp(k) exactly: the article's ideal stiffness switch is reproduced; with a lagging winch
// the PI removes the steady-state error.
//
// Unusable input (a non-finite set-point, measurement or dt, or dt ≤ 0): the previous command is
// held, invalid = true, and the loop's state is unchanged. Invalid config (non-finite or negative
// gains, non-finite bounds, min > max): command 0 N, invalid = true on every step; see valid().

#include "controllers/article_constants.hpp"

namespace trunk::fw {

class TensionLoop {
 public:
  struct Config {
    float kp = 0.5f;                                             // 1
    float ki_per_s = 20.0f;                                      // 1/s
    float command_min_N = 0.0f;                                  // N
    float command_max_N = static_cast<float>(kTensionMax_N);     // N
  };

  struct Inputs {
    float setpoint_N = 0.0f;  // sp(k)
    float measured_N = 0.0f;  // meas(k), tension sensor
    float dt_s = 0.0f;        // time since the previous step
  };

  struct Outputs {
    float command_N = 0.0f;   // cmd(k), to the winch
    bool saturated = false;   // at a limit: clamp acted or integration dropped
    bool invalid = false;     // input or config unusable (see above)
    float error_N = 0.0f;     // e(k), for logging
    float integral_N = 0.0f;  // I(k), for logging
  };

  TensionLoop() : TensionLoop(Config{}) {}
  explicit TensionLoop(const Config& config);

  static bool config_valid(const Config& config);

  // Starts a new run as if the winch had been commanded initial_setpoint_N and reached it:
  // sp(−1) = cmd(−1) = the clamped value, I = 0. A non-finite value resets to command_min_N and
  // returns false.
  bool reset(float initial_setpoint_N);

  Outputs step(const Inputs& in);

  bool valid() const { return valid_; }
  const Config& config() const { return config_; }
  float integral_N() const { return integral_N_; }
  float last_command_N() const { return last_command_N_; }

 private:
  float clamp_command(float value_N) const;

  Config config_{};
  bool valid_ = false;
  float previous_setpoint_N_ = 0.0f;
  float last_command_N_ = 0.0f;
  float integral_N_ = 0.0f;
};

}  // namespace trunk::fw
