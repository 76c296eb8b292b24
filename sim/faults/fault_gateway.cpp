#include "faults/fault_gateway.hpp"

#include "app/fault_flags.hpp"
#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace trunk::sim::faults {

fw::CanStatus FaultGateway::Feed::send(const fw::CanFrame& frame) {
  const fw::CanStatus s = twin_.send(frame);
  if (s == fw::CanStatus::Ok) {
    ++counters_.to_twin;
  } else {
    ++counters_.send_failures;
  }
  return s;
}

fw::CanStatus FaultGateway::Feed::receive(fw::CanFrame& out) {
  if (queue_.empty()) return fw::CanStatus::WouldBlock;
  out = queue_.front();
  queue_.pop_front();
  return fw::CanStatus::Ok;
}

FaultGateway::FaultGateway(fw::CanPort& fw_side, fw::CanPort& twin_side, const Config& config)
    : fw_(fw_side),
      twin_(twin_side),
      config_(config),
      feed_(twin_side, counters_),
      injector_(feed_, config.faults, config.control_period_s) {}

void FaultGateway::begin_cycle(double t_s) {
  t_s_ = t_s;
  injector_.begin_cycle(t_s);
  deliver();
}

void FaultGateway::deliver() {
  fw::CanFrame f{};
  while (injector_.receive(f) == fw::CanStatus::Ok) {
    if (fw_.send(f) == fw::CanStatus::Ok) {
      ++counters_.to_firmware;
    } else {
      ++counters_.send_failures;
    }
  }
}

void FaultGateway::from_twin(const fw::CanFrame& frame) {
  if (frame.id == kTurnId) {
    deliver();
    fw::CanFrame turn{};
    turn.id = kTurnId;
    if (fw_.send(turn) == fw::CanStatus::Ok) ++counters_.turns_to_firmware;
    return;
  }
  ++counters_.from_twin;
  if (frame.id == can::meta::kHostCmd.frame_id && !started_ && frame.dlc == can::meta::kHostCmd.dlc) {
    trunk_can_host_cmd_t cmd{};
    if (trunk_can_host_cmd_unpack(&cmd, frame.data, frame.dlc) == 0 &&
        cmd.command == TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE) {
      started_ = true;
      start_sync_ = syncs_;
      skip_next_sync_ = true;
      begin_cycle(0.0);
    }
  } else if (frame.id == can::meta::kSync.frame_id) {
    const int64_t k = syncs_++;
    if (skip_next_sync_) {
      skip_next_sync_ = false;
    } else {
      const double period = config_.control_period_s;
      double t = started_ ? static_cast<double>(k - start_sync_) * period
                          : static_cast<double>(k - config_.settle_cycles) * period;
      // Real time: the robot stands at t = 0 sending SYNC until the START comes; before it, t < 0.
      if (!started_ && t > -period) t = -period;
      begin_cycle(t);
    }
  }
  feed_.push(frame);
  deliver();
}

void FaultGateway::watch_firmware(const fw::CanFrame& frame) {
  uint16_t flags = fw_flags_;
  uint8_t state = 0xFF;
  if (frame.id == can::meta::kFwStatus.frame_id && frame.dlc == can::meta::kFwStatus.dlc) {
    trunk_can_fw_status_t s{};
    if (trunk_can_fw_status_unpack(&s, frame.data, frame.dlc) != 0) return;
    flags = s.fault_flags;
    state = s.state;
  } else if (frame.id == can::meta::kEmcyFw.frame_id && frame.dlc == can::meta::kEmcyFw.dlc) {
    trunk_can_emcy_fw_t e{};
    if (trunk_can_emcy_fw_unpack(&e, frame.data, frame.dlc) != 0) return;
    flags = e.fault_flags;
  } else {
    return;
  }
  const auto fresh = static_cast<uint16_t>(flags & ~fw_flags_);
  fw_flags_ = flags;  // a ResetFaults clears them: a later fault is news again
  if (fresh == 0u) return;
  const char* state_name = state == 0xFF ? "" : can::meta::fw_status_state_name(state);
  events_.push_back(FirmwareEvent{t_s_, fresh, fw::emcy_error_code(fresh), state_name});
}

void FaultGateway::from_firmware(const fw::CanFrame& frame) {
  if (frame.id == kTurnId) {
    if (twin_.send(frame) == fw::CanStatus::Ok) ++counters_.turns_to_twin;
    return;
  }
  ++counters_.from_firmware;
  watch_firmware(frame);
  (void)injector_.send(frame);  // a bus-off firmware's frames are lost here (it cannot know on vcan)
}

nlohmann::ordered_json FaultGateway::report() const {
  nlohmann::ordered_json j;
  j["faults_injected"] = injections_json(injector_.records());
  nlohmann::ordered_json events = nlohmann::ordered_json::array();
  for (const FirmwareEvent& e : events_) {
    nlohmann::ordered_json names = nlohmann::ordered_json::array();
    for (int bit = 0; bit < 16; ++bit) {
      if ((e.new_flags >> bit) & 1u) names.push_back(fw::fault_flag_name(static_cast<fw::FaultFlags>(1u << bit)));
    }
    events.push_back({{"t_s", e.t_s}, {"flags", names}, {"emcy_code", e.emcy_code}, {"state", e.state}});
  }
  j["firmware_fault_events"] = events;
  j["gateway"] = {{"frames_from_twin", counters_.from_twin},      {"frames_to_firmware", counters_.to_firmware},
                  {"frames_from_firmware", counters_.from_firmware}, {"frames_to_twin", counters_.to_twin},
                  {"turns_to_firmware", counters_.turns_to_firmware}, {"turns_to_twin", counters_.turns_to_twin},
                  {"send_failures", counters_.send_failures},       {"started", started_}};
  return j;
}

}  // namespace trunk::sim::faults
