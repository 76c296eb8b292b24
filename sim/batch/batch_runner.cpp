#include "batch/batch_runner.hpp"

#include <exception>
#include <memory>
#include <stdexcept>

namespace trunk::sim {

PointResult run_point(const SettledStart& start, const SweepPoint& point) {
  PointResult r;
  try {
    r.config = make_sil_config(point);
    r.sil = start.run(r.config);
  } catch (const std::invalid_argument& e) {
    r.error = e.what();
    r.invalid = true;
  } catch (const std::exception& e) {
    r.error = e.what();
  }
  return r;
}

std::vector<PointResult> run_batch(const std::vector<SweepPoint>& points) {
  std::vector<PointResult> out;
  out.reserve(points.size());
  std::unique_ptr<SettledStart> start;
  for (const SweepPoint& p : points) {
    if (!start || !start->serves(p)) start = std::make_unique<SettledStart>(p);
    out.push_back(run_point(*start, p));
  }
  return out;
}

}  // namespace trunk::sim
