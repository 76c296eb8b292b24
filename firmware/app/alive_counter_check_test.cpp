// AliveCounterCheck (HIP_FB's sequence check): the largest gap it accepts, the first one it refuses, and
// the resynchronisation after a refusal. Cases worked by hand on the 4-bit counter (mod 16).
#include "app/alive_counter_check.hpp"

#include <gtest/gtest.h>

namespace trunk::fw {
namespace {

constexpr uint8_t kHipFbMaxDelta = 2;  // firmware_node.cpp's kHipFbMaxCounterDelta (the DBC's E2E default)

TEST(AliveCounterCheck, AJumpOfExactlyTheMaximumIsAcceptedAndOneMoreIsRefused) {
  AliveCounterCheck check(kHipFbMaxDelta);
  EXPECT_TRUE(check.accept(14));  // the first frame
  EXPECT_TRUE(check.accept(0));   // 14 -> 0 across the wrap: delta 2, one frame lost
  EXPECT_TRUE(check.accept(1));   // delta 1
  EXPECT_FALSE(check.accept(4));  // delta 3: two frames lost is one too many
}

TEST(AliveCounterCheck, TheMaximumIsTheConfiguredOne) {
  AliveCounterCheck five(5);
  EXPECT_TRUE(five.accept(3));
  EXPECT_TRUE(five.accept(8));   // delta 5
  EXPECT_FALSE(five.accept(14)); // delta 6
}

TEST(AliveCounterCheck, AfterARefusedJumpTheNextFrameInSequenceIsAcceptedAgain) {
  AliveCounterCheck check(kHipFbMaxDelta);
  EXPECT_TRUE(check.accept(1));
  EXPECT_FALSE(check.accept(9));   // delta 8: out of sequence
  EXPECT_TRUE(check.accept(10));   // in sequence with the refused frame: resynchronised on it
  EXPECT_FALSE(check.accept(10));  // a repeat is still refused
  EXPECT_TRUE(check.accept(12));   // and the maximum gap accepted from the new position
}

}  // namespace
}  // namespace trunk::fw
