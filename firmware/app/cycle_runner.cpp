#include "app/cycle_runner.hpp"

namespace trunk::fw {

namespace {

constexpr int64_t kPhaseGainDivisor = 4;     // a quarter of the phase error per tick
constexpr int64_t kMaxTrimDivisor = 10;      // at most a tenth of a period per tick
constexpr int64_t kSyncFreshPeriods = 2;     // a SYNC older than this does not steer the phase

// x folded into (-period/2, period/2].
int64_t wrap_phase(int64_t x, int64_t period) {
  int64_t r = x % period;
  if (r > period / 2) r -= period;
  if (r <= -period / 2) r += period;
  return r;
}

}  // namespace

CycleRunner::CycleRunner(const Config& config, FirmwareNode& node, const Clock& clock, Observer* observer)
    : config_(config), node_(node), clock_(clock), observer_(observer) {
  sync_frames_seen_ = node_.telemetry().sync_frames;
  next_us_ = now_us() + (config_.mode == Mode::Lockstep ? config_.silence_us : config_.period_us);
}

uint64_t CycleRunner::wake_at_us() const { return next_us_ < 0 ? 0u : static_cast<uint64_t>(next_us_); }

bool CycleRunner::service() {
  const int64_t t0 = now_us();
  node_.poll();
  const uint32_t sync_frames = node_.telemetry().sync_frames;
  const bool sync_fresh = sync_frames != sync_frames_seen_;
  sync_frames_seen_ = sync_frames;
  if (sync_fresh) last_sync_us_ = t0;
  return config_.mode == Mode::Lockstep ? service_lockstep(t0, sync_fresh) : service_realtime(t0);
}

bool CycleRunner::service_lockstep(int64_t t0, bool sync_fresh) {
  // A cycle is being assembled: no silent step may split it.
  if (sync_fresh && next_us_ < t0 + config_.silence_us) next_us_ = t0 + config_.silence_us;
  if (node_.cycle_ready()) {
    node_.step();
    const int64_t t1 = now_us();
    ++counters_.ticks;
    ++counters_.lockstep_cycles;
    StepTiming timing;
    timing.kind = StepKind::LockstepCycle;
    timing.step_us = t1 - t0;
    timing.after_sync = true;
    timing.sync_to_step_us = t1 - last_sync_us_;
    report(timing);
    next_us_ = t1 + config_.silence_us;
    return true;
  }
  if (t0 >= next_us_) {
    node_.step();
    ++counters_.ticks;
    ++counters_.silent_steps;
    StepTiming timing;
    timing.kind = StepKind::SilentStep;
    timing.step_us = now_us() - t0;
    report(timing);
    next_us_ += config_.period_us;
    return true;
  }
  return false;
}

bool CycleRunner::service_realtime(int64_t t0) {
  if (t0 < next_us_) return false;
  const int64_t period = config_.period_us;
  node_.step();
  const int64_t t1 = now_us();
  ++counters_.ticks;
  StepTiming timing;
  timing.kind = StepKind::Tick;
  timing.step_us = t1 - t0;
  timing.tick_late_us = t0 - next_us_;
  timing.after_sync = last_sync_us_ >= 0;
  if (timing.after_sync) timing.sync_to_step_us = t0 - last_sync_us_;
  report(timing);
  int64_t scheduled = next_us_ + period;
  if (config_.phase_lock && last_sync_us_ >= 0 && t0 - last_sync_us_ < kSyncFreshPeriods * period) {
    const int64_t max_trim = period / kMaxTrimDivisor;
    int64_t err = wrap_phase(last_sync_us_ + config_.sync_offset_us - scheduled, period) / kPhaseGainDivisor;
    if (err > max_trim) err = max_trim;
    if (err < -max_trim) err = -max_trim;
    scheduled += err;
  }
  if (t1 >= scheduled) {  // a whole period lost: count it and start the schedule afresh
    ++counters_.overruns;
    scheduled = t1 + period;
  }
  next_us_ = scheduled;
  return true;
}

void CycleRunner::report(const StepTiming& timing) {
  if (observer_ != nullptr) observer_->on_step(timing);
}

}  // namespace trunk::fw
