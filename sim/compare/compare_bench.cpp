// The twin's physics step beside the same robot in other engines, in one process (Google Benchmark):
//   BM_Twin/A_explicit   the twin (Bullet's articulated-body step called directly), explicit contacts
//   BM_Twin/A_default    the twin with its default (implicit) contacts, at its default dt
//   BM_BulletWorld/A     the same multibody in Bullet's stock btMultiBodyDynamicsWorld
//   BM_MuJoCo/A          the same robot in MuJoCo from C: mj_step1, the forces, mj_step2 (where built)
// Each engine steps model A settled on its supports (the twin's settled state at t = 0, restored every
// 2000 steps), with the twin's forces: gravity, the penalty contacts (explicit, at the step's start),
// hip torque and the trunk's spring-dampers; the rigs compute them with the same code (planar_loads.hpp).
// The explicit runs step at 0.0625 ms, explicit contacts' stable step (robot_constants.hpp).
#include <benchmark/benchmark.h>

#include "bullet_world_robot.hpp"
#include "reference_controller.hpp"
#ifdef TRUNK_HAVE_MUJOCO
#include "mujoco_robot.hpp"
#endif

namespace {

using namespace trunk::sim;
using trunk::sim::compare::BulletWorldRobot;

constexpr double kExplicitDt_s = 0.0625e-3;
constexpr int64_t kRestoreEvery = 2000;

TwinConfig config(ContactIntegration integration, double dt_support_s) {
  TwinConfig c;
  c.robot.trunk = TrunkSpec::preset("A");
  c.ts_s = 1.0;
  c.contact_integration = integration;
  c.dt_support_s = dt_support_s;
  return c;
}

TwinConfig explicit_config() { return config(ContactIntegration::Explicit, kExplicitDt_s); }

// The twin settled with the reference controller, at t = 0.
Twin settled_twin(const TwinConfig& c) {
  Twin twin(c);
  testing::ReferenceControllerConfig ctl;
  ctl.ts_s = c.ts_s;
  const testing::ReferenceController controller(ctl);
  while (twin.time_s() < 0.0) twin.step_cycle(controller.step(twin.sensors()));
  return twin;
}

void BM_Twin(benchmark::State& state, ContactIntegration integration, double dt_support_s) {
  Twin twin = settled_twin(config(integration, dt_support_s));
  const TwinState settled = twin.save_state();
  int64_t n = 0;
  for (auto _ : state) {
    twin.physics_step_for_benchmark();
    if (++n % kRestoreEvery == 0) {
      state.PauseTiming();
      twin.restore_state(settled);
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK_CAPTURE(BM_Twin, A_explicit, ContactIntegration::Explicit, kExplicitDt_s);
BENCHMARK_CAPTURE(BM_Twin, A_default, TwinConfig{}.contact_integration, TwinConfig{}.dt_support_s);

// Any rig, from the twin's settled state with its hip torque and trunk stiffness held.
template <class Rig>
void BM_Rig(benchmark::State& state) {
  const TwinConfig c = explicit_config();
  const Twin twin = settled_twin(c);
  const GroundTruth gt = twin.ground_truth();
  Rig rig(c, kExplicitDt_s);
  rig.set_state(gt.joints);
  int64_t n = 0;
  for (auto _ : state) {
    rig.step(gt.stiffness_Nm_rad, gt.hip_torque_Nm, true);
    if (++n % kRestoreEvery == 0) {
      state.PauseTiming();
      rig.set_state(gt.joints);
      state.ResumeTiming();
    }
  }
  state.SetItemsProcessed(state.iterations());
}
BENCHMARK_TEMPLATE(BM_Rig, BulletWorldRobot)->Name("BM_BulletWorld/A");
#ifdef TRUNK_HAVE_MUJOCO
BENCHMARK_TEMPLATE(BM_Rig, trunk::sim::compare::MujocoRobot)->Name("BM_MuJoCo/A");
#endif

}  // namespace

BENCHMARK_MAIN();
