#include "controllers/hip_move_trajectory.hpp"

#include <cmath>

#include "controllers/article_constants.hpp"
#include "controllers/duration_us.hpp"
#include "controllers/trig.hpp"

namespace trunk::fw {

namespace {
constexpr float kPiF = static_cast<float>(kPi);
}  // namespace

bool HipMoveTrajectory::config_valid(const Config& c) {
  return std::isfinite(c.peak_speed_rad_s) && c.peak_speed_rad_s > 0.0f && std::isfinite(c.min_duration_s) &&
         c.min_duration_s >= 0.0f && c.min_duration_s <= kDurationMax_s;
}

bool HipMoveTrajectory::plan(float from_rad, float to_rad) {
  valid_ = false;
  duration_us_ = 0;
  from_rad_ = std::isfinite(from_rad) ? from_rad : 0.0f;
  to_rad_ = from_rad_;
  if (!config_valid(config_) || !std::isfinite(from_rad) || !std::isfinite(to_rad)) return false;
  float duration_s = 0.5f * kPiF * std::fabs(to_rad - from_rad) / config_.peak_speed_rad_s;
  if (duration_s < config_.min_duration_s) duration_s = config_.min_duration_s;
  int64_t us = 0;
  if (!duration_to_us(duration_s, us)) return false;
  to_rad_ = to_rad;
  duration_us_ = us;
  valid_ = true;
  return true;
}

HipMoveTrajectory::Sample HipMoveTrajectory::sample(int64_t t_us) const {
  if (!valid_ || t_us <= 0) return Sample{from_rad_, 0.0f};
  if (t_us >= duration_us_) return Sample{to_rad_, 0.0f};
  const float phase = static_cast<float>(t_us) / static_cast<float>(duration_us_);
  const float s = sin_f32(0.5f * kPiF * phase);
  const float span = to_rad_ - from_rad_;
  const float duration_s = static_cast<float>(duration_us_) * 1.0e-6f;
  return Sample{from_rad_ + span * s * s, span * (0.5f * kPiF / duration_s) * sin_f32(kPiF * phase)};
}

}  // namespace trunk::fw
