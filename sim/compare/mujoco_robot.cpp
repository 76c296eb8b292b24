#include "mujoco_robot.hpp"

#include <mujoco/mujoco.h>

#include <algorithm>
#include <cstdio>
#include <stdexcept>

namespace trunk::sim::compare {

namespace {

// MuJoCo wants every principal inertia of a moving body above mjMINVAL; a planar rod has one of 0. Its
// out-of-plane inertias never enter planar motion (all joints turn about z), so a floor changes nothing.
constexpr double kInertiaFloor_kg_m2 = 1e-9;

std::string inertial(const BodyInertia& b) {
  char buf[256];
  std::snprintf(buf, sizeof buf, "<inertial pos=\"%.17g %.17g 0\" mass=\"%.17g\" diaginertia=\"%.17g %.17g %.17g\"/>",
                b.com_x_m, b.com_y_m, b.mass_kg, std::max(b.inertia_xx_kg_m2, kInertiaFloor_kg_m2),
                std::max(b.inertia_yy_kg_m2, kInertiaFloor_kg_m2), b.inertia_zz_kg_m2);
  return buf;
}

}  // namespace

std::string robot_mjcf(const TwinConfig& config, double dt_s) {
  const RobotInertia in = compute_inertia(config.robot);
  char buf[256];
  std::string x = "<mujoco model=\"trunk_robot\">\n";
  std::snprintf(buf, sizeof buf,
                "  <option timestep=\"%.17g\" gravity=\"0 0 0\" integrator=\"Euler\">\n"
                "    <flag contact=\"disable\" constraint=\"disable\" gravity=\"disable\"/>\n  </option>\n",
                dt_s);
  x += buf;
  x += "  <worldbody>\n    <body name=\"lower_body\">\n      " + inertial(in.lower_body) + "\n";
  x += "      <joint name=\"ankle_x\" type=\"slide\" axis=\"1 0 0\"/>\n"
       "      <joint name=\"ankle_y\" type=\"slide\" axis=\"0 1 0\"/>\n"
       "      <joint name=\"pitch\" type=\"hinge\" axis=\"0 0 1\"/>\n";
  const auto& lengths = config.robot.trunk.link_length_m;
  std::string close = "    </body>\n";
  for (size_t k = 0; k < in.trunk_links.size(); ++k) {
    const double px = 0.0, py = k == 0 ? config.robot.lower_body.leg_length_m : 0.0;
    std::snprintf(buf, sizeof buf, "%*s<body name=\"link%zu\" pos=\"%.17g %.17g 0\">\n", static_cast<int>(6 + 2 * k),
                  "", k + 1, k == 0 ? px : lengths[k - 1], py);
    x += buf;
    x += std::string(8 + 2 * k, ' ') + inertial(in.trunk_links[k]) + "\n";
    const std::string joint = k == 0 ? "hip" : "joint" + std::to_string(k);
    x += std::string(8 + 2 * k, ' ') + "<joint name=\"" + joint + "\" type=\"hinge\" axis=\"0 0 1\"/>\n";
    close = std::string(6 + 2 * k, ' ') + "</body>\n" + close;
  }
  x += close + "  </worldbody>\n</mujoco>\n";
  return x;
}

MujocoRobot::MujocoRobot(const TwinConfig& config, double dt_s) : loads_(config) {
  const std::string xml = robot_mjcf(config, dt_s);
  mjVFS vfs;
  mj_defaultVFS(&vfs);
  mj_addBufferVFS(&vfs, "trunk_robot.xml", xml.data(), static_cast<int>(xml.size()));
  char error[1000] = "";
  m_ = mj_loadXML("trunk_robot.xml", &vfs, error, sizeof error);
  mj_deleteVFS(&vfs);
  if (m_ == nullptr) throw std::runtime_error(std::string("MuJoCo: the robot's MJCF does not load: ") + error);
  if (static_cast<size_t>(m_->nv) != loads_.coordinates() || static_cast<size_t>(m_->nbody) != loads_.bodies() + 1) {
    mj_deleteModel(m_);
    throw std::runtime_error("MuJoCo: the robot's model has not the twin's bodies and joints");
  }
  d_ = mj_makeData(m_);
}

MujocoRobot::~MujocoRobot() {
  if (d_ != nullptr) mj_deleteData(d_);
  if (m_ != nullptr) mj_deleteModel(m_);
}

void MujocoRobot::set_state(const JointState& s) {
  PlanarLoads::to_coordinates(s, d_->qpos, d_->qvel);
  mj_forward(m_, d_);
}

JointState MujocoRobot::state() const { return loads_.from_coordinates(d_->qpos, d_->qvel); }

double MujocoRobot::time_s() const { return d_->time; }

const char* MujocoRobot::version() { return mj_versionString(); }

void MujocoRobot::step(double stiffness_Nm_rad, double hip_torque_Nm, bool support_active) {
  mj_step1(m_, d_);
  loads_.compute(d_->qpos, d_->qvel, stiffness_Nm_rad, hip_torque_Nm, support_active);
  const size_t nb = loads_.bodies();
  for (size_t b = 0; b < nb; ++b) {
    double* f = d_->xfrc_applied + 6 * (b + 1);  // body 0 is the world
    f[0] = loads_.body_fx_N()[b];
    f[1] = loads_.body_fy_N()[b];
    f[5] = loads_.body_tz_Nm()[b];
  }
  for (size_t j = 0; j < nb - 1; ++j) d_->qfrc_applied[3 + j] = loads_.joint_torque_Nm()[j];
  mj_step2(m_, d_);
}

}  // namespace trunk::sim::compare
