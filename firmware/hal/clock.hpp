// Monotonic microsecond time base behind an interface, so control code never reads an OS clock.
// LinuxClock (CLOCK_MONOTONIC) lives in linux_clock.hpp: it is not part of the MCU core.
#pragma once

#include <cstdint>

namespace trunk::fw {

class Clock {
 public:
  virtual ~Clock() = default;
  virtual uint64_t now_us() const = 0;
};

// A clock that moves only when told to: deterministic tests and lockstep simulation.
class FakeClock final : public Clock {
 public:
  explicit FakeClock(uint64_t start_us = 0) : now_us_(start_us) {}
  uint64_t now_us() const override { return now_us_; }
  void set_us(uint64_t t_us) { now_us_ = t_us; }
  void advance_us(uint64_t dt_us) { now_us_ += dt_us; }

 private:
  uint64_t now_us_;
};

}  // namespace trunk::fw
