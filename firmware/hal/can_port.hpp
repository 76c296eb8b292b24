// The firmware's only way to the CAN bus: a small non-blocking interface with documented status
// codes. Implementations: InMemoryBus::Port (SIL, unit tests), SocketCanPort (Linux hosts), and
// on the MCU a driver for the CAN peripheral.
#pragma once

#include "hal/can_frame.hpp"

namespace trunk::fw {

enum class CanStatus : uint8_t {
  Ok,            // frame sent (queued for transmission) or received
  WouldBlock,    // nothing to receive now / transmit queue full: try again later
  BusError,      // the controller or the bus reported an error (error frame, interface down, ...)
  InvalidFrame,  // send: id > 0x7FF or dlc > 8; receive: a frame the firmware cannot represent
  Closed,        // the port is not open (or was closed); nothing can pass
};

constexpr const char* can_status_name(CanStatus status) {
  switch (status) {
    case CanStatus::Ok: return "Ok";
    case CanStatus::WouldBlock: return "WouldBlock";
    case CanStatus::BusError: return "BusError";
    case CanStatus::InvalidFrame: return "InvalidFrame";
    case CanStatus::Closed: return "Closed";
  }
  return "?";
}

class CanPort {
 public:
  virtual ~CanPort() = default;
  // Queues one frame for transmission. Never blocks.
  virtual CanStatus send(const CanFrame& frame) = 0;
  // Takes the oldest received frame, if any, into `out`. Never blocks: WouldBlock when empty.
  virtual CanStatus receive(CanFrame& out) = 0;
};

}  // namespace trunk::fw
