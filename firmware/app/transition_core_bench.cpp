// The firmware's control step on the host (Google Benchmark): TransitionCore::step — watchdogs, the state
// machine, the hip trajectory and PD law, the stiffness schedule and the winch loop — in the Running
// state of a transition (K_low 200 N.m/rad, Ts 3 s), with live sensors. The core is restarted (outside
// the timing) before its transition ends. Its cost on the target core is ./trunk pil's (instructions).
#include <benchmark/benchmark.h>

#include "app/transition_core.hpp"

namespace {

using trunk::fw::FirmwareConfig;
using trunk::fw::NodeState;
using trunk::fw::SensorSnapshot;
using trunk::fw::TransitionCore;

SensorSnapshot live(float angle_rad) {
  SensorSnapshot s;
  s.hip_angle_rad = angle_rad;
  s.hip_velocity_rad_s = 0.5f;
  s.tension_N = 900.0f;
  s.tension_measured = true;
  s.arrived = trunk::fw::Watchdog::Inputs{true, true, true, true};
  return s;
}

void start(TransitionCore& core) {
  core.init();
  core.step(live(0.0f));
  core.start({200.0f, 5000.0f, 3.0f});
  SensorSnapshot s = live(0.0f);
  s.sync_after_start = true;
  core.step(s);
}

void BM_TransitionCoreStep(benchmark::State& state) {
  const FirmwareConfig config;
  TransitionCore core(config);
  start(core);
  int n = 0;
  float angle = 0.0f;
  for (auto _ : state) {
    angle += 1e-4f;
    benchmark::DoNotOptimize(core.step(live(angle)));
    if (++n == 2500) {  // 2.5 s of the 3 s transition
      state.PauseTiming();
      core = TransitionCore(config);
      start(core);
      n = 0;
      angle = 0.0f;
      state.ResumeTiming();
    }
  }
  if (core.state() != NodeState::Running) state.SkipWithError("the core left Running");
}
BENCHMARK(BM_TransitionCoreStep);

}  // namespace

BENCHMARK_MAIN();
