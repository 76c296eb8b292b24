#pragma once
// Seconds (float, as the host sends them) -> the firmware's integer microsecond time base.
// Every schedule boundary (Ts, 5·Ts, 8·Ts) is an exact integer multiple of the rounded duration, so
// the trajectory, the stiffness schedule and the state machine agree on the same microsecond.

#include <cmath>
#include <cstdint>

namespace trunk::fw {

// Longest duration the controllers accept (1e6 s, ~11.6 days): keeps 8·Ts far from int64 overflow.
inline constexpr float kDurationMax_s = 1.0e6f;

// Rounds duration_s to the nearest whole microsecond. Returns false and leaves duration_us_out
// untouched if duration_s is not finite, negative or above kDurationMax_s.
inline bool duration_to_us(float duration_s, int64_t& duration_us_out) {
  if (!std::isfinite(duration_s) || duration_s < 0.0f || duration_s > kDurationMax_s) {
    return false;
  }
  duration_us_out = static_cast<int64_t>(std::llround(duration_s * 1.0e6f));
  return true;
}

}  // namespace trunk::fw
