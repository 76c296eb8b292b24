#include "hal/socketcan_port.hpp"

#include <gtest/gtest.h>
#include <net/if.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <string>

#include "hal/socketcan_test_support.hpp"

namespace trunk::fw {
namespace {

TEST(SocketCanPort, OpenRejectsBadInterfaceNames) {
  SocketCanPort port;
  EXPECT_EQ(port.open(nullptr), SocketCanOpenStatus::InvalidName);
  EXPECT_EQ(port.open(""), SocketCanOpenStatus::InvalidName);
  const std::string too_long(IFNAMSIZ, 'x');
  EXPECT_EQ(port.open(too_long.c_str()), SocketCanOpenStatus::InvalidName);
  EXPECT_FALSE(port.is_open());
}

TEST(SocketCanPort, OpenOnAMissingInterfaceOrKernelWithoutCanFailsWithAClearStatus) {
  // Independent probe of what the kernel offers, to know which failure is the right one.
  const int probe = ::socket(PF_CAN, SOCK_RAW, 1 /* CAN_RAW */);
  const int probe_errno = errno;
  if (probe >= 0) ::close(probe);
  SocketCanPort port;
  const SocketCanOpenStatus status = port.open("trunknosuch0");
  if (probe < 0 && probe_errno == EAFNOSUPPORT) {
    EXPECT_EQ(status, SocketCanOpenStatus::NoCanSupport) << socketcan_open_status_name(status);
    EXPECT_EQ(port.last_errno(), EAFNOSUPPORT);
  } else {
    EXPECT_EQ(status, SocketCanOpenStatus::NoSuchInterface) << socketcan_open_status_name(status);
  }
  EXPECT_FALSE(port.is_open());
  CanFrame f;
  EXPECT_EQ(port.send(f), CanStatus::Closed);  // a failed open leaves a usable, closed port
}

TEST(SocketCanPort, UnopenedPortReportsClosedEverywhere) {
  SocketCanPort port;
  CanFrame f;
  EXPECT_EQ(port.send(f), CanStatus::Closed);
  EXPECT_EQ(port.receive(f), CanStatus::Closed);
  EXPECT_EQ(port.wait_readable(1000), CanStatus::Closed);
  port.close();  // closing twice is harmless
  EXPECT_FALSE(port.is_open());
}

TEST(SocketCanPort, StatusNamesAreDistinct) {
  EXPECT_STREQ(socketcan_open_status_name(SocketCanOpenStatus::NoCanSupport), "NoCanSupport");
  EXPECT_STREQ(socketcan_open_status_name(SocketCanOpenStatus::NoSuchInterface), "NoSuchInterface");
  EXPECT_STREQ(can_status_name(CanStatus::WouldBlock), "WouldBlock");
}

// The rest needs a real SocketCAN interface: it runs where vcan0 exists (the HIL micro-VM,
// a CAN-enabled kernel) and is skipped, with the reason, elsewhere.
TEST(SocketCanPortOnVcan0, SendsReceivesAndReportsEmptyQueues) {
  const std::string why = vcan0_unavailable_reason();
  if (!why.empty()) GTEST_SKIP() << why;
  SocketCanPort a;
  SocketCanPort b;
  ASSERT_EQ(a.open("vcan0"), SocketCanOpenStatus::Ok);
  ASSERT_EQ(b.open("vcan0"), SocketCanOpenStatus::Ok);
  EXPECT_EQ(a.open("vcan0"), SocketCanOpenStatus::AlreadyOpen);
  CanFrame got;
  while (b.receive(got) == CanStatus::Ok) {
  }  // frames of other users of vcan0
  EXPECT_EQ(b.receive(got), CanStatus::WouldBlock);
  EXPECT_EQ(b.wait_readable(2000), CanStatus::WouldBlock);

  CanFrame f;
  f.id = 0x7F0;
  f.dlc = 5;
  for (uint8_t i = 0; i < 5; ++i) f.data[i] = static_cast<uint8_t>(0xC0 + i);
  ASSERT_EQ(a.send(f), CanStatus::Ok);
  ASSERT_EQ(b.wait_readable(200000), CanStatus::Ok);
  ASSERT_EQ(b.receive(got), CanStatus::Ok);
  EXPECT_EQ(got.id, 0x7F0u);
  ASSERT_EQ(got.dlc, 5);
  for (uint8_t i = 0; i < 5; ++i) EXPECT_EQ(got.data[i], 0xC0 + i);
  EXPECT_EQ(a.receive(got), CanStatus::WouldBlock);  // no own frames back

  CanFrame bad;
  bad.id = 0x800;
  EXPECT_EQ(a.send(bad), CanStatus::InvalidFrame);
}

}  // namespace
}  // namespace trunk::fw
