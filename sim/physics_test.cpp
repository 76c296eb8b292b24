// Physics checks of the twin against independent expectations (hand-derived mass matrices, conservation
// laws, statics), none of them depending on what a transition does. The implicit contact integration's
// own: implicit_contact_solver_test.cpp.
#include <Eigen/Dense>
#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "reference_controller.hpp"
#include "twin.hpp"

namespace trunk::sim {
namespace {

TwinConfig free_flight_config(const TrunkSpec& trunk, double gravity) {
  TwinConfig c;
  c.robot.trunk = trunk;
  c.ts_s = 10.0;  // long enough: nothing ends the run
  c.settle_s = 0.0;
  c.contacts_enabled = false;
  c.support = SupportMode::None;
  c.trunk_damping_Nms_rad = 0.0;
  c.gravity_m_s2 = gravity;
  return c;
}

// ---------------------------------------------------------------------------------------------------
// Statics: after settling, the contacts carry the whole weight.

class SettledTest : public ::testing::TestWithParam<std::string> {};

TEST_P(SettledTest, VerticalContactForcesSumToTheWeight) {
  TwinConfig c;
  c.robot.trunk = TrunkSpec::preset(GetParam());
  c.ts_s = 1.0;
  Twin twin(c);
  testing::ReferenceControllerConfig ctl;
  ctl.ts_s = c.ts_s;
  const testing::ReferenceController controller(ctl);
  while (twin.time_s() < 0.0) twin.step_cycle(controller.step(twin.sensors()));
  const double weight = twin.inertia().total_mass_kg * kGravity_m_s2;
  EXPECT_NEAR(twin.inertia().total_mass_kg, 90.0, 1e-12);
  EXPECT_NEAR(twin.monitor().result().settled_vertical_force_N, weight, 0.005 * weight);
  // The same from the ground truth's per-point cycle means.
  double fy = 0.0;
  for (const auto& p : twin.ground_truth().contacts) fy += p.fy_cycle_mean_N;
  EXPECT_NEAR(fy, weight, 0.005 * weight);
}

INSTANTIATE_TEST_SUITE_P(Presets, SettledTest, ::testing::Values("A", "B", "C", "rigid"));

// ---------------------------------------------------------------------------------------------------
// One trunk joint's oscillation frequency.
//
// Fixture: a two-link trunk (one trunk joint, stiffness K), zero gravity, no contacts, no damping, zero
// hip torque: a free-floating chain lower body - free hip - link 1 - spring - link 2. Only the trunk
// joint has stiffness, so the one non-zero mode has omega^2 = K * e^T M^-1 e = K / I_eff with e the
// trunk joint's coordinate and M the mass matrix at the posture (linearised, small amplitude). M is
// written here by hand from each body's COM Jacobian, independently of the twin.

struct Body2D {
  double m, izz;
};

// Mass matrix in (ankle x, ankle y, pitch, hip, theta1) at pitch = hip = theta1 = 0.
Eigen::Matrix<double, 5, 5> chain_mass_matrix(const RobotInertia& in, double leg, double l1) {
  // Absolute angles: phi0 = pitch, phi1 = pitch + hip, phi2 = phi1 + theta1; at the posture phi = 0.
  // d/dphi of R(phi) v at phi = 0 is (-v_y, v_x).
  using Vec2 = Eigen::Vector2d;
  auto perp = [](const Vec2& v) { return Vec2(-v.y(), v.x()); };
  Eigen::Matrix<double, 5, 5> M = Eigen::Matrix<double, 5, 5>::Zero();
  // For each body: COM position as a sum of vectors rotated by phi0, phi1 or phi2, from the ankle.
  struct Term {
    Vec2 v;
    int angle;  // 0, 1 or 2
  };
  const BodyInertia& b0 = in.lower_body;
  const BodyInertia& b1 = in.trunk_links[0];
  const BodyInertia& b2 = in.trunk_links[1];
  const std::vector<std::vector<Term>> coms = {
      {{Vec2(b0.com_x_m, b0.com_y_m), 0}},
      {{Vec2(0, leg), 0}, {Vec2(b1.com_x_m, 0), 1}},
      {{Vec2(0, leg), 0}, {Vec2(l1, 0), 1}, {Vec2(b2.com_x_m, 0), 2}},
  };
  const Body2D bodies[3] = {{b0.mass_kg, b0.inertia_zz_kg_m2}, {b1.mass_kg, b1.inertia_zz_kg_m2},
                            {b2.mass_kg, b2.inertia_zz_kg_m2}};
  for (int b = 0; b < 3; ++b) {
    Eigen::Matrix<double, 2, 5> Jv = Eigen::Matrix<double, 2, 5>::Zero();
    Eigen::Matrix<double, 1, 5> Jw = Eigen::Matrix<double, 1, 5>::Zero();
    Jv(0, 0) = 1.0;
    Jv(1, 1) = 1.0;
    for (const Term& t : coms[b]) {
      const Vec2 d = perp(t.v);
      // phi0 depends on pitch; phi1 on pitch, hip; phi2 on pitch, hip, theta1
      for (int j = 0; j <= t.angle; ++j) Jv.col(2 + j) += d;
    }
    for (int j = 0; j <= b; ++j) Jw(0, 2 + j) = 1.0;
    M += bodies[b].m * Jv.transpose() * Jv + bodies[b].izz * Jw.transpose() * Jw;
  }
  return M;
}

// Period from the upward zero crossings of theta1 (linear interpolation between cycle samples).
double measured_period_s(Twin& twin, double duration_s, const CycleInputs& in) {
  std::vector<double> crossings;
  double prev_t = twin.time_s(), prev = twin.joint_state().trunk_joint_angle_rad[0];
  while (twin.time_s() < duration_s) {
    twin.step_cycle(in);
    const double t = twin.time_s(), th = twin.joint_state().trunk_joint_angle_rad[0];
    if (prev < 0.0 && th >= 0.0) crossings.push_back(prev_t + (t - prev_t) * (-prev) / (th - prev));
    prev_t = t;
    prev = th;
  }
  if (crossings.size() < 3) return NAN;
  return (crossings.back() - crossings.front()) / static_cast<double>(crossings.size() - 1);
}

TEST(TrunkJointOscillation, FrequencyIsSqrtKOverIeff) {
  const TrunkSpec trunk = TrunkSpec::from_ratios("two-link", {1, 1});
  for (double k : {300.0, 1000.0, 5000.0}) {
    TwinConfig c = free_flight_config(trunk, 0.0);
    c.initial_tension_N = c.calibration.tension_for_stiffness_N(k);
    Twin twin(c);
    JointState js = twin.joint_state();
    js.trunk_joint_angle_rad[0] = 1e-3;  // small amplitude: linear regime
    twin.set_joint_state(js);
    const Eigen::Matrix<double, 5, 5> M =
        chain_mass_matrix(twin.inertia(), c.robot.lower_body.leg_length_m, trunk.link_length_m[0]);
    const double i_eff = 1.0 / M.inverse()(4, 4);
    const double omega = std::sqrt(k / i_eff);
    const double period = 2.0 * kPi / omega;
    CycleInputs in;
    in.tension_command_N = *c.initial_tension_N;
    const double measured = measured_period_s(twin, 12.0 * period, in);
    EXPECT_NEAR(measured, period, 0.01 * period) << "K = " << k << ", I_eff = " << i_eff;
    // Record how close it is (well inside 1 %).
    RecordProperty("relative_error_K" + std::to_string(static_cast<int>(k)), std::to_string(measured / period - 1.0));
  }
}

// One trunk joint's damping, on the same fixture with Kd > 0: theta'' = -(K theta + Kd theta') / I_eff, so
// the amplitude decays as exp(-Kd t / (2 I_eff)), whichever way the damping is stepped; stepped explicitly
// the relative mode is unstable once dt Kd / I_eff > 2, implicitly at no dt.

struct DampedJoint {
  TwinConfig config;
  double i_eff = 0.0;
};

DampedJoint damped_joint(double k, double zeta, bool implicit_damping, double dt_s) {
  const TrunkSpec trunk = TrunkSpec::from_ratios("two-link", {1, 1});
  DampedJoint d{free_flight_config(trunk, 0.0)};
  d.config.initial_tension_N = d.config.calibration.tension_for_stiffness_N(k);
  d.config.implicit_trunk_damping = implicit_damping;
  d.config.dt_s = d.config.dt_support_s = dt_s;
  Twin probe(d.config);
  const Eigen::Matrix<double, 5, 5> M =
      chain_mass_matrix(probe.inertia(), d.config.robot.lower_body.leg_length_m, trunk.link_length_m[0]);
  d.i_eff = 1.0 / M.inverse()(4, 4);
  d.config.trunk_damping_Nms_rad = 2.0 * zeta * std::sqrt(k * d.i_eff);
  return d;
}

// theta at every cycle boundary for `duration_s`, starting from theta = 1 mrad at rest.
std::vector<double> joint_angle_history(const TwinConfig& c, double duration_s) {
  Twin twin(c);
  JointState js = twin.joint_state();
  js.trunk_joint_angle_rad[0] = 1e-3;
  twin.set_joint_state(js);
  CycleInputs in;
  in.tension_command_N = *c.initial_tension_N;
  std::vector<double> theta{js.trunk_joint_angle_rad[0]};
  while (twin.time_s() < duration_s && !twin.finished()) {
    twin.step_cycle(in);
    theta.push_back(twin.joint_state().trunk_joint_angle_rad[0]);
  }
  return theta;
}

TEST(TrunkJointDamping, AmplitudeDecaysAsKdOverTwoIeffBothWays) {
  constexpr double k = 1000.0, zeta = 0.02;
  for (bool implicit_damping : {false, true}) {
    const DampedJoint d = damped_joint(k, zeta, implicit_damping, 0.5e-3);
    const double period_s = 2.0 * kPi / std::sqrt(k / d.i_eff);
    const std::vector<double> theta = joint_angle_history(d.config, 10.0 * period_s);
    // The largest |theta| in the first and in the tenth period: 9 periods of decay apart.
    const size_t per = static_cast<size_t>(period_s / 1e-3);
    double first = 0.0, last = 0.0;
    for (size_t i = 0; i < per; ++i) first = std::fmax(first, std::fabs(theta[i]));
    for (size_t i = 9 * per; i < 10 * per && i < theta.size(); ++i) last = std::fmax(last, std::fabs(theta[i]));
    const double rate = std::log(first / last) / (9.0 * period_s);
    const double expected = d.config.trunk_damping_Nms_rad / (2.0 * d.i_eff);
    EXPECT_NEAR(rate, expected, 0.03 * expected) << trunk_damping_name(implicit_damping);
  }
}

TEST(TrunkJointDamping, ImplicitIsStableWhereExplicitDiverges) {
  // Heavily overdamped at the default step: dt Kd / I_eff = 4 (explicit: the fast mode's factor 1 - 4 = -3).
  constexpr double k = 1000.0, dt = 0.5e-3;
  DampedJoint d = damped_joint(k, 1.0, false, dt);
  d.config.trunk_damping_Nms_rad = 4.0 * d.i_eff / dt;
  const std::vector<double> explicit_theta = joint_angle_history(d.config, 0.5);
  d.config.implicit_trunk_damping = true;
  const std::vector<double> implicit_theta = joint_angle_history(d.config, 0.5);
  double explicit_max = 0.0;
  for (double th : explicit_theta) explicit_max = std::isfinite(th) ? std::fmax(explicit_max, std::fabs(th)) : INFINITY;
  EXPECT_GT(explicit_max, 100.0 * 1e-3) << "explicit damping should blow up here (from 1 mrad)";
  // Implicit: theta creeps back to 0 without overshoot, at the slow mode's rate K / Kd (overdamped limit).
  for (size_t i = 1; i < implicit_theta.size(); ++i) {
    ASSERT_LE(implicit_theta[i], implicit_theta[i - 1]) << "cycle " << i;
    ASSERT_GE(implicit_theta[i], 0.0) << "cycle " << i;
  }
  const double t = static_cast<double>(implicit_theta.size() - 1) * 1e-3;
  const double expected = 1e-3 * std::exp(-k / d.config.trunk_damping_Nms_rad * t);
  EXPECT_NEAR(implicit_theta.back(), expected, 0.05 * expected);
}

// ---------------------------------------------------------------------------------------------------
// Conservation: no damping, no contacts, zero hip torque, constant stiffness.
//
// Bullet integrates semi-implicitly (velocities from the ABA accelerations, then positions with the new
// velocities): first order, so energy and momenta carry an O(dt) error that halves with dt (model A,
// K = 1000, below: 0.19 % energy and 0.48 % angular momentum at 0.125 ms). The conservation laws are
// therefore checked at a fine step, 1/64 ms, and the error's first-order convergence is checked too
// (a modelling error would not shrink with dt).

struct Conserved {
  double energy_J, angular_momentum, px, py;
};

Conserved conserved(const Twin& twin, double gravity) {
  const GroundTruth gt = twin.ground_truth();
  const double m = twin.inertia().total_mass_kg;
  double e = gt.kinetic_energy_J + gt.gravity_energy_J + gt.spring_energy_J;
  if (gravity > 0.0) {
    // Free fall in uniform gravity: the motion about the COM does not feel gravity, so the energy of
    // the motion relative to the COM is conserved on its own.
    e -= 0.5 * m * (gt.com_vx_m_s * gt.com_vx_m_s + gt.com_vy_m_s * gt.com_vy_m_s) + m * gravity * gt.com_y_m;
  }
  return {e, gt.angular_momentum_com_kg_m2_s, gt.momentum_x_kg_m_s, gt.momentum_y_kg_m_s};
}

struct ConservationErrors {
  double energy = 0.0, angular_momentum = 0.0, momentum = 0.0;  // max relative errors over the run
};

ConservationErrors conservation_errors(double gravity, double stiffness, double dt_s, double duration_s) {
  TwinConfig c = free_flight_config(TrunkSpec::preset("A"), gravity);
  c.initial_tension_N = c.calibration.tension_for_stiffness_N(stiffness);
  c.dt_s = dt_s;
  Twin twin(c);
  JointState js = twin.joint_state();
  js.ankle_vx_m_s = 0.2;
  js.ankle_vy_m_s = 0.1;
  js.lower_body_pitch_rate_rad_s = 0.3;
  js.hip_velocity_rad_s = 1.0;
  js.trunk_joint_velocity_rad_s = {0.5, -0.4, 0.3};
  js.trunk_joint_angle_rad = {0.05, -0.03, 0.02};
  twin.set_joint_state(js);
  const Conserved c0 = conserved(twin, gravity);
  CycleInputs in;
  in.tension_command_N = *c.initial_tension_N;
  ConservationErrors err;
  const double p0 = std::hypot(c0.px, c0.py);
  while (twin.time_s() < duration_s - 1e-9) {
    twin.step_cycle(in);
    const Conserved ci = conserved(twin, gravity);
    err.energy = std::fmax(err.energy, std::fabs(ci.energy_J - c0.energy_J) / std::fabs(c0.energy_J));
    err.angular_momentum =
        std::fmax(err.angular_momentum, std::fabs(ci.angular_momentum - c0.angular_momentum) / std::fabs(c0.angular_momentum));
    if (gravity == 0.0) err.momentum = std::fmax(err.momentum, std::hypot(ci.px - c0.px, ci.py - c0.py) / p0);
  }
  std::printf("[conservation g=%.2f K=%.0f dt=%.4g ms, %.0f s] max relative error: energy %.2e, angular momentum %.2e, "
              "momentum %.2e\n",
              gravity, stiffness, dt_s * 1e3, duration_s, err.energy, err.angular_momentum, err.momentum);
  return err;
}

constexpr double kFineDt_s = 1e-3 / 64.0;

TEST(Conservation, ZeroGravityEnergyMomentumAngularMomentumOver10s) {
  const ConservationErrors e = conservation_errors(0.0, 1000.0, kFineDt_s, 10.0);
  EXPECT_LT(e.energy, 1e-3);
  EXPECT_LT(e.angular_momentum, 1e-3);
  EXPECT_LT(e.momentum, 1e-3);
}

TEST(Conservation, FreeFallInternalEnergyAndAngularMomentumAboutTheComOver10s) {
  const ConservationErrors e = conservation_errors(kGravity_m_s2, 1000.0, kFineDt_s, 10.0);
  EXPECT_LT(e.energy, 1e-3);
  EXPECT_LT(e.angular_momentum, 1e-3);
}

TEST(Conservation, ErrorIsFirstOrderInDt) {
  // Stiff trunk (K_high), 2 s: halving dt halves the error (ratio 2 for a first-order method).
  const ConservationErrors a = conservation_errors(0.0, kStiffnessHigh_Nm_rad, 0.125e-3, 2.0);
  const ConservationErrors b = conservation_errors(0.0, kStiffnessHigh_Nm_rad, 0.0625e-3, 2.0);
  EXPECT_NEAR(a.energy / b.energy, 2.0, 0.4);
  EXPECT_NEAR(a.angular_momentum / b.angular_momentum, 2.0, 0.4);
  EXPECT_NEAR(a.momentum / b.momentum, 2.0, 0.4);
}

TEST(Conservation, FreeFallComAcceleratesAtG) {
  TwinConfig c = free_flight_config(TrunkSpec::preset("B"), kGravity_m_s2);
  c.dt_s = kFineDt_s;
  Twin twin(c);
  JointState js = twin.joint_state();
  js.hip_velocity_rad_s = 2.0;
  twin.set_joint_state(js);
  const GroundTruth g0 = twin.ground_truth();
  CycleInputs in;
  in.tension_command_N = c.initial_tension_or_default_N();
  for (int i = 0; i < 500; ++i) twin.step_cycle(in);
  const GroundTruth g1 = twin.ground_truth();
  const double dv = kGravity_m_s2 * 0.5;
  EXPECT_NEAR(g1.com_vy_m_s - g0.com_vy_m_s, -dv, 1e-3 * dv);
  EXPECT_NEAR(g1.com_vx_m_s - g0.com_vx_m_s, 0.0, 1e-3 * dv);
}

// ---------------------------------------------------------------------------------------------------
// A robot standing upright and still does not creep (model.md: the foot moves < 1 mm in 10 s).

double upright_creep_m(FrictionLaw law, ContactIntegration integration) {
  TwinConfig c;
  c.ts_s = 10.0;
  c.settle_s = 0.0;
  c.support = SupportMode::None;
  c.contact.friction_law = law;
  c.contact_integration = integration;
  Twin twin(c);
  JointState js = twin.joint_state();
  js.hip_angle_rad = kThetaMax_rad;
  twin.set_joint_state(js);
  const GroundTruth g0 = twin.ground_truth();
  double worst = 0.0;
  while (twin.time_s() < 10.0 - 1e-9) {
    const SensorSample& s = twin.sensors();
    CycleInputs in;  // the hip held upright by the article's PD
    in.hip_torque_Nm = -kHipKp_Nm_rad * (s.hip_angle_rad - kThetaMax_rad) - kHipKd_Nms_rad * s.hip_velocity_rad_s;
    in.tension_command_N = c.initial_tension_or_default_N();
    twin.step_cycle(in);
    const GroundTruth g = twin.ground_truth();
    worst = std::fmax(worst, std::fmax(std::fabs(g.heel_x_m - g0.heel_x_m), std::fabs(g.toe_x_m - g0.toe_x_m)));
  }
  EXPECT_FALSE(twin.monitor().failed());
  return worst;
}

TEST(NoCreep, UprightRobotStandingStillTwoBranchFriction) {
  for (ContactIntegration m : {ContactIntegration::Explicit, ContactIntegration::Implicit}) {
    const double creep = upright_creep_m(FrictionLaw::TwoBranch, m);
    EXPECT_LT(creep, 1e-3) << contact_integration_name(m);
    std::printf("[creep two-branch, %s] max foot displacement in 10 s: %.3g m\n", contact_integration_name(m), creep);
  }
}

TEST(NoCreep, UprightRobotStandingStillRegularisedFriction) {
  for (ContactIntegration m : {ContactIntegration::Explicit, ContactIntegration::Implicit}) {
    const double creep = upright_creep_m(FrictionLaw::Regularised, m);
    EXPECT_LT(creep, 1e-3) << contact_integration_name(m);
    std::printf("[creep regularised, %s] max foot displacement in 10 s: %.3g m\n", contact_integration_name(m), creep);
  }
}

// ---------------------------------------------------------------------------------------------------
// Halving the physics step changes the peak hip torque by < 1 % and no outcome.

struct DtCase {
  const char* model;
  double k_low, ts;
};

class DtHalvingTest : public ::testing::TestWithParam<DtCase> {};

TEST_P(DtHalvingTest, PeakHipTorqueWithinOnePercentSameOutcome) {
  const DtCase& p = GetParam();
  TwinConfig c;
  c.robot.trunk = TrunkSpec::preset(p.model);
  c.ts_s = p.ts;
  testing::ReferenceControllerConfig ctl;
  ctl.k_low_Nm_rad = p.k_low;
  const RunResult coarse = testing::run_reference_transition(c, ctl);
  c.dt_s *= 0.5;
  c.dt_support_s *= 0.5;
  const RunResult fine = testing::run_reference_transition(c, ctl);
  EXPECT_EQ(outcome_name(coarse.outcome), std::string(outcome_name(fine.outcome)));
  EXPECT_NEAR(coarse.peak_hip_torque_Nm, fine.peak_hip_torque_Nm, 0.01 * fine.peak_hip_torque_Nm);
  std::printf("[dt halving %s K=%g Ts=%g] %s %.2f N.m vs %s %.2f N.m (%+.3f %%)\n", p.model, p.k_low, p.ts,
              outcome_name(coarse.outcome), coarse.peak_hip_torque_Nm, outcome_name(fine.outcome),
              fine.peak_hip_torque_Nm, 100.0 * (coarse.peak_hip_torque_Nm / fine.peak_hip_torque_Nm - 1.0));
}

INSTANTIATE_TEST_SUITE_P(Runs, DtHalvingTest,
                         ::testing::Values(DtCase{"A", 1000.0, 3.0}, DtCase{"A", 200.0, 0.3},
                                           DtCase{"B", 500.0, 1.0}, DtCase{"C", 1500.0, 2.0},
                                           DtCase{"rigid", 1000.0, 3.0}, DtCase{"rigid", 1000.0, 1.0}),
                         [](const ::testing::TestParamInfo<DtCase>& i) {
                           return std::string(i.param.model) + "_" + std::to_string(i.index);
                         });

}  // namespace
}  // namespace trunk::sim
