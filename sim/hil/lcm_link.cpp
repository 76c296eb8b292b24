#include "hil/lcm_link.hpp"

#include <chrono>
#include <lcm/lcm-cpp.hpp>
#include <stdexcept>

namespace trunk::sim {

int64_t wall_utime() {
  return std::chrono::duration_cast<std::chrono::microseconds>(std::chrono::system_clock::now().time_since_epoch())
      .count();
}

trunk_lcm::lcmt_twin_state make_twin_state(const Twin& twin, const RobotNodes& nodes, double hip_torque_cmd_Nm,
                                           const char* phase) {
  const GroundTruth gt = twin.ground_truth();
  trunk_lcm::lcmt_twin_state m;
  m.utime = wall_utime();
  m.cycle = gt.cycle;
  m.t_s = gt.t_s;
  m.phase = phase;
  m.outcome = outcome_name(twin.monitor().result().outcome);
  const JointState& j = gt.joints;
  m.ankle_x_m = j.ankle_x_m;
  m.ankle_y_m = j.ankle_y_m;
  m.lower_body_pitch_rad = j.lower_body_pitch_rad;
  m.hip_angle_rad = j.hip_angle_rad;
  m.ankle_vx_m_s = j.ankle_vx_m_s;
  m.ankle_vy_m_s = j.ankle_vy_m_s;
  m.lower_body_pitch_rate_rad_s = j.lower_body_pitch_rate_rad_s;
  m.hip_velocity_rad_s = j.hip_velocity_rad_s;
  m.n_joints = static_cast<int32_t>(j.trunk_joint_angle_rad.size());
  m.trunk_joint_angle_rad = j.trunk_joint_angle_rad;
  m.trunk_joint_velocity_rad_s = j.trunk_joint_velocity_rad_s;
  m.trunk_joint_torque_Nm = gt.trunk_joint_torque_Nm;
  m.n_links = static_cast<int32_t>(gt.link_pitch_rad.size());
  m.link_pitch_rad = gt.link_pitch_rad;

  // Body poses: the lower body at the ankle; link 1 at the hip, link k at trunk joint k-1.
  m.n_bodies = 1 + m.n_links;
  m.body_x_m.assign(m.n_bodies, 0.0);
  m.body_y_m.assign(m.n_bodies, 0.0);
  m.body_angle_rad.assign(m.n_bodies, 0.0);
  m.body_x_m[0] = j.ankle_x_m;
  m.body_y_m[0] = j.ankle_y_m;
  m.body_angle_rad[0] = j.lower_body_pitch_rad;
  m.body_x_m[1] = gt.hip_x_m;
  m.body_y_m[1] = gt.hip_y_m;
  for (int32_t k = 1; k <= m.n_links; ++k) {
    m.body_angle_rad[k] = gt.link_pitch_rad[static_cast<size_t>(k - 1)];
    if (k == 1) continue;
    const std::string at = "joint" + std::to_string(k - 1);
    for (const ContactPointState& c : gt.contacts) {
      if (c.name == at) {
        m.body_x_m[k] = c.x_m;
        m.body_y_m[k] = c.y_m;
      }
    }
  }

  m.hip_torque_Nm = gt.hip_torque_Nm;
  m.hip_torque_cmd_Nm = hip_torque_cmd_Nm;
  m.hip_drive_state = static_cast<int8_t>(nodes.hip_state());
  m.winch_state = static_cast<int8_t>(nodes.winch_state());
  m.tension_N = gt.tension_N;
  m.tension_command_N = gt.tension_command_N;
  m.stiffness_Nm_rad = gt.stiffness_Nm_rad;
  m.com_x_m = gt.com_x_m;
  m.com_y_m = gt.com_y_m;
  m.com_vx_m_s = gt.com_vx_m_s;
  m.com_vy_m_s = gt.com_vy_m_s;
  m.hip_x_m = gt.hip_x_m;
  m.hip_y_m = gt.hip_y_m;
  m.head_x_m = gt.head_x_m;
  m.head_y_m = gt.head_y_m;
  m.kinetic_energy_J = gt.kinetic_energy_J;
  m.support_active = gt.support_active;

  m.n_contacts = static_cast<int32_t>(gt.contacts.size());
  for (const ContactPointState& c : gt.contacts) {
    m.contact_name.push_back(c.name);
    m.contact_active.push_back(c.active);
    m.contact_touching.push_back(c.in_contact);
    m.contact_x_m.push_back(c.x_m);
    m.contact_y_m.push_back(c.y_m);
    m.contact_fx_N.push_back(c.fx_N);
    m.contact_fy_N.push_back(c.fy_N);
    m.contact_fx_mean_N.push_back(c.fx_cycle_mean_N);
    m.contact_fy_mean_N.push_back(c.fy_cycle_mean_N);
  }
  return m;
}

trunk_lcm::lcmt_run_params make_run_params(const TwinConfig& config, const char* mode, double time_scale) {
  const RobotSpec& robot = config.robot;
  trunk_lcm::lcmt_run_params m;
  m.utime = wall_utime();
  m.mode = mode;
  m.time_scale = time_scale;
  m.model = robot.trunk.name;
  m.n_links = static_cast<int32_t>(robot.trunk.link_count());
  m.link_length_m = robot.trunk.link_length_m;
  m.link_mass_kg = robot.trunk.link_mass_kg;
  m.head_mass_kg = robot.head_mass_kg;
  m.total_mass_kg = robot.total_mass_kg();
  m.point_mass_links = robot.trunk_links_point_masses;
  m.ts_s = config.ts_s;
  m.settle_s = config.settle_s;
  m.hold_s = config.hold_s;
  m.t_end_s = config.t_end_s();
  m.support = support_mode_name(config.support);
  m.kd_Nms_rad = config.trunk_damping_Nms_rad;
  m.tension_tau_s = config.tension_tau_s;
  m.tension_max_N = config.tension_max_N;
  m.control_period_s = config.control_period_s;
  m.dt_s = config.dt_s;
  m.dt_support_s = config.dt_support_s;
  return m;
}

struct LcmLink::Handler {
  std::vector<trunk_lcm::lcmt_sim_control> received;
  void on_control(const lcm::ReceiveBuffer*, const std::string&, const trunk_lcm::lcmt_sim_control* msg) {
    received.push_back(*msg);
  }
};

LcmLink::LcmLink(const std::string& url) : lcm_(std::make_unique<lcm::LCM>(url)), handler_(std::make_unique<Handler>()) {
  if (!lcm_->good()) {
    throw std::runtime_error(
        "LCM could not start (UDP multicast needs a route: ip route add 224.0.0.0/4 dev lo; or give --lcm-url "
        "or --no-lcm)");
  }
  lcm_->subscribe(kLcmControlChannel, &Handler::on_control, handler_.get());
}

LcmLink::~LcmLink() = default;

int LcmLink::fd() const { return lcm_->getFileno(); }
void LcmLink::count(int publish_status, bool is_state) {
  if (publish_status != 0) {
    ++counters_.publish_failures;
  } else if (is_state) {
    ++counters_.states_published;
  }
}
void LcmLink::publish(const trunk_lcm::lcmt_twin_state& msg) { count(lcm_->publish(kLcmStateChannel, &msg), true); }
void LcmLink::publish(const trunk_lcm::lcmt_hil_status& msg) { count(lcm_->publish(kLcmStatusChannel, &msg), false); }
void LcmLink::publish(const trunk_lcm::lcmt_run_result& msg) { count(lcm_->publish(kLcmResultChannel, &msg), false); }
void LcmLink::publish(const trunk_lcm::lcmt_run_params& msg) { count(lcm_->publish(kLcmParamsChannel, &msg), false); }

std::vector<trunk_lcm::lcmt_sim_control> LcmLink::take_control(int timeout_ms) {
  // handleTimeout dispatches one message at most: drain what is already there.
  int r = lcm_->handleTimeout(timeout_ms);
  while (r > 0) r = lcm_->handleTimeout(0);
  std::vector<trunk_lcm::lcmt_sim_control> out;
  out.swap(handler_->received);
  return out;
}

}  // namespace trunk::sim
