// When the node steps: the wait -> poll -> step (-> publish) loop, one implementation for both ways
// of running the firmware against a robot, over any Clock and any way of waiting for frames.
//
//   Lockstep  the robot is the time master: the node steps once per SYNC cycle, as soon as the
//             cycle's frames are in (FirmwareNode::cycle_ready()). While no cycle comes for
//             silence_us, it steps every period_us on its own, so the watchdogs see the silence and
//             a lost robot leads to Fault. A SYNC postpones such a step by silence_us, so that none
//             splits a cycle being assembled.
//   Realtime  as on the MCU: a tick every period_us, frames taken as they come, one step() per tick.
//             With phase_lock, the tick's phase is trimmed toward sync_offset_us after each SYNC
//             (a CANopen SYNC consumer's phase lock: a quarter of the error, at most period/10 per
//             tick); a tick a whole period late is an overrun and the schedule starts afresh.
//
// Use: run(wait, stop), where wait(deadline_us) returns when a frame may have come or the clock
// reached deadline_us (earlier is allowed), and stop() ends the loop; or, from an own loop,
// service() after every wait until wake_at_us().
//
// No heap, no exceptions: the target runs it too. Timing statistics are the caller's (Observer).
#pragma once

#include <cstdint>

#include "app/firmware_node.hpp"
#include "hal/clock.hpp"

namespace trunk::fw {

class CycleRunner {
 public:
  enum class Mode : uint8_t { Lockstep, Realtime };

  struct Config {
    Mode mode = Mode::Lockstep;
    int64_t period_us = kControlPeriod_us;  // on the clock: lockstep's silent steps, realtime's ticks
    int64_t silence_us = 1000000;           // lockstep: step on the clock after this long without a cycle
    bool phase_lock = true;                 // realtime: trim the tick toward sync_offset_us after SYNC
    int64_t sync_offset_us = kControlPeriod_us / 2;
  };

  enum class StepKind : uint8_t { LockstepCycle, SilentStep, Tick };

  // One step's timing on the clock [µs].
  struct StepTiming {
    StepKind kind = StepKind::Tick;
    int64_t step_us = 0;          // poll + step
    int64_t tick_late_us = 0;     // Tick: tick time - scheduled time
    bool after_sync = false;      // a SYNC has been seen: sync_to_step_us is set
    int64_t sync_to_step_us = 0;  // LockstepCycle: SYNC's poll to the end of step; Tick: last SYNC to tick
  };

  class Observer {
   public:
    virtual void on_step(const StepTiming& timing) = 0;

   protected:
    ~Observer() = default;
  };

  struct Counters {
    uint64_t ticks = 0;            // step() calls
    uint64_t lockstep_cycles = 0;  // steps on a complete SYNC cycle
    uint64_t silent_steps = 0;     // lockstep: steps on the clock (no cycle came)
    uint64_t overruns = 0;         // realtime: ticks a whole period late or more
  };

  // The schedule starts at the clock's now.
  CycleRunner(const Config& config, FirmwareNode& node, const Clock& clock, Observer* observer = nullptr);

  // The clock time by which service() must be called if no frame comes.
  uint64_t wake_at_us() const;
  // Takes what the port has and steps the node if its time has come. Returns true if it stepped.
  bool service();

  template <class Wait, class Stop>
  void run(Wait&& wait, Stop&& stop) {
    while (!stop()) {
      wait(wake_at_us());
      service();
    }
  }

  const Counters& counters() const { return counters_; }

 private:
  bool service_lockstep(int64_t t0_us, bool sync_fresh);
  bool service_realtime(int64_t t0_us);
  int64_t now_us() const { return static_cast<int64_t>(clock_.now_us()); }
  void report(const StepTiming& timing);

  Config config_;
  FirmwareNode& node_;
  const Clock& clock_;
  Observer* observer_;
  Counters counters_{};
  uint32_t sync_frames_seen_ = 0;
  int64_t last_sync_us_ = -1;  // poll time of the last SYNC (< 0: none yet)
  int64_t next_us_ = 0;        // lockstep: the next silent step; realtime: the next tick
};

}  // namespace trunk::fw
