#include "hal/socketcan_port.hpp"

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>
#include <net/if.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <ctime>

namespace trunk::fw {

namespace {
constexpr uint32_t kUsPerS = 1000000u;
constexpr long kNsPerUs = 1000;
}

SocketCanPort::~SocketCanPort() { close(); }

void SocketCanPort::close() {
  if (fd_ >= 0) {
    ::close(fd_);
    fd_ = -1;
  }
}

SocketCanOpenStatus SocketCanPort::open(const char* ifname) {
  if (fd_ >= 0) return SocketCanOpenStatus::AlreadyOpen;
  if (ifname == nullptr || ifname[0] == '\0' || std::strlen(ifname) >= IFNAMSIZ) {
    return SocketCanOpenStatus::InvalidName;
  }
  const int fd = ::socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
  if (fd < 0) {
    last_errno_ = errno;
    if (last_errno_ == EAFNOSUPPORT || last_errno_ == EPROTONOSUPPORT) return SocketCanOpenStatus::NoCanSupport;
    if (last_errno_ == EPERM || last_errno_ == EACCES) return SocketCanOpenStatus::PermissionDenied;
    return SocketCanOpenStatus::SystemError;
  }
  const unsigned int ifindex = if_nametoindex(ifname);
  if (ifindex == 0) {
    last_errno_ = errno;
    ::close(fd);
    return SocketCanOpenStatus::NoSuchInterface;
  }
  const can_err_mask_t err_mask = CAN_ERR_MASK;  // every error class
  if (setsockopt(fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof(err_mask)) != 0) {
    last_errno_ = errno;
    ::close(fd);
    return SocketCanOpenStatus::SystemError;
  }
  sockaddr_can addr{};
  addr.can_family = AF_CAN;
  addr.can_ifindex = static_cast<int>(ifindex);
  if (bind(fd, reinterpret_cast<const sockaddr*>(&addr), sizeof(addr)) != 0) {
    last_errno_ = errno;
    ::close(fd);
    if (last_errno_ == ENODEV) return SocketCanOpenStatus::NoSuchInterface;
    if (last_errno_ == EPERM || last_errno_ == EACCES) return SocketCanOpenStatus::PermissionDenied;
    return SocketCanOpenStatus::SystemError;
  }
  fd_ = fd;
  last_errno_ = 0;
  return SocketCanOpenStatus::Ok;
}

CanStatus SocketCanPort::send(const CanFrame& frame) {
  if (fd_ < 0) return CanStatus::Closed;
  if (!is_valid_frame(frame)) return CanStatus::InvalidFrame;
  can_frame raw{};
  raw.can_id = frame.id;  // standard frame: no EFF/RTR/ERR flags
  raw.can_dlc = frame.dlc;
  std::memcpy(raw.data, frame.data, frame.dlc);
  const ssize_t n = ::write(fd_, &raw, sizeof(raw));
  if (n == static_cast<ssize_t>(sizeof(raw))) return CanStatus::Ok;
  last_errno_ = n < 0 ? errno : EIO;
  if (last_errno_ == EAGAIN || last_errno_ == EWOULDBLOCK || last_errno_ == ENOBUFS) return CanStatus::WouldBlock;
  if (last_errno_ == EBADF) return CanStatus::Closed;
  return CanStatus::BusError;
}

CanStatus SocketCanPort::receive(CanFrame& out) {
  if (fd_ < 0) return CanStatus::Closed;
  can_frame raw{};
  const ssize_t n = ::read(fd_, &raw, sizeof(raw));
  if (n < 0) {
    last_errno_ = errno;
    if (last_errno_ == EAGAIN || last_errno_ == EWOULDBLOCK || last_errno_ == EINTR) return CanStatus::WouldBlock;
    if (last_errno_ == EBADF) return CanStatus::Closed;
    return CanStatus::BusError;
  }
  if (n != static_cast<ssize_t>(sizeof(raw))) return CanStatus::InvalidFrame;  // e.g. a CAN FD frame
  if ((raw.can_id & CAN_ERR_FLAG) != 0u) {
    last_error_class_ = raw.can_id & CAN_ERR_MASK;
    return CanStatus::BusError;
  }
  if ((raw.can_id & (CAN_EFF_FLAG | CAN_RTR_FLAG)) != 0u || raw.can_dlc > kCanMaxDlc) {
    return CanStatus::InvalidFrame;
  }
  out = CanFrame{};
  out.id = raw.can_id & CAN_SFF_MASK;
  out.dlc = raw.can_dlc;
  std::memcpy(out.data, raw.data, raw.can_dlc);
  return CanStatus::Ok;
}

CanStatus SocketCanPort::wait_readable(uint32_t timeout_us) {
  if (fd_ < 0) return CanStatus::Closed;
  pollfd pfd{};
  pfd.fd = fd_;
  pfd.events = POLLIN;
  timespec timeout{};
  timeout.tv_sec = static_cast<time_t>(timeout_us / kUsPerS);
  timeout.tv_nsec = static_cast<long>(timeout_us % kUsPerS) * kNsPerUs;
  const int r = ::ppoll(&pfd, 1, &timeout, nullptr);  // ppoll: microsecond timeouts, unlike poll
  if (r == 0) return CanStatus::WouldBlock;
  if (r < 0) {
    last_errno_ = errno;
    return last_errno_ == EINTR ? CanStatus::WouldBlock : CanStatus::BusError;
  }
  if ((pfd.revents & POLLIN) != 0) return CanStatus::Ok;
  return CanStatus::BusError;  // POLLERR/POLLHUP/POLLNVAL
}

}  // namespace trunk::fw
