// The JSON object of one run, as `trunk-sim run --json` prints it: one writer for SIL and HIL, so both
// carry the same keys in the same order (HIL appends its own after them).
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include "run_monitor.hpp"
#include "twin_config.hpp"

namespace trunk::sim {

std::string json_number(double v);                      // null when not finite
std::string json_string(const std::string& s);          // quoted; control characters become spaces
std::string json_optional(const std::optional<double>& v);

// What the run's JSON holds beyond the twin's RunResult and config.
struct RunJsonExtras {
  int64_t cycles = 0;
  double wall_s = 0.0;
  std::string firmware_state;
  uint32_t firmware_faults = 0;
  std::optional<uint32_t> firmware_rx_rejected;  // null where the node cannot know (HIL)
  std::optional<double> k_low_Nm_rad, k_high_Nm_rad;  // as sent in the START (null: never sent)
};

// The run's keys without the closing brace: "{\"outcome\": ..., \"params\": {...}" — append further
// ", \"key\": value" pairs and then "}".
std::string run_json_open(const RunResult& run, const TwinConfig& twin, const RunJsonExtras& extras);

}  // namespace trunk::sim
