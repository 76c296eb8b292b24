// Settle once, run many: every run of a sweep that shares the settling parameters (all but K_low and
// Ts, see same_settling) starts from the same state at t = 0. This is the one place that decides how.
//
// Today it settles afresh for every run (run_sil), which is by definition what a single
// `trunk-sim run` does. The switch to a real snapshot (the SIL session at t = 0: twin, firmware and
// nodes copied onto a new bus, then the START frame) happens in SettledStart alone; the batch runner
// and the bindings do not change, and the equality tests (sweep row == single run) keep holding it to
// "bit-identical to settling afresh".
#pragma once

#include <functional>

#include "batch/sweep_point.hpp"
#include "sil/sil_runner.hpp"

namespace trunk::sim {

class SettledStart {
 public:
  // The settling parameters of `representative` (its K_low and Ts do not matter).
  explicit SettledStart(const SweepPoint& representative);

  bool serves(const SweepPoint& point) const { return same_settling(key_, point); }
  // Whether runs start from a snapshot (false: each run settles afresh).
  static bool uses_snapshot() { return false; }

  // One transition from the settled state; throws like run_sil.
  SilResult run(const SilConfig& config, const std::function<void(const SilCycleView&)>& on_cycle = {}) const;

 private:
  SweepPoint key_;
};

}  // namespace trunk::sim
