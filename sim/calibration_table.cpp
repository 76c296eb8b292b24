#include "calibration_table.hpp"

#include <cmath>
#include <stdexcept>
#include <string>

#include "robot_constants.hpp"

namespace trunk::sim {

CalibrationTable::CalibrationTable()
    : CalibrationTable({kCalibrationTension_N[0], kCalibrationTension_N[1]},
                       {kCalibrationStiffness_Nm_rad[0], kCalibrationStiffness_Nm_rad[1]}) {}

CalibrationTable::CalibrationTable(std::vector<double> tension_N, std::vector<double> stiffness_Nm_rad)
    : tension_(std::move(tension_N)), stiffness_(std::move(stiffness_Nm_rad)) {
  if (tension_.size() != stiffness_.size()) {
    throw std::invalid_argument("calibration table: " + std::to_string(tension_.size()) + " tensions but " +
                                std::to_string(stiffness_.size()) + " stiffnesses");
  }
  if (tension_.size() < 2) throw std::invalid_argument("calibration table: at least 2 points are needed");
  for (size_t i = 0; i < tension_.size(); ++i) {
    if (!std::isfinite(tension_[i]) || !std::isfinite(stiffness_[i])) {
      throw std::invalid_argument("calibration table: point " + std::to_string(i) + " is not finite");
    }
    if (tension_[i] < 0.0) throw std::invalid_argument("calibration table: negative tension at point " + std::to_string(i));
    if (stiffness_[i] < 0.0) throw std::invalid_argument("calibration table: negative stiffness at point " + std::to_string(i));
    if (i > 0 && !(tension_[i] > tension_[i - 1] && stiffness_[i] > stiffness_[i - 1])) {
      throw std::invalid_argument("calibration table: tension and stiffness must both increase strictly (point " +
                                  std::to_string(i) + ")");
    }
  }
}

double CalibrationTable::stiffness_Nm_rad(double tension_N) const {
  if (!(tension_N > tension_.front())) return stiffness_.front();  // also catches NaN: slack-string end
  if (tension_N >= tension_.back()) return stiffness_.back();
  size_t i = 1;
  while (tension_[i] < tension_N) ++i;
  const double f = (tension_N - tension_[i - 1]) / (tension_[i] - tension_[i - 1]);
  return stiffness_[i - 1] + f * (stiffness_[i] - stiffness_[i - 1]);
}

double CalibrationTable::tension_for_stiffness_N(double k) const {
  if (!std::isfinite(k) || k < stiffness_.front() || k > stiffness_.back()) {
    throw std::out_of_range("stiffness " + std::to_string(k) + " N.m/rad is outside the calibration table [" +
                            std::to_string(stiffness_.front()) + ", " + std::to_string(stiffness_.back()) + "]");
  }
  if (k == stiffness_.back()) return tension_.back();
  size_t i = 1;
  while (stiffness_[i] <= k) ++i;
  const double f = (k - stiffness_[i - 1]) / (stiffness_[i] - stiffness_[i - 1]);
  return tension_[i - 1] + f * (tension_[i] - tension_[i - 1]);
}

}  // namespace trunk::sim
