#include "app/watchdog.hpp"

#include <gtest/gtest.h>

namespace trunk::fw {
namespace {

Watchdog::Inputs all_seen() { return {true, true, true, true}; }

TEST(Watchdog, SyncMissingForNCyclesTimesOutAtTheNthCycleNotBefore) {
  Watchdog::Config cfg;
  cfg.sync_timeout_cycles = 3;
  Watchdog wd(cfg);
  EXPECT_EQ(wd.step(all_seen()).timed_out, 0u);
  Watchdog::Inputs no_sync = all_seen();
  no_sync.sync_seen = false;
  EXPECT_EQ(wd.step(no_sync).timed_out, 0u);  // 1 missing
  EXPECT_EQ(wd.step(no_sync).timed_out, 0u);  // 2 missing
  EXPECT_EQ(wd.step(no_sync).timed_out, kFaultSyncTimeout);  // 3 missing
  EXPECT_EQ(wd.missed_cycles(kFaultSyncTimeout), 3u);
  EXPECT_FALSE(wd.inputs_live());
  EXPECT_EQ(wd.step(all_seen()).timed_out, 0u);  // the condition, not a latch
  EXPECT_TRUE(wd.inputs_live());
}

TEST(Watchdog, EachSourceRaisesItsOwnFlag) {
  struct Case {
    bool Watchdog::Inputs::*field;
    FaultFlags flag;
    uint32_t Watchdog::Config::*timeout;
  };
  const Case cases[] = {
      {&Watchdog::Inputs::sync_seen, kFaultSyncTimeout, &Watchdog::Config::sync_timeout_cycles},
      {&Watchdog::Inputs::hip_fb_seen, kFaultHipFbTimeout, &Watchdog::Config::hip_fb_timeout_cycles},
      {&Watchdog::Inputs::winch_fb_seen, kFaultWinchFbTimeout, &Watchdog::Config::winch_fb_timeout_cycles},
      {&Watchdog::Inputs::posture_seen, kFaultPostureTimeout, &Watchdog::Config::posture_timeout_cycles},
  };
  for (const Case& c : cases) {
    Watchdog::Config cfg;
    cfg.*(c.timeout) = 5;
    Watchdog wd(cfg);
    wd.step(all_seen());
    Watchdog::Inputs in = all_seen();
    in.*(c.field) = false;
    for (int i = 1; i < 5; ++i) ASSERT_EQ(wd.step(in).timed_out, 0u) << "flag " << c.flag << " cycle " << i;
    EXPECT_EQ(wd.step(in).timed_out, c.flag);
  }
}

TEST(Watchdog, DefaultTimeoutsAreTenCyclesAndFiftyForPosture) {
  Watchdog wd;
  wd.step(all_seen());
  Watchdog::Inputs none{};
  for (int i = 1; i < 10; ++i) ASSERT_EQ(wd.step(none).timed_out, 0u) << i;
  EXPECT_EQ(wd.step(none).timed_out, kFaultSyncTimeout | kFaultHipFbTimeout | kFaultWinchFbTimeout);
  for (int i = 11; i < 50; ++i) ASSERT_EQ(wd.step(none).timed_out & kFaultPostureTimeout, 0u) << i;
  EXPECT_EQ(wd.step(none).timed_out, kFaultTimeouts);
}

TEST(Watchdog, SourcesAreWatchedFromTheirFirstFrameOnly) {
  Watchdog::Config cfg;
  cfg.sync_timeout_cycles = 2;
  Watchdog wd(cfg);
  Watchdog::Inputs none{};
  for (int i = 0; i < 100; ++i) ASSERT_EQ(wd.step(none).timed_out, 0u);
  EXPECT_FALSE(wd.inputs_live());  // never heard the robot: not live, but no fault either
  Watchdog::Inputs sync_only{};
  sync_only.sync_seen = true;
  wd.step(sync_only);
  EXPECT_FALSE(wd.inputs_live());  // HIP_FB and WINCH_FB never seen
  EXPECT_EQ(wd.step(none).timed_out, 0u);
  EXPECT_EQ(wd.step(none).timed_out, kFaultSyncTimeout);
}

TEST(Watchdog, WithoutWaitingForTheFirstFrameSilenceFromTheStartTimesOut) {
  Watchdog::Config cfg;
  cfg.wait_for_first_frame = false;
  cfg.sync_timeout_cycles = 2;
  cfg.hip_fb_timeout_cycles = 0;  // disabled
  cfg.winch_fb_timeout_cycles = 0;
  cfg.posture_timeout_cycles = 0;
  Watchdog wd(cfg);
  EXPECT_TRUE(wd.inputs_live());
  Watchdog::Inputs none{};
  EXPECT_EQ(wd.step(none).timed_out, 0u);
  EXPECT_EQ(wd.step(none).timed_out, kFaultSyncTimeout);
}

TEST(Watchdog, ZeroTimeoutDisablesThatWatchdogAndCountsAsLive) {
  Watchdog::Config cfg;
  cfg.sync_timeout_cycles = 0;
  cfg.hip_fb_timeout_cycles = 0;
  cfg.winch_fb_timeout_cycles = 0;
  cfg.posture_timeout_cycles = 0;
  Watchdog wd(cfg);
  EXPECT_TRUE(wd.inputs_live());
  wd.step(all_seen());
  for (int i = 0; i < 1000; ++i) ASSERT_EQ(wd.step(Watchdog::Inputs{}).timed_out, 0u);
}

TEST(Watchdog, PostureIsNotAControlInput) {
  Watchdog wd;
  Watchdog::Inputs no_posture = all_seen();
  no_posture.posture_seen = false;
  wd.step(no_posture);
  EXPECT_TRUE(wd.inputs_live());
}

TEST(Watchdog, ResetRestartsCountingButRemembersWhatWasSeen) {
  Watchdog::Config cfg;
  cfg.sync_timeout_cycles = 3;
  Watchdog wd(cfg);
  wd.step(all_seen());
  Watchdog::Inputs no_sync = all_seen();
  no_sync.sync_seen = false;
  for (int i = 0; i < 3; ++i) wd.step(no_sync);
  ASSERT_EQ(wd.timed_out(), kFaultSyncTimeout);
  wd.reset();
  EXPECT_EQ(wd.timed_out(), 0u);
  EXPECT_EQ(wd.missed_cycles(kFaultSyncTimeout), 0u);
  EXPECT_EQ(wd.step(no_sync).timed_out, 0u);
  EXPECT_EQ(wd.step(no_sync).timed_out, 0u);
  EXPECT_EQ(wd.step(no_sync).timed_out, kFaultSyncTimeout);  // still armed: the robot is still gone
}

TEST(Watchdog, MissedCountSaturatesAtTheTimeout) {
  Watchdog::Config cfg;
  cfg.sync_timeout_cycles = 4;
  Watchdog wd(cfg);
  wd.step(all_seen());
  for (int i = 0; i < 100; ++i) wd.step(Watchdog::Inputs{});
  EXPECT_EQ(wd.missed_cycles(kFaultSyncTimeout), 4u);
  EXPECT_EQ(wd.missed_cycles(0x8000u), 0u);  // not a source
}

}  // namespace
}  // namespace trunk::fw
