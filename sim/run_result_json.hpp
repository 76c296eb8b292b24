// The JSON object of one run, as `trunk-sim run --json` prints it: one writer for SIL and HIL, so both
// carry the same keys in the same order (HIL appends its own after them). Numbers in shortest round-trip
// form (nlohmann-json); a value that holds a float is written as the float's shortest decimal.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <nlohmann/json.hpp>

#include "run_monitor.hpp"
#include "twin_config.hpp"

namespace trunk::sim {

// A double holding a single-precision value (decoded from a CAN frame), as the double nearest to that
// float's shortest decimal: 646.29998779296875 (= 646.3f) gives 646.3. Any other double is returned as it is.
double float_shortest_decimal(double v);

// What the run's JSON holds beyond the twin's RunResult and config.
struct RunJsonExtras {
  int64_t cycles = 0;
  double wall_s = 0.0;
  std::string firmware_state;
  uint32_t firmware_faults = 0;
  std::optional<uint32_t> firmware_rx_rejected;  // null where the node cannot know (HIL)
  std::optional<double> k_low_Nm_rad, k_high_Nm_rad;  // as sent in the START (null: never sent)
};

// The run's object: "outcome", "success", ..., "params": {...}; add further keys to it, then json_text().
nlohmann::ordered_json run_json(const RunResult& run, const TwinConfig& twin, const RunJsonExtras& extras);

// How a faulted run left the robot (the fault matrix's end posture): "drive_state" (the hip drive's, DBC
// HIP_FB.DriveState name), "end_trunk_pitch_deg", "end_support_active", "impact" (null, or the speeds where
// something touched the ground: point, head, joints).
void add_end_posture_json(nlohmann::ordered_json& j, const RunResult& run, const std::string& drive_state);

// A document as one line of JSON text; a string that is not UTF-8 gets U+FFFD instead of an exception.
std::string json_text(const nlohmann::ordered_json& j);

}  // namespace trunk::sim
