#include "calibration_table.hpp"

#include <gtest/gtest.h>

#include <limits>
#include <stdexcept>

namespace trunk::sim {
namespace {

TEST(CalibrationTable, DefaultIsLinearFrom100To5000) {
  const CalibrationTable t;
  EXPECT_DOUBLE_EQ(t.stiffness_Nm_rad(0.0), 100.0);
  EXPECT_DOUBLE_EQ(t.stiffness_Nm_rad(1000.0), 2550.0);  // 100 + 4900/2
  EXPECT_DOUBLE_EQ(t.stiffness_Nm_rad(2000.0), 5000.0);
  EXPECT_DOUBLE_EQ(t.min_stiffness_Nm_rad(), 100.0);
  EXPECT_DOUBLE_EQ(t.max_stiffness_Nm_rad(), 5000.0);
}

TEST(CalibrationTable, StaysAtTheTableEndsOutside) {
  const CalibrationTable t;
  EXPECT_DOUBLE_EQ(t.stiffness_Nm_rad(-10.0), 100.0);
  EXPECT_DOUBLE_EQ(t.stiffness_Nm_rad(4000.0), 5000.0);
}

TEST(CalibrationTable, InverseOfTheDefault) {
  const CalibrationTable t;
  EXPECT_DOUBLE_EQ(t.tension_for_stiffness_N(5000.0), 2000.0);
  EXPECT_DOUBLE_EQ(t.tension_for_stiffness_N(100.0), 0.0);
  EXPECT_DOUBLE_EQ(t.tension_for_stiffness_N(2550.0), 1000.0);
  // K_low grid of the article: 200 N.m/rad -> 100/4900 * 2000 N
  EXPECT_NEAR(t.tension_for_stiffness_N(200.0), 2000.0 * 100.0 / 4900.0, 1e-9);
  EXPECT_THROW(t.tension_for_stiffness_N(99.0), std::out_of_range);
  EXPECT_THROW(t.tension_for_stiffness_N(5001.0), std::out_of_range);
  EXPECT_THROW(t.tension_for_stiffness_N(std::numeric_limits<double>::quiet_NaN()), std::out_of_range);
}

TEST(CalibrationTable, PiecewiseLinearThroughSeveralPoints) {
  const CalibrationTable t({0.0, 100.0, 300.0}, {50.0, 150.0, 1150.0});
  EXPECT_DOUBLE_EQ(t.stiffness_Nm_rad(50.0), 100.0);
  EXPECT_DOUBLE_EQ(t.stiffness_Nm_rad(100.0), 150.0);
  EXPECT_DOUBLE_EQ(t.stiffness_Nm_rad(200.0), 650.0);
  EXPECT_DOUBLE_EQ(t.tension_for_stiffness_N(650.0), 200.0);
  EXPECT_DOUBLE_EQ(t.tension_for_stiffness_N(150.0), 100.0);
  for (double k : {50.0, 77.0, 150.0, 420.0, 1150.0}) {
    EXPECT_NEAR(t.stiffness_Nm_rad(t.tension_for_stiffness_N(k)), k, 1e-9);
  }
}

TEST(CalibrationTable, RejectsInvalidTables) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_THROW(CalibrationTable({0.0}, {100.0}), std::invalid_argument);
  EXPECT_THROW(CalibrationTable({0.0, 1.0}, {100.0}), std::invalid_argument);
  EXPECT_THROW(CalibrationTable({0.0, 1.0, 1.0}, {1.0, 2.0, 3.0}), std::invalid_argument);   // tension flat
  EXPECT_THROW(CalibrationTable({0.0, 1.0, 2.0}, {1.0, 3.0, 2.0}), std::invalid_argument);   // stiffness falls
  EXPECT_THROW(CalibrationTable({0.0, nan}, {1.0, 2.0}), std::invalid_argument);
  EXPECT_THROW(CalibrationTable({-1.0, 1.0}, {1.0, 2.0}), std::invalid_argument);
}

}  // namespace
}  // namespace trunk::sim
