#include "controllers/hip_pd_controller.hpp"

#include <cmath>

namespace trunk::fw {

HipPdController::Outputs HipPdController::step(const Inputs& in) const {
  const Config& c = config_;
  const bool inputs_finite = std::isfinite(in.angle_rad) && std::isfinite(in.velocity_rad_s) &&
                             std::isfinite(in.target_angle_rad);
  // +inf limit is allowed (no limit); NaN and negative limits are not.
  const bool config_ok = std::isfinite(c.kp_Nm_per_rad) && std::isfinite(c.kd_Nms_per_rad) &&
                         !std::isnan(c.torque_limit_Nm) && c.torque_limit_Nm >= 0.0f;
  Outputs out;
  if (!inputs_finite || !config_ok) {
    out.invalid = true;
    return out;
  }
  const float torque =
      -c.kp_Nm_per_rad * (in.angle_rad - in.target_angle_rad) - c.kd_Nms_per_rad * in.velocity_rad_s;
  if (!std::isfinite(torque)) {
    out.invalid = true;
    return out;
  }
  out.torque_Nm = torque;
  const float limit = c.torque_limit_Nm;
  if (limit > 0.0f) {
    if (torque > limit) {
      out.torque_Nm = limit;
      out.saturated = true;
    } else if (torque < -limit) {
      out.torque_Nm = -limit;
      out.saturated = true;
    }
  }
  return out;
}

}  // namespace trunk::fw
