// The string-tension -> joint-stiffness calibration of the rubber-disc trunk (model.md [choice]: a
// monotonic table, default linear 0 N -> 100 N.m/rad, 2000 N -> 5000 N.m/rad). Piecewise linear between
// points; outside [T_0, T_last] the stiffness stays at the table's end value (the physical table ends:
// slack string / fully compressed discs), as the firmware's table does. Double precision for the twin.
#pragma once

#include <vector>

namespace trunk::sim {

class CalibrationTable {
 public:
  CalibrationTable();  // the default table of model.md
  // Throws std::invalid_argument unless: >= 2 points, equal sizes, all finite, tension >= 0, both
  // columns strictly increasing.
  CalibrationTable(std::vector<double> tension_N, std::vector<double> stiffness_Nm_rad);

  double stiffness_Nm_rad(double tension_N) const;
  // Inverse. Throws std::out_of_range if K is outside [min_stiffness, max_stiffness] or not finite.
  double tension_for_stiffness_N(double stiffness_Nm_rad) const;
  double min_stiffness_Nm_rad() const { return stiffness_.front(); }
  double max_stiffness_Nm_rad() const { return stiffness_.back(); }
  const std::vector<double>& tension_points_N() const { return tension_; }
  const std::vector<double>& stiffness_points_Nm_rad() const { return stiffness_; }

 private:
  std::vector<double> tension_;
  std::vector<double> stiffness_;
};

}  // namespace trunk::sim
