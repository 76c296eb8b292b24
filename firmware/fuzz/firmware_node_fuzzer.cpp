// libFuzzer target: FirmwareNode (firmware/app/firmware_node.hpp) fed arbitrary frame sequences in
// every state. The input's first bytes choose the state to start from (Boot, Idle, Running, Hold,
// Done, Fault) and the configuration (hip torque limit off or 1..1200 N·m, hold 0 / 20 ms / 2 s);
// the node is driven there by a valid prefix (a robot that follows the trajectory, a valid START),
// then the rest of the input is a program of operations: arbitrary frames (any id, any DLC, any
// payload), robot cycles with arbitrary feedback values, host commands with valid E2E and arbitrary
// content, port errors, and control steps.
//
// Invariants checked at every step() (abort() with a message on the first violation):
//   - exactly one HIP_CMD and one WINCH_CMD, with the DBC's DLC, valid E2E, alive counters +1 per cycle;
//     frames in identifier (arbitration) order; HB_FW every cycle, its Fault bit = state Fault
//   - hip torque finite, within the HIP_CMD range and, with a configured limit, within the limit
//     (+ half the frame's 0.1 N·m quantum); tension finite and within the WINCH_CMD range
//   - in Fault and Boot: torque 0 and Enable 0
//   - receive counters consistent (frames = accepted + rejected + unknown + ignored, rejected = its parts),
//     telemetry's cycle +1 per step
// and after every operation: a Fault is left only by a host command that passed E2E (ResetFaults), and
// Boot only for Fault (a host Abort, the watchdogs) until init(). The authenticated path
// (command_authenticator.hpp, arming.hpp): the operations also send the operator's signed commands (the right
// key, fresh counters), replays of them, HOST_AUTH frames with arbitrary bytes and commands signed with
// another key; a HOST_AUTH verifies only in an operation that sent the operator's, a run starts (Idle ->
// Running) no more often than the operator sent signed Starts, and a Fault is left for Idle no more often
// than the operator sent signed ResetFaults.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <vector>

#include "app/firmware_node.hpp"
#include "e2e/e2e.hpp"
#include "fuzz_input.hpp"
#include "testing/protocol_frames.hpp"
#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace {

using trunk::fuzz::FuzzInput;
using namespace trunk::fw;
namespace can = trunk::can;
namespace meta = trunk::can::meta;

[[noreturn]] void violated(const char* what, NodeState state, uint64_t cycle) {
  std::fprintf(stderr, "firmware_node fuzz: invariant violated: %s (state %s, cycle %llu)\n", what,
               to_string(state), static_cast<unsigned long long>(cycle));
  std::abort();
}

// A port whose receive queue the fuzzer fills and whose sent frames it inspects.
class FuzzPort final : public CanPort {
 public:
  CanStatus send(const CanFrame& f) override {
    sent.push_back(f);
    return CanStatus::Ok;
  }
  CanStatus receive(CanFrame& out) override {
    if (inject != CanStatus::Ok) {
      const CanStatus s = inject;
      inject = CanStatus::Ok;
      return s;
    }
    if (rx.empty()) return CanStatus::WouldBlock;
    out = rx.front();
    rx.pop_front();
    return CanStatus::Ok;
  }
  std::deque<CanFrame> rx;
  std::vector<CanFrame> sent;
  CanStatus inject = CanStatus::Ok;
};

class Harness {
 public:
  Harness(const FirmwareConfig& config) : config_(config), node_(config, port_) {}

  // ---- the robot and the host, written with the generated codec ----
  void sync(uint8_t counter) {
    port_.rx.push_back(testing::sync_frame(trunk_can_sync_t{counter}));
  }
  void hip_fb(int32_t angle_raw, int16_t velocity_raw, uint8_t drive_state) {
    trunk_can_hip_fb_t h{};
    h.angle = angle_raw;
    h.velocity = velocity_raw;
    h.drive_state = drive_state;
    // The drive follows the last command (the firmware checks the measured torque against it).
    h.torque = trunk_can_hip_fb_torque_encode(std::clamp(drive_torque_Nm_,
                                                         static_cast<float>(meta::kHipFbTorqueRange.minimum),
                                                         static_cast<float>(meta::kHipFbTorqueRange.maximum)));
    h.alive_counter = static_cast<uint8_t>(hip_alive_++ & 0xFu);
    port_.rx.push_back(testing::hip_fb_frame(h));
  }
  void winch_fb(uint16_t tension_raw, uint8_t winch_state) {
    trunk_can_winch_fb_t w{};
    w.tension = tension_raw;
    w.winch_state = winch_state;
    w.alive_counter = static_cast<uint8_t>(winch_alive_++ & 0xFu);
    port_.rx.push_back(testing::winch_fb_frame(w));  // with its E2E
  }
  void posture() {
    port_.rx.push_back(testing::posture_1_frame(trunk_can_posture_1_t{}));
  }
  CanFrame host_command(uint8_t command, uint16_t k_low_raw, uint16_t ts_raw, uint16_t k_high_raw) {
    trunk_can_host_cmd_t c{};
    c.command = command;
    c.k_low = k_low_raw;
    c.ts = ts_raw;
    c.k_high = k_high_raw;
    c.alive_counter = host_counter_;
    host_counter_ = static_cast<uint8_t>((host_counter_ + 1u) & 0xFu);
    const CanFrame f = testing::host_cmd_frame(c);
    port_.rx.push_back(f);
    return f;
  }
  // The operator's command with its HOST_AUTH (the right key, the next counter), remembered for replays.
  void signed_command(uint8_t command, uint16_t k_low_raw, uint16_t ts_raw, uint16_t k_high_raw) {
    const CanFrame cmd = host_command(command, k_low_raw, ts_raw, k_high_raw);
    const CanFrame auth = testing::host_auth_frame(cmd, config_.auth.key, kNonce, ++freshness_);
    port_.rx.push_back(auth);
    last_signed_[0] = cmd;
    last_signed_[1] = auth;
    have_signed_ = true;
    if (command == TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE) ++operator_starts_;
    if (command == TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE) ++operator_resets_;
    sent_operator_auth_ = true;
  }

  // One valid cycle of a robot that follows the trajectory exactly and a winch that gives the
  // commanded tension, then the control step.
  void good_cycle() {
    const FirmwareTelemetry& t = node_.telemetry();
    const float angle = t.theta_d_rad;
    // As a drive would: within what HIP_FB carries (the codec's encode is undefined outside it).
    const float velocity = std::clamp((angle - last_theta_d_) / (static_cast<float>(config_.control_period_us) * 1e-6f),
                                      static_cast<float>(meta::kHipFbVelocityRange.minimum),
                                      static_cast<float>(meta::kHipFbVelocityRange.maximum));
    last_theta_d_ = angle;
    sync(sync_counter_++);
    hip_fb(trunk_can_hip_fb_angle_encode(angle), trunk_can_hip_fb_velocity_encode(velocity),
           TRUNK_CAN_HIP_FB_DRIVE_STATE_ENABLED_CHOICE);
    winch_fb(trunk_can_winch_fb_tension_encode(tension_cmd_N_), TRUNK_CAN_WINCH_FB_WINCH_STATE_ENABLED_CHOICE);
    if (cycle_ % 10 == 0) posture();
    operate_and_step();
  }

  // Hands the queued frames to the node (poll) and runs step(), checking its output.
  void operate_and_step() {
    node_.poll();
    step();
  }

  void step() {
    const uint64_t cycle_before = node_.telemetry().cycle;
    port_.sent.clear();
    node_.step();
    ++cycle_;
    check_step(cycle_before);
  }

  void check_counters() const {
    const RxCounters& rx = node_.telemetry().rx;
    const NodeState s = node_.state();
    if (rx.rejected != rx.rejected_dlc + rx.rejected_e2e + rx.rejected_invalid) {
      violated("rx.rejected != its parts", s, cycle_);
    }
    if (rx.frames != rx.accepted + rx.rejected + rx.unknown + rx.ignored) {
      violated("rx.frames != accepted + rejected + unknown + ignored", s, cycle_);
    }
  }

  void check_step(uint64_t cycle_before) {
    const FirmwareTelemetry& t = node_.telemetry();
    const NodeState s = node_.state();
    if (t.cycle != cycle_before + 1) violated("telemetry cycle not +1 per step", s, cycle_);
    int hip = 0, winch = 0, hb = 0;
    uint32_t last_id = 0;
    for (const CanFrame& f : port_.sent) {
      if (!is_valid_frame(f)) violated("an invalid frame sent", s, cycle_);
      if (f.id < last_id) violated("frames not in identifier order", s, cycle_);
      last_id = f.id;
      if (f.id == meta::kHipCmd.frame_id) {
        ++hip;
        check_hip_cmd(f, s);
      } else if (f.id == meta::kWinchCmd.frame_id) {
        ++winch;
        check_winch_cmd(f, s);
      } else if (f.id == meta::kHbFw.frame_id) {
        ++hb;
        trunk_can_hb_fw_t h{};
        if (f.dlc != meta::kHbFw.dlc) violated("HB_FW DLC", s, cycle_);
        trunk_can_hb_fw_unpack(&h, f.data, f.dlc);
        if ((h.fault != 0) != (s == NodeState::Fault)) violated("HB_FW Fault bit != state Fault", s, cycle_);
      }
    }
    if (hip != 1) violated("not exactly one HIP_CMD in the cycle", s, cycle_);
    if (winch != 1) violated("not exactly one WINCH_CMD in the cycle", s, cycle_);
    if (hb != 1) violated("not exactly one HB_FW in the cycle", s, cycle_);
    check_counters();
  }

  void check_hip_cmd(const CanFrame& f, NodeState s) {
    if (f.dlc != meta::kHipCmd.dlc) violated("HIP_CMD DLC", s, cycle_);
    if (hip_rx_.check(f.data, f.dlc) != (hip_seen_ ? can::E2EStatus::Ok : can::E2EStatus::Initial)) {
      violated("HIP_CMD E2E (CRC or alive counter not +1)", s, cycle_);
    }
    hip_seen_ = true;
    trunk_can_hip_cmd_t h{};
    trunk_can_hip_cmd_unpack(&h, f.data, f.dlc);
    const float torque_Nm = trunk_can_hip_cmd_torque_cmd_decode(h.torque_cmd);
    if (!std::isfinite(torque_Nm)) violated("HIP_CMD torque not finite", s, cycle_);
    drive_torque_Nm_ = h.enable != 0 ? torque_Nm : 0.0f;
    if (torque_Nm < static_cast<float>(meta::kHipCmdTorqueCmdRange.minimum) ||
        torque_Nm > static_cast<float>(meta::kHipCmdTorqueCmdRange.maximum)) {
      violated("HIP_CMD torque outside the frame's range", s, cycle_);
    }
    const float limit = config_.hip_pd.torque_limit_Nm;
    if (limit > 0.0f && std::isfinite(limit) && std::fabs(torque_Nm) > limit + 0.05f + 1e-3f) {
      violated("HIP_CMD torque above the configured limit", s, cycle_);
    }
    if (!std::isfinite(node_.telemetry().hip_torque_cmd_Nm)) violated("telemetry torque not finite", s, cycle_);
    // Boot, or a fault that took the hip's loop (fault_reaction.hpp): no torque, no Enable; the quick stop
    // whenever a hip-lost flag is latched. A hip-intact reaction keeps the hip enabled under the PD.
    const FaultReactionKind reaction = node_.telemetry().reaction;
    const bool hip_dropped = s == NodeState::Boot || (s == NodeState::Fault && (reaction == FaultReactionKind::DriveQuickStop ||
                                                                                reaction == FaultReactionKind::ZeroTorque));
    if (hip_dropped && (h.torque_cmd != 0 || h.enable != 0)) violated("torque or Enable not 0 with the hip loop lost", s, cycle_);
    if (s == NodeState::Fault && hip_loop_lost(node_.telemetry().fault_flags) &&
        config_.fault_reaction.graded && (h.quick_stop != 1 || h.enable != 0)) {
      violated("a hip-lost fault without the drive's quick stop", s, cycle_);
    }
    if (s != NodeState::Fault && h.quick_stop != 0) violated("QuickStop outside Fault", s, cycle_);
    if (s == NodeState::Fault && reaction == FaultReactionKind::ReturnToFourLegs &&
        std::fabs(torque_Nm) > config_.fault_reaction.return_torque_limit_Nm + 0.05f + 1e-3f) {
      violated("the return to four legs above its torque limit", s, cycle_);
    }
  }

  void check_winch_cmd(const CanFrame& f, NodeState s) {
    if (f.dlc != meta::kWinchCmd.dlc) violated("WINCH_CMD DLC", s, cycle_);
    if (winch_rx_.check(f.data, f.dlc) != (winch_seen_ ? can::E2EStatus::Ok : can::E2EStatus::Initial)) {
      violated("WINCH_CMD E2E (CRC or alive counter not +1)", s, cycle_);
    }
    winch_seen_ = true;
    trunk_can_winch_cmd_t w{};
    trunk_can_winch_cmd_unpack(&w, f.data, f.dlc);
    tension_cmd_N_ = trunk_can_winch_cmd_tension_cmd_decode(w.tension_cmd);
    if (!std::isfinite(tension_cmd_N_) || tension_cmd_N_ < static_cast<float>(meta::kWinchCmdTensionCmdRange.minimum) ||
        tension_cmd_N_ > static_cast<float>(meta::kWinchCmdTensionCmdRange.maximum)) {
      violated("WINCH_CMD tension not finite or outside the frame's range", s, cycle_);
    }
  }

  // Drives the node into `target` with valid traffic only; false if it did not get there.
  bool reach(NodeState target, FuzzInput& in) {
    if (target == NodeState::Boot) return node_.state() == NodeState::Boot;
    if (!node_.init(kNonce)) return false;
    good_cycle();
    if (target == NodeState::Idle) return node_.state() == NodeState::Idle;
    if (target == NodeState::Fault) {
      if (in.u8() % 2 == 0) {
        host_command(TRUNK_CAN_HOST_CMD_COMMAND_ABORT_CHOICE, 0, 0, 0);
        node_.poll();
      } else {  // the hip drive reports a fault
        sync(sync_counter_++);
        hip_fb(0, 0, TRUNK_CAN_HIP_FB_DRIVE_STATE_FAULT_CHOICE);
        winch_fb(trunk_can_winch_fb_tension_encode(tension_cmd_N_), TRUNK_CAN_WINCH_FB_WINCH_STATE_ENABLED_CHOICE);
        operate_and_step();
      }
      return node_.state() == NodeState::Fault;
    }
    // A valid START: K_low 100..5000 N·m/rad, Ts 60..120 ms (short prefixes, yet a swing whose velocity
    // stays inside the firmware's plausibility bound, as a real hip's must), K_high of the table's range.
    const uint16_t k_low_raw = static_cast<uint16_t>(in.range(1000, 50000));
    const uint16_t ts_raw = static_cast<uint16_t>(in.range(60, 120));
    const uint16_t k_high_raw = static_cast<uint16_t>(in.range(1000, 50000));
    signed_command(TRUNK_CAN_HOST_CMD_COMMAND_ARM_CHOICE, 0, 0, 0);
    for (uint32_t i = 0; i < config_.host_cmd_min_interval_cycles; ++i) good_cycle();  // then the Start may follow
    signed_command(TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE, k_low_raw, ts_raw, k_high_raw);
    const uint64_t bound = 8u * 120u + 2000u + 100u;  // cycles: 8·Ts + hold + margin
    for (uint64_t i = 0; i < bound && node_.state() != target; ++i) {
      good_cycle();
      if (node_.state() == NodeState::Fault) return false;
    }
    return node_.state() == target;
  }

  // One operation of the program.
  void operate(FuzzInput& in) {
    const NodeState before = node_.state();
    const uint32_t host_commands_before = node_.telemetry().host_commands;
    const uint32_t verified_before = node_.telemetry().auth.verified;
    sent_operator_auth_ = false;
    const uint8_t op = in.u8();
    switch (op % 12) {
      case 0:
      case 1: {  // an arbitrary frame: an id of the DBC, or any id; any DLC; any payload
        CanFrame f;
        const uint8_t pick = in.u8();
        f.id = pick < 200 ? meta::kAll[pick % meta::kMessageCount].frame_id : in.u32();
        f.dlc = in.u8() < 200 ? static_cast<uint8_t>(in.u8() % 9) : in.u8();
        for (uint8_t& b : f.data) b = in.u8();
        if (in.u8() % 2 == 0) {
          node_.on_frame(f);
        } else {
          port_.rx.push_back(f);
          node_.poll();
        }
        break;
      }
      case 2: {  // a robot cycle with arbitrary feedback values (raw, anything the frames can carry)
        const uint8_t mask = in.u8();
        if (mask & 1u) sync(in.u8() < 200 ? sync_counter_++ : in.u8());
        if (mask & 2u) hip_fb(static_cast<int32_t>(in.u32()), static_cast<int16_t>(in.u16()), in.u8() % 4);
        if (mask & 4u) winch_fb(in.u16(), in.u8() % 4);
        if (mask & 8u) posture();
        node_.poll();
        if (node_.cycle_ready() || (mask & 16u)) step();
        break;
      }
      case 3:
      case 4:  // a valid cycle (so the fuzzer can stay in Running/Hold and go deeper)
        good_cycle();
        break;
      case 5: {  // a host command with valid E2E and arbitrary content
        const uint8_t command = in.u8() % 16;
        const uint16_t k_low = in.u16(), ts = in.u16(), k_high = in.u16();
        host_command(command, k_low, ts, k_high);
        node_.poll();
        break;
      }
      case 6:  // the port reports an error
        port_.inject = in.u8() % 2 ? CanStatus::BusError : CanStatus::InvalidFrame;
        node_.poll();
        break;
      case 7:  // a control step whether or not a cycle was assembled (real-time loop)
        step();
        break;
      case 9: {  // the operator: an Arm, a Start of valid values, or a ResetFaults, signed
        const uint8_t which = in.u8() % 3;
        if (which == 0) {
          signed_command(TRUNK_CAN_HOST_CMD_COMMAND_ARM_CHOICE, 0, 0, 0);
        } else if (which == 1) {
          signed_command(TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE, static_cast<uint16_t>(in.range(1000, 50000)),
                         static_cast<uint16_t>(in.range(60, 120)), static_cast<uint16_t>(in.range(1000, 50000)));
        } else {
          signed_command(TRUNK_CAN_HOST_CMD_COMMAND_RESET_FAULTS_CHOICE, 0, 0, 0);
        }
        node_.poll();
        break;
      }
      case 10: {  // an attacker: the operator's last signed pair again, or a command signed with another key
        if (have_signed_ && in.u8() % 2 == 0) {
          port_.rx.push_back(last_signed_[0]);
          port_.rx.push_back(last_signed_[1]);
        } else {
          crypto::AesKey other = config_.auth.key;
          other[in.u8() % other.size()] ^= static_cast<uint8_t>(1u + in.u8() % 255u);
          const CanFrame cmd = host_command(static_cast<uint8_t>(in.u8() % 5), in.u16(), in.u16(), in.u16());
          port_.rx.push_back(testing::host_auth_frame(cmd, other, in.u8() % 2 ? kNonce : in.u32(), in.u32() & 0xFFFFFFu));
        }
        node_.poll();
        break;
      }
      case 11: {  // a HOST_AUTH of arbitrary bytes, after a command or alone
        if (in.u8() % 2) host_command(static_cast<uint8_t>(in.u8() % 5), in.u16(), in.u16(), in.u16());
        CanFrame f = testing::frame_of(meta::kHostAuth);
        for (uint8_t i = 0; i < f.dlc; ++i) f.data[i] = in.u8();
        port_.rx.push_back(f);
        node_.poll();
        break;
      }
      default:  // several silent steps: the watchdogs
        for (uint8_t i = 0, n = static_cast<uint8_t>(in.u8() % 16); i < n; ++i) step();
        break;
    }
    check_counters();
    const NodeState after = node_.state();
    if (before == NodeState::Fault && after != NodeState::Fault &&
        !(after == NodeState::Idle && node_.telemetry().host_commands > host_commands_before)) {
      violated("left Fault without a host ResetFaults", after, cycle_);
    }
    if (node_.telemetry().auth.verified != verified_before && !sent_operator_auth_) {
      violated("a HOST_AUTH verified that the operator did not sign", after, cycle_);
    }
    if (before == NodeState::Idle && after == NodeState::Running && ++runs_started_ > operator_starts_) {
      violated("a run started without the operator's signed Start", after, cycle_);
    }
    if (before == NodeState::Fault && after == NodeState::Idle && ++fault_resets_ > operator_resets_) {
      violated("a Fault left without the operator's signed ResetFaults", after, cycle_);
    }
    if (before == NodeState::Boot && after != NodeState::Boot && after != NodeState::Fault) {
      violated("left Boot for a state other than Fault without init()", after, cycle_);
    }
  }

  FirmwareNode& node() { return node_; }
  // The program's own count starts after the valid prefix (whose signed Start reach() sent).
  void begin_program() { operator_starts_ = operator_resets_ = runs_started_ = fault_resets_ = 0; }

 private:
  static constexpr uint32_t kNonce = 0xF0220001u;
  FirmwareConfig config_;
  FuzzPort port_;
  FirmwareNode node_;
  uint8_t sync_counter_ = 0, host_counter_ = 0;
  uint32_t hip_alive_ = 0, winch_alive_ = 0;
  float drive_torque_Nm_ = 0.0f;  // what the drive applies: the last HIP_CMD
  uint64_t cycle_ = 0;
  float last_theta_d_ = 0.0f;
  float tension_cmd_N_ = 2000.0f;
  can::E2EReceiver hip_rx_{meta::kHipCmd.e2e_data_id, meta::kHipCmd.dlc, 1};
  can::E2EReceiver winch_rx_{meta::kWinchCmd.e2e_data_id, meta::kWinchCmd.dlc, 1};
  bool hip_seen_ = false, winch_seen_ = false;
  // The authenticated path: the operator's counter and last signed pair, and what it asked for.
  uint32_t freshness_ = 0;
  CanFrame last_signed_[2] = {};
  bool have_signed_ = false, sent_operator_auth_ = false;
  uint32_t operator_starts_ = 0, operator_resets_ = 0, runs_started_ = 0, fault_resets_ = 0;
};

constexpr NodeState kStates[] = {NodeState::Boot, NodeState::Idle,  NodeState::Running,
                                 NodeState::Hold, NodeState::Done, NodeState::Fault};
constexpr size_t kMaxOperations = 1000;  // keeps one input fast

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  FuzzInput in(data, size);
  const NodeState target = kStates[in.u8() % 6];
  const uint8_t variant = in.u8();
  FirmwareConfig config;
  if (variant & 1u) config.hip_pd.torque_limit_Nm = static_cast<float>(1u + in.u16() % 1200u);
  const float holds_s[] = {0.02f, 0.0f, config.hold_s};
  config.hold_s = holds_s[(variant >> 1) % 3];
  if (target == NodeState::Hold && config.hold_s == 0.0f) config.hold_s = holds_s[0];  // hold 0 skips Hold
  Harness h(config);
  if (!h.reach(target, in)) {
    std::fprintf(stderr, "firmware_node fuzz: the valid prefix did not reach %s (now %s, fault flags 0x%x)\n",
                 to_string(target), to_string(h.node().state()),
                 static_cast<unsigned>(h.node().telemetry().fault_flags));
    std::abort();
  }
  h.begin_program();
  for (size_t i = 0; i < kMaxOperations && !in.empty(); ++i) h.operate(in);
  return 0;
}
