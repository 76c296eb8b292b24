// Every tunable of the firmware node, with the article's / the DBC's defaults. Checked once by
// FirmwareNode::init() (check_config below); an invalid configuration puts the node in Fault with
// kFaultConfigInvalid and it never controls.
#pragma once

#include <cstddef>
#include <cstdint>

#include "app/command_authenticator.hpp"
#include "app/fault_monitor.hpp"
#include "app/fault_reaction.hpp"
#include "app/watchdog.hpp"
#include "controllers/article_constants.hpp"
#include "controllers/calibration_table.hpp"
#include "controllers/hip_pd_controller.hpp"
#include "controllers/hip_trajectory.hpp"
#include "controllers/tension_loop.hpp"

namespace trunk::fw {

static_assert(kDefaultCalibrationPoints == 2, "FirmwareConfig's default table lists two points");

struct FirmwareConfig {
  int64_t control_period_us = kControlPeriod_us;  // one step() = one control cycle
  float hold_s = static_cast<float>(kHold_s);     // Hold phase after 8·Ts
  float ts_min_s = static_cast<float>(kTsMin_s);  // accepted Ts range of a host START
  float ts_max_s = static_cast<float>(kTsMax_s);
  float k_high_default_Nm_per_rad = static_cast<float>(kStiffnessHigh_Nm_per_rad);  // before any START

  HipTrajectory::Config trajectory{};
  HipPdController::Config hip_pd{};  // hip_pd.torque_limit_Nm: 0 = no limit (the article)
  TensionLoop::Config tension_loop{};
  Watchdog::Config watchdog{};
  FaultMonitor::Config monitor{};  // plausibility checks
  FaultReaction::Config fault_reaction{};  // what a latched fault commands (graded by what it leaves)

  // Calibration table, string tension [N] -> trunk stiffness [N·m/rad]; validated at init().
  size_t calibration_points = kDefaultCalibrationPoints;
  float calibration_tension_N[CalibrationTable::kMaxPoints] = {kDefaultCalibrationTension_N[0],
                                                               kDefaultCalibrationTension_N[1]};
  float calibration_stiffness_Nm_per_rad[CalibrationTable::kMaxPoints] = {
      kDefaultCalibrationStiffness_Nm_per_rad[0], kDefaultCalibrationStiffness_Nm_per_rad[1]};

  uint32_t status_period_cycles = 100;  // FW_STATUS: DBC cycle time 100 ms at 1 ms cycles
  uint32_t emcy_inhibit_cycles = 100;   // EMCY_FW: DBC minimum interval 100 ms at 1 ms cycles
  uint32_t host_cmd_min_interval_cycles = 100;  // HOST_CMD: DBC minimum interval 100 ms (0: not checked)

  // Authenticated commands (command_authenticator.hpp, arming.hpp). The key: the target's flash page
  // (firmware/arm), trunk-fw's --key-file; the default is the published test key, which FW_AUTH reports.
  CommandAuthenticator::Config auth{};
  uint32_t auth_pair_window_cycles = 10;  // HOST_AUTH must follow its HOST_CMD within this
  uint32_t arm_window_cycles = 10000;     // an arming lapses after 10 s at 1 kHz
};

enum class ConfigError : uint8_t {
  None,
  Calibration,           // the table fails CalibrationTable::validate
  KHighOutsideTable,     // k_high_default not inside the table's stiffness range
  ControlPeriod,         // ≤ 0
  Timing,                // hold or Ts range not finite / negative / min > max
  HipController,         // gains or limit not finite, negative limit, θmax not finite
  TensionLoop,           // TensionLoop::config_valid fails
  Cadence,               // status period 0
  FaultReaction,         // FaultReaction::config_valid fails
  Auth,                  // no key (all 0x00 / 0xFF: an erased page), or a window or lockout of 0
};

const char* to_string(ConfigError error);

// First problem found (in the order of the enum), or None. calibration_status gets the table's
// own verdict.
ConfigError check_config(const FirmwareConfig& config, CalibrationStatus& calibration_status);

}  // namespace trunk::fw
