#include "app/arming.hpp"

#include <gtest/gtest.h>

namespace trunk::fw {
namespace {

TEST(Arming, ArmsTheCommandOfItsState) {
  Arming a(100);
  EXPECT_EQ(a.arm(NodeState::Idle, false, 5), CmdResult::Accepted);
  EXPECT_TRUE(a.allows(Arming::Armed::Start, 5));
  EXPECT_FALSE(a.allows(Arming::Armed::ResetFaults, 5));
  EXPECT_EQ(a.arm(NodeState::Fault, false, 6), CmdResult::Accepted);
  EXPECT_TRUE(a.allows(Arming::Armed::ResetFaults, 6));
  EXPECT_FALSE(a.allows(Arming::Armed::Start, 6));
  EXPECT_EQ(a.arm(NodeState::Done, false, 7), CmdResult::Accepted);
  EXPECT_TRUE(a.allows(Arming::Armed::ResetFaults, 7));
}

TEST(Arming, RefusesWhereNoCommandCouldFollow) {
  for (NodeState s : {NodeState::Boot, NodeState::Running, NodeState::Hold}) {
    Arming a(100);
    EXPECT_EQ(a.arm(s, false, 0), CmdResult::WrongState) << to_string(s);
    EXPECT_EQ(a.armed(0), Arming::Armed::Nothing);
  }
  Arming a(100);
  EXPECT_EQ(a.arm(NodeState::Idle, true, 0), CmdResult::WrongState);  // a start already pending
}

TEST(Arming, LapsesAfterItsWindowAndOnDisarm) {
  Arming a(100);
  ASSERT_EQ(a.arm(NodeState::Idle, false, 1000), CmdResult::Accepted);
  EXPECT_TRUE(a.allows(Arming::Armed::Start, 1099));
  EXPECT_FALSE(a.allows(Arming::Armed::Start, 1100));
  ASSERT_EQ(a.arm(NodeState::Idle, false, 2000), CmdResult::Accepted);
  a.disarm();
  EXPECT_FALSE(a.allows(Arming::Armed::Start, 2001));
}

}  // namespace
}  // namespace trunk::fw
