// The fault-injecting layer between the firmware and the rest of the bus: a CanPort in front of the
// firmware's own port. Frames the firmware receives (from the twin's nodes and the host) and frames it
// sends (to the drive and the winch) pass through it and get the bus faults of fault_spec.hpp that are
// active at the current cycle's time. Used by the SIL session (in front of the in-memory bus port) and by
// the HIL gateway (between two SocketCAN buses). Without faults it passes every frame unchanged, in order.
//
// Time has the cycle's granularity: begin_cycle(t) at each cycle boundary releases delayed and deferred
// frames that are due. Babble models the bus's capacity: per cycle bitrate x period bits, of which the
// babbler takes `load` at top priority; the other frames use what is left in the order they come, what
// does not fit waits for the next cycle, and a node's transmit queue of kQueueDepth frames drops the rest.
// Deterministic: every random choice comes from a seeded generator per fault.
#pragma once

#include <cstdint>
#include <deque>
#include <random>
#include <vector>

#include "faults/fault_spec.hpp"
#include "hal/can_port.hpp"

namespace trunk::sim::faults {

class BusFaultInjector final : public fw::CanPort {
 public:
  static constexpr size_t kQueueDepth = 16;  // frames one direction may wait for bus time

  // Keeps the bus faults of `faults` (plant faults are the nodes' business).
  BusFaultInjector(fw::CanPort& inner, const std::vector<FaultSpec>& faults, double control_period_s);
  // A copy of `other`'s state in front of another port (the SIL's snapshot at t = 0).
  BusFaultInjector(const BusFaultInjector& other, fw::CanPort& inner) : BusFaultInjector(other) { inner_ = &inner; }
  BusFaultInjector& operator=(const BusFaultInjector&) = delete;

  // The cycle boundary at transition time t_s: releases what is due (outbound frames go to the bus).
  void begin_cycle(double t_s);
  // From the firmware to the bus.
  fw::CanStatus send(const fw::CanFrame& frame) override;
  // From the bus to the firmware.
  fw::CanStatus receive(fw::CanFrame& out) override;

  bool empty() const { return faults_.empty(); }
  std::vector<InjectionRecord> records() const;

 private:
  BusFaultInjector(const BusFaultInjector&) = default;

  struct Active {
    FaultSpec spec;
    InjectionRecord record;
    std::mt19937_64 rng;
    uint32_t burst_left = 0;
    bool burst_started = false;
    bool holding = false;  // reorder: a frame waits for the next of its id
    fw::CanFrame held{};
    std::deque<std::pair<double, fw::CanFrame>> history;  // replay: recent frames and their time
  };
  struct Timed {
    double release_t_s;
    fw::CanFrame frame;
  };

  bool matches(const Active& a, const fw::CanFrame& f, bool inbound) const;
  double uniform(Active& a);
  // Applies the faults to one frame; appends what goes on (with extra delay) to `out`.
  void apply(const fw::CanFrame& frame, bool inbound, std::vector<Timed>& out);
  // Bus time for one frame: true if it fits in this cycle's remaining capacity.
  bool take_bus_time(const fw::CanFrame& frame);
  void emit_inbound(const fw::CanFrame& frame);
  fw::CanStatus emit_outbound(const fw::CanFrame& frame);

  fw::CanPort* inner_;
  std::vector<Active> faults_;
  double period_s_;
  double t_s_ = -1e300;
  double budget_bits_ = 0.0;
  bool babbling_ = false;
  std::vector<Timed> delayed_in_, delayed_out_;
  std::deque<fw::CanFrame> ready_in_;
  std::deque<fw::CanFrame> deferred_in_, deferred_out_;
  std::vector<Timed> scratch_;
};

// Worst-case length of a classical CAN 2.0A data frame on the wire, bit stuffing included.
uint32_t can_frame_bits(uint8_t dlc);

}  // namespace trunk::sim::faults
