#include "hil/twin_options.hpp"

#include <gtest/gtest.h>

namespace trunk::sim {
namespace {

TwinOptions parse(std::vector<std::string> a) { return parse_twin_options(a); }

TEST(TwinOptions, PhysicalOptionsReachTheTwinConfig) {
  const TwinOptions o = parse({"--lockstep", "--model", "B", "--ts", "0.4", "--kd", "1", "--tension-tau", "0.02",
                               "--settle", "0.5", "--hold", "1", "--iface", "vcan1"});
  EXPECT_EQ(o.mode, HilMode::Lockstep);
  EXPECT_EQ(o.twin.robot.trunk.name, "B");
  EXPECT_DOUBLE_EQ(o.twin.ts_s, 0.4);
  EXPECT_DOUBLE_EQ(o.twin.trunk_damping_Nms_rad, 1.0);
  EXPECT_DOUBLE_EQ(o.twin.tension_tau_s, 0.02);
  EXPECT_DOUBLE_EQ(o.twin.settle_s, 0.5);
  EXPECT_DOUBLE_EQ(o.twin.hold_s, 1.0);
  EXPECT_EQ(o.iface, "vcan1");
  EXPECT_NO_THROW(o.twin.validate());
}

TEST(TwinOptions, ControlRateSetsThePeriod) {
  const TwinOptions o = parse({"--realtime", "--ts", "1", "--control-hz", "500", "--dt", "0.0005"});
  EXPECT_EQ(o.mode, HilMode::Realtime);
  EXPECT_DOUBLE_EQ(o.twin.control_period_s, 0.002);
}

TEST(TwinOptions, BadInputIsRefusedWithAMessage) {
  EXPECT_THROW(parse({"--ts", "0.15"}), HilOptionError);                              // no mode
  EXPECT_THROW(parse({"--lockstep", "--realtime", "--ts", "0.15"}), HilOptionError);  // both
  EXPECT_THROW(parse({"--lockstep"}), HilOptionError);                                // no Ts
  EXPECT_THROW(parse({"--lockstep", "--ts", "abc"}), HilOptionError);
  EXPECT_THROW(parse({"--lockstep", "--ts", "nan"}), HilOptionError);
  EXPECT_THROW(parse({"--lockstep", "--ts", "1", "--drive-timeout-cycles", "0"}), HilOptionError);
  EXPECT_THROW(parse({"--lockstep", "--ts", "1", "--wait-ms", "-1"}), HilOptionError);
  EXPECT_THROW(parse({"--lockstep", "--ts", "1", "--frobnicate"}), HilOptionError);
  EXPECT_THROW(parse({"--lockstep", "--ts", "1", "--control-hz", "3000"}), HilOptionError);  // 333.3 us
  EXPECT_THROW(parse({"--lockstep", "--ts", "1", "--model", "Z"}), std::invalid_argument);
  EXPECT_THROW(parse({"--lockstep", "--ts", "1", "--masses", "1,2"}), HilOptionError);
}

TEST(TwinOptions, SimControlModeDoesNotNeedTs) {
  const TwinOptions o = parse({"--lockstep", "--wait-sim-control"});
  EXPECT_TRUE(o.wait_sim_control);
}

}  // namespace
}  // namespace trunk::sim
