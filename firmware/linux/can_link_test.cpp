// can_link: trunk-fw's check of its interface against the `ip -details -json link show` outputs recorded
// for the host's check (host_tools/tests/data/ip_link, described in test_hil_link.py): the same verdicts.
#include "can_link.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <sstream>
#include <string>

namespace trunk::fw {
namespace {

constexpr uint32_t kDbcBitrate_bps = 1000000;  // trunk_can_meta.hpp's kBitrate_bps, as trunk-fw passes it

CanLink recorded(const std::string& name) {
  std::ifstream in(std::string(TRUNK_IP_LINK_RECORDINGS) + "/" + name + ".json");
  std::stringstream text;
  text << in.rdbuf();
  CanLink link;
  EXPECT_TRUE(parse_ip_link_json(text.str(), link)) << name;
  return link;
}

TEST(CanLink, AControllerWithNoBitRateIsRefusedWithTheCommandThatSetsIt) {
  const CanLink c = recorded("can0_no_bitrate");  // a freshly plugged adapter: down, no bit timing
  EXPECT_EQ(c.kind, "can");
  EXPECT_EQ(c.bitrate_bps, 0u);
  EXPECT_FALSE(c.up);
  EXPECT_EQ(can_link_refusal(c, kDbcBitrate_bps),
            "can0 has no bit rate set, the bus of the DBC runs at 1000000 bit/s: sudo ip link set can0 down && "
            "sudo ip link set can0 up type can bitrate 1000000 restart-ms 100");
}

TEST(CanLink, AControllerAtTheDbcBitRateIsAcceptedAndAtAnotherRefused) {
  const CanLink c = recorded("can0_1000k");
  EXPECT_EQ(c.bitrate_bps, 1000000u);
  EXPECT_TRUE(c.up);
  EXPECT_EQ(can_link_refusal(c, kDbcBitrate_bps), "");
  const std::string why = can_link_refusal(recorded("can0_500k"), kDbcBitrate_bps);
  EXPECT_EQ(why.rfind("can0 runs at 500000 bit/s, the bus of the DBC runs at 1000000 bit/s: ", 0), 0u) << why;
}

TEST(CanLink, ADownInterfaceIsRefusedWithItsOwnFix) {
  EXPECT_EQ(can_link_refusal(recorded("vcan0_down"), kDbcBitrate_bps), "vcan0 is down: sudo ip link set vcan0 up");
  EXPECT_EQ(can_link_refusal(recorded("can0_1000k_down"), kDbcBitrate_bps),
            "can0 is down: sudo ip link set can0 down && sudo ip link set can0 up type can bitrate 1000000 "
            "restart-ms 100");
}

TEST(CanLink, AVirtualBusThatIsUpIsAcceptedWithoutABitRate) {
  const CanLink v = recorded("vcan0");
  EXPECT_EQ(v.kind, "vcan");
  EXPECT_FALSE(v.is_controller());
  EXPECT_EQ(can_link_refusal(v, kDbcBitrate_bps), "");
}

TEST(CanLink, UnreadableIpOutputIsNotAnInterface) {
  CanLink link;
  for (const char* text : {"", "[]", "{}", "[1]", "not json", R"([{"ifname":"a"},{"ifname":"b"}])", R"([{"x":1}])"}) {
    EXPECT_FALSE(parse_ip_link_json(text, link)) << text;
  }
}

}  // namespace
}  // namespace trunk::fw
