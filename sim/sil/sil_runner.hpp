// SIL: the firmware's node and the twin in one process, exchanging the real CAN frames (encoded and
// decoded by the codec generated from the DBC, so with the protocol's quantisation) over the in-memory
// bus, in the SYNC-driven cycle of architecture.md:
//
//   for each control cycle k (t_k = (k - settle_cycles) * period):
//     host:     at k = settle_cycles - arm_lead_cycles, HOST_CMD Arm with its HOST_AUTH (the firmware's
//               FW_AUTH heard since its first cycle); at k = settle_cycles (t = 0), HOST_CMD
//               Start(K_low, Ts, K_high) with its HOST_AUTH, before the SYNC
//     twin:     SYNC, HIP_FB, WINCH_FB, POSTURE (sampled at t_k)           -> bus
//     firmware: poll; step() once the cycle's frames are in                 -> HIP_CMD, WINCH_CMD, HB, ...
//     twin:     poll the commands; zero-order hold over [t_k, t_k+1); physics at dt between cycles
//
// The firmware is the unchanged firmware core; it is configured as the board would be (its
// FirmwareConfig) and told the transition only over CAN.
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "app/firmware_config.hpp"
#include "app/firmware_telemetry.hpp"
#include "faults/fault_spec.hpp"
#include "nodes/robot_nodes.hpp"
#include "twin.hpp"

namespace trunk::sim {

struct SilConfig {
  TwinConfig twin{};                 // robot, contacts, run protocol (twin.ts_s is the Ts sent), integration
  fw::FirmwareConfig firmware{};     // the board's configuration
  double k_low_Nm_rad = 0.0;         // sent in the START command (rigid trunk: any value inside the table)
  double k_high_Nm_rad = fw::kStiffnessHigh_Nm_per_rad;
  uint32_t drive_command_timeout_cycles = 5;
  // The hip drive's fallback damping (RobotNodesConfig); 0 = zero torque (with the firmware's
  // fault_reaction.graded = false: the reaction before the graded one, for comparison).
  double drive_quick_stop_damping_Nms_rad = kDriveQuickStopDamping_Nms_rad;
  // Faults to inject (faults/fault_spec.hpp): bus faults in front of the firmware's port, plant faults in
  // the robot's nodes. With faults, a START the firmware refuses is a result, not an error.
  std::vector<faults::FaultSpec> faults{};
  // The host's key (the firmware's: firmware.auth.key). SIL's hosts use the published test key.
  fw::crypto::AesKey host_key = fw::kTestKey;
};

// How long before the START the SIL's host arms: HOST_CMD's minimum interval (the firmware's) and 10
// cycles; the settling must be longer.
int64_t arm_lead_cycles(const SilConfig& config);

// A change of the firmware's latched faults, as the run saw it (cycle by cycle).
struct FirmwareFaultEvent {
  double t_s = 0.0;
  uint16_t new_flags = 0;   // latched at this cycle
  uint16_t emcy_code = 0;   // the firmware's EMCY error code for them
  std::string state;        // the firmware's state after the cycle
};

// An attack on the authenticated commands (faults::FaultKind::Attack*) and what the firmware answered.
struct AttackRecord {
  std::string spec;
  double t_s = 0.0;    // when its frames went out
  std::string result;  // the firmware's CmdResult once they were judged (the pairing window after)
};

// Everything one cycle produced, for traces (called after the cycle's physics).
struct SilCycleView {
  const Twin& twin;
  const fw::FirmwareTelemetry& firmware;
  const RobotCommands& applied;  // what the drive and the winch applied over the cycle
};

struct SilResult {
  RunResult run;
  int64_t cycles = 0;
  double wall_s = 0.0;
  std::string firmware_state;      // at the end
  uint16_t firmware_faults = 0;
  fw::RxCounters firmware_rx{};
  RobotNodesCounters nodes{};
  uint64_t cycles_not_ready = 0;   // cycles whose frames the firmware did not have complete (should be 0)
  // With faults only:
  std::vector<faults::InjectionRecord> faults_injected{};
  std::vector<FirmwareFaultEvent> fault_events{};
  std::string start_result;        // the firmware's answer to the START (or "not received")
  std::string fault_reaction;      // the firmware's fault reaction at the end (fault_reaction.hpp)
  std::string drive_state;         // the hip drive's state at the end (DBC HIP_FB.DriveState name)
  double peak_hip_torque_cmd_Nm = 0.0;  // largest |torque| the firmware commanded (after t = 0)
  uint32_t hip_held_cycles = 0;    // cycles the firmware held its torque (no usable hip reading)
  fw::FaultMonitor::Counters monitor{};
  std::vector<AttackRecord> attacks{};
};

// The robot's nodes as `config` configures them (the drive's timeout and fallback).
RobotNodesConfig sil_nodes_config(const SilConfig& config);

// The one entry check of a SIL configuration: std::invalid_argument with a one-line message.
void validate_sil_config(const SilConfig& config);

// Every frame put on the bus, with the run's time since t = -settle (candump_log.hpp writes them).
using SilFrameObserver = std::function<void(double time_s, const fw::CanFrame& frame)>;

// Validates the configuration (std::invalid_argument, one line), runs one transition.
// on_cycle, if given, sees every cycle (settling included); on_frame every frame on the bus.
SilResult run_sil(const SilConfig& config, const std::function<void(const SilCycleView&)>& on_cycle = {},
                  const SilFrameObserver& on_frame = {});

}  // namespace trunk::sim
