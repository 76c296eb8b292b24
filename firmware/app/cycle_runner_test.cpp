#include "app/cycle_runner.hpp"

#include <gtest/gtest.h>

#include <vector>

#include "app/firmware_node_test_support.hpp"
#include "hal/clock_test_support.hpp"
#include "hal/in_memory_bus.hpp"

namespace trunk::fw {
namespace {

using testing::FakeClock;
using testing::FakeRobot;
using Mode = CycleRunner::Mode;
using StepKind = CycleRunner::StepKind;

constexpr int64_t kPeriod_us = 1000;
constexpr int64_t kSilence_us = 50000;
constexpr uint64_t kStart_us = 1000000;

struct Recorder final : CycleRunner::Observer {
  std::vector<CycleRunner::StepTiming> steps;
  void on_step(const CycleRunner::StepTiming& t) override { steps.push_back(t); }
};

class CycleRunnerTest : public ::testing::Test {
 protected:
  CycleRunnerTest() : clock(kStart_us), node(testing::relaxed_config(), bus.port(0)), robot(bus.port(1)) { node.init(testing::kTestBootNonce); }

  CycleRunner::Config config(Mode mode) const {
    CycleRunner::Config c;
    c.mode = mode;
    c.period_us = kPeriod_us;
    c.silence_us = kSilence_us;
    return c;
  }

  InMemoryBus bus;
  FakeClock clock;
  FirmwareNode node;
  FakeRobot robot;
  Recorder recorder;
};

TEST_F(CycleRunnerTest, LockstepStepsOncePerCompleteCycleAndOnlyThen) {
  CycleRunner runner(config(Mode::Lockstep), node, clock, &recorder);
  EXPECT_EQ(runner.wake_at_us(), kStart_us + kSilence_us);
  EXPECT_FALSE(runner.service());  // nothing came
  robot.send_hip = robot.send_winch = false;
  robot.send_cycle();  // SYNC alone
  clock.advance_us(100);
  EXPECT_FALSE(runner.service());
  EXPECT_FALSE(node.cycle_ready());
  robot.send_sync = false;
  robot.send_hip = robot.send_winch = true;
  robot.send_cycle();  // the cycle's feedback completes it
  clock.advance_us(200);
  EXPECT_TRUE(runner.service());
  EXPECT_FALSE(runner.service());  // the cycle is used up
  EXPECT_EQ(node.telemetry().cycle, 1u);
  EXPECT_EQ(runner.counters().lockstep_cycles, 1u);
  EXPECT_EQ(runner.counters().silent_steps, 0u);
  ASSERT_EQ(recorder.steps.size(), 1u);
  EXPECT_EQ(recorder.steps[0].kind, StepKind::LockstepCycle);
  EXPECT_EQ(recorder.steps[0].sync_to_step_us, 200);  // SYNC's poll at +100, step at +300
  EXPECT_EQ(runner.wake_at_us(), clock.now_us() + kSilence_us);
  EXPECT_TRUE(robot.read_outputs().have_hip);
}

TEST_F(CycleRunnerTest, LockstepStepsOnTheClockWhenTheRobotFallsSilentAndTheWatchdogFaults) {
  CycleRunner runner(config(Mode::Lockstep), node, clock);
  for (int k = 0; k < 5; ++k) {
    robot.send_cycle();
    clock.advance_us(kPeriod_us);
    ASSERT_TRUE(runner.service());
  }
  const uint64_t last_cycle_us = clock.now_us();
  clock.set_us(last_cycle_us + kSilence_us - 1);
  EXPECT_FALSE(runner.service());  // a pause shorter than the guard is normal in lockstep
  clock.set_us(runner.wake_at_us());
  EXPECT_EQ(runner.wake_at_us(), last_cycle_us + kSilence_us);
  const uint32_t sync_timeout = testing::relaxed_config().watchdog.sync_timeout_cycles;
  for (uint32_t k = 0; k < sync_timeout; ++k) {
    ASSERT_TRUE(runner.service()) << k;
    EXPECT_EQ(runner.wake_at_us(), clock.now_us() + kPeriod_us);  // then every period
    clock.set_us(runner.wake_at_us());
  }
  EXPECT_EQ(runner.counters().silent_steps, sync_timeout);
  EXPECT_EQ(node.state(), NodeState::Fault);
  EXPECT_NE(node.telemetry().fault_flags & kFaultSyncTimeout, 0u);
}

TEST_F(CycleRunnerTest, LockstepSyncPostponesASilentStepSoThatNoneSplitsACycle) {
  CycleRunner runner(config(Mode::Lockstep), node, clock);
  clock.set_us(runner.wake_at_us() - 10);
  robot.send_hip = robot.send_winch = false;
  robot.send_cycle();  // a SYNC just before the silent step was due
  EXPECT_FALSE(runner.service());
  EXPECT_EQ(runner.wake_at_us(), clock.now_us() + kSilence_us);
  clock.advance_us(20);
  EXPECT_FALSE(runner.service());  // the old deadline passed: still no step
  EXPECT_EQ(runner.counters().ticks, 0u);
}

TEST_F(CycleRunnerTest, RealtimeTicksEveryPeriodWhateverTheRobotDoes) {
  CycleRunner::Config c = config(Mode::Realtime);
  c.phase_lock = false;
  CycleRunner runner(c, node, clock, &recorder);
  EXPECT_EQ(runner.wake_at_us(), kStart_us + kPeriod_us);
  clock.advance_us(kPeriod_us - 1);
  EXPECT_FALSE(runner.service());
  for (int k = 0; k < 20; ++k) {
    clock.set_us(runner.wake_at_us() + 7);  // each tick 7 µs late
    if (k % 2 == 0) robot.send_cycle();     // frames or not, the tick comes
    ASSERT_TRUE(runner.service());
  }
  EXPECT_EQ(runner.counters().ticks, 20u);
  EXPECT_EQ(runner.counters().lockstep_cycles, 0u);
  EXPECT_EQ(runner.wake_at_us(), kStart_us + 21 * kPeriod_us);  // late ticks do not shift the schedule
  EXPECT_EQ(node.telemetry().cycle, 20u);
  ASSERT_EQ(recorder.steps.size(), 20u);
  EXPECT_EQ(recorder.steps[0].kind, StepKind::Tick);
  EXPECT_EQ(recorder.steps[0].tick_late_us, 7);
  EXPECT_TRUE(recorder.steps[0].after_sync);
  EXPECT_EQ(recorder.steps[0].sync_to_step_us, 0);
}

TEST_F(CycleRunnerTest, RealtimeCountsAnOverrunAndRestartsTheSchedule) {
  CycleRunner::Config c = config(Mode::Realtime);
  c.phase_lock = false;
  CycleRunner runner(c, node, clock);
  clock.set_us(runner.wake_at_us() + kPeriod_us + 300);  // more than a whole period late
  ASSERT_TRUE(runner.service());
  EXPECT_EQ(runner.counters().overruns, 1u);
  EXPECT_EQ(runner.wake_at_us(), clock.now_us() + kPeriod_us);
  clock.set_us(runner.wake_at_us());
  ASSERT_TRUE(runner.service());
  EXPECT_EQ(runner.counters().overruns, 1u);
}

TEST_F(CycleRunnerTest, RealtimePhaseLocksTheTickToTheSyncOffset) {
  CycleRunner::Config c = config(Mode::Realtime);
  c.sync_offset_us = 400;
  CycleRunner runner(c, node, clock);
  // The robot's SYNC comes at kStart_us + 100 + k·period: the tick should settle at SYNC + 400.
  uint64_t sync_us = kStart_us + 100;
  int64_t phase_us = 0;
  for (int k = 0; k < 60; ++k) {
    while (sync_us < runner.wake_at_us()) {
      clock.set_us(sync_us);
      robot.send_cycle();
      runner.service();
      sync_us += kPeriod_us;
    }
    clock.set_us(runner.wake_at_us());
    ASSERT_TRUE(runner.service());
    phase_us = static_cast<int64_t>(clock.now_us() - (sync_us - kPeriod_us));
  }
  EXPECT_NEAR(static_cast<double>(phase_us), 400.0, 4.0);
  EXPECT_EQ(runner.counters().overruns, 0u);
}

TEST_F(CycleRunnerTest, RunWaitsUntilTheDeadlineAndStopsWhenTold) {
  CycleRunner runner(config(Mode::Realtime), node, clock);
  std::vector<uint64_t> deadlines;
  runner.run(
      [&](uint64_t deadline_us) {
        deadlines.push_back(deadline_us);
        clock.set_us(deadline_us);
      },
      [&] { return runner.counters().ticks >= 5; });
  EXPECT_EQ(runner.counters().ticks, 5u);
  ASSERT_EQ(deadlines.size(), 5u);
  EXPECT_EQ(deadlines[0], kStart_us + kPeriod_us);
  EXPECT_EQ(deadlines[4], kStart_us + 5 * kPeriod_us);
}

}  // namespace
}  // namespace trunk::fw
