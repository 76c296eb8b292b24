#include "app/fault_reaction.hpp"

#include <cmath>

namespace trunk::fw {

const char* to_string(FaultReactionKind kind) {
  switch (kind) {
    case FaultReactionKind::None: return "none";
    case FaultReactionKind::HoldFourLegs: return "hold_four_legs";
    case FaultReactionKind::ReturnToFourLegs: return "return_to_four_legs";
    case FaultReactionKind::Finish: return "finish";
    case FaultReactionKind::HoldUpright: return "hold_upright";
    case FaultReactionKind::DriveQuickStop: return "drive_quick_stop";
    case FaultReactionKind::ZeroTorque: return "zero_torque";
  }
  return "?";
}

bool FaultReaction::config_valid(const Config& c) {
  return HipMoveTrajectory::config_valid(c.return_move) && std::isfinite(c.return_torque_limit_Nm) &&
         c.return_torque_limit_Nm > 0.0f && std::isfinite(c.divergence_rad) && c.divergence_rad > 0.0f;
}

void FaultReaction::begin(FaultPhase phase, int64_t t_us, float hip_angle_rad, float theta_max_rad) {
  active_ = true;
  fault_t_us_ = t_us;
  elapsed_us_ = 0;
  diverging_cycles_ = 0;
  move_ = HipMoveTrajectory(config_.return_move);
  const auto by_policy = [](Policy p) {
    return p == Policy::Finish ? FaultReactionKind::Finish : FaultReactionKind::ReturnToFourLegs;
  };
  switch (phase) {
    case FaultPhase::Idle: kind_ = FaultReactionKind::HoldFourLegs; theta_hold_rad_ = 0.0f; break;
    case FaultPhase::Swing: kind_ = by_policy(config_.swing); break;
    case FaultPhase::AfterSwing: kind_ = by_policy(config_.after_swing); break;
    case FaultPhase::Upright: kind_ = FaultReactionKind::HoldUpright; theta_hold_rad_ = theta_max_rad; break;
  }
  if (kind_ == FaultReactionKind::ReturnToFourLegs && !move_.plan(hip_angle_rad, 0.0f)) {
    // No usable angle to start from (not a hip-intact fault then: the quick stop will take over).
    theta_hold_rad_ = std::isfinite(hip_angle_rad) ? hip_angle_rad : 0.0f;
    kind_ = FaultReactionKind::HoldFourLegs;
  }
  if (!config_.graded) kind_ = FaultReactionKind::ZeroTorque;
}

FaultReaction::Outputs FaultReaction::step(FaultFlags latched, int64_t period_us, float hip_error_rad) {
  Outputs out;
  if (!active_) return out;
  // This cycle is one period after the last one before the fault (begin()'s t_us).
  const int64_t now_us = elapsed_us_ + period_us;
  if (config_.graded && hip_loop_lost(latched)) kind_ = FaultReactionKind::DriveQuickStop;  // never back
  const bool holding = kind_ == FaultReactionKind::HoldFourLegs || kind_ == FaultReactionKind::HoldUpright ||
                       kind_ == FaultReactionKind::ReturnToFourLegs || kind_ == FaultReactionKind::Finish;
  if (holding && config_.divergence_cycles > 0) {
    diverging_cycles_ = std::fabs(hip_error_rad) > config_.divergence_rad ? diverging_cycles_ + 1 : 0;  // NaN: 0
    if (diverging_cycles_ >= config_.divergence_cycles) kind_ = FaultReactionKind::DriveQuickStop;
  }
  out.kind = kind_;
  switch (kind_) {
    case FaultReactionKind::None:
    case FaultReactionKind::ZeroTorque: break;
    case FaultReactionKind::DriveQuickStop: out.quick_stop = true; break;
    case FaultReactionKind::HoldFourLegs:
    case FaultReactionKind::HoldUpright:
      out.hip_controlled = true;
      out.theta_d_rad = theta_hold_rad_;
      break;
    case FaultReactionKind::ReturnToFourLegs:
      out.hip_controlled = true;
      out.theta_d_rad = move_.sample(elapsed_us_).angle_rad;
      out.torque_limit_Nm = config_.return_torque_limit_Nm;
      break;
    case FaultReactionKind::Finish:
      out.hip_controlled = true;
      out.finish_clock = true;
      out.finish_t_us = fault_t_us_ + now_us;
      break;
  }
  elapsed_us_ = now_us;
  return out;
}

}  // namespace trunk::fw
