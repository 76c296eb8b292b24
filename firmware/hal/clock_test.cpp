#include <gtest/gtest.h>

#include "hal/clock.hpp"
#include "hal/clock_test_support.hpp"
#include "hal/linux_clock.hpp"

namespace trunk::fw {
namespace {

TEST(FakeClock, MovesOnlyWhenTold) {
  testing::FakeClock clock(5);
  const Clock& c = clock;
  EXPECT_EQ(c.now_us(), 5u);
  clock.advance_us(1000);
  EXPECT_EQ(c.now_us(), 1005u);
  clock.set_us(42);
  EXPECT_EQ(c.now_us(), 42u);
}

TEST(LinuxClock, IsMonotonicAndSleepsUntilAnAbsoluteTime) {
  LinuxClock clock;
  const uint64_t t0 = clock.now_us();
  const uint64_t target = t0 + 2000;
  clock.sleep_until_us(target);
  const uint64_t t1 = clock.now_us();
  EXPECT_GE(t1, target);
  EXPECT_LT(t1, target + 500000);  // generous: a loaded CI machine, but not unbounded
  clock.sleep_until_us(t0);       // already past: returns at once
  EXPECT_GE(clock.now_us(), t1);
}

}  // namespace
}  // namespace trunk::fw
