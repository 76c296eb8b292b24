// Test support: a Clock that moves only when told to, for deterministic tests of timed code.
#pragma once

#include <cstdint>

#include "hal/clock.hpp"

namespace trunk::fw::testing {

class FakeClock final : public Clock {
 public:
  explicit FakeClock(uint64_t start_us = 0) : now_us_(start_us) {}
  uint64_t now_us() const override { return now_us_; }
  void set_us(uint64_t t_us) { now_us_ = t_us; }
  void advance_us(uint64_t dt_us) { now_us_ += dt_us; }

 private:
  uint64_t now_us_;
};

}  // namespace trunk::fw::testing
