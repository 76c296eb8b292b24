#include "controllers/hip_trajectory.hpp"

#include <cmath>

#include "controllers/duration_us.hpp"
#include "controllers/trig.hpp"

namespace trunk::fw {

HipTrajectory::Sample HipTrajectory::sample(int64_t t_us, float ts_s) const {
  const float theta_max = config_.theta_max_rad;
  int64_t ts_us = 0;
  if (!std::isfinite(theta_max) || !duration_to_us(ts_s, ts_us) || ts_us < 1) {
    return Sample{0.0f, 0.0f, false};
  }
  if (t_us <= 0) {
    return Sample{0.0f, 0.0f, true};
  }
  if (t_us >= ts_us) {
    return Sample{theta_max, 0.0f, true};
  }
  constexpr float kPiF = static_cast<float>(kPi);
  // 0 < phase < 1; both operands are exact or within one float rounding of the integers.
  const float phase = static_cast<float>(t_us) / static_cast<float>(ts_us);
  const float half_angle = 0.5f * kPiF * phase;  // π·t/(2·Ts)
  const float s = sin_f32(half_angle);
  const float ts_eff_s = static_cast<float>(ts_us) * 1.0e-6f;
  Sample out;
  out.angle_rad = theta_max * s * s;
  out.velocity_rad_s = 0.5f * theta_max * (kPiF / ts_eff_s) * sin_f32(kPiF * phase);
  out.valid = true;
  if (!std::isfinite(out.angle_rad) || !std::isfinite(out.velocity_rad_s)) {
    return Sample{0.0f, 0.0f, false};  // only for an absurd θmax: the product overflowed
  }
  return out;
}

}  // namespace trunk::fw
