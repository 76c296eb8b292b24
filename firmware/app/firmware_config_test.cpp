#include "app/firmware_config.hpp"

#include <gtest/gtest.h>

#include <limits>

namespace trunk::fw {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

ConfigError check(const FirmwareConfig& c) {
  CalibrationStatus cal = CalibrationStatus::Ok;
  return check_config(c, cal);
}

TEST(FirmwareConfig, DefaultsAreTheArticlesAndValid) {
  const FirmwareConfig c;
  EXPECT_EQ(c.control_period_us, 1000);
  EXPECT_FLOAT_EQ(c.hold_s, 2.0f);
  EXPECT_FLOAT_EQ(c.k_high_default_Nm_per_rad, 5000.0f);
  EXPECT_FLOAT_EQ(c.hip_pd.kp_Nm_per_rad, 1000.0f);
  EXPECT_FLOAT_EQ(c.hip_pd.kd_Nms_per_rad, 5.0f);
  EXPECT_EQ(c.hip_pd.torque_limit_Nm, 0.0f);
  EXPECT_EQ(c.calibration_points, 2u);
  EXPECT_FLOAT_EQ(c.calibration_tension_N[1], 2000.0f);
  EXPECT_FLOAT_EQ(c.calibration_stiffness_Nm_per_rad[0], 100.0f);
  EXPECT_EQ(c.status_period_cycles, 100u);
  CalibrationStatus cal = CalibrationStatus::NotFinite;
  EXPECT_EQ(check_config(c, cal), ConfigError::None);
  EXPECT_EQ(cal, CalibrationStatus::Ok);
}

TEST(FirmwareConfig, EachKindOfBadConfigurationIsNamed) {
  FirmwareConfig c;
  c.calibration_points = 1;
  CalibrationStatus cal = CalibrationStatus::Ok;
  EXPECT_EQ(check_config(c, cal), ConfigError::Calibration);
  EXPECT_EQ(cal, CalibrationStatus::TooFewPoints);

  c = FirmwareConfig{};
  c.calibration_tension_N[0] = kNaN;
  EXPECT_EQ(check(c), ConfigError::Calibration);

  c = FirmwareConfig{};
  c.k_high_default_Nm_per_rad = 5001.0f;
  EXPECT_EQ(check(c), ConfigError::KHighOutsideTable);

  c = FirmwareConfig{};
  c.control_period_us = 0;
  EXPECT_EQ(check(c), ConfigError::ControlPeriod);

  c = FirmwareConfig{};
  c.hold_s = kNaN;
  EXPECT_EQ(check(c), ConfigError::Timing);
  c = FirmwareConfig{};
  c.ts_min_s = 0.0f;
  EXPECT_EQ(check(c), ConfigError::Timing);

  c = FirmwareConfig{};
  c.hip_pd.torque_limit_Nm = -1.0f;
  EXPECT_EQ(check(c), ConfigError::HipController);
  c = FirmwareConfig{};
  c.trajectory.theta_max_rad = kNaN;
  EXPECT_EQ(check(c), ConfigError::HipController);

  c = FirmwareConfig{};
  c.tension_loop.command_min_N = 10.0f;
  c.tension_loop.command_max_N = 5.0f;
  EXPECT_EQ(check(c), ConfigError::TensionLoop);

  c = FirmwareConfig{};
  c.status_period_cycles = 0;
  EXPECT_EQ(check(c), ConfigError::Cadence);
  EXPECT_STREQ(to_string(ConfigError::Cadence), "Cadence");
}

}  // namespace
}  // namespace trunk::fw
