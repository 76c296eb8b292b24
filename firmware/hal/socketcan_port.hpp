// CanPort over a Linux SocketCAN raw socket (host runs: HIL on vcan0 or a real adapter).
// Non-blocking; error frames are enabled (CAN_RAW_ERR_FILTER = all classes) and reported by
// receive() as BusError with the error class kept in last_error_class(). Linux only: not part of
// the MCU core.
#pragma once

#include <cstdint>

#include "hal/can_port.hpp"

namespace trunk::fw {

enum class SocketCanOpenStatus : uint8_t {
  Ok,
  InvalidName,       // null, empty, or longer than IFNAMSIZ-1
  AlreadyOpen,
  NoCanSupport,      // socket(AF_CAN) failed with EAFNOSUPPORT/EPROTONOSUPPORT: the kernel has no CAN
  NoSuchInterface,   // no network interface of that name
  PermissionDenied,  // EPERM/EACCES
  SystemError,       // any other failure; see last_errno()
};

constexpr const char* socketcan_open_status_name(SocketCanOpenStatus status) {
  switch (status) {
    case SocketCanOpenStatus::Ok: return "Ok";
    case SocketCanOpenStatus::InvalidName: return "InvalidName";
    case SocketCanOpenStatus::AlreadyOpen: return "AlreadyOpen";
    case SocketCanOpenStatus::NoCanSupport: return "NoCanSupport";
    case SocketCanOpenStatus::NoSuchInterface: return "NoSuchInterface";
    case SocketCanOpenStatus::PermissionDenied: return "PermissionDenied";
    case SocketCanOpenStatus::SystemError: return "SystemError";
  }
  return "?";
}

class SocketCanPort final : public CanPort {
 public:
  SocketCanPort() = default;
  ~SocketCanPort() override;
  SocketCanPort(const SocketCanPort&) = delete;
  SocketCanPort& operator=(const SocketCanPort&) = delete;

  SocketCanOpenStatus open(const char* ifname);
  void close();
  bool is_open() const { return fd_ >= 0; }
  int fd() const { return fd_; }  // for the caller's own poll loop

  // Ok; InvalidFrame (id > 0x7FF or dlc > 8, nothing sent); WouldBlock (transmit queue full:
  // EAGAIN/ENOBUFS); BusError (interface down, or another write error: see last_errno()); Closed.
  CanStatus send(const CanFrame& frame) override;
  // Ok; WouldBlock (nothing there); BusError (an error frame arrived: last_error_class() holds its
  // CAN_ERR_* class bits; or a read error); InvalidFrame (an extended, remote or malformed frame
  // arrived: dropped); Closed.
  CanStatus receive(CanFrame& out) override;
  // Ok when a frame (or error frame) can be read, WouldBlock on timeout, Closed, BusError.
  CanStatus wait_readable(uint32_t timeout_us);

  int last_errno() const { return last_errno_; }
  uint32_t last_error_class() const { return last_error_class_; }

 private:
  int fd_ = -1;
  int last_errno_ = 0;
  uint32_t last_error_class_ = 0;
};

}  // namespace trunk::fw
