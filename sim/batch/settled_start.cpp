#include "batch/settled_start.hpp"

namespace trunk::sim {

SettledStart::SettledStart(const SweepPoint& representative) : key_(representative) {}

SilResult SettledStart::run(const SilConfig& config, const std::function<void(const SilCycleView&)>& on_cycle) const {
  return run_sil(config, on_cycle);
}

}  // namespace trunk::sim
