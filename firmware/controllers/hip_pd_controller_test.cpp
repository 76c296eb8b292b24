#include "controllers/hip_pd_controller.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

namespace trunk::fw {
namespace {

constexpr float kNan = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// model.md: τh = −K̂p·(θh − θd) − K̂d·θ̇h, in double.
double law(double kp, double kd, double angle, double velocity, double target) {
  return -kp * (angle - target) - kd * velocity;
}

TEST(HipPdController, DefaultsAreTheArticleGainsWithoutLimit) {
  const HipPdController::Config c;
  EXPECT_EQ(c.kp_Nm_per_rad, 1000.0f);
  EXPECT_EQ(c.kd_Nms_per_rad, 5.0f);
  EXPECT_EQ(c.torque_limit_Nm, 0.0f);
}

TEST(HipPdController, HandComputedTorque) {
  const HipPdController pd;
  // θ = 0.1, θd = 0.5, θ̇ = 2: −1000·(−0.4) − 5·2 = 390 N·m.
  const HipPdController::Outputs out = pd.step({0.1f, 2.0f, 0.5f});
  EXPECT_NEAR(out.torque_Nm, 390.0, 1e-3);
  EXPECT_FALSE(out.saturated);
  EXPECT_FALSE(out.invalid);
  // At the target and at rest: no torque.
  EXPECT_EQ(pd.step({0.7f, 0.0f, 0.7f}).torque_Nm, 0.0f);
  // Moving at the target: pure damping, opposing the motion.
  EXPECT_NEAR(pd.step({0.7f, -3.0f, 0.7f}).torque_Nm, 15.0, 1e-4);
}

TEST(HipPdController, TorqueFollowsTheLawOverAGrid) {
  const HipPdController::Config c{850.0f, 7.5f, 0.0f};
  const HipPdController pd(c);
  for (double angle = -3.0; angle <= 3.0; angle += 0.37) {
    for (double velocity = -40.0; velocity <= 40.0; velocity += 6.1) {
      for (double target = -0.2; target <= 1.8; target += 0.45) {
        const HipPdController::Outputs out = pd.step({static_cast<float>(angle),
                                                      static_cast<float>(velocity),
                                                      static_cast<float>(target)});
        const double expected = law(850.0, 7.5, static_cast<float>(angle),
                                    static_cast<float>(velocity), static_cast<float>(target));
        // float arithmetic on terms of a few thousand N·m.
        EXPECT_NEAR(out.torque_Nm, expected, 1e-6 * (850.0 * 5.0 + 7.5 * 40.0) + 1e-4);
        EXPECT_FALSE(out.saturated);
        EXPECT_FALSE(out.invalid);
      }
    }
  }
}

TEST(HipPdController, SaturatesAtTorqueLimitOnBothSides) {
  const HipPdController pd(HipPdController::Config{1000.0f, 5.0f, 100.0f});
  // +390 N·m wanted -> +100.
  HipPdController::Outputs out = pd.step({0.1f, 2.0f, 0.5f});
  EXPECT_EQ(out.torque_Nm, 100.0f);
  EXPECT_TRUE(out.saturated);
  // −1000·0.4 − 10 = −410 N·m wanted -> −100.
  out = pd.step({0.5f, 2.0f, 0.1f});
  EXPECT_EQ(out.torque_Nm, -100.0f);
  EXPECT_TRUE(out.saturated);
  // Just beyond the limit on either side (±150 N·m wanted).
  out = pd.step({0.1f, 0.0f, 0.25f});
  EXPECT_EQ(out.torque_Nm, 100.0f);
  EXPECT_TRUE(out.saturated);
  out = pd.step({0.25f, 0.0f, 0.1f});
  EXPECT_EQ(out.torque_Nm, -100.0f);
  EXPECT_TRUE(out.saturated);
  // Inside the limit: the law, unsaturated. −1000·0.05 − 5·1 = −55 N·m.
  out = pd.step({0.15f, 1.0f, 0.1f});
  EXPECT_NEAR(out.torque_Nm, -55.0, 1e-3);
  EXPECT_FALSE(out.saturated);
  // Exactly at the limit (−1000·(−0.0625) = 62.5, limit 62.5): not clipped.
  const HipPdController at(HipPdController::Config{1000.0f, 0.0f, 62.5f});
  out = at.step({0.0f, 0.0f, 0.0625f});
  EXPECT_EQ(out.torque_Nm, 62.5f);
  EXPECT_FALSE(out.saturated);
}

TEST(HipPdController, NoLimitByDefault) {
  const HipPdController pd;
  // 100 rad of error: 1e5 N·m, passed through.
  const HipPdController::Outputs out = pd.step({0.0f, 0.0f, 100.0f});
  EXPECT_NEAR(out.torque_Nm, 1.0e5, 1e-1);
  EXPECT_FALSE(out.saturated);
  // +inf limit also means no limit.
  const HipPdController inf_limit(HipPdController::Config{1000.0f, 5.0f, kInf});
  EXPECT_NEAR(inf_limit.step({0.0f, 0.0f, 100.0f}).torque_Nm, 1.0e5, 1e-1);
  EXPECT_FALSE(inf_limit.step({0.0f, 0.0f, 100.0f}).invalid);
}

TEST(HipPdController, NonFiniteInputGivesZeroTorqueAndFlag) {
  const HipPdController pd(HipPdController::Config{1000.0f, 5.0f, 100.0f});
  const HipPdController::Inputs good{0.1f, 2.0f, 0.5f};
  for (float bad : {kNan, kInf, -kInf}) {
    for (int field = 0; field < 3; ++field) {
      HipPdController::Inputs in = good;
      (field == 0 ? in.angle_rad : field == 1 ? in.velocity_rad_s : in.target_angle_rad) = bad;
      const HipPdController::Outputs out = pd.step(in);
      EXPECT_EQ(out.torque_Nm, 0.0f) << field;
      EXPECT_TRUE(out.invalid) << field;
      EXPECT_FALSE(out.saturated) << field;
    }
  }
  // Finite inputs whose torque overflows float: flagged, not ±inf.
  const HipPdController::Outputs out = pd.step({3e38f, 0.0f, -3e38f});
  EXPECT_EQ(out.torque_Nm, 0.0f);
  EXPECT_TRUE(out.invalid);
}

TEST(HipPdController, UnusableConfigGivesZeroTorqueAndFlag) {
  for (const HipPdController::Config c :
       {HipPdController::Config{kNan, 5.0f, 0.0f}, HipPdController::Config{1000.0f, kInf, 0.0f},
        HipPdController::Config{1000.0f, 5.0f, kNan}, HipPdController::Config{1000.0f, 5.0f, -1.0f}}) {
    const HipPdController::Outputs out = HipPdController(c).step({0.1f, 2.0f, 0.5f});
    EXPECT_EQ(out.torque_Nm, 0.0f);
    EXPECT_TRUE(out.invalid);
  }
}

}  // namespace
}  // namespace trunk::fw
