// Speed of whole SIL runs (Google Benchmark): the firmware core, the generated codecs, the in-memory
// bus and the twin, one transition per iteration. Counters: simulated seconds per wall second
// (x_real_time) and physics steps per run. Run on one core, e.g.
//   taskset -c 0 build/sim/sil/trunk_sil_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include "sil/sil_runner.hpp"
#include "sil/sil_session.hpp"

namespace {

using trunk::sim::SilConfig;
using trunk::sim::SilResult;

SilConfig config(const char* model, double k_low, double ts_s) {
  SilConfig c;
  c.twin.robot.trunk = trunk::sim::TrunkSpec::preset(model);
  c.twin.ts_s = ts_s;
  c.k_low_Nm_rad = k_low;
  return c;
}

// A whole run as `trunk-sim run` makes it: settling (1 s) included.
void BM_SilRun(benchmark::State& state, const char* model, double k_low, double ts_s) {
  const SilConfig c = config(model, k_low, ts_s);
  double simulated_s = 0.0;
  int64_t steps = 0;
  for (auto _ : state) {
    const SilResult r = trunk::sim::run_sil(c);
    simulated_s = r.run.t_end_s + c.twin.settle_s;
    steps = r.run.physics_steps;
    benchmark::DoNotOptimize(r.run.peak_hip_torque_Nm);
  }
  state.counters["x_real_time"] =
      benchmark::Counter(simulated_s * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
  state.counters["steps"] = static_cast<double>(steps);
}

// A sweep's run: the transition from a copy of the settled session (settling done once, outside).
void BM_SilRunFromSnapshot(benchmark::State& state, const char* model, double k_low, double ts_s) {
  const SilConfig c = config(model, k_low, ts_s);
  trunk::sim::SilSession settled(c);
  settled.settle();
  double simulated_s = 0.0;
  for (auto _ : state) {
    trunk::sim::SilSession run(settled, c);
    const SilResult r = run.run();
    simulated_s = r.run.t_end_s;
    benchmark::DoNotOptimize(r.run.peak_hip_torque_Nm);
  }
  state.counters["x_real_time"] =
      benchmark::Counter(simulated_s * static_cast<double>(state.iterations()), benchmark::Counter::kIsRate);
}

BENCHMARK_CAPTURE(BM_SilRun, A_K200_Ts0_15, "A", 200.0, 0.15)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SilRun, A_K1000_Ts3, "A", 1000.0, 3.0)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SilRun, rigid_Ts0_5, "rigid", 5000.0, 0.5)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SilRunFromSnapshot, A_K200_Ts0_15, "A", 200.0, 0.15)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_SilRunFromSnapshot, A_K1000_Ts3, "A", 1000.0, 3.0)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
