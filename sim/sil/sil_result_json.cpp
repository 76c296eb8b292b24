#include "sil/sil_result_json.hpp"

#include "run_result_json.hpp"

namespace trunk::sim {

nlohmann::ordered_json sil_run_json(const SilResult& r, const SilConfig& config) {
  RunJsonExtras extras;
  extras.cycles = r.cycles;
  extras.wall_s = r.wall_s;
  extras.firmware_state = r.firmware_state;
  extras.firmware_faults = r.firmware_faults;
  extras.firmware_rx_rejected = r.firmware_rx.rejected;
  extras.k_low_Nm_rad = config.k_low_Nm_rad;
  extras.k_high_Nm_rad = config.k_high_Nm_rad;
  return run_json(r.run, config.twin, extras);
}

}  // namespace trunk::sim
