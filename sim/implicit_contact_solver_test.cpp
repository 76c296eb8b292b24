// The implicit contact integration: ImplicitContactSolver alone against an independent solve of the
// chain's mass matrix, and inside the twin against Bullet's own response and the explicit integration.
#include "implicit_contact_solver.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <stdexcept>
#include <string>
#include <vector>

#include "reference_controller.hpp"
#include "twin.hpp"

namespace trunk::sim {
namespace {

// ---------------------------------------------------------------------------------------------------
// The solver alone: a lower body and one link, one point on the link in contact.

TEST(ImplicitContactSolver, OnePointGetsTheLawAtItsEndOfStepVelocityAndItsVelocityChange) {
  const std::vector<double> mass_kg{60.0, 30.0}, izz_kg_m2{5.0, 1.0};
  const double com_x[2] = {0.0, 0.35}, com_y[2] = {0.5, 1.05}, origin_x[2] = {0.0, 0.0}, origin_y[2] = {0.0, 1.0};
  const double pitch = 0.2, c0 = std::cos(pitch), s0 = std::sin(pitch);
  // Bullet's layout: pitch rate, the lower body's COM velocity in its frame (y, then x), the hinge rate.
  const double v[4] = {0.1, -0.2, 0.05, -0.3};
  const double px = 0.7, py = 1.1, h = -1e-3, vx_start = 0.02, vy_start = -0.2, dt = 1e-3;
  for (ContactIntegration mode : {ContactIntegration::ImplicitDamping, ContactIntegration::Implicit}) {
    ContactParams params;
    ImplicitContactSolver solver(mass_kg, izz_kg_m2, 2);
    solver.clear();
    solver.add_point(7, 1, px, py, h, vx_start, vy_start);
    solver.solve(params, mode, dt, com_x, com_y, origin_x, origin_y, c0, s0, v);
    ASSERT_EQ(solver.count(), 1u);
    const ImplicitContactSolver::Point& p = solver.point(0);
    EXPECT_EQ(p.index, 7u);

    // Independently: K = dt J M^-1 J^T and v_free = J xi_free from the full mass matrix's solve.
    ChainMassMatrix m(mass_kg, izz_kg_m2);
    ASSERT_TRUE(m.set_posture(com_x, com_y, origin_x, origin_y));
    std::vector<double> jx(4), jy(4), mjx(4), mjy(4);
    m.point_jacobian(1, px, py, jx.data(), jy.data());
    m.solve(jx.data(), mjx.data());
    m.solve(jy.data(), mjy.data());
    const double xi[4] = {c0 * v[2] - s0 * v[1], s0 * v[2] + c0 * v[1], v[0], v[0] + v[3]};
    double vx_free = 0.0, vy_free = 0.0;
    PointResponse k;
    for (size_t i = 0; i < 4; ++i) {
      vx_free += jx[i] * xi[i];
      vy_free += jy[i] * xi[i];
      k.xx += dt * jx[i] * mjx[i];
      k.xy += dt * jx[i] * mjy[i];
      k.yy += dt * jy[i] * mjy[i];
    }
    const ContactForce f = contact_force_implicit(params, mode, h, vx_start, vy_start, vx_free, vy_free, k);
    ASSERT_TRUE(f.fy_N > 0.0);
    EXPECT_NEAR(p.fx, f.fx_N, 1e-9 * f.fy_N) << contact_integration_name(mode);
    EXPECT_NEAR(p.fy, f.fy_N, 1e-9 * f.fy_N) << contact_integration_name(mode);

    // The velocity change dt M^-1 J^T F, back in Bullet's layout (6 base entries first, untouched).
    double dxi[4];
    for (size_t i = 0; i < 4; ++i) dxi[i] = dt * (mjx[i] * p.fx + mjy[i] * p.fy);
    const std::vector<double>& d = solver.velocity_change();
    ASSERT_EQ(d.size(), 10u);
    for (size_t i = 0; i < 6; ++i) EXPECT_EQ(d[i], 0.0);
    const double expected[4] = {dxi[2], -s0 * dxi[0] + c0 * dxi[1], c0 * dxi[0] + s0 * dxi[1], dxi[3] - dxi[2]};
    for (size_t i = 0; i < 4; ++i) EXPECT_NEAR(d[6 + i], expected[i], 1e-12) << i;
  }
}

TEST(ImplicitContactSolver, HoldsAtMostItsPointsAndClearStartsAStep) {
  ImplicitContactSolver solver({60.0, 30.0}, {5.0, 1.0}, 1);
  solver.add_point(0, 0, 0.0, 0.0, -1e-3, 0.0, 0.0);
  EXPECT_THROW(solver.add_point(1, 0, 0.0, 0.0, -1e-3, 0.0, 0.0), std::out_of_range);
  solver.clear();
  EXPECT_EQ(solver.count(), 0u);
}

// ---------------------------------------------------------------------------------------------------
// Inside the twin.

ContactPointState point_named(const GroundTruth& gt, const std::string& name) {
  for (const ContactPointState& p : gt.contacts) {
    if (p.name == name) return p;
  }
  throw std::runtime_error("no contact point " + name);
}

// Without the law's velocity terms (Ktd = K^td = mu = 0) the implicit path applies the same spring forces
// as the explicit one, through the twin's own mass matrix instead of Bullet's ABA: the trajectories agree
// to rounding. This checks ChainMassMatrix and the map between its coordinates and Bullet's against Bullet.
TEST(ImplicitContacts, WithoutVelocityTermsTheyMatchBulletsOwnResponse) {
  for (const char* model : {"A", "C", "rigid"}) {
    TwinConfig c;
    c.robot.trunk = TrunkSpec::preset(model);
    c.ts_s = 0.2;
    c.settle_s = 0.1;
    c.contact.damping_Ns_m = 0.0;
    c.contact.friction_viscous_Ns_m = 0.0;
    c.contact.friction_coefficient = 0.0;
    c.dt_support_s = 0.125e-3;  // stable without damping
    c.dt_s = 0.125e-3;
    testing::ReferenceControllerConfig ctl;
    ctl.ts_s = c.ts_s;
    const testing::ReferenceController controller(ctl);
    c.contact_integration = ContactIntegration::Explicit;
    Twin a(c);
    c.contact_integration = ContactIntegration::Implicit;
    Twin b(c);
    double worst = 0.0;
    while (a.time_s() < 0.15 - 1e-9) {
      a.step_cycle(controller.step(a.sensors()));
      b.step_cycle(controller.step(b.sensors()));
      const JointState ja = a.joint_state(), jb = b.joint_state();
      for (double d : {ja.ankle_x_m - jb.ankle_x_m, ja.ankle_y_m - jb.ankle_y_m,
                       ja.lower_body_pitch_rad - jb.lower_body_pitch_rad, ja.hip_angle_rad - jb.hip_angle_rad,
                       ja.ankle_vx_m_s - jb.ankle_vx_m_s, ja.hip_velocity_rad_s - jb.hip_velocity_rad_s}) {
        worst = std::fmax(worst, std::fabs(d));
      }
      for (size_t i = 0; i < ja.trunk_joint_angle_rad.size(); ++i) {
        worst = std::fmax(worst, std::fabs(ja.trunk_joint_velocity_rad_s[i] - jb.trunk_joint_velocity_rad_s[i]));
      }
    }
    EXPECT_LT(worst, 1e-9) << model;
    EXPECT_GT(a.ground_truth().contacts[0].fy_cycle_mean_N, 100.0) << model;  // the contacts were loaded
  }
}

// The settled robot, one physics step per control cycle (so the cycle mean of a contact force is that
// step's force): the hand's friction force over the last 0.5 s of the settling.
struct HandSettling {
  int sign_changes = 0;
  double max_step_change_N = 0.0;  // largest |Fx(step) - Fx(step before)|
  double hand_creep_m = 0.0, foot_creep_m = 0.0;  // over the whole settling
  double fx_N = 0.0, fy_N = 0.0;                  // at t = 0
};

HandSettling settle_hand(const char* model, ContactIntegration integration, double dt_s) {
  TwinConfig c;
  c.robot.trunk = TrunkSpec::preset(model);
  c.ts_s = 1.0;
  c.contact_integration = integration;
  c.control_period_s = dt_s;
  c.dt_support_s = dt_s;
  c.dt_s = dt_s;
  Twin twin(c);
  testing::ReferenceControllerConfig ctl;
  ctl.ts_s = c.ts_s;
  const testing::ReferenceController controller(ctl);
  auto hand = [](const GroundTruth& g) { return point_named(g, "hand"); };
  const GroundTruth g0 = twin.ground_truth();
  const double hand_x0 = hand(g0).x_m;
  HandSettling r;
  double prev = 0.0;
  bool have_prev = false;
  while (twin.time_s() < -1e-9) {
    twin.step_cycle(controller.step(twin.sensors()));
    const GroundTruth g = twin.ground_truth();
    const ContactPointState h = hand(g);
    r.hand_creep_m = std::fmax(r.hand_creep_m, std::fabs(h.x_m - hand_x0));
    r.foot_creep_m = std::fmax(r.foot_creep_m, std::fmax(std::fabs(g.heel_x_m - g0.heel_x_m), std::fabs(g.toe_x_m - g0.toe_x_m)));
    if (twin.time_s() > -0.5) {
      const double fx = h.fx_cycle_mean_N;
      if (have_prev) {
        r.sign_changes += (fx > 0.0) != (prev > 0.0);
        r.max_step_change_N = std::fmax(r.max_step_change_N, std::fabs(fx - prev));
      }
      prev = fx;
      have_prev = true;
    }
    r.fx_N = h.fx_cycle_mean_N;
    r.fy_N = h.fy_cycle_mean_N;
  }
  return r;
}

TEST(ImplicitContacts, TheSettledHandNeitherChattersNorCreeps) {
  for (const char* model : {"A", "B", "C"}) {
    for (double dt : {0.125e-3, 0.5e-3}) {
      const HandSettling r = settle_hand(model, ContactIntegration::Implicit, dt);
      EXPECT_EQ(r.sign_changes, 0) << model << " dt " << dt;
      EXPECT_LT(r.max_step_change_N, 1.0) << model << " dt " << dt;
      EXPECT_LT(r.hand_creep_m, 1e-3) << model << " dt " << dt;
      EXPECT_LT(r.foot_creep_m, 1e-3) << model << " dt " << dt;
      // It sticks inside the friction cone, carrying a share of the weight.
      EXPECT_GT(r.fy_N, 100.0) << model;
      EXPECT_LE(std::fabs(r.fx_N), kFrictionCoefficient * r.fy_N) << model;
      std::printf("[settled hand %s, dt %.3g ms] Fx %.1f N, Fy %.1f N, step-to-step change <= %.2g N, hand creep %.3g mm, "
                  "foot creep %.3g mm\n",
                  model, dt * 1e3, r.fx_N, r.fy_N, r.max_step_change_N, 1e3 * r.hand_creep_m, 1e3 * r.foot_creep_m);
    }
  }
}

// implicit-light: the hand still implicit (it sticks, no chatter), the heavy foot stepped explicitly: its
// two-branch friction alternates and lets it slide further while settling than under Implicit, which is why
// it is an option and not the default.
TEST(ImplicitContacts, ImplicitLightHoldsTheHandButTheExplicitFootCreeps) {
  const HandSettling light = settle_hand("A", ContactIntegration::ImplicitLight, 0.5e-3);
  const HandSettling all = settle_hand("A", ContactIntegration::Implicit, 0.5e-3);
  EXPECT_EQ(light.sign_changes, 0);
  EXPECT_LT(light.hand_creep_m, 1e-3);
  EXPECT_GT(light.fy_N, 100.0);
  EXPECT_LE(std::fabs(light.fx_N), kFrictionCoefficient * light.fy_N);
  EXPECT_GT(light.foot_creep_m, all.foot_creep_m);
  std::printf("[settled A, dt 0.5 ms] foot creep %.3g mm implicit-light vs %.3g mm implicit; hand creep %.3g mm\n",
              1e3 * light.foot_creep_m, 1e3 * all.foot_creep_m, 1e3 * light.hand_creep_m);
}

TEST(ImplicitContacts, TheSameFixtureShowsTheExplicitStepsChatter) {
  // What the implicit integration removes (and a check that the fixture detects it): stepped explicitly at
  // 0.125 ms the hand's friction force alternates every other step and the hand creeps by centimetres.
  const HandSettling r = settle_hand("A", ContactIntegration::Explicit, 0.125e-3);
  EXPECT_GT(r.sign_changes, 1000);  // of 4000 steps
  EXPECT_GT(r.max_step_change_N, 50.0);
  EXPECT_GT(r.hand_creep_m, 5e-3);
  std::printf("[settled hand A, explicit 0.125 ms] %d sign changes in 4000 steps, step-to-step change up to %.0f N, "
              "hand creep %.1f mm\n",
              r.sign_changes, r.max_step_change_N, 1e3 * r.hand_creep_m);
}

// Both integrations approximate the same solution: with a small step they agree (the explicit one only
// converges as O(dt) where the hand sticks, hence its finer step).
TEST(ImplicitContacts, ExplicitAndImplicitAgreeWhenTheStepIsSmall) {
  struct Case {
    const char* model;
    double k_low, ts, explicit_dt_s, tolerance;
  };
  for (const Case& k : {Case{"C", 1000.0, 0.3, 1e-3 / 32.0, 0.003}, Case{"A", 1000.0, 0.2, 1e-3 / 128.0, 0.005}}) {
    TwinConfig c;
    c.robot.trunk = TrunkSpec::preset(k.model);
    c.ts_s = k.ts;
    testing::ReferenceControllerConfig ctl;
    ctl.k_low_Nm_rad = k.k_low;
    c.contact_integration = ContactIntegration::Explicit;
    c.dt_support_s = k.explicit_dt_s;
    const RunResult e = testing::run_reference_transition(c, ctl);
    c.contact_integration = ContactIntegration::Implicit;
    c.dt_support_s = 1e-3 / 32.0;
    const RunResult i = testing::run_reference_transition(c, ctl);
    EXPECT_EQ(outcome_name(e.outcome), std::string(outcome_name(i.outcome))) << k.model;
    EXPECT_NEAR(e.peak_hip_torque_Nm, i.peak_hip_torque_Nm, k.tolerance * i.peak_hip_torque_Nm) << k.model;
    EXPECT_NEAR(e.t_end_s, i.t_end_s, 0.05) << k.model;
    std::printf("[explicit %.4g ms vs implicit 0.03125 ms, %s K=%g Ts=%g] %s %.2f N.m vs %s %.2f N.m, t_end %.3f vs %.3f s\n",
                k.explicit_dt_s * 1e3, k.model, k.k_low, k.ts, outcome_name(e.outcome), e.peak_hip_torque_Nm,
                outcome_name(i.outcome), i.peak_hip_torque_Nm, e.t_end_s, i.t_end_s);
  }
}

}  // namespace
}  // namespace trunk::sim
