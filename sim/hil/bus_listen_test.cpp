#include "hil/bus_listen.hpp"

#include <gtest/gtest.h>

#include <functional>

#include "hal/clock_test_support.hpp"
#include "hal/in_memory_bus.hpp"
#include "nodes/robot_nodes.hpp"
#include "trunk_can_meta.hpp"

namespace trunk::sim {
namespace {

namespace meta = can::meta;
constexpr uint64_t kWindow_us = kDefaultListenWindow_ms * 1000ull;
constexpr uint64_t kCycle_us = 1000;  // the other node's control period

// The bus as the twin finds it: port 0 the listening twin, port 1 another node; `other_cycle` runs at
// every 1 ms of the fake clock while the twin waits.
struct Bench {
  fw::InMemoryBus bus{fw::InMemoryBus::Config{2, 64, 4096}};
  fw::testing::FakeClock clock{1'000'000};
  uint64_t cycles = 0;
  std::function<void(uint64_t cycle)> other_cycle = [](uint64_t) {};

  ListenResult listen(uint64_t window_us = kWindow_us) {
    bus.port(0).set_open(true);
    bus.port(1).set_open(true);
    return listen_for_robot_nodes(bus.port(0), clock, window_us, [this](uint64_t timeout_us) {
      clock.advance_us(timeout_us < kCycle_us ? timeout_us : kCycle_us);
      other_cycle(cycles++);
    });
  }
};

fw::CanFrame frame(uint32_t id, uint8_t dlc) {
  fw::CanFrame f{};
  f.id = id;
  f.dlc = dlc;
  return f;
}

TEST(BusListen, RefusesABusWhereAnotherTwinIsRunningWhateverThePhaseOfItsHeartbeats) {
  const double pitch[4] = {1.5, 1.5, 1.5, 1.5};
  for (uint64_t phase = 1; phase <= 100; phase += 11) {  // cycles since its last heartbeat
    Bench b;
    RobotNodes other(RobotNodesConfig{}, b.bus.port(1));
    RobotMeasurement m;
    m.link_pitch_rad = pitch;
    b.bus.port(1).set_open(false);  // what it sent before the twin came: not on the twin's port
    for (uint64_t k = 0; k < phase; ++k) other.send_cycle_frames(m);
    b.other_cycle = [&](uint64_t) { other.send_cycle_frames(m); };
    const uint64_t t0 = b.clock.now_us();
    const ListenResult r = b.listen();
    ASSERT_TRUE(r.node_heard) << "phase " << phase;
    EXPECT_EQ(r.frame_id, meta::kHbHip.frame_id);  // the drive's heartbeat goes first
    EXPECT_STREQ(r.frame_name, "HB_HIP");
    EXPECT_STREQ(r.node, "hip drive");
    // Heard at its next heartbeat, not at the window's end; and it heard the other frames before it.
    EXPECT_LE(b.clock.now_us() - t0, meta::kHbHip.cycle_time_ms * 1000ull);
    EXPECT_GT(r.frames_heard, 1u);
  }
}

TEST(BusListen, NamesEachNodeTheTwinPlays) {
  const struct {
    const can::MessageMeta& hb;
    const char* node;
  } cases[] = {{meta::kHbHip, "hip drive"}, {meta::kHbWinch, "winch"}, {meta::kHbPosture, "posture sensors"}};
  for (const auto& c : cases) {
    Bench b;
    b.other_cycle = [&](uint64_t k) {
      if (k == 30) b.bus.port(1).send(frame(c.hb.frame_id, c.hb.dlc));
    };
    const ListenResult r = b.listen();
    ASSERT_TRUE(r.node_heard) << c.hb.name;
    EXPECT_STREQ(r.node, c.node);
    EXPECT_STREQ(r.frame_name, c.hb.name);
    EXPECT_STREQ(robot_node_of_heartbeat(c.hb.frame_id), c.node);
  }
  EXPECT_EQ(robot_node_of_heartbeat(meta::kHbFw.frame_id), nullptr);
}

TEST(BusListen, AcceptsABusWithOnlyTheFirmwareAndTheHostAndListensTheWholeWindowSendingNothing) {
  Bench b;
  b.other_cycle = [&](uint64_t) {
    b.bus.port(1).send(frame(meta::kHbFw.frame_id, meta::kHbFw.dlc));  // HB_FW every 1 ms (DBC)
    b.bus.port(1).send(frame(meta::kFwStatus.frame_id, meta::kFwStatus.dlc));
  };
  const uint64_t t0 = b.clock.now_us();
  const ListenResult r = b.listen();
  EXPECT_FALSE(r.node_heard);
  EXPECT_EQ(b.clock.now_us() - t0, kWindow_us);
  EXPECT_EQ(r.frames_heard, 2 * kWindow_us / kCycle_us);
  EXPECT_EQ(b.bus.port(0).sent_count(), 0u);
  EXPECT_EQ(b.bus.port(1).received_count(), 0u);  // the twin said nothing
}

TEST(BusListen, HearsANodeWhoseFirstHeartbeatInTheWindowWasLost) {
  // The heartbeat at 100 ms is lost (the twin's port does not get it), the one at 200 ms arrives.
  Bench c;
  c.other_cycle = [&](uint64_t k) {
    if (k == 99) {
      c.bus.port(0).set_open(false);
      c.bus.port(1).send(frame(meta::kHbWinch.frame_id, meta::kHbWinch.dlc));
      c.bus.port(0).set_open(true);
    }
    if (k == 199) c.bus.port(1).send(frame(meta::kHbWinch.frame_id, meta::kHbWinch.dlc));
  };
  const uint64_t t0 = c.clock.now_us();
  const ListenResult r = c.listen();
  ASSERT_TRUE(r.node_heard);
  EXPECT_STREQ(r.node, "winch");
  EXPECT_EQ(c.clock.now_us() - t0, 200 * kCycle_us);
  EXPECT_EQ(c.bus.port(0).dropped_closed_count(), 1u);
}

TEST(BusListen, ANodeThatComesAfterTheWindowIsNotWaitedFor) {
  Bench b;
  b.other_cycle = [&](uint64_t k) {
    if (k == kWindow_us / kCycle_us + 5) b.bus.port(1).send(frame(meta::kHbHip.frame_id, meta::kHbHip.dlc));
  };
  const uint64_t t0 = b.clock.now_us();
  EXPECT_FALSE(b.listen().node_heard);
  EXPECT_EQ(b.clock.now_us() - t0, kWindow_us);
}

}  // namespace
}  // namespace trunk::sim
