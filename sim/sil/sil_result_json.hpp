// The JSON object of one SIL run, as `trunk-sim run --json` prints it and the sweep binding returns it:
// run_json() (run_result_json.hpp) with what the SIL session knows beyond the twin.
#pragma once

#include <nlohmann/json.hpp>

#include "sil/sil_runner.hpp"

namespace trunk::sim {

nlohmann::ordered_json sil_run_json(const SilResult& result, const SilConfig& config);

}  // namespace trunk::sim
