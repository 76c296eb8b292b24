#include "twin_config.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace trunk::sim {
namespace {

TwinConfig valid() {
  TwinConfig c;
  c.ts_s = 0.15;
  return c;
}

void expect_rejected(const TwinConfig& c, const std::string& field) {
  try {
    c.validate();
    ADD_FAILURE() << "accepted a config with a bad " << field;
  } catch (const std::invalid_argument& e) {
    EXPECT_NE(std::string(e.what()).find(field), std::string::npos) << e.what();
  }
}

TEST(TwinConfig, DefaultsAreModelMdChoices) {
  const TwinConfig c = valid();
  EXPECT_NO_THROW(c.validate());
  EXPECT_EQ(c.support, SupportMode::ArmGround);
  EXPECT_EQ(c.trunk_damping_Nms_rad, 10.0);
  EXPECT_EQ(c.settle_s, 1.0);
  EXPECT_EQ(c.hold_s, 2.0);
  EXPECT_EQ(c.tension_tau_s, 0.0);
  EXPECT_EQ(c.lower_body_pitch_limit_rad, 0.0);
  EXPECT_EQ(c.dt_support_s, 1e-3);
  EXPECT_EQ(c.dt_s, 1e-3);
  EXPECT_TRUE(c.implicit_trunk_damping);
  EXPECT_EQ(c.contact_integration, ContactIntegration::Implicit);
  EXPECT_EQ(c.control_period_s, 1e-3);
  EXPECT_EQ(c.robot.trunk.name, "A");
  EXPECT_DOUBLE_EQ(c.initial_tension_or_default_N(), 2000.0);  // K_high through the default table
}

TEST(TwinConfig, DerivedCounts) {
  const TwinConfig c = valid();
  EXPECT_EQ(c.substeps_support(), static_cast<int>(std::lround(1e-3 / c.dt_support_s)));
  EXPECT_EQ(c.substeps(), static_cast<int>(std::lround(1e-3 / c.dt_s)));
  EXPECT_EQ(c.settle_cycles(), 1000);
  EXPECT_EQ(c.end_cycle(), 1000 + 3200);  // 8 * 0.15 + 2 = 3.2 s, despite rounding
  TwinConfig d = valid();
  d.ts_s = 0.1234;  // 8 * Ts + 2 = 2.9872 s -> first boundary at or after: 2.988 s
  EXPECT_EQ(d.end_cycle(), 1000 + 2988);
}

TEST(TwinConfig, RejectsBadValuesNamingTheField) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  TwinConfig c = TwinConfig{};
  expect_rejected(c, "ts_s");  // Ts is required
  c = valid(); c.ts_s = -1.0; expect_rejected(c, "ts_s");
  c = valid(); c.ts_s = nan; expect_rejected(c, "ts_s");
  c = valid(); c.dt_s = 0.0; expect_rejected(c, "dt_s");
  c = valid(); c.dt_s = 0.3e-3; expect_rejected(c, "dt_s");                 // 1 ms / 0.3 ms not whole
  c = valid(); c.dt_support_s = -1e-4; expect_rejected(c, "dt_support_s");
  c = valid(); c.control_period_s = nan; expect_rejected(c, "control_period_s");
  c = valid(); c.settle_s = 0.0005; expect_rejected(c, "settle_s");         // not a whole number of cycles
  c = valid(); c.hold_s = -1.0; expect_rejected(c, "hold_s");
  c = valid(); c.trunk_damping_Nms_rad = -1.0; expect_rejected(c, "trunk_damping");
  c = valid(); c.tension_tau_s = nan; expect_rejected(c, "tension_tau_s");
  c = valid(); c.initial_tension_N = 6000.0; expect_rejected(c, "initial_tension_N");
  c = valid(); c.gravity_m_s2 = nan; expect_rejected(c, "gravity");
  c = valid(); c.lower_body_pitch_limit_rad = -0.1; expect_rejected(c, "pitch_limit");
  c = valid(); c.robot.trunk.link_mass_kg[0] = -3.0; expect_rejected(c, "link 1 mass");
  c = valid(); c.contact.damping_Ns_m = -1.0; expect_rejected(c, "damping Ktd");
  c = valid(); c.robot.trunk = TrunkSpec::from_ratios("short", {1, 1}, 0.5); expect_rejected(c, "arm_attach");
  c = valid(); c.calibration = CalibrationTable({0.0, 100.0}, {10.0, 20.0}); expect_rejected(c, "K_high");
}

TEST(TwinConfig, SupportModeNames) {
  for (SupportMode m : {SupportMode::ArmGround, SupportMode::Arm, SupportMode::Ground, SupportMode::Trunk,
                        SupportMode::Both, SupportMode::None}) {
    EXPECT_EQ(parse_support_mode(support_mode_name(m)), m);
  }
  EXPECT_STREQ(support_mode_name(SupportMode::ArmGround), "arm+ground");
  EXPECT_THROW(parse_support_mode("hand"), std::invalid_argument);
}

}  // namespace
}  // namespace trunk::sim
