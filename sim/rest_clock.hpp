// The early success end's clock (TwinConfig::decide_success_s): how long the run has held its condition
// (upright, over its foot, at rest) without a break. Every cycle boundary at which the condition does not
// hold restarts it, so a robot at rest for part of the time, moving again, then at rest is decided only
// hold_s after the last start of rest, never on the accumulated time. Times in s, cycles of the control
// period.
#pragma once

#include <cstdint>

namespace trunk::sim {

struct RestClock {
  int64_t since_cycle = -1;  // the boundary the condition last started to hold at; -1: not holding

  // At cycle boundary `cycle`: whether the condition has held at every boundary of the last hold_s
  // (within tolerance_s, for hold_s not a whole number of periods).
  bool held_for(bool holding, int64_t cycle, double period_s, double hold_s, double tolerance_s) {
    if (!holding) {
      since_cycle = -1;
      return false;
    }
    if (since_cycle < 0) since_cycle = cycle;
    return static_cast<double>(cycle - since_cycle) * period_s >= hold_s - tolerance_s;
  }
};

}  // namespace trunk::sim
