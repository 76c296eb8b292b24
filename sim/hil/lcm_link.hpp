// The twin's LCM interface: publishes the ground truth (TRUNK_TWIN_STATE), the session state
// (TRUNK_HIL_STATUS) and the run result (TRUNK_RUN_RESULT); takes sim control (TRUNK_SIM_CONTROL).
// The firmware never speaks LCM.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "nodes/robot_nodes.hpp"
#include "trunk_lcm/lcmt_hil_status.hpp"
#include "trunk_lcm/lcmt_run_params.hpp"
#include "trunk_lcm/lcmt_run_result.hpp"
#include "trunk_lcm/lcmt_sim_control.hpp"
#include "trunk_lcm/lcmt_twin_state.hpp"
#include "twin.hpp"

namespace lcm {
class LCM;
}

namespace trunk::sim {

inline constexpr const char* kLcmStateChannel = "TRUNK_TWIN_STATE";
inline constexpr const char* kLcmStatusChannel = "TRUNK_HIL_STATUS";
inline constexpr const char* kLcmResultChannel = "TRUNK_RUN_RESULT";
inline constexpr const char* kLcmParamsChannel = "TRUNK_RUN_PARAMS";
inline constexpr const char* kLcmControlChannel = "TRUNK_SIM_CONTROL";

int64_t wall_utime();  // µs since the Unix epoch (LCM's utime convention)

// The ground-truth message of the twin's current boundary.
trunk_lcm::lcmt_twin_state make_twin_state(const Twin& twin, const RobotNodes& nodes, double hip_torque_cmd_Nm,
                                           const char* phase);

// The parameters of a run of `config` (validated), for TRUNK_RUN_PARAMS. mode: "lockstep" | "realtime".
trunk_lcm::lcmt_run_params make_run_params(const TwinConfig& config, const char* mode, double time_scale);

// What the link sent since it opened. LCM is best effort: a failed publish is counted, not retried.
struct LcmLinkCounters {
  uint64_t states_published = 0;  // TRUNK_TWIN_STATE messages handed to the kernel
  uint64_t publish_failures = 0;  // publishes LCM refused (e.g. the socket's send buffer full)
};

class LcmLink {
 public:
  // url "" = LCM's default. Throws std::runtime_error when LCM cannot start (no multicast route, ...).
  explicit LcmLink(const std::string& url);
  ~LcmLink();
  LcmLink(const LcmLink&) = delete;
  LcmLink& operator=(const LcmLink&) = delete;

  int fd() const;
  void publish(const trunk_lcm::lcmt_twin_state& msg);
  void publish(const trunk_lcm::lcmt_hil_status& msg);
  void publish(const trunk_lcm::lcmt_run_result& msg);
  void publish(const trunk_lcm::lcmt_run_params& msg);
  // Dispatches what arrived (waiting at most timeout_ms) and hands over the sim-control messages.
  std::vector<trunk_lcm::lcmt_sim_control> take_control(int timeout_ms);
  const LcmLinkCounters& counters() const { return counters_; }

 private:
  struct Handler;
  std::unique_ptr<lcm::LCM> lcm_;
  std::unique_ptr<Handler> handler_;
  LcmLinkCounters counters_;
  void count(int publish_status, bool is_state);
};

}  // namespace trunk::sim
