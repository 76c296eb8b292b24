// A batch of sweep points run in one call, in order, in this thread: consecutive points that share
// their settling parameters share one SettledStart. A point that fails gets its error in its result
// (the batch goes on): `invalid` for parameters run_sil refuses, otherwise a run failure.
#pragma once

#include <cstdint>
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

// A replay (identification, host_tools/trunk_tools/identify): the run of a point as run_batch runs it, the
// same bits, with the frames the bus carried from t = 0 on whose identifier is in `ids` (all if empty), as
// a CAN log of the run holds them: the host tools decode both with the one DBC decoder.
struct ReplayResult {
  PointResult point;
  std::vector<double> t_s;          // the run's time since t = -settle (the CAN log's stamps)
  std::vector<uint32_t> id;
  std::vector<uint8_t> dlc;
  std::vector<uint8_t> data;        // 8 bytes a frame, zero-padded
};

std::vector<ReplayResult> replay_batch(const std::vector<SweepPoint>& points, const std::vector<uint32_t>& ids);

}  // namespace trunk::sim
