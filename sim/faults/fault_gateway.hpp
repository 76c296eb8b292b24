// The HIL fault gateway's logic: the project's own CAN gateway between two buses, the firmware's (vcan0)
// and the twin's (vcan1: the robot's nodes and the host). Every frame is forwarded both ways through one
// BusFaultInjector, exactly as the SIL session puts it in front of the firmware's port: what the
// firmware receives gets the bus faults, and what it sends where the fault says so (busoff:FW, faults
// on HIP_CMD / WINCH_CMD ...). The program around it (fault_gateway_main.cpp) owns the sockets.
//
// Time: the cycle boundaries are the twin's SYNC frames, seen here before any fault (a fault that drops
// SYNC for the firmware still gives the gateway its clock). t = (k - settle_cycles) x period for the
// k-th SYNC before the host's START; the host's HOST_CMD Start opens t = 0 at once (in SIL the START is
// sent in the cycle of t = 0, after that cycle's boundary), and the SYNC that follows it is that cycle.
//
// Lockstep turns (kTurnId, not a DBC frame; only on a run with a gateway): with faults a cycle cannot be
// recognised by its frames any more (a dropped HIP_FB, a silent drive), so the twin marks the end of its
// cycle's frames with a turn frame; the gateway delivers what the faults let through to the firmware,
// then passes the turn on; trunk-fw --lockstep-turns steps once per turn and answers with a turn after
// its frames, which the gateway passes back to the twin, which then steps its physics. The order of SIL
// (boundary, robot's frames, firmware poll + step, robot poll + step), on two buses. Turns are never
// faulted. In real time there are no turns: frames are forwarded as they come.
//
// The firmware's fault events (FW_STATUS / EMCY_FW as the firmware sent them, before any fault, the new
// flags at the cycle they appeared) and the injector's records go to the run's JSON (report()).
#pragma once

#include <cstdint>
#include <deque>
#include <string>
#include <vector>

#include <nlohmann/json.hpp>

#include "faults/bus_fault_injector.hpp"
#include "faults/fault_spec.hpp"
#include "hal/can_port.hpp"
#include "hal/lockstep_turn.hpp"

namespace trunk::sim::faults {

class FaultGateway {
 public:
  static constexpr uint32_t kTurnId = fw::kLockstepTurnId;

  struct Config {
    std::vector<FaultSpec> faults;
    double control_period_s = 0.001;
    int64_t settle_cycles = 0;
  };
  struct Counters {
    uint64_t from_twin = 0, to_firmware = 0, from_firmware = 0, to_twin = 0;
    uint64_t turns_to_firmware = 0, turns_to_twin = 0;
    uint64_t send_failures = 0;  // a bus refused a forwarded frame
  };
  struct FirmwareEvent {
    double t_s;
    uint16_t new_flags;
    uint16_t emcy_code;
    std::string state;
  };

  // Both ports outlive the gateway: fw_side is the firmware's bus, twin_side the twin's and the host's.
  FaultGateway(fw::CanPort& fw_side, fw::CanPort& twin_side, const Config& config);
  FaultGateway(const FaultGateway&) = delete;
  FaultGateway& operator=(const FaultGateway&) = delete;

  // A frame that arrived on the twin's bus / on the firmware's bus.
  void from_twin(const fw::CanFrame& frame);
  void from_firmware(const fw::CanFrame& frame);

  double t_s() const { return t_s_; }
  bool started() const { return started_; }
  const Counters& counters() const { return counters_; }
  const std::vector<FirmwareEvent>& firmware_events() const { return events_; }
  std::vector<InjectionRecord> records() const { return injector_.records(); }
  // {"faults_injected": [...], "firmware_fault_events": [...], "gateway": {counters}}
  nlohmann::ordered_json report() const;

 private:
  // The injector's "bus" side: frames of the twin's bus handed in one by one; sends go to the twin's bus.
  class Feed final : public fw::CanPort {
   public:
    Feed(fw::CanPort& twin_side, Counters& counters) : twin_(twin_side), counters_(counters) {}
    void push(const fw::CanFrame& f) { queue_.push_back(f); }
    fw::CanStatus send(const fw::CanFrame& frame) override;
    fw::CanStatus receive(fw::CanFrame& out) override;

   private:
    fw::CanPort& twin_;
    Counters& counters_;
    std::deque<fw::CanFrame> queue_;
  };

  void begin_cycle(double t_s);
  void deliver();  // what the injector lets through, to the firmware
  void watch_firmware(const fw::CanFrame& frame);

  fw::CanPort& fw_;
  fw::CanPort& twin_;
  Config config_;
  Counters counters_;
  Feed feed_;
  BusFaultInjector injector_;
  bool started_ = false;
  int64_t syncs_ = 0;            // SYNC frames seen
  int64_t start_sync_ = 0;       // index of the SYNC of t = 0
  bool skip_next_sync_ = false;  // the START already opened its cycle
  double t_s_ = -1e300;
  uint16_t fw_flags_ = 0;        // latched flags the firmware has reported
  std::vector<FirmwareEvent> events_;
};

}  // namespace trunk::sim::faults
