#include "controllers/stiffness_schedule.hpp"

#include <cmath>

#include "controllers/duration_us.hpp"
#include "controllers/trig.hpp"

namespace trunk::fw {

namespace {
bool stiffness_ok(float k) { return std::isfinite(k) && k >= 0.0f; }
}  // namespace

bool StiffnessSchedule::params_valid(const Params& p) {
  int64_t ts_us = 0;
  return stiffness_ok(p.k_low) && stiffness_ok(p.k_high) && duration_to_us(p.ts_s, ts_us) &&
         ts_us >= 1;
}

StiffnessSchedule::StiffnessSchedule(const Params& params) : params_(params) {
  valid_ = params_valid(params);
  if (!valid_) {
    fallback_Nm_per_rad_ =
        stiffness_ok(params.k_high) ? params.k_high : static_cast<float>(kStiffnessHigh_Nm_per_rad);
    return;
  }
  duration_to_us(params.ts_s, ts_us_);
  blend_start_us_ = kBlendStart_Ts * ts_us_;
  blend_end_us_ = kBlendEnd_Ts * ts_us_;
}

float StiffnessSchedule::stiffness_at(int64_t t_us) const {
  if (!valid_) {
    return fallback_Nm_per_rad_;
  }
  if (t_us < 0 || t_us >= blend_end_us_) {
    return params_.k_high;
  }
  if (t_us <= blend_start_us_) {
    return params_.k_low;
  }
  constexpr float kPiF = static_cast<float>(kPi);
  // 0 < phase < 1 over the blend window of 3·Ts.
  const float phase = static_cast<float>(t_us - blend_start_us_) /
                      static_cast<float>(blend_end_us_ - blend_start_us_);
  const float s = sin_f32(0.5f * kPiF * phase);
  return params_.k_low + (params_.k_high - params_.k_low) * (s * s);
}

}  // namespace trunk::fw
