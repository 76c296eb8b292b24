#include "contact_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>

namespace trunk::sim {
namespace {

// Hand-computed with model.md's constants: Ktp = 1e4 N/m, Ktd = 1e3 N.s/m, mu = 0.4, K^td = 1e3 N.s/m.
constexpr double kTol = 1e-9;

TEST(ContactModel, DefaultsAreModelMdConstants) {
  const ContactParams p;
  EXPECT_EQ(p.stiffness_N_m, 1.0e4);
  EXPECT_EQ(p.damping_Ns_m, 1.0e3);
  EXPECT_EQ(p.friction_coefficient, 0.4);
  EXPECT_EQ(p.friction_viscous_Ns_m, 1.0e3);
  EXPECT_EQ(p.friction_law, FrictionLaw::TwoBranch);
  EXPECT_TRUE(p.clamp_normal_nonnegative);
}

TEST(ContactModel, NoForceAboveOrExactlyOnTheSurface) {
  const ContactParams p;
  for (double y : {0.0, 1e-12, 0.3}) {
    const ContactForce f = contact_force(p, y, 0.5, -2.0);
    EXPECT_FALSE(f.in_contact);
    EXPECT_EQ(f.fx_N, 0.0);
    EXPECT_EQ(f.fy_N, 0.0);
  }
}

TEST(ContactModel, PenetratingAndSlidingForwardTwoBranch) {
  // y = -0.01 m, ydot = -0.1 m/s: Fy = 1e4*0.01 + 1e3*0.1 = 200 N.
  // xdot = +0.2 m/s: Fx = -0.4*200 - 1e3*0.2 = -280 N.
  const ContactForce f = contact_force(ContactParams{}, -0.01, 0.2, -0.1);
  EXPECT_TRUE(f.in_contact);
  EXPECT_NEAR(f.fy_N, 200.0, kTol);
  EXPECT_NEAR(f.fx_N, -280.0, kTol);
}

TEST(ContactModel, SlidingBackwardTwoBranch) {
  // Fy = 200 N as above; xdot = -0.05: Fx = +0.4*200 + 1e3*0.05 = 130 N.
  const ContactForce f = contact_force(ContactParams{}, -0.01, -0.05, -0.1);
  EXPECT_NEAR(f.fx_N, 130.0, kTol);
}

TEST(ContactModel, AtRestTheTwoBranchLawTakesTheForwardBranch) {
  // xdot = 0 belongs to the xdot >= 0 branch: Fx = -mu*Fy = -0.4*100 = -40 N (y = -0.01, ydot = 0).
  const ContactForce f = contact_force(ContactParams{}, -0.01, 0.0, 0.0);
  EXPECT_NEAR(f.fy_N, 100.0, kTol);
  EXPECT_NEAR(f.fx_N, -40.0, kTol);
}

TEST(ContactModel, NormalForceClampedWhenLeaving) {
  // y = -0.01, ydot = +0.5: raw Fy = 100 - 500 = -400 N -> clamped to 0; the viscous friction remains:
  // xdot = 0.1 -> Fx = -0.4*0 - 1e3*0.1 = -100 N.
  const ContactForce f = contact_force(ContactParams{}, -0.01, 0.1, 0.5);
  EXPECT_TRUE(f.in_contact);
  EXPECT_EQ(f.fy_N, 0.0);
  EXPECT_NEAR(f.fx_N, -100.0, kTol);
}

TEST(ContactModel, UnclampedNormalForceCanPull) {
  ContactParams p;
  p.clamp_normal_nonnegative = false;
  // Fy = -400 N; xdot = 0.1: Fx = -0.4*(-400) - 100 = 60 N.
  const ContactForce f = contact_force(p, -0.01, 0.1, 0.5);
  EXPECT_NEAR(f.fy_N, -400.0, kTol);
  EXPECT_NEAR(f.fx_N, 60.0, kTol);
}

TEST(ContactModel, RegularisedFrictionCapsTheViscousTerm) {
  ContactParams p;
  p.friction_law = FrictionLaw::Regularised;
  // Fy = 200 N, cap mu*Fy = 80 N.
  EXPECT_NEAR(contact_force(p, -0.01, 0.2, -0.1).fx_N, -80.0, kTol);   // -200 capped
  EXPECT_NEAR(contact_force(p, -0.01, 0.05, -0.1).fx_N, -50.0, kTol);  // within the cap
  EXPECT_NEAR(contact_force(p, -0.01, -0.5, -0.1).fx_N, 80.0, kTol);   // +500 capped
  EXPECT_EQ(contact_force(p, -0.01, 0.0, -0.1).fx_N, 0.0);             // at rest: no force
}

TEST(ContactModel, SeparateFunctionsAgreeWithTheCombinedOne) {
  const ContactParams p;
  const double fy = contact_normal_force(p, -0.003, 0.02);  // 30 - 20 = 10 N
  EXPECT_NEAR(fy, 10.0, kTol);
  EXPECT_NEAR(contact_friction_force(p, fy, -0.001), 0.4 * 10.0 + 1.0, kTol);
  EXPECT_EQ(contact_normal_force(p, 0.001, -5.0), 0.0);
}

TEST(ContactModel, ValidateRejectsNegativeOrNonFiniteCoefficients) {
  ContactParams p;
  EXPECT_NO_THROW(p.validate());
  p.stiffness_N_m = -1.0;
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = ContactParams{};
  p.friction_coefficient = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(p.validate(), std::invalid_argument);
  p = ContactParams{};
  p.friction_viscous_Ns_m = std::numeric_limits<double>::infinity();
  EXPECT_THROW(p.validate(), std::invalid_argument);
}

// ---- Implicit integration of the law (contact_force_implicit) -------------------------------------------
// v+ = v_free + K F. Hand computations with model.md's constants at y = -0.01 m (spring 100 N).

ContactForce implicit(const ContactParams& p, double y, double vx_free, double vy_free, PointResponse k,
                      ContactIntegration mode = ContactIntegration::Implicit, double vx_start = 0.0) {
  return contact_force_implicit(p, mode, y, vx_start, 0.0, vx_free, vy_free, k);
}

TEST(ContactModelImplicit, NamesRoundTripAndUnknownNamesAreRejected) {
  for (ContactIntegration m : {ContactIntegration::Explicit, ContactIntegration::ImplicitDamping,
                               ContactIntegration::Implicit}) {
    EXPECT_EQ(parse_contact_integration(contact_integration_name(m)), m);
  }
  EXPECT_THROW(parse_contact_integration("semi"), std::invalid_argument);
}

TEST(ContactModelImplicit, WithoutResponseItIsTheLawAtTheFreeVelocity) {
  const ContactParams p;
  for (double vx : {0.2, -0.05, 0.0}) {
    const ContactForce a = implicit(p, -0.01, vx, -0.1, {});
    const ContactForce b = contact_force(p, -0.01, vx, -0.1);
    EXPECT_NEAR(a.fx_N, b.fx_N, kTol) << vx;  // includes xdot = 0 -> the forward branch, -mu*Fy
    EXPECT_NEAR(a.fy_N, b.fy_N, kTol) << vx;
  }
  EXPECT_FALSE(implicit(p, 0.001, 1.0, -1.0, {1e-3, 0.0, 1e-3}).in_contact);
}

TEST(ContactModelImplicit, ExplicitModeIsTheLawAtTheStartVelocity) {
  const ContactParams p;
  const ContactForce f = contact_force_implicit(p, ContactIntegration::Explicit, -0.01, 0.2, -0.1, 5.0, 5.0,
                                                {1.0, 0.0, 1.0});
  EXPECT_NEAR(f.fx_N, -280.0, kTol);
  EXPECT_NEAR(f.fy_N, 200.0, kTol);
}

TEST(ContactModelImplicit, NormalDampingAtTheEndVelocity) {
  // Fy = -Ktp y - Ktd (vy_free + kyy Fy)  ->  Fy = (100 - 1e3 * vy_free) / (1 + 1e3 kyy).
  ContactParams p;
  p.friction_coefficient = 0.0;
  p.friction_viscous_Ns_m = 0.0;
  const PointResponse k{0.0, 0.0, 1e-3};  // Ktd * kyy = 1
  EXPECT_NEAR(implicit(p, -0.01, 0.0, -0.1, k).fy_N, (100.0 + 100.0) / 2.0, kTol);
  // Leaving fast: the law at the end velocity is negative -> clamped to 0 (and then v+ = v_free).
  EXPECT_EQ(implicit(p, -0.01, 0.0, 0.5, k).fy_N, 0.0);
}

TEST(ContactModelImplicit, ViscousFrictionAloneIsTheSemiImplicitFormula) {
  // mu = 0: Fx = -c (v_free + kxx Fx)  ->  Fx = -c v_free / (1 + c kxx); c kxx = 5 here (explicit stepping
  // would overshoot to v+ = -4 v_free).
  ContactParams p;
  p.friction_coefficient = 0.0;
  const PointResponse k{5e-3, 0.0, 0.0};
  const ContactForce f = implicit(p, -0.01, 0.3, 0.0, k);
  EXPECT_NEAR(f.fx_N, -1e3 * 0.3 / 6.0, kTol);
  EXPECT_NEAR(0.3 + k.xx * f.fx_N, 0.05, kTol);  // v+ keeps its sign and shrinks 6-fold
}

TEST(ContactModelImplicit, TwoBranchSticksWhenNeitherBranchIsConsistent) {
  // Fy = 100 N (vy = 0, kyy = 0), mu Fy = 40 N, kxx = 1e-3: a free velocity of 0.03 m/s needs
  // Fx = -30 N to stop within the step, inside the cone: stick, v+ = 0.
  const ContactParams p;
  const PointResponse k{1e-3, 0.0, 0.0};
  const ContactForce f = implicit(p, -0.01, 0.03, 0.0, k);
  EXPECT_NEAR(f.fy_N, 100.0, kTol);
  EXPECT_NEAR(f.fx_N, -30.0, kTol);
  // The explicit law would have applied -mu Fy - c v = -70 N and reversed the motion: v+ = -0.04 m/s.
  EXPECT_LT(0.03 + k.xx * contact_force(p, -0.01, 0.03, 0.0).fx_N, 0.0);
}

TEST(ContactModelImplicit, TwoBranchSlidesWhenTheConeCannotStopThePoint) {
  // v_free = 0.1 m/s: stopping needs -100 N, beyond mu Fy = 40 N: forward branch at v+:
  // v+ = (0.1 - kxx * 40) / (1 + c kxx) = 0.06 / 2 = 0.03 m/s, Fx = -40 - 1e3 * 0.03 = -70 N.
  const ContactParams p;
  const PointResponse k{1e-3, 0.0, 0.0};
  EXPECT_NEAR(implicit(p, -0.01, 0.1, 0.0, k).fx_N, -70.0, kTol);
  EXPECT_NEAR(implicit(p, -0.01, -0.1, 0.0, k).fx_N, 70.0, kTol);  // backward, by symmetry
}

TEST(ContactModelImplicit, ImplicitDampingKeepsTheStartVelocitysBranch) {
  // Same point as the stick case, start velocity negative: backward branch Fx = +40 - c v+,
  // v+ = (0.03 + 1e-3 * 40) / 2 = 0.035 m/s, Fx = 40 - 35 = 5 N (the Coulomb term pushes along the motion).
  const ContactParams p;
  const ContactForce f = implicit(p, -0.01, 0.03, 0.0, {1e-3, 0.0, 0.0}, ContactIntegration::ImplicitDamping, -0.01);
  EXPECT_NEAR(f.fx_N, 5.0, kTol);
}

TEST(ContactModelImplicit, RegularisedFrictionAtTheEndVelocity) {
  ContactParams p;
  p.friction_law = FrictionLaw::Regularised;
  const PointResponse k{1e-3, 0.0, 0.0};
  // Within the cap: Fx = -c v_free / (1 + c kxx) = -30 / 2 = -15 N.
  EXPECT_NEAR(implicit(p, -0.01, 0.03, 0.0, k).fx_N, -15.0, kTol);
  // Beyond it: capped at -mu Fy = -40 N (c v+ = 1e3 * (0.1 - 0.04) = 60 N > 40 N).
  EXPECT_NEAR(implicit(p, -0.01, 0.1, 0.0, k).fx_N, -40.0, kTol);
}

TEST(ContactModelImplicit, TheResultSatisfiesTheLawAtTheEndVelocityWithCoupling) {
  // Over a grid of free velocities and coupled responses, the force obeys the law at v+ = v_free + K F:
  // Fy = max(0, -Ktp y - Ktd vy+); Fx = -mu Fy sgn(vx+) - c vx+ when sliding, or vx+ = 0 and |Fx| <= mu Fy.
  const ContactParams p;
  const double tol = 1e-9;
  int stuck = 0, slid = 0;
  for (double kxx : {1e-5, 1e-3, 1e-2}) {
    for (double ratio : {-0.9, -0.3, 0.0, 0.5, 0.95}) {
      const double kyy = 0.2 * kxx;
      const PointResponse k{kxx, ratio * std::sqrt(kxx * kyy), kyy};
      for (double vx : {-0.5, -0.04, -0.001, 0.0, 0.002, 0.03, 0.4}) {
        for (double vy : {-0.3, 0.0, 0.05}) {
          const ContactForce f = implicit(p, -0.01, vx, vy, k);
          const double vxe = vx + k.xx * f.fx_N + k.xy * f.fy_N, vye = vy + k.xy * f.fx_N + k.yy * f.fy_N;
          const double fy_law = std::fmax(0.0, -p.stiffness_N_m * -0.01 - p.damping_Ns_m * vye);
          EXPECT_NEAR(f.fy_N, fy_law, tol * (1.0 + fy_law)) << kxx << " " << ratio << " " << vx << " " << vy;
          const double scale = 1.0 + std::fabs(f.fx_N);
          if (std::fabs(vxe) <= 1e-12) {
            ++stuck;
            EXPECT_LE(std::fabs(f.fx_N), p.friction_coefficient * f.fy_N + tol * scale);
          } else {
            ++slid;
            const double law = (vxe > 0.0 ? -1.0 : 1.0) * p.friction_coefficient * f.fy_N - p.friction_viscous_Ns_m * vxe;
            EXPECT_NEAR(f.fx_N, law, tol * scale) << kxx << " " << ratio << " " << vx << " " << vy;
          }
        }
      }
    }
  }
  EXPECT_GT(stuck, 10);  // the grid covers both regimes
  EXPECT_GT(slid, 10);
}

}  // namespace
}  // namespace trunk::sim
