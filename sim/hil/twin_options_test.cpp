#include "hil/twin_options.hpp"

#include <gtest/gtest.h>

#include <string>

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

TEST(TwinOptions, TheInterfaceTakesPythonCansChannelNamesAndTheOldOne) {
  EXPECT_EQ(parse({"--lockstep", "--ts", "1", "-c", "vcan2"}).iface, "vcan2");
  EXPECT_EQ(parse({"--lockstep", "--ts", "1", "--channel", "vcan3"}).iface, "vcan3");
  EXPECT_EQ(parse({"--lockstep", "--ts", "1", "--iface=vcan4"}).iface, "vcan4");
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

TEST(TwinOptions, AValueMayFollowAnEqualsSign) {
  const TwinOptions o = parse({"--realtime", "--ts=0.15", "--kd=2", "--iface=vcan3", "--drive-timeout-cycles=7",
                               "--links=0.5,0.5", "--support=ground"});
  EXPECT_DOUBLE_EQ(o.twin.ts_s, 0.15);
  EXPECT_DOUBLE_EQ(o.twin.trunk_damping_Nms_rad, 2.0);
  EXPECT_EQ(o.iface, "vcan3");
  EXPECT_EQ(o.drive_timeout_cycles, 7u);
  EXPECT_EQ(o.twin.robot.trunk.link_count(), 2u);
  EXPECT_EQ(o.twin.support, SupportMode::Ground);
}

TEST(TwinOptions, TheLastOfARepeatedOptionCounts) {
  const TwinOptions o = parse({"--lockstep", "--ts", "0.2", "--ts", "0.3", "--model", "C", "--model", "B"});
  EXPECT_DOUBLE_EQ(o.twin.ts_s, 0.3);
  EXPECT_EQ(o.model, "B");
}

TEST(TwinOptions, ANegativeValueIsAValueNotAnOption) {
  EXPECT_THROW(parse({"--lockstep", "--ts", "1", "--start-guard-us", "-1"}), HilOptionError);
  EXPECT_DOUBLE_EQ(parse({"--lockstep", "--ts", "-1"}).twin.ts_s, -1.0);  // the twin's config refuses it later
}

TEST(TwinOptions, HelpShowsEveryOptionWithItsDefault) {
  const std::string help = twin_usage();
  for (const char* shown : {"-c,--channel,--iface IFACE=vcan0", "--lockstep", "--realtime", "--drive-timeout-cycles N=5",
                            "--wait-ms MS=500", "--start-timeout-s S=60", "--time-scale X=1",
                            "--start-guard-us US=2000", "--listen-ms MS=250", "--lcm-url URL", "--no-lcm", "--lcm-decimate N=1",
                            "--wait-sim-control", "--json", "--result FILE", "--model NAME=A", "--links",
                            "--masses", "--head-mass KG=5", "--point-mass-links", "--ts TS", "--kd KD=10",
                            "--tension-tau TAU=0", "--support MODE=arm+ground", "--keep-support",
                            "--friction LAW=two-branch", "--contact-integration M=implicit", "--settle S=1",
                            "--hold S=2", "--pitch-limit-deg DEG", "--upright-fraction F=0.8",
                            "--no-stop-at-failure", "--dt S=0.001", "--dt-support S=0.001", "--trunk-damping M=implicit",
                            "--control-hz HZ=1000"}) {
    EXPECT_NE(help.find(shown), std::string::npos) << shown;
  }
  EXPECT_NE(help.find("N.m.s/rad"), std::string::npos);  // units in the descriptions
}

TEST(TwinOptions, ListenWindowIsInMillisecondsAndZeroTurnsTheCheckOff) {
  EXPECT_DOUBLE_EQ(parse({"--lockstep", "--ts", "1"}).listen_ms, kDefaultListenWindow_ms);
  EXPECT_DOUBLE_EQ(parse({"--lockstep", "--ts", "1", "--listen-ms", "0"}).listen_ms, 0.0);
  EXPECT_DOUBLE_EQ(parse({"--lockstep", "--ts", "1", "--listen-ms", "400"}).listen_ms, 400.0);
  EXPECT_THROW(parse({"--lockstep", "--ts", "1", "--listen-ms", "-1"}), HilOptionError);
  EXPECT_THROW(parse({"--lockstep", "--ts", "1", "--listen-ms", "nan"}), HilOptionError);
}

TEST(TwinOptions, SimControlModeDoesNotNeedTs) {
  const TwinOptions o = parse({"--lockstep", "--wait-sim-control"});
  EXPECT_TRUE(o.wait_sim_control);
}

}  // namespace
}  // namespace trunk::sim
