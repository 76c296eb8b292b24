#pragma once
// Trunk-joint stiffness schedule Kp(t) that the string-tension switch must achieve (model.md,
// "Trunk stiffness schedule"):
//
//   Kp(t) = K_high                                                    t < 0
//   Kp(t) = K_low                                                     0 ≤ t < 5·Ts
//   Kp(t) = K_low + (K_high − K_low)·(1 − cos(π·(t − 5·Ts)/(3·Ts)))/2   5·Ts ≤ t ≤ 8·Ts
//   Kp(t) = K_high                                                    t > 8·Ts
//
// K in N·m/rad, t = time since the transition start in integer µs, Ts in s rounded once to whole
// µs (duration_us.hpp), so 5·Ts and 8·Ts are exact integers: blend_start_us() and blend_end_us().
// The value is exactly K_low on [0, 5·Ts] and exactly K_high at t ≥ 8·Ts. The blend is evaluated as
// K_low + (K_high − K_low)·sin²(π·(t − 5·Ts)/(6·Ts)), the same function; its slope is zero at both
// ends, so Kp is C¹ from 0+ onwards.
//
// Params are valid when all are finite, K_low ≥ 0, K_high ≥ 0 and 1 µs ≤ Ts ≤ kDurationMax_s
// (K_low > K_high is allowed: the blend then goes down). With invalid params valid() is false and
// stiffness_at() returns the safe stiff trunk at all t: k_high if it is finite and ≥ 0, else the
// article's K_high.

#include <cstdint>

#include "controllers/article_constants.hpp"

namespace trunk::fw {

class StiffnessSchedule {
 public:
  struct Params {
    float k_low = static_cast<float>(kStiffnessHigh_Nm_per_rad);   // N·m/rad
    float k_high = static_cast<float>(kStiffnessHigh_Nm_per_rad);  // N·m/rad
    float ts_s = 1.0f;                                             // s
  };

  StiffnessSchedule() : StiffnessSchedule(Params{}) {}
  explicit StiffnessSchedule(const Params& params);

  static bool params_valid(const Params& params);

  float stiffness_at(int64_t t_us) const;  // N·m/rad

  bool valid() const { return valid_; }
  const Params& params() const { return params_; }
  int64_t ts_us() const { return ts_us_; }                // 0 when invalid
  int64_t blend_start_us() const { return blend_start_us_; }  // 5·Ts, 0 when invalid
  int64_t blend_end_us() const { return blend_end_us_; }      // 8·Ts, 0 when invalid

 private:
  Params params_{};
  bool valid_ = false;
  float fallback_Nm_per_rad_ = static_cast<float>(kStiffnessHigh_Nm_per_rad);
  int64_t ts_us_ = 0;
  int64_t blend_start_us_ = 0;
  int64_t blend_end_us_ = 0;
};

}  // namespace trunk::fw
