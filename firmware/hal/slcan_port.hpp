// A CanPort over a serial line speaking SLCAN (slcan.hpp): on the target, the firmware's CAN port over
// the board's UART (the board acts as a CANable-style adapter: it answers the Lawicel commands); on the
// host, the twin's end of the same line (it sends the commands and ignores the answers). One class,
// so that both ends parse and format lines with the same code.
//
// Bytes move only in service(): it takes what the link has (at most kMaxBytesPerService) into lines
// and frames, and writes queued frames while the link accepts bytes. send() and receive() never touch
// the link: send() queues (a CAN controller's transmit mailboxes), receive() takes the oldest received
// frame. Fixed-capacity rings, no heap, no exceptions.
//
//   adapter role: starts closed; `O` opens, `C` closes (frames in either direction are refused while
//                 closed: BEL for a line, Closed from send()); S0..S8, V, N, F answered; `H` sets
//                 halt_requested() (the PIL image then reports and stops).
//   host role:    open from the start; answers (CR, BEL) and command lines from the far end counted.
#pragma once

#include <cstddef>
#include <cstdint>

#include "hal/can_port.hpp"
#include "hal/slcan.hpp"

namespace trunk::fw {

// A byte pipe that never blocks: false when there is nothing to read / no room to write now.
class SerialLink {
 public:
  virtual bool read_byte(uint8_t& out) = 0;
  virtual bool write_byte(uint8_t byte) = 0;

 protected:
  ~SerialLink() = default;
};

class SlcanPort final : public CanPort {
 public:
  enum class Role : uint8_t { Adapter, Host };
  static constexpr size_t kQueueFrames = 64;
  static constexpr size_t kMaxBytesPerService = 512;

  struct Counters {
    uint64_t frames_in = 0;        // frames received and queued
    uint64_t frames_out = 0;       // frames written to the link
    uint64_t lines_refused = 0;    // malformed, too long, unknown command, frame while closed: BEL
    uint64_t rx_overflows = 0;     // frames lost because the receive ring was full
    uint64_t answers_in = 0;       // host role: CR / BEL / command lines from the adapter
    uint64_t refusals_in = 0;      // host role: BEL among them
  };

  SlcanPort(SerialLink& link, Role role) : link_(&link), role_(role), open_(role == Role::Host) {}

  // Never on the heap (a member, a local or placement-new'd into static storage): plain new is
  // deleted, and the class's own no-op deallocation function keeps the virtual destructor from
  // pulling the global operator delete, and with it the heap, into the MCU image.
  static void* operator new(size_t) = delete;
  static void* operator new(size_t, void* where) noexcept { return where; }
  static void operator delete(void*) {}

  CanStatus send(const CanFrame& frame) override;
  CanStatus receive(CanFrame& out) override;

  // Moves bytes between the link and the rings (see above). Returns true if any byte moved.
  bool service();
  // Host role: queues a command line (e.g. "O", "H"), CR added; false if the line does not fit.
  bool send_command(const char* command);
  // Every queued frame and command has been handed to the link.
  bool tx_idle() const { return tx_count_ == 0 && tx_pos_ == tx_len_; }

  bool is_open() const { return open_; }
  bool halt_requested() const { return halt_; }
  const Counters& counters() const { return counters_; }

 private:
  void on_line();
  void answer(char c);
  void answer_text(const char* text);
  void refuse() {
    ++counters_.lines_refused;
    answer(kSlcanRefused);
  }
  bool load_next_tx_line();

  SerialLink* link_;
  Role role_;
  bool open_;
  bool halt_ = false;
  bool discarding_ = false;  // a line too long: drop it up to its CR

  char line_[kSlcanMaxLine + 1] = {};
  size_t line_len_ = 0;

  CanFrame rx_[kQueueFrames] = {};
  size_t rx_head_ = 0, rx_count_ = 0;
  CanFrame tx_[kQueueFrames] = {};
  size_t tx_head_ = 0, tx_count_ = 0;

  // The line being written, then answers and commands waiting (written before the next frame).
  char tx_line_[kSlcanMaxLine + 1] = {};
  size_t tx_len_ = 0, tx_pos_ = 0;
  char pending_[32] = {};
  size_t pending_len_ = 0;

  Counters counters_{};
};

}  // namespace trunk::fw
