// The firmware's control step on the host (Google Benchmark): TransitionCore::step — watchdogs, the state
// machine, the hip trajectory and PD law, the stiffness schedule and the winch loop — in the Running
// state of a transition (K_low 200 N.m/rad, Ts 3 s), with live sensors. The core is restarted (outside
// the timing) before its transition ends. Its cost on the target core is ./trunk pil's (instructions).
#include <benchmark/benchmark.h>

#include "app/transition_core.hpp"

namespace {

using trunk::fw::Commands;
using trunk::fw::FirmwareConfig;
using trunk::fw::NodeState;
using trunk::fw::SensorSnapshot;
using trunk::fw::TransitionCore;

// A robot that follows: the hip at the last set-point (velocity its difference per cycle), the drive's
// torque and the winch's tension those last commanded — plausible to the fault monitor, so the core
// stays in Running and every check runs.
struct FollowingRobot {
  float dt_s = 1e-3f;
  Commands last{};
  float angle_rad = 0.0f;

  SensorSnapshot read() const {
    SensorSnapshot s;
    s.hip_angle_rad = last.theta_d_rad;
    s.hip_velocity_rad_s = (last.theta_d_rad - angle_rad) / dt_s;
    s.hip_torque_measured_Nm = last.hip_torque_Nm;
    s.tension_N = last.winch_tension_N;
    s.tension_measured = true;
    s.arrived = trunk::fw::Watchdog::Inputs{true, true, true, true};
    return s;
  }
  void apply(const Commands& c) {
    angle_rad = last.theta_d_rad;
    last = c;
  }
};

void start(TransitionCore& core, FollowingRobot& robot) {
  core.init();
  robot = FollowingRobot{};
  robot.apply(core.step(robot.read()));
  core.start({200.0f, 5000.0f, 3.0f});
  SensorSnapshot s = robot.read();
  s.sync_after_start = true;
  robot.apply(core.step(s));
}

void BM_TransitionCoreStep(benchmark::State& state) {
  const FirmwareConfig config;
  TransitionCore core(config);
  FollowingRobot robot;
  start(core, robot);
  int n = 0;
  for (auto _ : state) {
    const Commands c = core.step(robot.read());
    benchmark::DoNotOptimize(c);
    robot.apply(c);
    if (++n == 2500) {  // 2.5 s of the 3 s transition
      state.PauseTiming();
      if (core.state() != NodeState::Running) {
        state.SkipWithError("the core left Running");
        break;
      }
      core = TransitionCore(config);
      start(core, robot);
      n = 0;
      state.ResumeTiming();
    }
  }
  if (core.state() != NodeState::Running) state.SkipWithError("the core left Running");
}
BENCHMARK(BM_TransitionCoreStep);

}  // namespace

BENCHMARK_MAIN();
