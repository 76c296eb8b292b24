#include "sil/sil_session.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <stdexcept>
#include <string>

#include "app/fault_flags.hpp"
#include "app/firmware_node.hpp"
#include "faults/bus_fault_injector.hpp"
#include "hal/in_memory_bus.hpp"
#include "sil/host_authenticator.hpp"
#include "sil/host_command.hpp"
#include "sil/twin_cycle.hpp"
#include "trunk_can_meta.hpp"

namespace trunk::sim {
namespace {

constexpr size_t kFirmwarePort = 0;
constexpr size_t kRobotPort = 1;
constexpr size_t kHostPort = 2;
constexpr uint32_t kSilBootNonce = 0x511B0075u;

fw::CanFrame host_cmd(const HostCommandArgs& args, uint8_t counter) {
  fw::CanFrame cmd{};
  if (!make_host_command(args, counter, cmd)) {
    throw std::invalid_argument("K_low, Ts or K_high cannot be encoded in HOST_CMD (see the DBC's ranges)");
  }
  return cmd;
}

// The host's command with its HOST_AUTH.
void send_signed(fw::InMemoryBus::Port& host, HostAuthenticator& auth, const fw::CanFrame& cmd,
                 std::vector<fw::CanFrame>* record = nullptr) {
  fw::CanFrame tag{};
  if (!auth.sign(cmd, tag)) throw std::logic_error("SIL host: no FW_AUTH heard before the Arm");
  host.send(cmd);
  host.send(tag);
  if (record != nullptr) {
    record->push_back(cmd);
    record->push_back(tag);
  }
}

// The tap keeps one cycle's frames for a frame observer (a few dozen at most; more are counted, not kept).
constexpr size_t kTapCapacity = 256;

fw::InMemoryBus::Config bus_config() { return fw::InMemoryBus::Config{3, 64, kTapCapacity}; }

}  // namespace

struct SilSession::Parts {
  Parts(const SilConfig& c)
      : bus(bus_config()),
        injector(bus.port(kFirmwarePort), c.faults, c.twin.control_period_s),
        firmware(c.firmware, injector),
        robot(c.twin, sil_nodes_config(c), bus.port(kRobotPort)),
        host_auth(c.host_key) {
    robot.set_plant_faults(c.faults);
  }
  Parts(const Parts& settled, const SilConfig& c)
      : bus(bus_config()),
        injector(settled.injector, bus.port(kFirmwarePort)),
        firmware(settled.firmware, injector),
        robot(settled.robot, c.twin, bus.port(kRobotPort)),
        host_auth(settled.host_auth),
        host_e2e_counter(settled.host_e2e_counter),
        operator_frames(settled.operator_frames),
        cycles_not_ready(settled.cycles_not_ready) {}

  fw::InMemoryBus bus;
  faults::BusFaultInjector injector;  // between the firmware and the bus; without faults a pass-through
  fw::FirmwareNode firmware;
  TwinCycle robot;
  HostAuthenticator host_auth;  // the host's side of the authenticated commands
  uint8_t host_e2e_counter = 0;  // the host's HOST_CMD stream (the attacks continue it)
  std::vector<fw::CanFrame> operator_frames;  // the operator's signed frames of this boot (for a replay)
  std::vector<AttackRecord> attacks;
  std::vector<int64_t> attack_judged_cycle;  // when each attack's result is read
  uint64_t cycles_not_ready = 0;
  std::vector<FirmwareFaultEvent> fault_events;
  std::string start_result;
  double peak_hip_torque_cmd_Nm = 0.0;
};

SilSession::SilSession(const SilConfig& config) : config_(config) {
  validate_sil_config(config_);
  const auto t0 = std::chrono::steady_clock::now();
  parts_ = std::make_unique<Parts>(config_);
  // A fixed boot nonce: SIL is deterministic to the bit, its CAN log included (a boot of trunk-fw or of
  // the target draws its own).
  if (!parts_->firmware.init(kSilBootNonce)) {
    throw std::invalid_argument(std::string("the firmware refused its configuration: ") +
                                fw::to_string(parts_->firmware.telemetry().config_error));
  }
  wall_s_ = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

SilSession::SilSession(const SilSession& settled, const SilConfig& config) : config_(config) {
  validate_sil_config(config_);
  if (!settled.settled()) throw std::invalid_argument("SIL snapshot: the session to copy is not settled");
  if (!config_.faults.empty() || !settled.config_.faults.empty()) {
    // A fault may act while settling: a run with faults settles itself (trunk-sim run does).
    throw std::invalid_argument("SIL snapshot: runs with faults are not run from a settled snapshot");
  }
  if (settled.parts_->robot.cycle() != config_.twin.settle_cycles()) {
    throw std::invalid_argument("SIL snapshot: the settling time differs");
  }
  parts_ = std::make_unique<Parts>(*settled.parts_, config_);
}

SilSession::~SilSession() = default;

bool SilSession::settled() const { return parts_->robot.cycle() >= config_.twin.settle_cycles(); }

void SilSession::cycle(const std::function<void(const SilCycleView&)>& on_cycle) {
  Parts& p = *parts_;
  fw::InMemoryBus::Port& host = p.bus.port(kHostPort);
  const int64_t start_cycle = config_.twin.settle_cycles();
  const bool starting = p.robot.cycle() == start_cycle;
  const bool with_faults = !config_.faults.empty();
  if (with_faults) p.injector.begin_cycle(static_cast<double>(p.robot.cycle() - start_cycle) * config_.twin.control_period_s);
  if (with_faults) play_attacks(host);
  if (p.robot.cycle() == start_cycle - arm_lead_cycles(config_)) {
    send_signed(host, p.host_auth, host_cmd(HostCommandArgs{HostCommand::Arm}, p.host_e2e_counter++), &p.operator_frames);
  }
  if (starting) {
    const HostCommandArgs start{HostCommand::Start, config_.k_low_Nm_rad, config_.twin.ts_s, config_.k_high_Nm_rad};
    send_signed(host, p.host_auth, host_cmd(start, p.host_e2e_counter++), &p.operator_frames);
  }
  p.robot.send_cycle_frames();

  const uint16_t faults_before = p.firmware.telemetry().fault_flags;
  const uint32_t host_commands_before = p.firmware.telemetry().host_commands;
  p.firmware.poll();
  if (!p.firmware.cycle_ready()) ++p.cycles_not_ready;
  p.firmware.step();
  if (with_faults) {
    const fw::FirmwareTelemetry& t = p.firmware.telemetry();
    const double t_s = static_cast<double>(p.robot.cycle() - start_cycle) * config_.twin.control_period_s;
    const auto fresh = static_cast<uint16_t>(t.fault_flags & ~faults_before);
    if (fresh != 0u) {
      p.fault_events.push_back(FirmwareFaultEvent{t_s, fresh, fw::emcy_error_code(fresh), fw::to_string(t.state)});
    }
    if (starting) {
      p.start_result = t.host_commands == host_commands_before ? "not received" : fw::to_string(t.last_cmd_result);
    }
    if (t_s >= 0.0 && t.hip_enable) {
      p.peak_hip_torque_cmd_Nm = std::max(p.peak_hip_torque_cmd_Nm, static_cast<double>(std::fabs(t.hip_torque_cmd_Nm)));
    }
  } else if (starting) {
    const fw::FirmwareTelemetry& t = p.firmware.telemetry();
    if (t.last_cmd_result != fw::CmdResult::Accepted || t.state != fw::NodeState::Running) {
      throw std::invalid_argument(std::string("the firmware refused the START command: ") +
                                  fw::to_string(t.last_cmd_result));
    }
  }

  for (size_t i = 0; i < p.attack_judged_cycle.size(); ++i) {
    if (p.attack_judged_cycle[i] == p.robot.cycle()) p.attacks[i].result = fw::to_string(p.firmware.telemetry().last_cmd_result);
  }
  p.robot.poll();
  fw::CanFrame heard{};
  while (host.receive(heard) == fw::CanStatus::Ok) p.host_auth.observe(heard);
  if (on_frame_) {
    const double boundary_s = static_cast<double>(p.robot.cycle()) * config_.twin.control_period_s;
    if (p.bus.tap_dropped() != 0) throw std::runtime_error("CAN log: more than 256 frames in one cycle");
    for (size_t i = 0; i < p.bus.tap_size(); ++i) on_frame_(boundary_s + 1e-6 * static_cast<double>(i), p.bus.tap(i).frame);
  }
  p.bus.clear_tap();
  const RobotCommands& applied = p.robot.step();
  if (on_cycle) on_cycle(SilCycleView{p.robot.twin(), p.firmware.telemetry(), applied});
}

void SilSession::play_attacks(fw::InMemoryBus::Port& host) {
  Parts& p = *parts_;
  const int64_t start_cycle = config_.twin.settle_cycles();
  const int64_t cycle = p.robot.cycle();
  const double t_s = static_cast<double>(cycle - start_cycle) * config_.twin.control_period_s;
  // An attacker that knows the protocol sends its Arm, waits out the minimum interval as the operator does,
  // then its Start: part 0 at the onset, part 1 arm_lead_cycles later.
  const int64_t lead = arm_lead_cycles(config_);
  const HostCommandArgs arm{HostCommand::Arm};
  const HostCommandArgs start{HostCommand::Start, config_.k_low_Nm_rad, config_.twin.ts_s, config_.k_high_Nm_rad};
  auto send_with_tag = [&](const fw::CanFrame& cmd, const fw::crypto::AesKey& key, uint32_t nonce, uint32_t freshness,
                           bool forge) {
    fw::CanFrame tag{};
    tag.id = can::meta::kHostAuth.frame_id;
    tag.dlc = can::meta::kHostAuth.dlc;
    uint8_t bytes[8];
    std::copy(cmd.data, cmd.data + 8, bytes);
    fw::CommandAuthenticator::sign(key, bytes, nonce, freshness, tag.data);
    if (forge) {
      for (int i = 3; i < 8; ++i) tag.data[i] = static_cast<uint8_t>(tag.data[i] ^ (0xA5 + i));  // a made-up MAC
    }
    host.send(cmd);
    host.send(tag);
  };
  for (const faults::FaultSpec& f : config_.faults) {
    if (!f.is_attack()) continue;
    const int64_t onset =
        std::max<int64_t>(static_cast<int64_t>(std::ceil(f.start_s / config_.twin.control_period_s - 1e-9)) + start_cycle, 1);
    const bool one_part = f.kind == faults::FaultKind::AttackNoAuth || f.kind == faults::FaultKind::AttackNoArm;
    const int part = cycle == onset ? 0 : (!one_part && cycle == onset + lead) ? 1 : -1;
    if (part < 0) continue;
    const HostCommandArgs& what = one_part || part == 1 ? start : arm;
    const uint32_t nonce = p.host_auth.boot_nonce();
    const uint32_t fresh = p.firmware.telemetry().auth.freshness + 1;  // what FW_AUTH announced, + 1
    fw::crypto::AesKey other_key = config_.host_key;
    other_key[0] ^= 0x5A;
    switch (f.kind) {
      case faults::FaultKind::AttackNoAuth: host.send(host_cmd(start, p.host_e2e_counter++)); break;
      case faults::FaultKind::AttackNoArm:
        send_with_tag(host_cmd(start, p.host_e2e_counter++), config_.host_key, nonce, fresh, false);
        break;
      case faults::FaultKind::AttackReplaySameBoot:  // the operator's Arm, then its Start, verbatim
        for (size_t i = 0; i < 2 && 2 * part + i < p.operator_frames.size(); ++i) host.send(p.operator_frames[2 * part + i]);
        break;
      case faults::FaultKind::AttackReplayOtherBoot:
        send_with_tag(host_cmd(what, p.host_e2e_counter++), config_.host_key, nonce ^ 0x9E3779B9u, fresh, false);
        break;
      case faults::FaultKind::AttackForgedMac:
        send_with_tag(host_cmd(what, p.host_e2e_counter++), config_.host_key, nonce, fresh, true);
        break;
      case faults::FaultKind::AttackWrongKey:
        send_with_tag(host_cmd(what, p.host_e2e_counter++), other_key, nonce, fresh, false);
        break;
      default: break;
    }
    if (part == 0) {
      p.attacks.push_back(AttackRecord{f.text, t_s, ""});
      p.attack_judged_cycle.push_back(onset + (one_part ? 0 : lead) +
                                      static_cast<int64_t>(config_.firmware.auth_pair_window_cycles) + 1);
    }
  }
}

void SilSession::observe_frames(SilFrameObserver on_frame) { on_frame_ = std::move(on_frame); }

void SilSession::settle(const std::function<void(const SilCycleView&)>& on_cycle) {
  const auto t0 = std::chrono::steady_clock::now();
  while (!settled() && !parts_->robot.finished()) cycle(on_cycle);
  wall_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

SilResult SilSession::run(const std::function<void(const SilCycleView&)>& on_cycle) {
  settle(on_cycle);
  const auto t0 = std::chrono::steady_clock::now();
  SilResult out;
  Parts& p = *parts_;
  while (!p.robot.finished()) cycle(on_cycle);
  out.run = p.robot.twin().result();
  out.cycles = p.robot.cycle();
  out.cycles_not_ready = p.cycles_not_ready;
  out.firmware_state = fw::to_string(p.firmware.state());
  out.firmware_faults = p.firmware.telemetry().fault_flags;
  out.firmware_rx = p.firmware.telemetry().rx;
  out.nodes = p.robot.nodes().counters();
  if (!config_.faults.empty()) {
    out.faults_injected = p.injector.records();
    for (const faults::InjectionRecord& r : p.robot.nodes().plant_fault_records()) out.faults_injected.push_back(r);
    for (const faults::FaultSpec& f : config_.faults) {  // the host's attacks: when their frames went out
      if (!f.is_attack()) continue;
      faults::InjectionRecord r{f.text, faults::kind_name(f.kind), f.target, f.start_s, f.duration_s};
      for (const AttackRecord& a : p.attacks) {
        if (a.spec == f.text) faults::note_applied(r, a.t_s);
      }
      out.faults_injected.push_back(r);
    }
    out.fault_events = p.fault_events;
    out.start_result = p.start_result;
    out.peak_hip_torque_cmd_Nm = p.peak_hip_torque_cmd_Nm;
    out.hip_held_cycles = p.firmware.telemetry().hip_held_cycles;
    out.monitor = p.firmware.telemetry().monitor;
    out.fault_reaction = fw::to_string(p.firmware.telemetry().reaction);
    out.drive_state = drive_state_name(p.robot.nodes().hip_state());
    out.attacks = p.attacks;
  }
  wall_s_ += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  out.wall_s = wall_s_;
  return out;
}

}  // namespace trunk::sim
