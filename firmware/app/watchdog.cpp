#include "app/watchdog.hpp"

namespace trunk::fw {

namespace {
constexpr FaultFlags kChannelFlag[4] = {kFaultSyncTimeout, kFaultHipFbTimeout, kFaultWinchFbTimeout,
                                        kFaultPostureTimeout};
}  // namespace

Watchdog::Watchdog(const Config& config) : config_(config) {
  channels_[0].timeout_cycles = config.sync_timeout_cycles;
  channels_[1].timeout_cycles = config.hip_fb_timeout_cycles;
  channels_[2].timeout_cycles = config.winch_fb_timeout_cycles;
  channels_[3].timeout_cycles = config.posture_timeout_cycles;
  for (Channel& ch : channels_) ch.armed = !config.wait_for_first_frame;
}

bool Watchdog::channel_step(Channel& ch, bool seen) {
  if (seen) {
    ch.armed = true;
    ch.missed = 0;
    return false;
  }
  if (!ch.armed || ch.timeout_cycles == 0) return false;
  if (ch.missed < ch.timeout_cycles) ++ch.missed;  // saturates: no wrap after years of silence
  return ch.missed >= ch.timeout_cycles;
}

Watchdog::Outputs Watchdog::step(const Inputs& in) {
  const bool seen[kChannels] = {in.sync_seen, in.hip_fb_seen, in.winch_fb_seen, in.posture_seen};
  timed_out_ = 0;
  for (int i = 0; i < kChannels; ++i) {
    if (channel_step(channels_[i], seen[i])) timed_out_ = static_cast<FaultFlags>(timed_out_ | kChannelFlag[i]);
  }
  return Outputs{timed_out_};
}

void Watchdog::reset() {
  for (Channel& ch : channels_) ch.missed = 0;
  timed_out_ = 0;
}

bool Watchdog::inputs_live() const {
  for (int i = 0; i < 3; ++i) {  // SYNC, HIP_FB, WINCH_FB
    const Channel& ch = channels_[i];
    if (ch.timeout_cycles == 0) continue;
    if (!ch.armed || ch.missed >= ch.timeout_cycles) return false;
  }
  return true;
}

int Watchdog::channel_index(FaultFlags source) {
  for (int i = 0; i < kChannels; ++i) {
    if (kChannelFlag[i] == source) return i;
  }
  return -1;
}

uint32_t Watchdog::missed_cycles(FaultFlags source) const {
  const int i = channel_index(source);
  return i < 0 ? 0u : channels_[i].missed;
}

}  // namespace trunk::fw
