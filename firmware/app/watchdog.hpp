// Watchdogs on the frames the control loop lives on: SYNC, HIP_FB, WINCH_FB and POSTURE_1.
//
// Called once per control cycle with what arrived since the previous cycle. A source times out when
// it has been missing for timeout_cycles consecutive cycles (N = 3: seen in cycle k, missing in
// k+1, k+2, k+3 -> timed out at k+3). timeout_cycles = 0 disables that watchdog.
// Like a CANopen heartbeat consumer, a source is watched from its first frame on
// (wait_for_first_frame = true): a firmware switched on before the robot does not fault at once,
// and inputs_live() tells the state machine whether the robot is there at all. With
// wait_for_first_frame = false every source is watched from the start.
// timed_out() is the current condition, not a latch: latching is the state machine's business.
#pragma once

#include <cstdint>

#include "app/fault_flags.hpp"

namespace trunk::fw {

class Watchdog {
 public:
  struct Config {
    uint32_t sync_timeout_cycles = 10;      // 10 ms at 1 kHz
    uint32_t hip_fb_timeout_cycles = 10;
    uint32_t winch_fb_timeout_cycles = 10;
    uint32_t posture_timeout_cycles = 50;   // POSTURE_1 comes every 10 ms: 5 frames missed
    bool wait_for_first_frame = true;
  };

  struct Inputs {
    bool sync_seen = false;  // at least one valid frame of that kind since the previous cycle
    bool hip_fb_seen = false;
    bool winch_fb_seen = false;
    bool posture_seen = false;
  };

  struct Outputs {
    FaultFlags timed_out = 0;  // kFaultSyncTimeout | kFaultHipFbTimeout | ... currently timed out
  };

  Watchdog() : Watchdog(Config{}) {}
  explicit Watchdog(const Config& config);

  Outputs step(const Inputs& in);
  // Starts counting afresh (after a fault reset); which sources were ever seen is kept.
  void reset();

  // SYNC, HIP_FB and WINCH_FB (the control loop's inputs) are watched and not timed out.
  // A disabled watchdog counts as live.
  bool inputs_live() const;
  FaultFlags timed_out() const { return timed_out_; }
  uint32_t missed_cycles(FaultFlags source) const;  // source: one of the four timeout flags
  const Config& config() const { return config_; }

 private:
  struct Channel {
    uint32_t timeout_cycles = 0;
    uint32_t missed = 0;
    bool armed = false;
  };
  static constexpr int kChannels = 4;
  static int channel_index(FaultFlags source);
  static bool channel_step(Channel& ch, bool seen);

  Config config_;
  Channel channels_[kChannels];
  FaultFlags timed_out_ = 0;
};

}  // namespace trunk::fw
