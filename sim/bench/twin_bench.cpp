// Speed of the twin (Google Benchmark): one physics step with every force (gravity, contacts, hip and
// trunk-joint torques, monitor) and whole runs with the test-side controller. Run on one core, e.g.
//   taskset -c 0 build/sim/trunk_sim_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "reference_controller.hpp"
#include "twin.hpp"

namespace {

using trunk::sim::RunResult;
using trunk::sim::TrunkSpec;
using trunk::sim::Twin;
using trunk::sim::TwinConfig;
using trunk::sim::TwinState;
namespace testing = trunk::sim::testing;

TwinConfig config(const char* model, double ts_s) {
  TwinConfig c;
  c.robot.trunk = TrunkSpec::preset(model);
  c.ts_s = ts_s;
  return c;
}

// The settled four-legged posture (contacts active: heel, toe, hand, ground support), stepped at dt_s.
void BM_PhysicsStep(benchmark::State& state, const char* model) {
  Twin twin(config(model, 1.0));
  testing::ReferenceControllerConfig ctl;
  ctl.ts_s = 1.0;
  const testing::ReferenceController controller(ctl);
  while (twin.time_s() < 0.0) twin.step_cycle(controller.step(twin.sensors()));
  const TwinState settled = twin.save_state();
  int64_t n = 0;
  for (auto _ : state) {
    twin.physics_step_for_benchmark();
    if (++n % 20000 == 0) {  // keep the robot near the settled state
      state.PauseTiming();
      twin.restore_state(settled);
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK_CAPTURE(BM_PhysicsStep, A, "A");
BENCHMARK_CAPTURE(BM_PhysicsStep, rigid, "rigid");

// A whole run: settle 1 s, transition, hold 2 s (or the first failure), controller in the loop.
void BM_WholeRun(benchmark::State& state, const char* model, double k_low, double ts_s) {
  testing::ReferenceControllerConfig ctl;
  ctl.k_low_Nm_rad = k_low;
  double simulated_s = 0.0;
  int64_t steps = 0;
  for (auto _ : state) {
    const RunResult r = testing::run_reference_transition(config(model, ts_s), ctl);
    simulated_s += r.t_end_s + 1.0;
    steps += r.physics_steps;
    benchmark::DoNotOptimize(r.peak_hip_torque_Nm);
  }
  state.counters["sim_s_per_run"] = simulated_s / static_cast<double>(state.iterations());
  state.counters["steps_per_run"] = static_cast<double>(steps) / static_cast<double>(state.iterations());
  state.counters["realtime_x"] = benchmark::Counter(simulated_s, benchmark::Counter::kIsRate);
}
BENCHMARK_CAPTURE(BM_WholeRun, A_K1000_Ts3, "A", 1000.0, 3.0)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_WholeRun, A_K200_Ts0_3, "A", 200.0, 0.3)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_WholeRun, rigid_Ts3, "rigid", 1000.0, 3.0)->Unit(benchmark::kMillisecond);

// Building a twin (multibody, contact points, initial posture).
void BM_BuildTwin(benchmark::State& state) {
  for (auto _ : state) {
    Twin twin(config("A", 1.0));
    benchmark::DoNotOptimize(twin.cycle());
  }
}
BENCHMARK(BM_BuildTwin)->Unit(benchmark::kMicrosecond);

}  // namespace

BENCHMARK_MAIN();
