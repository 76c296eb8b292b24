// A CAN bus inside one process, for SIL runs and unit tests. Like a real bus it is a broadcast
// medium: a frame sent on one port is delivered, in send order, to every other open port (not back
// to the sender, as a CAN controller does not receive its own frames). Every port has a fixed-size
// receive FIFO; all memory is allocated in the constructor, none afterwards. A full FIFO drops the
// new frame and counts an overrun, like a CAN controller's receive FIFO; the sender is not told.
//
// For tests: a tap records every frame put on the bus (with its sender and a sequence number), and
// inject() delivers arbitrary frames, even ones no CAN controller could send (dlc > 8, id > 0x7FF).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>

#include "hal/can_port.hpp"

namespace trunk::fw {

class InMemoryBus {
 public:
  struct Config {
    size_t num_ports = 2;
    size_t queue_capacity = 64;  // receive FIFO depth per port, in frames
    size_t tap_capacity = 0;     // frames the tap keeps (0 = no tap); later frames are counted, not kept
  };

  static constexpr size_t kInjected = static_cast<size_t>(-1);  // TapEntry::from_port of injected frames

  struct TapEntry {
    uint64_t sequence = 0;  // 0, 1, 2, ... over everything put on the bus
    size_t from_port = 0;   // sending port index, or kInjected
    CanFrame frame{};
  };

  class Port final : public CanPort {
   public:
    // Ok, InvalidFrame (id > 0x7FF or dlc > 8: not delivered), or Closed.
    CanStatus send(const CanFrame& frame) override;
    // Ok, WouldBlock (FIFO empty), or Closed.
    CanStatus receive(CanFrame& out) override;

    // A closed port neither sends nor receives: frames for it are dropped (a node switched off).
    void set_open(bool open) { open_ = open; }
    bool is_open() const { return open_; }
    size_t index() const { return index_; }
    size_t pending() const { return count_; }
    uint64_t sent_count() const { return sent_; }
    uint64_t received_count() const { return received_; }
    uint64_t overrun_count() const { return overruns_; }          // frames lost to a full FIFO
    uint64_t dropped_closed_count() const { return dropped_closed_; }  // frames lost while closed

    Port() = default;
    Port(const Port&) = delete;
    Port& operator=(const Port&) = delete;

   private:
    friend class InMemoryBus;
    bool push(const CanFrame& frame);

    InMemoryBus* bus_ = nullptr;
    CanFrame* fifo_ = nullptr;
    size_t capacity_ = 0;
    size_t head_ = 0;
    size_t count_ = 0;
    size_t index_ = 0;
    bool open_ = false;
    uint64_t sent_ = 0;
    uint64_t received_ = 0;
    uint64_t overruns_ = 0;
    uint64_t dropped_closed_ = 0;
  };

  InMemoryBus() : InMemoryBus(Config{}) {}
  explicit InMemoryBus(const Config& config);
  InMemoryBus(const InMemoryBus&) = delete;
  InMemoryBus& operator=(const InMemoryBus&) = delete;

  size_t num_ports() const { return num_ports_; }
  // Out of range: a port that is always Closed (so a wrong index is a status, not a crash).
  Port& port(size_t node_index);

  // Delivers `frame` exactly as given to one port (false: index out of range, port closed or FIFO
  // full) or to every open port. Recorded by the tap with from_port = kInjected.
  bool inject(const CanFrame& frame, size_t to_port);
  void inject_all(const CanFrame& frame);

  uint64_t frames_on_bus() const { return sequence_; }
  size_t tap_size() const { return tap_count_; }
  const TapEntry& tap(size_t i) const;  // i < tap_size(); out of range: an empty entry
  uint64_t tap_dropped() const { return tap_dropped_; }
  void clear_tap();

 private:
  void record(size_t from_port, const CanFrame& frame);
  void deliver(size_t from_port, const CanFrame& frame);

  size_t num_ports_;
  std::unique_ptr<Port[]> ports_;
  std::unique_ptr<CanFrame[]> fifo_storage_;
  std::unique_ptr<TapEntry[]> tap_;
  size_t tap_capacity_;
  size_t tap_count_ = 0;
  uint64_t tap_dropped_ = 0;
  uint64_t sequence_ = 0;
  Port closed_port_;
  TapEntry empty_entry_{};
};

}  // namespace trunk::fw
