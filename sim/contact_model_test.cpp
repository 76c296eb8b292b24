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

}  // namespace
}  // namespace trunk::sim
