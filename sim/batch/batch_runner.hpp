// A batch of sweep points run in one call, in order, in this thread: consecutive points that share
// their settling parameters share one SettledStart. A point that fails gets its error in its result
// (the batch goes on): `invalid` for parameters run_sil refuses, otherwise a run failure.
#pragma once

#include <string>
#include <vector>

#include "batch/settled_start.hpp"
#include "batch/sweep_point.hpp"

namespace trunk::sim {

struct PointResult {
  SilConfig config;  // what ran (make_sil_config of the point)
  SilResult sil;
  std::string error;     // empty: the run completed
  bool invalid = false;  // error is a parameter error (std::invalid_argument)
};

PointResult run_point(const SettledStart& start, const SweepPoint& point);
std::vector<PointResult> run_batch(const std::vector<SweepPoint>& points);

}  // namespace trunk::sim
