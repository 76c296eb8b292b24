// CLOCK_MONOTONIC as the firmware's Clock, plus an absolute sleep for a host-side control timer.
#pragma once

#include "hal/clock.hpp"

namespace trunk::fw {

class LinuxClock final : public Clock {
 public:
  uint64_t now_us() const override;
  // Sleeps until now_us() >= t_us (clock_nanosleep TIMER_ABSTIME, so periods do not drift).
  // Returns at once if t_us is already past; retried on signals.
  void sleep_until_us(uint64_t t_us) const;
};

}  // namespace trunk::fw
