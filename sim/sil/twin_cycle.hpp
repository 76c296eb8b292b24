// The twin's side of one control cycle, shared by the SIL runner (in-memory bus) and the HIL twin
// node (SocketCAN): the Bullet twin and the robot's CAN nodes on one port.
//
//   send_cycle_frames()  SYNC, HIP_FB, WINCH_FB, POSTURE, heartbeats, sampled at the current boundary
//   poll()               the firmware's HIP_CMD / WINCH_CMD off the port (RobotNodes checks E2E)
//   step()               one control period of physics with what the drive and the winch apply
//                        (zero-order hold of the last accepted commands; zero torque after the
//                        drive's command timeout)
//
// The order of these calls is the caller's: it is what makes a run lockstep or real time.
#pragma once

#include <cstdint>
#include <vector>

#include "hal/can_port.hpp"
#include "nodes/robot_nodes.hpp"
#include "twin.hpp"

namespace trunk::sim {

class TwinCycle {
 public:
  // Builds the twin (throws std::invalid_argument on a bad config) and its nodes on `port`, configured by
  // `nodes` (its trunk_links and initial tension are the twin's).
  TwinCycle(const TwinConfig& config, const RobotNodesConfig& nodes, fw::CanPort& port);
  // A copy of a settled `other` (before t = 0) continued under `config` — which may differ from other's
  // only in the transition (Ts, hold, outcome rules) — with its nodes on `port` (SIL snapshots).
  TwinCycle(const TwinCycle& other, const TwinConfig& config, fw::CanPort& port);
  TwinCycle(const TwinCycle&) = delete;
  TwinCycle& operator=(const TwinCycle&) = delete;

  void send_cycle_frames();
  // The plant faults the robot's nodes play (faults/fault_spec.hpp).
  void set_plant_faults(const std::vector<faults::FaultSpec>& faults) { nodes_.set_plant_faults(faults); }
  void poll() { nodes_.poll(); }
  bool commands_complete() const { return nodes_.commands_complete(); }
  // Steps the physics one control period; returns what was applied over it.
  const RobotCommands& step();

  const Twin& twin() const { return twin_; }
  const RobotNodes& nodes() const { return nodes_; }
  const RobotCommands& applied() const { return applied_; }  // over the last step()
  bool finished() const { return twin_.finished(); }
  int64_t cycle() const { return twin_.cycle(); }

 private:
  static RobotNodesConfig nodes_config(const Twin& twin, RobotNodesConfig base);

  Twin twin_;
  RobotNodes nodes_;
  RobotCommands applied_{};
};

}  // namespace trunk::sim
