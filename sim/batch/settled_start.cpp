#include "batch/settled_start.hpp"

#include <chrono>

#include "sil/sil_session.hpp"

namespace trunk::sim {

SettledStart::SettledStart(const SweepPoint& representative) : key_(representative) {}
SettledStart::~SettledStart() = default;

SilResult SettledStart::run(const SilConfig& config, const std::function<void(const SilCycleView&)>& on_cycle,
                            const SilFrameObserver& on_frame) const {
  const auto t0 = std::chrono::steady_clock::now();
  if (!settled_) {
    auto session = std::make_unique<SilSession>(config);
    session->settle();
    settled_ = std::move(session);
  }
  SilSession run(*settled_, config);
  if (on_frame) run.observe_frames(on_frame);
  SilResult out = run.run(on_cycle);
  out.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return out;
}

}  // namespace trunk::sim
