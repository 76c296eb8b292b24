// Settle once, run many: every run of a sweep that shares the settling parameters (all but K_low and
// Ts, see same_settling) starts from the same state at t = 0. This is the one place that decides how.
//
// The first run settles a SIL session (twin, firmware node and robot nodes at t = 0, nothing
// commanded yet) and keeps it; every run, the first included, is a copy of that settled session onto a
// new bus followed by the START frame (sil/sil_session.hpp). That is bit-identical to settling afresh,
// which the equality tests (sweep row == single `trunk-sim run`) keep holding it to.
#pragma once

#include <functional>
#include <memory>

#include "batch/sweep_point.hpp"
#include "sil/sil_runner.hpp"

namespace trunk::sim {

class SilSession;

class SettledStart {
 public:
  // The settling parameters of `representative` (its K_low and Ts do not matter).
  explicit SettledStart(const SweepPoint& representative);
  ~SettledStart();

  bool serves(const SweepPoint& point) const { return same_settling(key_, point); }
  // Whether runs start from a snapshot (false: each run settles afresh).
  static bool uses_snapshot() { return true; }

  // One transition from the settled state; throws like run_sil. on_cycle sees the transition's cycles
  // only (the settling ran once, before); on_frame, if given, every frame put on the bus from t = 0 on (the
  // bus's tap: the run is the same bits with or without it).
  SilResult run(const SilConfig& config, const std::function<void(const SilCycleView&)>& on_cycle = {},
                const SilFrameObserver& on_frame = {}) const;

 private:
  SweepPoint key_;
  mutable std::unique_ptr<SilSession> settled_;  // made by the first run
};

}  // namespace trunk::sim
