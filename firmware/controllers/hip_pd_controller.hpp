#pragma once
// Hip joint PD controller (model.md, "Hip trajectory and controller"):
//
//   τh = −K̂p·(θh − θd) − K̂d·θ̇h                  [N·m]; θ in rad, θ̇ in rad/s
//   if torque_limit_Nm > 0:  τh = clamp(τh, −limit, +limit), saturated = (the clamp acted)
//
// K̂p = 1000 N·m/rad, K̂d = 5 N·m·s/rad by default; torque_limit_Nm = 0 means no limit (the article).
// Damping acts on the hip velocity, not on the velocity error (the article's law).
//
// Not usable -> torque 0 N·m and invalid = true (a hip drive with no torque is the safe state):
// any input not finite, a gain or limit not finite, a negative limit, or a non-finite result.

#include "controllers/article_constants.hpp"

namespace trunk::fw {

class HipPdController {
 public:
  struct Config {
    float kp_Nm_per_rad = static_cast<float>(kHipKp_Nm_per_rad);
    float kd_Nms_per_rad = static_cast<float>(kHipKd_Nms_per_rad);
    float torque_limit_Nm = 0.0f;  // 0 = no limit; +inf is also no limit
  };

  struct Inputs {
    float angle_rad = 0.0f;         // θh, measured
    float velocity_rad_s = 0.0f;    // θ̇h, measured
    float target_angle_rad = 0.0f;  // θd
  };

  struct Outputs {
    float torque_Nm = 0.0f;
    bool saturated = false;  // the torque limit clipped the law's value
    bool invalid = false;    // input/config/result unusable; torque_Nm is 0
  };

  HipPdController() = default;
  explicit HipPdController(const Config& config) : config_(config) {}

  Outputs step(const Inputs& in) const;

  const Config& config() const { return config_; }

 private:
  Config config_{};
};

}  // namespace trunk::fw
