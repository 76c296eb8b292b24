// The robot's CAN nodes, played by the twin: the hip drive (SYNC producer, hip feedback, hip torque
// command), the winch with its tension sensor (tension feedback, tension command) and the trunk-link
// posture sensors. Used unchanged by the SIL runner (in-memory bus) and the HIL twin node (SocketCAN).
//
// Per control cycle, at its boundary (the SYNC instant):
//   send_cycle_frames(sample): SYNC, HIP_FB, WINCH_FB, POSTURE_1/2 (every posture period), heartbeats
//     (every heartbeat period), all encoded by the codec generated from the DBC.
//   poll(): takes HIP_CMD / WINCH_CMD off the bus; DLC and E2E (CRC, alive counter) checked; a rejected
//     frame is counted and leaves the previous command in force.
//   inputs(): the commands for the coming cycle, zero-order hold of the last accepted ones, as a drive
//     does. The drive's fallback is its damping quick stop (CiA 402, stay-in-quick-stop): torque 0 and a
//     damping -D * its motor-side velocity (RobotCommands::hip_damping_Nms_rad, the drive's fast loop,
//     which the twin steps implicitly) — when it has heard no valid command for command_timeout_cycles
//     (DriveState CommandTimeout, until commands come back), in its own fault state (Fault), and when the
//     firmware commands it (HIP_CMD QuickStop: QuickStop, then Braked once the hip stood still for
//     standstill_cycles: the power stage off, the dynamic brake — the motor's phases shorted — damping any
//     motion the same way). quick_stop_damping_Nms_rad = 0 is the drive before that fallback: zero torque.
//     The winch holds its last tension (its brake) on its timeout and reports CommandTimeout. A drive
//     told Enable = 0 (and no quick stop) applies zero torque.
//   The stand (stand_operator.hpp): the frames of the firmware and the host tell the operator whether the
//     stand may be pulled at Ts (support_release()).
//
// Plant faults (faults/fault_spec.hpp; set_plant_faults) are played here, from the cycle whose time
// t_s (RobotMeasurement::t_s) is inside their window: the hip encoder stuck (the joint angle frozen at
// the onset; the velocity, the drive's motor-side measurement, stays live), offset, Gaussian noise, NaN (the angle's "no valid reading" raw minimum on the wire);
// the drive saturating at N·m (the measured torque is the applied one) or in its fault state (DriveState
// Fault, EMCY_HIP 0x2310 once, zero torque); the tension sensor stuck, drifting (N/s from the onset) or
// dropping out (reads 0 N); the winch jammed (the command frozen at the onset's tension: with an ideal
// winch the tension cannot change); the string snapped (no tension: the winch pulls on nothing, the
// sensor reads 0); the posture sensors stuck.
#pragma once

#include <cstddef>
#include <cstdint>
#include <vector>

#include <random>

#include "e2e/e2e.hpp"
#include "faults/fault_spec.hpp"
#include "hal/can_port.hpp"
#include "nodes/stand_operator.hpp"
#include "robot_constants.hpp"

namespace trunk::sim {

struct RobotNodesConfig {
  size_t trunk_links = 4;                  // posture sensors: POSTURE_1 carries links 1..4, POSTURE_2 5..8
  uint32_t command_timeout_cycles = 5;     // drive/winch: cycles without a valid command -> timeout
  double quick_stop_damping_Nms_rad = kDriveQuickStopDamping_Nms_rad;  // the drive's fallback; 0 = zero torque
  double standstill_speed_rad_s = kDriveStandstillSpeed_rad_s;         // |hip rate| below it ...
  uint32_t standstill_cycles = kDriveStandstillCycles;                 // ... for this long: Braked
  uint32_t posture_period_cycles = 10;     // DBC: POSTURE_x every 10 ms at 1 kHz
  uint32_t heartbeat_period_cycles = 100;  // DBC: HB_HIP/WINCH/POSTURE every 100 ms
  double initial_tension_command_N = 0.0;  // what the winch holds before its first command
};

// What the nodes measure at the cycle boundary (SI units; quantised by the codec on the way out).
struct RobotMeasurement {
  double t_s = 0.0;  // transition time of this boundary (plant faults' windows)
  double hip_angle_rad = 0.0;
  double hip_velocity_rad_s = 0.0;
  double hip_torque_Nm = 0.0;
  double tension_N = 0.0;
  const double* link_pitch_rad = nullptr;  // trunk_links values
};

struct RobotCommands {
  double hip_torque_Nm = 0.0;
  double hip_damping_Nms_rad = 0.0;  // the drive's quick stop or dynamic brake: -D * hip rate on top
  double hip_damping_limit_Nm = kDriveDampingTorqueLimit_Nm;  // |D * rate| at most this
  double tension_command_N = 0.0;
  bool support_release = true;       // the operator may pull the stand (stand_operator.hpp)

  bool operator==(const RobotCommands& o) const {
    return hip_torque_Nm == o.hip_torque_Nm && hip_damping_Nms_rad == o.hip_damping_Nms_rad &&
           hip_damping_limit_Nm == o.hip_damping_limit_Nm &&
           tension_command_N == o.tension_command_N && support_release == o.support_release;
  }
  bool operator!=(const RobotCommands& o) const { return !(*this == o); }
};

struct RobotNodesCounters {
  uint64_t cycles = 0;
  uint64_t hip_cmd_accepted = 0, winch_cmd_accepted = 0;
  uint64_t rejected_dlc = 0, rejected_e2e = 0;
  uint64_t other_frames = 0;      // frames for other nodes (status, heartbeats, host commands)
  uint64_t send_failures = 0;     // CanPort::send did not return Ok
  uint64_t cycles_without_hip_cmd = 0, cycles_without_winch_cmd = 0;  // counted at each SYNC
};

// HIP_FB.DriveState (and WINCH_FB.WinchState, which uses the first four) as in the DBC.
enum class DriveState : uint8_t { Disabled = 0, Enabled = 1, CommandTimeout = 2, Fault = 3, QuickStop = 4, Braked = 5 };
const char* drive_state_name(DriveState state);  // the DBC's value names: "Disabled", "Enabled", ...

class RobotNodes {
 public:
  RobotNodes(const RobotNodesConfig& config, fw::CanPort& port);
  // A copy of `other`'s state on another port (the SIL's snapshot at t = 0).
  RobotNodes(const RobotNodes& other, fw::CanPort& port) : RobotNodes(other) { port_ = &port; }
  RobotNodes& operator=(const RobotNodes&) = delete;

  void send_cycle_frames(const RobotMeasurement& m);
  void poll();
  // Both commands of the current cycle (accepted since the last SYNC): the lockstep condition.
  bool commands_complete() const { return hip_cmd_this_cycle_ && winch_cmd_this_cycle_; }
  RobotCommands inputs() const;

  DriveState hip_state() const;
  DriveState winch_state() const;
  const RobotNodesCounters& counters() const { return counters_; }
  const StandOperator& stand() const { return stand_; }
  // The drive damps (its quick stop or dynamic brake) over the coming cycle.
  bool hip_damping_active() const;

  // Keeps the plant faults of `faults` (bus faults are the injector's business).
  void set_plant_faults(const std::vector<faults::FaultSpec>& faults);
  std::vector<faults::InjectionRecord> plant_fault_records() const;

 private:
  RobotNodes(const RobotNodes&) = default;
  void on_frame(const fw::CanFrame& frame);
  void send(uint32_t id, const uint8_t* data, uint8_t dlc);

  RobotNodesConfig config_;
  fw::CanPort* port_;
  can::E2EReceiver hip_cmd_rx_;
  can::E2EReceiver winch_cmd_rx_;
  RobotNodesCounters counters_{};
  uint64_t cycle_ = 0;
  uint8_t sync_counter_ = 0;
  uint8_t hip_fb_counter_ = 0, winch_fb_counter_ = 0;
  bool hip_enabled_ = false;
  bool hip_quick_stop_cmd_ = false;
  uint32_t hip_still_cycles_ = 0;  // cycles at standstill in a commanded quick stop
  double hip_torque_cmd_Nm_ = 0.0;
  double tension_cmd_N_ = 0.0;
  uint32_t hip_silent_cycles_ = 0, winch_silent_cycles_ = 0;
  bool hip_ever_ = false, winch_ever_ = false;
  bool hip_cmd_this_cycle_ = false, winch_cmd_this_cycle_ = false;

  struct PlantFault {
    faults::FaultSpec spec;
    faults::InjectionRecord record;
    std::mt19937_64 rng;
    bool captured = false;
    double hold[8] = {};  // values frozen at the onset
  };
  // Applies the active plant faults to what is measured; sets the actuator effects for inputs().
  void apply_plant_faults(const RobotMeasurement& m, double& angle, double& velocity, double& tension,
                          double* pitch, bool& angle_nan);
  std::vector<PlantFault> plant_faults_;
  bool drive_fault_ = false, drive_fault_reported_ = false;
  double drive_limit_Nm_ = -1.0;  // < 0: no saturation
  bool winch_jammed_ = false, string_snapped_ = false;
  double jam_tension_N_ = 0.0;
  StandOperator stand_{};
};

}  // namespace trunk::sim
