// Test helper: why a real vcan0 cannot be used here ("" when it can).
#pragma once

#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <string>

namespace trunk::fw {

inline std::string vcan0_unavailable_reason() {
  const int fd = ::socket(PF_CAN, SOCK_RAW, 1 /* CAN_RAW */);
  if (fd < 0) {
    return std::string("this kernel has no SocketCAN (socket(AF_CAN): ") + std::strerror(errno) +
           "); runs in the HIL micro-VM or on a CAN-enabled kernel";
  }
  ::close(fd);
  if (if_nametoindex("vcan0") == 0) {
    return "no vcan0 interface (modprobe vcan; ip link add dev vcan0 type vcan; ip link set vcan0 up)";
  }
  return "";
}

}  // namespace trunk::fw
