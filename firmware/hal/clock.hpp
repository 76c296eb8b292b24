// Monotonic microsecond time base behind an interface, so control code never reads an OS clock.
// LinuxClock (CLOCK_MONOTONIC) lives in linux_clock.hpp: it is not part of the MCU core; the tests'
// FakeClock in clock_test_support.hpp.
#pragma once

#include <cstdint>

namespace trunk::fw {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual uint64_t now_us() const = 0;
};

}  // namespace trunk::fw
