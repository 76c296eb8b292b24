// The firmware node: the bus adapter around TransitionCore (transition_core.hpp). It decodes the
// frames into the core's SensorSnapshot and host commands, runs core.step() once per cycle and
// encodes the Commands, with the protocol's own duties: E2E, cadences, EMCY, counters.
//
// Use (one control cycle per step()):
//   FirmwareNode node(config, port);  node.init();
//   lockstep (HIL, SIL):  node.poll(); if (node.cycle_ready()) node.step();
//                         (and call step() also when no cycle became ready for a period or more,
//                          so the watchdogs see the robot's silence)
//   real time (MCU):      every control_period_us: node.poll(); node.step();
//   Both loops, on a Clock: CycleRunner (cycle_runner.hpp).
//
// Frames in (decoded with the cantools codec generated from trunk.dbc): every frame of the DBC
// addressed to the firmware must have the DBC's DLC (else rejected and counted); HOST_CMD and WINCH_FB
// must also pass the E2E check (CRC-8 + alive counter), HIP_FB its alive counter's sequence check
// (alive_counter_check.hpp): a corrupted, repeated, reordered or replayed frame is rejected, counted
// and never applied, the previous value stays in force; ids not in the DBC are ignored and counted; DBC frames
// the firmware sends itself are ignored (counted apart). Nothing a frame contains reaches undefined
// behaviour: all fields are bounded integers, scaled to float by the codec.
//   SYNC       starts a cycle; HIP_FB, WINCH_FB after it complete it (cycle_ready()).
//   HIP_FB     hip angle/velocity/torque; DriveState 3 (Fault) -> kFaultHipDrive; the readings go to
//              the core's plausibility checks (fault_monitor.hpp).
//   WINCH_FB   tension; WinchState 3 (Fault) -> kFaultWinch.
//   POSTURE_1/2 link pitches (telemetry; POSTURE_1 is watched).
//   EMCY_HIP / EMCY_WINCH with a non-zero error code -> kFaultHipDrive / kFaultWinch.
//   HOST_CMD   4 Arm, 1 Start (K_low, Ts, K_high, checked by the state machine), 3 ResetFaults (also
//              clears the warnings): each waits for its HOST_AUTH (command_authenticator.hpp) and needs
//              the arming (arming.hpp) — the rules in can_protocol/README.md; an Arm, Start or ResetFaults
//              sooner than host_cmd_min_interval_cycles after the previous one -> TooFast, not applied,
//              kWarningHostCmdRate (reported, no Fault), EMCY_FW 0x8200. 2 Abort (-> Fault with
//              kFaultHostAbort, from every state; never authenticated, disarms), 0 None (only asks for
//              the status frames), others -> UnknownCommand. The result goes out in FW_STATUS at the
//              next step().
//   HOST_AUTH  the authenticator of the HOST_CMD waiting (within auth_pair_window_cycles).
//
// Frames out, at step(), in identifier (= arbitration) order: EMCY_FW, FW_STATUS, HIP_CMD,
// WINCH_CMD, FW_AUTH, HB_FW.
//   EMCY_FW    when a fault appears (error code of fault_flags.hpp, FaultFlags = all latched,
//              Detail = the new flags) and 0x0000 after ResetFaults; at most one per
//              emcy_inhibit_cycles (later news waits, it is not lost).
//   HIP_CMD    the core's torque, enable and quick stop (the torque clamped to what the frame carries,
//              counted).
//   WINCH_CMD  the core's tension (clamped to the frame's range), Enable 1 always.
//   FW_STATUS  every status_period_cycles, and at the first step() after a host command or a new
//              fault. RxRejected/RxUnknown saturate at 65535 on the wire (telemetry keeps 32 bits).
//   FW_AUTH    boot nonce, last accepted freshness, armed, locked out, test key, refusals: every
//              status_period_cycles and at the first step() after an authenticated-path event.
//   HB_FW      every cycle: NmtState 5 (Operational; 0 BootUp before init()), Fault bit in Fault.
// HIP_CMD and WINCH_CMD carry E2E protection with their own alive counters (0, 1, ... 15, 0, ...).
//
// No heap, no exceptions, no RTTI; every buffer is a member.
#pragma once

#include <cstddef>
#include <cstdint>

#include "app/alive_counter_check.hpp"
#include "app/arming.hpp"
#include "app/command_authenticator.hpp"
#include "app/firmware_config.hpp"
#include "app/firmware_telemetry.hpp"
#include "app/transition_core.hpp"
#include "e2e/e2e.hpp"
#include "hal/can_port.hpp"

namespace trunk::fw {

class FirmwareNode {
 public:
  // Most frames one poll() takes, so a port that never runs dry cannot stall the loop.
  static constexpr size_t kMaxFramesPerPoll = 256;

  FirmwareNode(const FirmwareConfig& config, CanPort& port);
  // A node in exactly `other`'s state that talks on `port` from now on (settle once, run many: the
  // SIL's snapshot at t = 0). Everything but the port is plain data, so this is a memberwise copy.
  FirmwareNode(const FirmwareNode& other, CanPort& port);
  FirmwareNode& operator=(const FirmwareNode&) = delete;

  // Checks the configuration (check_config): Boot -> Idle, or Fault with kFaultConfigInvalid.
  // Returns true when Idle. Only the first call has an effect. boot_nonce: this boot's random value
  // (the target's RNG, getrandom() on Linux), the first half of the authenticated commands' freshness.
  bool init(uint32_t boot_nonce);

  // Takes every frame the port has (at most kMaxFramesPerPoll) into on_frame(); counts the
  // port's BusError and InvalidFrame reports. Returns the number of frames handed to on_frame().
  size_t poll();
  void on_frame(const CanFrame& frame);

  // The lockstep trigger: a SYNC not yet stepped, and HIP_FB and WINCH_FB received after it.
  bool cycle_ready() const { return sync_pending_ && hip_fb_since_sync_ && winch_fb_since_sync_; }

  // One control cycle (see above).
  void step();

  const FirmwareTelemetry& telemetry() const { return telemetry_; }
  // The core's inputs as decoded so far (the measurements of the next step()).
  const SensorSnapshot& sensors() const { return sensors_; }
  const FirmwareConfig& config() const { return core_.config(); }
  NodeState state() const { return core_.state(); }

 private:
  void handle_host_command(const CanFrame& frame);
  void handle_host_auth(const CanFrame& frame);
  void apply_authenticated(const uint8_t (&host_cmd)[8]);
  void resolve_pending(CmdResult result);
  void finish_command(CmdResult result);
  void disarm();
  void send_auth_status();
  void publish(const Commands& commands);
  void raise(FaultFlags flags);
  void note_fresh_faults(FaultFlags fresh);
  void send(const CanFrame& frame);
  void send_emcy();
  void send_hip_cmd(float torque_Nm, bool enable, bool quick_stop);
  void send_winch_cmd(float tension_N, bool enable);
  void send_status();
  void send_heartbeat();
  FaultFlags fault_flags_reported() const { return static_cast<FaultFlags>(core_.fault_flags() | warnings_); }

  FirmwareNode(const FirmwareNode&) = default;  // only through the port-taking copy above

  CanPort* port_;
  TransitionCore core_;
  can::E2EReceiver host_cmd_e2e_;
  AliveCounterCheck hip_fb_sequence_;  // HIP_FB: alive counter, no CRC (its 8 bytes are full)
  can::E2EReceiver winch_fb_e2e_;
  SensorSnapshot sensors_{};

  // Lockstep bookkeeping of the cycle being assembled.
  bool sync_pending_ = false;
  bool hip_fb_since_sync_ = false;
  bool winch_fb_since_sync_ = false;
  bool have_sync_counter_ = false;

  uint8_t hip_cmd_counter_ = 0;
  uint8_t winch_cmd_counter_ = 0;
  uint8_t status_counter_ = 0;
  bool status_due_ = false;
  FaultFlags emcy_pending_flags_ = 0;
  bool emcy_reset_pending_ = false;
  bool emcy_ever_sent_ = false;
  uint64_t last_emcy_cycle_ = 0;
  FaultFlags warnings_ = 0;  // kWarningHostCmdRate: reported, not latched in the core
  bool have_host_cmd_cycle_ = false;
  uint64_t last_host_cmd_cycle_ = 0;

  // Authenticated commands: the HOST_CMD waiting for its HOST_AUTH, the verifier, the arming.
  CommandAuthenticator authenticator_;
  Arming arming_;
  bool pending_cmd_ = false;
  uint64_t pending_cmd_cycle_ = 0;
  uint8_t pending_cmd_bytes_[8] = {};
  bool refused_cmd_waiting_ = false;  // a command refused as TooFast: its HOST_AUTH may still come
  uint64_t refused_cmd_cycle_ = 0;
  bool auth_status_due_ = false;

  FirmwareTelemetry telemetry_{};
};

}  // namespace trunk::fw
