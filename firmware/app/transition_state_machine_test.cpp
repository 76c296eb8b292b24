#include "app/transition_state_machine.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace trunk::fw {
namespace {

using SM = TransitionStateMachine;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

SM::Params good_params() { return SM::Params{200.0f, 5000.0f, 0.15f}; }

SM idle_machine(const FirmwareConfig& cfg = FirmwareConfig{}) {
  SM sm(cfg);
  sm.boot(0);
  return sm;
}

// Drives a machine into each state.
SM machine_in(NodeState s) {
  FirmwareConfig cfg;
  cfg.hold_s = 0.05f;
  SM sm(cfg);
  if (s == NodeState::Boot) return sm;
  sm.boot(0);
  if (s == NodeState::Idle) return sm;
  if (s == NodeState::Fault) {
    sm.raise_faults(kFaultSyncTimeout);
    return sm;
  }
  EXPECT_EQ(sm.start(SM::Params{200.0f, 5000.0f, 0.01f}, true), CmdResult::Accepted);
  sm.on_cycle(true);  // t = 0: Running
  const int64_t stop_us = s == NodeState::Running ? 0 : s == NodeState::Hold ? sm.running_end_us() : sm.hold_end_us();
  while (sm.t_us() < stop_us) sm.on_cycle(true);
  EXPECT_EQ(sm.state(), s);
  return sm;
}

const NodeState kAllStates[] = {NodeState::Boot, NodeState::Idle, NodeState::Running,
                                NodeState::Hold, NodeState::Done, NodeState::Fault};

TEST(TransitionStateMachine, BootGoesIdleWithAValidConfigAndStiffTrunk) {
  SM sm;
  EXPECT_EQ(sm.state(), NodeState::Boot);
  sm.boot(0);
  EXPECT_EQ(sm.state(), NodeState::Idle);
  EXPECT_EQ(sm.fault_flags(), 0u);
  EXPECT_FLOAT_EQ(sm.params().k_low, 5000.0f);  // before any start: K_high everywhere
  EXPECT_FLOAT_EQ(sm.params().k_high, 5000.0f);
  sm.boot(kFaultConfigInvalid);  // outside Boot: no effect
  EXPECT_EQ(sm.state(), NodeState::Idle);
}

TEST(TransitionStateMachine, BootWithAConfigFaultGoesToFault) {
  SM sm;
  sm.boot(kFaultConfigInvalid);
  EXPECT_EQ(sm.state(), NodeState::Fault);
  EXPECT_EQ(sm.fault_flags(), kFaultConfigInvalid);
}

TEST(TransitionStateMachine, InvalidOwnConfigFaultsAtBoot) {
  FirmwareConfig bad_cfgs[7];
  bad_cfgs[0].control_period_us = 0;
  bad_cfgs[1].hold_s = -1.0f;
  bad_cfgs[2].ts_min_s = 2.0f;  // min > max
  bad_cfgs[2].ts_max_s = 1.0f;
  bad_cfgs[3].calibration_stiffness_Nm_per_rad[0] = kNaN;  // k_min
  bad_cfgs[4].k_high_default_Nm_per_rad = 6000.0f;  // outside the table
  bad_cfgs[5].hold_s = kInf;
  bad_cfgs[6].calibration_points = 1;  // no stiffness range
  for (const FirmwareConfig& cfg : bad_cfgs) {
    EXPECT_FALSE(SM::config_valid(cfg));
    SM sm(cfg);
    sm.boot(0);
    EXPECT_EQ(sm.state(), NodeState::Fault);
    EXPECT_EQ(sm.fault_flags(), kFaultConfigInvalid);
    EXPECT_EQ(sm.reset_faults(), CmdResult::WrongState);  // a configuration does not heal
  }
  EXPECT_TRUE(SM::config_valid(FirmwareConfig{}));
}

TEST(TransitionStateMachine, StartIsAcceptedOnlyInIdle) {
  for (NodeState s : kAllStates) {
    SM sm = machine_in(s);
    const CmdResult r = sm.start(good_params(), true);
    if (s == NodeState::Idle) {
      EXPECT_EQ(r, CmdResult::Accepted);
      EXPECT_TRUE(sm.start_pending());
    } else {
      EXPECT_EQ(r, CmdResult::WrongState) << to_string(s);
      EXPECT_EQ(sm.state(), s);
      EXPECT_FALSE(sm.start_pending());
    }
  }
}

TEST(TransitionStateMachine, StartIsRefusedWhileTheRobotIsNotHeardOrAStartIsPending) {
  SM sm = idle_machine();
  EXPECT_EQ(sm.start(good_params(), false), CmdResult::WrongState);
  EXPECT_FALSE(sm.start_pending());
  ASSERT_EQ(sm.start(good_params(), true), CmdResult::Accepted);
  EXPECT_EQ(sm.start(good_params(), true), CmdResult::WrongState);
}

TEST(TransitionStateMachine, NonFiniteParametersAreRefusedAsNotFinite) {
  const float bad[] = {kNaN, kInf, -kInf};
  for (float b : bad) {
    for (int which = 0; which < 3; ++which) {
      SM sm = idle_machine();
      SM::Params p = good_params();
      (which == 0 ? p.k_low : which == 1 ? p.ts_s : p.k_high) = b;
      EXPECT_EQ(sm.start(p, true), CmdResult::NotFinite) << which;
      EXPECT_FALSE(sm.start_pending());
    }
  }
}

TEST(TransitionStateMachine, TsOutsideTheAcceptedRangeIsRefused) {
  struct Case {
    float ts_s;
    CmdResult expected;
  };
  const Case cases[] = {
      {0.01f, CmdResult::Accepted},       {60.0f, CmdResult::Accepted},      {0.15f, CmdResult::Accepted},
      {0.0099f, CmdResult::TsOutOfRange}, {60.01f, CmdResult::TsOutOfRange}, {0.0f, CmdResult::TsOutOfRange},
      {-0.15f, CmdResult::TsOutOfRange},  {1e30f, CmdResult::TsOutOfRange},
  };
  for (const Case& c : cases) {
    SM sm = idle_machine();
    SM::Params p = good_params();
    p.ts_s = c.ts_s;
    EXPECT_EQ(sm.start(p, true), c.expected) << c.ts_s;
  }
}

TEST(TransitionStateMachine, LimitsDecodedFromTheBusAHairOutsideAreAcceptedAndPutInside) {
  // Ts raw 60000 × 0.001f and K raw 50000 × 0.1f as the generated codec decodes them.
  const float ts = 60000.0f * 0.001f;
  ASSERT_GT(ts, 60.0f);  // the reason for the slack
  SM sm = idle_machine();
  ASSERT_EQ(sm.start(SM::Params{1000.0f * 0.1f, 50000.0f * 0.1f, ts}, true), CmdResult::Accepted);
  sm.on_cycle(true);
  EXPECT_EQ(sm.params().ts_s, 60.0f);
  EXPECT_EQ(sm.running_end_us(), 480000000);
  SM sm2 = idle_machine();
  EXPECT_EQ(sm2.start(SM::Params{200.0f, 5000.0f, 60.0f * (1.0f + 3e-6f)}, true), CmdResult::TsOutOfRange);
  EXPECT_EQ(sm2.start(SM::Params{200.0f, 5000.0f * (1.0f + 3e-6f), 0.15f}, true), CmdResult::KHighOutOfRange);
}

TEST(TransitionStateMachine, StiffnessOutsideTheCalibrationRangeIsRefused) {
  struct Case {
    float k_low;
    float k_high;
    CmdResult expected;
  };
  const Case cases[] = {
      {100.0f, 5000.0f, CmdResult::Accepted},         {5000.0f, 100.0f, CmdResult::Accepted},
      {99.9f, 5000.0f, CmdResult::KLowOutOfRange},    {5000.5f, 5000.0f, CmdResult::KLowOutOfRange},
      {-200.0f, 5000.0f, CmdResult::KLowOutOfRange},  {200.0f, 5000.5f, CmdResult::KHighOutOfRange},
      {200.0f, 99.0f, CmdResult::KHighOutOfRange},    {99.0f, 6000.0f, CmdResult::KLowOutOfRange},
  };
  for (const Case& c : cases) {
    SM sm = idle_machine();
    EXPECT_EQ(sm.start(SM::Params{c.k_low, c.k_high, 0.2f}, true), c.expected) << c.k_low << " " << c.k_high;
  }
  FirmwareConfig narrow;  // the range follows the table the node was configured with
  narrow.calibration_stiffness_Nm_per_rad[0] = 300.0f;
  narrow.calibration_stiffness_Nm_per_rad[1] = 4000.0f;
  narrow.k_high_default_Nm_per_rad = 4000.0f;
  SM sm = idle_machine(narrow);
  EXPECT_EQ(sm.start(SM::Params{200.0f, 4000.0f, 0.2f}, true), CmdResult::KLowOutOfRange);
  EXPECT_EQ(sm.start(SM::Params{300.0f, 5000.0f, 0.2f}, true), CmdResult::KHighOutOfRange);
}

TEST(TransitionStateMachine, ChecksRunInTheDocumentedOrder) {
  SM sm = idle_machine();
  EXPECT_EQ(sm.start(SM::Params{kNaN, 1e6f, -1.0f}, true), CmdResult::NotFinite);
  EXPECT_EQ(sm.start(SM::Params{1.0f, 1e6f, -1.0f}, true), CmdResult::TsOutOfRange);
  EXPECT_EQ(sm.start(SM::Params{1.0f, 1e6f, 1.0f}, true), CmdResult::KLowOutOfRange);
  EXPECT_EQ(sm.start(SM::Params{kNaN, 1e6f, -1.0f}, false), CmdResult::WrongState);
}

TEST(TransitionStateMachine, RefusedParametersAreNeverApplied) {
  SM sm = idle_machine();
  ASSERT_EQ(sm.start(SM::Params{99.0f, 5000.0f, 0.2f}, true), CmdResult::KLowOutOfRange);
  sm.on_cycle(true);
  EXPECT_EQ(sm.state(), NodeState::Idle);
  EXPECT_FLOAT_EQ(sm.params().k_low, 5000.0f);
  EXPECT_FLOAT_EQ(sm.params().ts_s, 1.0f);
}

TEST(TransitionStateMachine, StartTakesEffectAtTheFirstCycleWhoseSyncFollowsIt) {
  SM sm = idle_machine();
  ASSERT_EQ(sm.start(good_params(), true), CmdResult::Accepted);
  sm.on_cycle(false);  // this cycle's SYNC came before the start: still Idle
  EXPECT_EQ(sm.state(), NodeState::Idle);
  EXPECT_TRUE(sm.start_pending());
  sm.on_cycle(true);
  EXPECT_EQ(sm.state(), NodeState::Running);
  EXPECT_EQ(sm.t_us(), 0);
  EXPECT_FLOAT_EQ(sm.params().k_low, 200.0f);
  sm.on_cycle(false);  // later cycles advance regardless
  EXPECT_EQ(sm.t_us(), 1000);
}

// Ts = 0.15 s: 8·Ts = 1.2 s = cycle 1200 after t = 0, 8·Ts + 2 s = cycle 3200 (1 ms cycles).
TEST(TransitionStateMachine, RunningToHoldAtEightTsAndHoldToDoneAfterTheHoldTime) {
  SM sm = idle_machine();
  ASSERT_EQ(sm.start(good_params(), true), CmdResult::Accepted);
  sm.on_cycle(true);
  int cycle = 0;
  int first_hold = -1;
  int first_done = -1;
  for (; cycle <= 4000; ++cycle) {
    if (cycle > 0) sm.on_cycle(true);
    ASSERT_EQ(sm.t_us(), int64_t{1000} * cycle);
    if (first_hold < 0 && sm.state() == NodeState::Hold) first_hold = cycle;
    if (first_done < 0 && sm.state() == NodeState::Done) first_done = cycle;
    if (cycle < 1200) {
      ASSERT_EQ(sm.state(), NodeState::Running) << cycle;
    }
  }
  EXPECT_EQ(first_hold, 1200);
  EXPECT_EQ(first_done, 3200);
  EXPECT_EQ(sm.state(), NodeState::Done);
  EXPECT_EQ(sm.running_end_us(), 1200000);
  EXPECT_EQ(sm.hold_end_us(), 3200000);
}

TEST(TransitionStateMachine, PhaseBoundariesNotOnACycleFallOnTheNextCycle) {
  FirmwareConfig cfg;
  cfg.hold_s = 0.0105f;  // 10500 µs
  SM sm = idle_machine(cfg);
  ASSERT_EQ(sm.start(SM::Params{200.0f, 5000.0f, 0.0101f}, true), CmdResult::Accepted);  // 8·Ts = 80800 µs
  sm.on_cycle(true);
  int first_hold = -1;
  int first_done = -1;
  for (int cycle = 0; cycle < 200; ++cycle) {
    if (cycle > 0) sm.on_cycle(true);
    if (first_hold < 0 && sm.state() == NodeState::Hold) first_hold = cycle;
    if (first_done < 0 && sm.state() == NodeState::Done) first_done = cycle;
  }
  EXPECT_EQ(first_hold, 81);  // 81000 µs ≥ 80800 µs
  EXPECT_EQ(first_done, 92);  // 92000 µs ≥ 91300 µs
}

TEST(TransitionStateMachine, ZeroHoldGoesFromRunningStraightToDone) {
  FirmwareConfig cfg;
  cfg.hold_s = 0.0f;
  SM sm = idle_machine(cfg);
  ASSERT_EQ(sm.start(SM::Params{200.0f, 5000.0f, 0.01f}, true), CmdResult::Accepted);
  sm.on_cycle(true);
  for (int cycle = 1; cycle < 80; ++cycle) {
    sm.on_cycle(true);
    ASSERT_EQ(sm.state(), NodeState::Running);
  }
  sm.on_cycle(true);
  EXPECT_EQ(sm.state(), NodeState::Done);
}

TEST(TransitionStateMachine, HostAbortFromEveryStateFaultsWithTheHostAbortFlag) {
  for (NodeState s : kAllStates) {
    SM sm = machine_in(s);
    sm.raise_faults(kFaultHostAbort);
    EXPECT_EQ(sm.state(), NodeState::Fault);
    EXPECT_NE(sm.fault_flags() & kFaultHostAbort, 0u);
  }
}

TEST(TransitionStateMachine, FaultFromEveryStateDropsAPendingStart) {
  for (NodeState s : kAllStates) {
    SM sm = machine_in(s);
    if (s == NodeState::Idle) {
      ASSERT_EQ(sm.start(good_params(), true), CmdResult::Accepted);
    }
    sm.raise_faults(kFaultHipFbTimeout);
    EXPECT_EQ(sm.state(), NodeState::Fault) << to_string(s);
    EXPECT_FALSE(sm.start_pending());
    sm.on_cycle(true);
    EXPECT_EQ(sm.state(), NodeState::Fault);  // faults stay until reset
  }
}

TEST(TransitionStateMachine, RaiseFaultsReportsOnlyNewFlags) {
  SM sm = idle_machine();
  EXPECT_EQ(sm.raise_faults(0), 0u);
  EXPECT_EQ(sm.state(), NodeState::Idle);  // nothing raised: no fault
  EXPECT_EQ(sm.raise_faults(kFaultSyncTimeout), kFaultSyncTimeout);
  EXPECT_EQ(sm.raise_faults(kFaultSyncTimeout), 0u);
  EXPECT_EQ(sm.raise_faults(kFaultSyncTimeout | kFaultWinch), kFaultWinch);
  EXPECT_EQ(sm.fault_flags(), kFaultSyncTimeout | kFaultWinch);
}

TEST(TransitionStateMachine, ResetFaultsOnlyFromFaultOrDone) {
  for (NodeState s : kAllStates) {
    SM sm = machine_in(s);
    const CmdResult r = sm.reset_faults();
    if (s == NodeState::Fault || s == NodeState::Done) {
      EXPECT_EQ(r, CmdResult::Accepted) << to_string(s);
      EXPECT_EQ(sm.state(), NodeState::Idle);
      EXPECT_EQ(sm.fault_flags(), 0u);
      EXPECT_EQ(sm.t_us(), 0);
    } else {
      EXPECT_EQ(r, CmdResult::WrongState) << to_string(s);
      EXPECT_EQ(sm.state(), s);
    }
  }
}

TEST(TransitionStateMachine, AfterAResetANewTransitionRunsAndOldParametersStayUntilThen) {
  SM sm = machine_in(NodeState::Done);
  ASSERT_EQ(sm.reset_faults(), CmdResult::Accepted);
  EXPECT_FLOAT_EQ(sm.params().k_low, 200.0f);  // the last run's parameters are still in force
  ASSERT_EQ(sm.start(SM::Params{1000.0f, 4000.0f, 0.5f}, true), CmdResult::Accepted);
  sm.on_cycle(true);
  EXPECT_EQ(sm.state(), NodeState::Running);
  EXPECT_EQ(sm.running_end_us(), 4000000);
  EXPECT_FLOAT_EQ(sm.params().k_high, 4000.0f);
}

TEST(TransitionStateMachine, NamesMatchTheDbcValueTables) {
  EXPECT_STREQ(to_string(NodeState::Hold), "Hold");
  EXPECT_STREQ(to_string(CmdResult::KHighOutOfRange), "KHighOutOfRange");
  EXPECT_EQ(static_cast<int>(NodeState::Fault), 5);
  EXPECT_EQ(static_cast<int>(CmdResult::UnknownCommand), 6);
}

}  // namespace
}  // namespace trunk::fw
