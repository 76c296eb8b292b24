// One SIL session: the firmware node, the twin with its CAN nodes and the host on one in-memory bus,
// stepped in the SYNC-driven cycle (see sil_runner.hpp). Split in two so that a sweep can settle once and
// run many transitions from copies of the settled session:
//
//   SilSession settled(config);  settled.settle();            // to t = 0, nothing commanded yet
//   SilSession run(settled, other_config);  run.run();         // bit-identical to settling afresh
//
// The copy takes the twin, the firmware node and the robot's nodes onto a new bus; at t = 0 the bus is
// empty (every frame of the last settling cycle was taken), so nothing else carries over.
#pragma once

#include <functional>
#include <memory>

#include "hal/in_memory_bus.hpp"
#include "sil/sil_runner.hpp"

namespace trunk::sim {

class SilSession {
 public:
  // Validates `config` (std::invalid_argument, one line) and builds everything at t = -settle.
  explicit SilSession(const SilConfig& config);
  // A copy of a settled session, to run `config`'s transition. `config` must have the same settling
  // parameters as `settled`'s (everything but K_low, Ts, K_high, hold and the outcome rules): that is
  // the caller's key (batch/SettledStart uses SweepPoint's same_settling); a different robot shape or
  // a session not settled is std::invalid_argument.
  SilSession(const SilSession& settled, const SilConfig& config);
  ~SilSession();
  SilSession(const SilSession&) = delete;
  SilSession& operator=(const SilSession&) = delete;

  // From now on, every frame put on the bus goes to `on_frame` after its cycle (the bus's tap: nothing a
  // node sees changes).
  void observe_frames(SilFrameObserver on_frame);

  // Runs the settling cycles (t < 0). on_cycle sees each.
  void settle(const std::function<void(const SilCycleView&)>& on_cycle = {});
  bool settled() const;
  // Settles if needed, sends START at t = 0, runs to the end of the transition.
  SilResult run(const std::function<void(const SilCycleView&)>& on_cycle = {});

 private:
  struct Parts;
  void cycle(const std::function<void(const SilCycleView&)>& on_cycle);
  // The host's attacks of config_.faults (fault_spec.hpp: attack:*), each once, at its onset.
  void play_attacks(fw::InMemoryBus::Port& host);

  SilConfig config_;
  std::unique_ptr<Parts> parts_;
  SilFrameObserver on_frame_;
  double wall_s_ = 0.0;
};

}  // namespace trunk::sim
