// Speed of the twin (Google Benchmark): one physics step with every force (gravity, contacts, hip and
// trunk-joint torques, monitor) and whole runs with the test-side controller. Run on one core, e.g.
//   taskset -c 0 build/sim/trunk_sim_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
#include <benchmark/benchmark.h>

#include <cmath>

#include "reference_controller.hpp"
#include "twin.hpp"

namespace {

using trunk::sim::ContactIntegration;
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

// The trunk joints' damping: the default's, or stepped explicitly / implicitly.
enum class Damping { Default, Explicit, Implicit };

TwinConfig config(const char* model, double ts_s, ContactIntegration integration, Damping damping = Damping::Default) {
  TwinConfig c = config(model, ts_s);
  c.contact_integration = integration;
  // Explicit contacts at their stable step while the support is present (the hand chatters above it and,
  // stepped on for seconds with the inputs frozen, blows up).
  if (integration == ContactIntegration::Explicit) c.dt_support_s = trunk::sim::kExplicitStableDtSupport_s;
  if (damping != Damping::Default) c.implicit_trunk_damping = damping == Damping::Implicit;
  return c;
}

// Times physics steps from `start`, restored every `restore_every` steps (untimed).
void time_steps_from(benchmark::State& state, Twin& twin, const TwinState& start, int64_t restore_every) {
  int64_t n = 0;
  for (auto _ : state) {
    twin.physics_step_for_benchmark();
    if (++n % restore_every == 0) {
      state.PauseTiming();
      twin.restore_state(start);
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
}

// The settled four-legged posture (contacts active: heel, toe, hand, ground support), stepped at
// dt_support_s, with the given contact integration.
void BM_PhysicsStep(benchmark::State& state, const char* model, ContactIntegration integration,
                    Damping damping = Damping::Default) {
  Twin twin(config(model, 1.0, integration, damping));
  testing::ReferenceControllerConfig ctl;
  ctl.ts_s = 1.0;
  const testing::ReferenceController controller(ctl);
  while (twin.time_s() < 0.0) twin.step_cycle(controller.step(twin.sensors()));
  // Restored every 10 s simulated: the robot stays near the settled state.
  time_steps_from(state, twin, twin.save_state(), std::llround(10.0 / twin.config().dt_support_s));
}
BENCHMARK_CAPTURE(BM_PhysicsStep, A_explicit, "A", ContactIntegration::Explicit);
BENCHMARK_CAPTURE(BM_PhysicsStep, A_implicit, "A", ContactIntegration::Implicit);
BENCHMARK_CAPTURE(BM_PhysicsStep, A_implicit_light, "A", ContactIntegration::ImplicitLight);
BENCHMARK_CAPTURE(BM_PhysicsStep, A_implicit_damping_explicit, "A", ContactIntegration::Implicit, Damping::Explicit);
BENCHMARK_CAPTURE(BM_PhysicsStep, A_implicit_damping_implicit, "A", ContactIntegration::Implicit, Damping::Implicit);
BENCHMARK_CAPTURE(BM_PhysicsStep, rigid_explicit, "rigid", ContactIntegration::Explicit);
BENCHMARK_CAPTURE(BM_PhysicsStep, rigid_implicit, "rigid", ContactIntegration::Implicit);

// Upright on the foot alone (heel and toe; the support removed), after a successful transition (model A,
// K_low 1000, Ts 3, stepped to t = 8 Ts + 1 s): the phase where most of a sweep's steps are.
void BM_PhysicsStepUpright(benchmark::State& state, const char* model, ContactIntegration integration,
                           Damping damping = Damping::Default) {
  constexpr double kTs_s = 3.0;
  TwinConfig c = config(model, kTs_s, integration, damping);
  c.hold_s = 3.0;
  Twin twin(c);
  testing::ReferenceControllerConfig ctl;
  ctl.ts_s = kTs_s;
  ctl.k_low_Nm_rad = 1000.0;
  const testing::ReferenceController controller(ctl);
  while (twin.time_s() < 8.0 * kTs_s + 1.0) twin.step_cycle(controller.step(twin.sensors()));
  int on_foot = 0, elsewhere = 0;
  for (const trunk::sim::ContactPointState& p : twin.ground_truth().contacts) {
    if (p.active && p.in_contact) ++(p.name == "heel" || p.name == "toe" ? on_foot : elsewhere);
  }
  if ((twin.finished() && !twin.result().success) || on_foot != 2 || elsewhere != 0) {
    state.SkipWithError("the transition did not end upright on heel and toe");
    return;
  }
  // 0.2 s: the hip torque stays the last command, so the robot must not drift away from upright.
  time_steps_from(state, twin, twin.save_state(), std::llround(0.2 / twin.config().dt_s));
}
BENCHMARK_CAPTURE(BM_PhysicsStepUpright, A_explicit, "A", ContactIntegration::Explicit);
BENCHMARK_CAPTURE(BM_PhysicsStepUpright, A_implicit, "A", ContactIntegration::Implicit);
BENCHMARK_CAPTURE(BM_PhysicsStepUpright, A_implicit_light, "A", ContactIntegration::ImplicitLight);
BENCHMARK_CAPTURE(BM_PhysicsStepUpright, A_implicit_damping_explicit, "A", ContactIntegration::Implicit,
                  Damping::Explicit);
BENCHMARK_CAPTURE(BM_PhysicsStepUpright, A_implicit_damping_implicit, "A", ContactIntegration::Implicit,
                  Damping::Implicit);

// A whole run: settle 1 s, transition, hold 2 s (or the first failure), controller in the loop; the
// default config, or the given contact integration and dt_support_s.
void whole_run(benchmark::State& state, const TwinConfig& cfg, double k_low) {
  testing::ReferenceControllerConfig ctl;
  ctl.k_low_Nm_rad = k_low;
  double simulated_s = 0.0;
  int64_t steps = 0;
  for (auto _ : state) {
    const RunResult r = testing::run_reference_transition(cfg, ctl);
    simulated_s += r.t_end_s + cfg.settle_s;
    steps += r.physics_steps;
    benchmark::DoNotOptimize(r.peak_hip_torque_Nm);
  }
  state.counters["sim_s_per_run"] = simulated_s / static_cast<double>(state.iterations());
  state.counters["steps_per_run"] = static_cast<double>(steps) / static_cast<double>(state.iterations());
  state.counters["realtime_x"] = benchmark::Counter(simulated_s, benchmark::Counter::kIsRate);
}

void BM_WholeRun(benchmark::State& state, const char* model, double k_low, double ts_s) {
  whole_run(state, config(model, ts_s), k_low);
}
BENCHMARK_CAPTURE(BM_WholeRun, A_K1000_Ts3, "A", 1000.0, 3.0)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_WholeRun, A_K200_Ts0_3, "A", 200.0, 0.3)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_WholeRun, rigid_Ts3, "rigid", 1000.0, 3.0)->Unit(benchmark::kMillisecond);

void BM_WholeRunWith(benchmark::State& state, const char* model, double k_low, double ts_s,
                     ContactIntegration integration, double dt_support_s) {
  TwinConfig c = config(model, ts_s, integration);
  c.dt_support_s = dt_support_s;
  whole_run(state, c, k_low);
}
BENCHMARK_CAPTURE(BM_WholeRunWith, A_K1000_Ts3_explicit_dts0_125ms, "A", 1000.0, 3.0, ContactIntegration::Explicit,
                  0.125e-3)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_WholeRunWith, A_K1000_Ts3_implicit_dts0_5ms, "A", 1000.0, 3.0, ContactIntegration::Implicit,
                  0.5e-3)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_WholeRunWith, A_K200_Ts0_3_explicit_dts0_125ms, "A", 200.0, 0.3, ContactIntegration::Explicit,
                  0.125e-3)->Unit(benchmark::kMillisecond);
BENCHMARK_CAPTURE(BM_WholeRunWith, A_K200_Ts0_3_implicit_dts0_5ms, "A", 200.0, 0.3, ContactIntegration::Implicit,
                  0.5e-3)->Unit(benchmark::kMillisecond);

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
