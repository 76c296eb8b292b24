#include "sil/twin_cycle.hpp"

namespace trunk::sim {

RobotNodesConfig TwinCycle::nodes_config(const Twin& twin, RobotNodesConfig c) {
  c.trunk_links = twin.trunk_links();
  c.initial_tension_command_N = twin.ground_truth().tension_command_N;
  return c;
}

TwinCycle::TwinCycle(const TwinConfig& config, const RobotNodesConfig& nodes, fw::CanPort& port)
    : twin_(config), nodes_(nodes_config(twin_, nodes), port) {}

TwinCycle::TwinCycle(const TwinCycle& other, const TwinConfig& config, fw::CanPort& port)
    : twin_(config), nodes_(other.nodes_, port), applied_(other.applied_) {
  twin_.continue_settled_state(other.twin_.save_state());
}

void TwinCycle::send_cycle_frames() {
  const SensorSample& s = twin_.sensors();
  RobotMeasurement m;
  m.t_s = s.t_s;
  m.hip_angle_rad = s.hip_angle_rad;
  m.hip_velocity_rad_s = s.hip_velocity_rad_s;
  m.hip_torque_Nm = s.hip_torque_Nm;
  m.tension_N = s.tension_N;
  m.link_pitch_rad = s.link_pitch_rad.data();
  nodes_.send_cycle_frames(m);
}

const RobotCommands& TwinCycle::step() {
  applied_ = nodes_.inputs();
  twin_.step_cycle(CycleInputs{applied_.hip_torque_Nm, applied_.tension_command_N, applied_.hip_damping_Nms_rad,
                               applied_.hip_damping_limit_Nm, applied_.support_release});
  return applied_;
}

}  // namespace trunk::sim
