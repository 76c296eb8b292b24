// Test-side stand-in for the firmware (double precision, no CAN): model.md's hip trajectory and PD,
// and the trunk stiffness schedule turned into a tension command through the calibration table's
// inverse. For the twin's own physics tests and benchmark only; in the SIL the firmware does this.
//
//   theta_d(t) = 0 (t < 0); theta_max/2 - theta_max/2*cos(pi*t/Ts) (0 <= t <= Ts); theta_max (t > Ts)
//   tau_h      = -Kp_hat*(theta_h - theta_d) - Kd_hat*theta_h_dot   [optionally saturated]
//   Kp(t)      = K_high (t < 0); K_low (0 <= t < 5Ts); K_low + (K_high-K_low)(1-cos(pi(t-5Ts)/(3Ts)))/2
//                (5Ts <= t <= 8Ts); K_high (t > 8Ts)
//   tension    = calibration^-1(Kp(t))
#pragma once

#include "calibration_table.hpp"
#include "robot_constants.hpp"
#include "twin.hpp"

namespace trunk::sim::testing {

struct ReferenceControllerConfig {
  double k_low_Nm_rad = 1000.0;
  double k_high_Nm_rad = kStiffnessHigh_Nm_rad;
  double ts_s = 1.0;
  double theta_max_rad = kThetaMax_rad;
  double hip_kp_Nm_rad = kHipKp_Nm_rad;
  double hip_kd_Nms_rad = kHipKd_Nms_rad;
  double hip_torque_limit_Nm = 0.0;  // 0 = none
  CalibrationTable calibration{};
};

double hip_target_rad(double t_s, double ts_s, double theta_max_rad);
double stiffness_schedule_Nm_rad(double t_s, double k_low, double k_high, double ts_s);

class ReferenceController {
 public:
  explicit ReferenceController(ReferenceControllerConfig config) : config_(std::move(config)) {}
  CycleInputs step(const SensorSample& s) const;
  const ReferenceControllerConfig& config() const { return config_; }

 private:
  ReferenceControllerConfig config_;
};

// A whole run: twin built from cfg, controller from ctl (ts_s copied from cfg), stepped until finished.
RunResult run_reference_transition(const TwinConfig& cfg, const ReferenceControllerConfig& ctl);
// Same, continuing from a given (e.g. settled) twin.
RunResult run_reference_transition(Twin& twin, const ReferenceControllerConfig& ctl);

}  // namespace trunk::sim::testing
