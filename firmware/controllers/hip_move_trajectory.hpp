#pragma once
// A planned hip move from one angle to another at bounded speed (the fault reaction's return to four
// legs, fault_reaction.hpp):
//
//   θd(t) = θ0 + (θ1 − θ0)·sin²(π·t/(2·T))   0 ≤ t ≤ T;   θ1 after;   θ0 before
//   θ̇d(t) = (θ1 − θ0)·(π/(2·T))·sin(π·t/T)
//   T = max(min_duration_s, π·|θ1 − θ0| / (2·peak_speed_rad_s))
//
// The cosine profile starts and ends at rest and its peak speed is π·|θ1 − θ0|/(2·T) ≤ peak_speed:
// with the PD's torque limit, the move is slow enough that the drive does not saturate on it.
// θ in rad, t in µs since the move began.
//
// Preconditions, checked by plan() (no UB, no exception): θ0, θ1 finite, peak_speed > 0 finite,
// min_duration ≥ 0 finite, T ≤ kDurationMax_s. Otherwise the plan is invalid and sample() holds θ0.

#include <cstdint>

namespace trunk::fw {

class HipMoveTrajectory {
 public:
  struct Config {
    float peak_speed_rad_s = 1.0f;  // the profile's fastest point
    float min_duration_s = 0.5f;    // a short move still takes this long
  };

  struct Sample {
    float angle_rad = 0.0f;
    float velocity_rad_s = 0.0f;
  };

  HipMoveTrajectory() = default;
  explicit HipMoveTrajectory(const Config& config) : config_(config) {}

  static bool config_valid(const Config& config);

  // Plans the move θ0 -> θ1; false (and the move holds θ0) if an input is unusable.
  bool plan(float from_rad, float to_rad);
  Sample sample(int64_t t_us) const;

  int64_t duration_us() const { return duration_us_; }
  bool valid() const { return valid_; }
  const Config& config() const { return config_; }

 private:
  Config config_{};
  float from_rad_ = 0.0f;
  float to_rad_ = 0.0f;
  int64_t duration_us_ = 0;
  bool valid_ = false;
};

}  // namespace trunk::fw
