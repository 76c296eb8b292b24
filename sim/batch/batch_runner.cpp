#include "batch/batch_runner.hpp"

#include <algorithm>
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

std::vector<ReplayResult> replay_batch(const std::vector<SweepPoint>& points, const std::vector<uint32_t>& ids) {
  std::vector<ReplayResult> out;
  out.reserve(points.size());
  std::unique_ptr<SettledStart> start;
  for (const SweepPoint& p : points) {
    if (!start || !start->serves(p)) start = std::make_unique<SettledStart>(p);
    ReplayResult r;
    const SilFrameObserver keep = [&r, &ids](double time_s, const fw::CanFrame& f) {
      if (!ids.empty() && std::find(ids.begin(), ids.end(), f.id) == ids.end()) return;
      r.t_s.push_back(time_s);
      r.id.push_back(f.id);
      r.dlc.push_back(f.dlc);
      for (int i = 0; i < 8; ++i) r.data.push_back(i < f.dlc ? f.data[i] : uint8_t{0});
    };
    try {
      r.point.config = make_sil_config(p);
      r.point.sil = start->run(r.point.config, {}, keep);
    } catch (const std::invalid_argument& e) {
      r.point.error = e.what();
      r.point.invalid = true;
    } catch (const std::exception& e) {
      r.point.error = e.what();
    }
    out.push_back(std::move(r));
  }
  return out;
}

}  // namespace trunk::sim
