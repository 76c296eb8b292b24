#pragma once
// Desired hip angle of the transition (model.md, "Hip trajectory and controller"):
//
//   θd(t) = 0                                  t < 0
//   θd(t) = θmax/2 − (θmax/2)·cos(π·t/Ts)      0 ≤ t ≤ Ts
//   θd(t) = θmax                               t > Ts
//   θ̇d(t) = (θmax/2)·(π/Ts)·sin(π·t/Ts) on [0, Ts], 0 elsewhere
//
// θ in rad, t = time since the transition start in integer µs, Ts in s (rounded to whole µs, see
// duration_us.hpp). The angle is evaluated as θmax·sin²(π·t/(2·Ts)), the same function without the
// cancellation of 1 − cos near t = 0. The sample is exactly 0 for t ≤ 0 and exactly θmax for t ≥ Ts.
//
// Preconditions, checked on every call (no UB, no exception): θmax finite, Ts finite and
// 1 µs ≤ Ts ≤ kDurationMax_s, and a finite result. Otherwise the sample is
// {0 rad, 0 rad/s, valid = false}.

#include <cstdint>

#include "controllers/article_constants.hpp"

namespace trunk::fw {

class HipTrajectory {
 public:
  struct Config {
    float theta_max_rad = static_cast<float>(kThetaMax_rad);
  };

  struct Sample {
    float angle_rad = 0.0f;
    float velocity_rad_s = 0.0f;
    bool valid = true;  // false: Ts or θmax unusable, angle and velocity are 0
  };

  HipTrajectory() = default;
  explicit HipTrajectory(const Config& config) : config_(config) {}

  Sample sample(int64_t t_us, float ts_s) const;

  const Config& config() const { return config_; }

 private:
  Config config_{};
};

}  // namespace trunk::fw
