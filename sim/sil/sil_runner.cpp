#include "sil/sil_runner.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "sil/sil_session.hpp"
#include "trunk_can_reflect.hpp"

namespace trunk::sim {
namespace {

// Resolution of a HOST_CMD signal, from the DBC (through the generated reflection table).
double host_cmd_resolution(const char* signal) {
  const can::reflect::MessageInfo* m = can::reflect::find_message("HOST_CMD");
  const can::reflect::SignalInfo* s = m ? can::reflect::find_signal(*m, signal) : nullptr;
  return s ? s->scale : 1.0;
}

}  // namespace

RobotNodesConfig sil_nodes_config(const SilConfig& c) {
  RobotNodesConfig n;
  n.command_timeout_cycles = c.drive_command_timeout_cycles;
  n.quick_stop_damping_Nms_rad = c.drive_quick_stop_damping_Nms_rad;
  return n;
}

int64_t arm_lead_cycles(const SilConfig& c) { return static_cast<int64_t>(c.firmware.host_cmd_min_interval_cycles) + 10; }

void validate_sil_config(const SilConfig& c) {
  c.twin.validate();
  if (c.twin.settle_cycles() <= arm_lead_cycles(c)) {
    throw std::invalid_argument("settle " + std::to_string(c.twin.settle_s) + " s is too short for the host to arm " +
                                "before the START (more than " + std::to_string(arm_lead_cycles(c)) +
                                " cycles: the Arm precedes the Start by HOST_CMD's minimum interval)");
  }
  if (!std::isfinite(c.k_low_Nm_rad) || !std::isfinite(c.k_high_Nm_rad)) {
    throw std::invalid_argument("K_low and K_high must be finite numbers");
  }
  const double period_us = c.twin.control_period_s * 1e6;
  if (std::fabs(period_us - static_cast<double>(c.firmware.control_period_us)) > 1e-6) {
    throw std::invalid_argument("the firmware's control period (" + std::to_string(c.firmware.control_period_us) +
                                " us) differs from the twin's (" + std::to_string(period_us) + " us)");
  }
  if (c.drive_command_timeout_cycles == 0) throw std::invalid_argument("drive command timeout must be >= 1 cycle");
  if (!(c.drive_quick_stop_damping_Nms_rad >= 0.0) || !std::isfinite(c.drive_quick_stop_damping_Nms_rad)) {
    throw std::invalid_argument("the drive's quick-stop damping must be a finite number >= 0 N.m.s/rad");
  }
  const double dt_max_s = std::fmax(c.twin.dt_s, c.twin.dt_support_s);
  if (c.drive_quick_stop_damping_Nms_rad * dt_max_s > kDriveDampingStepMax_Nms2_rad) {
    throw std::invalid_argument("the drive's quick-stop damping " + std::to_string(c.drive_quick_stop_damping_Nms_rad) +
                                " N.m.s/rad is beyond what the twin steps stably at dt " + std::to_string(dt_max_s) +
                                " s (D x dt <= 0.3)");
  }
  // The transition reaches the firmware in HOST_CMD: values it cannot carry exactly would make the
  // firmware run another schedule than the twin's, so they are refused rather than rounded.
  auto on_grid = [](double v, double resolution) {
    const double steps = v / resolution;
    return std::fabs(steps - std::round(steps)) < 1e-6;
  };
  if (!(c.twin.ts_s >= fw::kTsMin_s && c.twin.ts_s <= fw::kTsMax_s)) {
    throw std::invalid_argument("Ts = " + std::to_string(c.twin.ts_s) + " s is outside the firmware's 0.01..60 s");
  }
  if (!on_grid(c.twin.ts_s, host_cmd_resolution("Ts"))) {
    throw std::invalid_argument("Ts must be a multiple of 0.001 s (HOST_CMD's resolution)");
  }
  if (!on_grid(c.k_low_Nm_rad, host_cmd_resolution("KLow")) || !on_grid(c.k_high_Nm_rad, host_cmd_resolution("KHigh"))) {
    throw std::invalid_argument("K_low and K_high must be multiples of 0.1 N.m/rad (HOST_CMD's resolution)");
  }
  for (double k : {c.k_low_Nm_rad, c.k_high_Nm_rad}) {
    if (k < c.twin.calibration.min_stiffness_Nm_rad() || k > c.twin.calibration.max_stiffness_Nm_rad()) {
      throw std::invalid_argument("stiffness " + std::to_string(k) + " N.m/rad is outside the calibration table (" +
                                  std::to_string(c.twin.calibration.min_stiffness_Nm_rad()) + ".." +
                                  std::to_string(c.twin.calibration.max_stiffness_Nm_rad()) + ")");
    }
  }
}

SilResult run_sil(const SilConfig& config, const std::function<void(const SilCycleView&)>& on_cycle,
                  const SilFrameObserver& on_frame) {
  SilSession session(config);
  if (on_frame) session.observe_frames(on_frame);
  return session.run(on_cycle);  // its wall_s covers building, settling and the transition
}

}  // namespace trunk::sim
