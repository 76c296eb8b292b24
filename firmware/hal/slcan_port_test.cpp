// SLCAN lines and the SlcanPort over a byte pipe: what a CANable-style adapter and python-can's slcan
// interface exchange.
#include "hal/slcan_port.hpp"

#include <gtest/gtest.h>

#include <deque>
#include <string>

namespace trunk::fw {
namespace {

TEST(Slcan, EncodesAndParsesEveryDlc) {
  for (uint8_t dlc = 0; dlc <= 8; ++dlc) {
    CanFrame f{};
    f.id = 0x1A5u + dlc;
    f.dlc = dlc;
    for (uint8_t i = 0; i < dlc; ++i) f.data[i] = static_cast<uint8_t>(0xF0u + i * 3u);
    char line[kSlcanMaxLine] = {};
    const size_t n = slcan_encode(f, line);
    ASSERT_EQ(n, 6u + 2u * dlc);
    EXPECT_EQ(line[n - 1], '\r');
    CanFrame back{};
    ASSERT_TRUE(slcan_parse_frame(line, n - 1, back));
    EXPECT_EQ(back.id, f.id);
    EXPECT_EQ(back.dlc, f.dlc);
    for (uint8_t i = 0; i < dlc; ++i) EXPECT_EQ(back.data[i], f.data[i]);
  }
  CanFrame f{};
  f.id = 0x123;
  f.dlc = 2;
  f.data[0] = 0xAB;
  f.data[1] = 0x01;
  char line[kSlcanMaxLine] = {};
  EXPECT_EQ(std::string(line, slcan_encode(f, line)), "t1232AB01\r");  // python-can's format
}

TEST(Slcan, RefusesMalformedLines) {
  CanFrame f{};
  for (const char* bad : {"t12", "t1232AB0", "t1232AB012", "t8000", "t12G0", "t1239", "T12345678", "x"}) {
    EXPECT_FALSE(slcan_parse_frame(bad, std::char_traits<char>::length(bad), f)) << bad;
  }
  EXPECT_TRUE(slcan_parse_frame("t7FF0", 5, f));
  EXPECT_TRUE(slcan_parse_frame("t1232ab01", 9, f));  // lower-case hex is accepted
  CanFrame too_long{};
  too_long.dlc = 9;
  char line[kSlcanMaxLine] = {};
  EXPECT_EQ(slcan_encode(too_long, line), 0u);
}

class Fifo final : public SerialLink {
 public:
  bool read_byte(uint8_t& b) override {
    if (bytes.empty()) return false;
    b = bytes.front();
    bytes.pop_front();
    return true;
  }
  bool write_byte(uint8_t b) override {
    if (written.size() >= room) return false;
    written.push_back(static_cast<char>(b));
    return true;
  }
  void feed(const std::string& s) { bytes.insert(bytes.end(), s.begin(), s.end()); }
  std::deque<uint8_t> bytes;
  std::string written;
  size_t room = 1u << 20;
};

TEST(SlcanPort, AdapterAnswersCommandsAndPassesFramesOnlyWhenOpen) {
  Fifo link;
  SlcanPort port(link, SlcanPort::Role::Adapter);
  CanFrame f{};
  link.feed("t1230\r");
  port.service();
  EXPECT_EQ(port.receive(f), CanStatus::Closed);
  EXPECT_EQ(link.written, "\a");
  EXPECT_EQ(port.send(f), CanStatus::Closed);
  link.written.clear();
  link.feed("S6\rV\rO\rt1231FF\rZ9\r");
  port.service();
  EXPECT_EQ(link.written, "\rV1011\r\r\a");  // S6, V, O answered; Z9 not supported
  ASSERT_EQ(port.receive(f), CanStatus::Ok);
  EXPECT_EQ(f.id, 0x123u);
  EXPECT_EQ(f.data[0], 0xFFu);
  EXPECT_EQ(port.receive(f), CanStatus::WouldBlock);
  EXPECT_EQ(port.counters().lines_refused, 2u);
}

TEST(SlcanPort, QueuesFramesAndWritesThemAsTheLinkAccepts) {
  Fifo link;
  link.room = 7;  // less than one line
  SlcanPort port(link, SlcanPort::Role::Host);
  CanFrame f{};
  f.id = 0x080;
  f.dlc = 1;
  f.data[0] = 0x5A;
  ASSERT_EQ(port.send(f), CanStatus::Ok);
  f.id = 0x701;
  ASSERT_EQ(port.send(f), CanStatus::Ok);
  port.service();
  EXPECT_EQ(link.written, "t08015A");
  EXPECT_FALSE(port.tx_idle());
  link.room = 100;
  port.service();
  EXPECT_EQ(link.written, "t08015A\rt70115A\r");
  EXPECT_TRUE(port.tx_idle());
  for (size_t i = 0; i < SlcanPort::kQueueFrames; ++i) ASSERT_EQ(port.send(f), CanStatus::Ok);
  EXPECT_EQ(port.send(f), CanStatus::WouldBlock);
}

TEST(SlcanPort, DropsAnOverlongLineAndCountsReceiveOverflow) {
  Fifo link;
  SlcanPort port(link, SlcanPort::Role::Adapter);
  link.feed("O\r" + std::string(100, '1') + "\rt0010\r");
  port.service();
  EXPECT_EQ(port.counters().lines_refused, 1u);
  CanFrame f{};
  ASSERT_EQ(port.receive(f), CanStatus::Ok);
  EXPECT_EQ(f.id, 0x001u);
  std::string many;
  for (size_t i = 0; i < SlcanPort::kQueueFrames + 3; ++i) many += "t0020\r";
  link.feed(many);
  while (port.service()) {
  }
  EXPECT_EQ(port.counters().rx_overflows, 3u);
}

TEST(SlcanPort, HostCountsAnswersAndAdapterSeesHalt) {
  Fifo to_adapter;
  SlcanPort host(to_adapter, SlcanPort::Role::Host);
  ASSERT_TRUE(host.send_command("H"));
  host.service();
  EXPECT_EQ(to_adapter.written, "H\r");
  Fifo adapter_link;
  adapter_link.feed(to_adapter.written);
  SlcanPort adapter(adapter_link, SlcanPort::Role::Adapter);
  adapter.service();
  EXPECT_TRUE(adapter.halt_requested());
  host.service();
  Fifo answers;
  answers.feed("\r\a\rt1000\r");
  SlcanPort host2(answers, SlcanPort::Role::Host);
  host2.service();
  EXPECT_EQ(host2.counters().answers_in, 3u);
  EXPECT_EQ(host2.counters().refusals_in, 1u);
  CanFrame f{};
  EXPECT_EQ(host2.receive(f), CanStatus::Ok);
}

}  // namespace
}  // namespace trunk::fw
