// The simulation twin of the trunk-transition robot (model.md): a Bullet btMultiBody (Featherstone,
// joint coordinates, double precision) stepped directly by its articulated-body algorithm, without a
// btMultiBodyDynamicsWorld and without Bullet's collision or contact solver.
//
//   Bullet link 0  lower body (foot + leg), PLANAR joint to the fixed world: x, y, pitch
//   Bullet link 1  trunk link 1, on the actuated hip (revolute about +z)
//   Bullet link k  trunk link k, on trunk joint k-1 (revolute about +z), k = 2..n
//   7 degrees of freedom for A, B, C; 4 for the rigid trunk.
//
// Angles (counter-clockwise about +z, radians):
//   lower-body pitch: 0 with the leg vertical; positive leans backward (the hip moves toward -x).
//   hip angle theta_h: 0 with trunk link 1 along the lower body's +x (horizontal, forward over the toe in
//     the four-legged posture), pi/2 with the trunk in line with the leg (upright).
//   trunk joint angle theta_i (i = 1..n-1): 0 with links i and i+1 in line.
//   link pitch (the posture sensors): trunk link k's direction from world +x, wrapped to (-pi, pi].
//
// Forces, each physics step, from the state at the step's start:
//   gravity on every body; hip torque = the cycle's command (zero-order hold);
//   trunk joints tau_i = -Kp*theta_i - Kd*theta_i_dot with Kp = calibration(tension), the tension
//     following the winch command with a first-order lag tau_T (winch_lag.hpp; tau_T = 0: tension = command);
//   penalty contacts (contact_model.hpp) at heel, toe, the support points while the support is present,
//     and the fall-detection points (hip, every trunk joint, head).
// Integration: Bullet's semi-implicit Euler (velocities from the ABA accelerations, then positions), at
// dt_support_s for control cycles that start with the support present, dt_s afterwards. Contact forces
// (TwinConfig::contact_integration): Explicit, the law at the step-start state, applied with the other
// forces; Implicit (default) / ImplicitDamping, the ABA first steps the velocities with every other force,
// then each point in contact gets the force that satisfies the law at its end-of-step velocity
// (v+ = v_free + dt J M^-1 J^T F, M from ChainMassMatrix at the step's start; projected Gauss-Seidel over
// the points: implicit_contact_solver.hpp), and that force's velocity change dt M^-1 J^T F is added to
// Bullet's velocities.
//
// Run protocol: the twin starts at t = -settle_s in the four-legged posture (ankle at x = 0, foot on the
// ground, trunk horizontal, every contact point exactly on its surface, zero velocity); t = 0 is the
// transition start; the support is removed at the first physics step with t >= Ts; the run ends at the
// first cycle boundary >= 8*Ts + hold_s, or (stop_at_failure) at the end of the cycle of a failure.
//
// Determinism: the same config and inputs give the same trajectory bit for bit (no randomness, no
// threads, fixed operation order). Copying a Twin (or save_state/restore_state) continues bit-identically.
#pragma once

#include <cstdint>
#include <memory>
#include <limits>
#include <string>
#include <vector>

#include "rest_clock.hpp"
#include "robot_spec.hpp"
#include "run_monitor.hpp"
#include "trajectory_hash.hpp"
#include "twin_config.hpp"

class btMultiBody;

namespace trunk::sim {

class ImplicitContactSolver;

// What the robot's actuators apply over one control cycle (the firmware's commands, held constant over
// the cycle, and what the drive does by itself), and the operator's hand on the stand.
struct CycleInputs {
  double hip_torque_Nm = 0.0;      // must be finite
  double tension_command_N = 0.0;  // must be finite; the winch saturates it to [0, tension_max_N]
  // The hip drive's damping quick stop, -D * hip rate on top of the torque (>= 0, finite): the drive's own
  // fast loop, at every physics step (a 1 kHz zero-order hold of a stiff D would not be stable).
  double hip_damping_Nms_rad = 0.0;
  // What the drive can give to that damping, |D * rate| <= it (> 0; infinity: no limit).
  double hip_damping_limit_Nm = std::numeric_limits<double>::infinity();
  // The operator pulls the stand (the support) at Ts only from a robot whose firmware runs the transition:
  // false keeps it down over this cycle (model.md, Contacts: support).
  bool support_release = true;
};

// What the robot's nodes measure at a cycle boundary (the SYNC instant).
struct SensorSample {
  int64_t cycle = 0;            // control cycles since t = -settle_s
  double t_s = 0.0;             // time since the transition start (negative while settling)
  double hip_angle_rad = 0.0;
  double hip_velocity_rad_s = 0.0;
  double hip_torque_Nm = 0.0;   // the drive's applied torque over the cycle just ended (mean, its damping included)
  double tension_N = 0.0;       // string tension
  std::vector<double> link_pitch_rad;  // trunk link 1..n direction from +x, CCW, in (-pi, pi]
};

// Generalized coordinates in model.md's terms (see the header comment for the angle conventions).
struct JointState {
  double ankle_x_m = 0.0;
  double ankle_y_m = 0.0;
  double lower_body_pitch_rad = 0.0;
  double hip_angle_rad = 0.0;
  std::vector<double> trunk_joint_angle_rad;  // n-1 values
  double ankle_vx_m_s = 0.0;
  double ankle_vy_m_s = 0.0;
  double lower_body_pitch_rate_rad_s = 0.0;
  double hip_velocity_rad_s = 0.0;
  std::vector<double> trunk_joint_velocity_rad_s;  // n-1 values
};

enum class ContactPointKind { Heel, Toe, SupportHand, SupportGround, SupportTrunk, FallHip, FallJoint, FallHead };

struct ContactPointState {
  std::string name;  // "heel", "toe", "hand", "ground_support", "trunk_support", "hip", "joint<i>", "head"
  ContactPointKind kind = ContactPointKind::Heel;
  int body = 0;             // 0 = lower body, k = trunk link k
  bool active = false;      // support points are inactive once removed; all inactive if contacts are off
  double surface_y_m = 0.0; // height of the surface it touches (0 = ground)
  double x_m = 0.0, y_m = 0.0, vx_m_s = 0.0, vy_m_s = 0.0;
  bool in_contact = false;  // below its surface
  // The law's force at the current state (its explicit evaluation). Under an implicit contact integration
  // the steps apply the law at their end-of-step velocities instead: see the cycle means.
  double fx_N = 0.0, fy_N = 0.0;
  // Mean over the physics steps of the last control cycle of the force they applied (what a 1 kHz force
  // sensor would report; with explicit contacts the two-branch friction makes single-step values
  // alternate). 0 before the first cycle.
  double fx_cycle_mean_N = 0.0, fy_cycle_mean_N = 0.0;
};

// Full state and derived quantities at the current instant (computed on demand).
struct GroundTruth {
  int64_t cycle = 0;
  double t_s = 0.0;
  JointState joints;
  std::vector<double> link_pitch_rad;
  double stiffness_Nm_rad = 0.0;  // trunk joint stiffness now, from the tension
  double tension_N = 0.0;
  double tension_command_N = 0.0;  // after the winch's saturation
  bool tension_command_saturated = false;
  double hip_torque_Nm = 0.0;
  std::vector<double> trunk_joint_torque_Nm;  // spring-damper torques now
  bool support_active = false;
  std::vector<ContactPointState> contacts;
  double com_x_m = 0.0, com_y_m = 0.0, com_vx_m_s = 0.0, com_vy_m_s = 0.0;  // whole body
  double hip_x_m = 0.0, hip_y_m = 0.0, head_x_m = 0.0, head_y_m = 0.0;
  double heel_x_m = 0.0, toe_x_m = 0.0;
  double kinetic_energy_J = 0.0;
  double gravity_energy_J = 0.0;  // sum of m*g*y_com (ground = 0)
  double spring_energy_J = 0.0;   // sum of Kp*theta_i^2/2 at the current Kp
  double momentum_x_kg_m_s = 0.0, momentum_y_kg_m_s = 0.0;
  double angular_momentum_com_kg_m2_s = 0.0;  // about the whole-body COM, +z
};

// Everything that evolves, for settle-once-run-many: restore_state() into a Twin built from the same
// config continues exactly as the original would.
struct TwinState {
  int64_t cycle = 0;
  int64_t physics_steps = 0;
  std::vector<double> q;   // Bullet's position variables: pitch, y_com, x_com (lower body), hip, joints
  std::vector<double> qd;  // Bullet's velocity dofs (the planar ones in the lower body's frame)
  double tension_N = 0.0;
  double tension_command_N = 0.0;
  bool tension_command_saturated = false;
  double hip_torque_Nm = 0.0;
  std::vector<double> hip_delay_line;  // the drive's dead time: the commands still to come (hip_drive_response.hpp)
  size_t hip_delay_head = 0;
  double hip_drive_torque_Nm = 0.0;    // its lag's state
  bool support_active = false;
  int64_t upright_at_rest_since_cycle = -1;  // TwinConfig::decide_success_s: -1 = not holding
  bool decided = false;                      // ended early as a success
  RunMonitor monitor;
  TrajectoryHasher hasher;
};

class Twin {
 public:
  // Validates the config (throws std::invalid_argument with a one-line message), builds the multibody
  // (about 3.3 µs of CPU: BM_BuildTwin in sim/bench) and places the robot at t = -settle_s.
  explicit Twin(TwinConfig config);
  Twin(const Twin& other);             // a new multibody, same state: continues bit-identically
  Twin& operator=(const Twin& other);
  Twin(Twin&&) noexcept;
  Twin& operator=(Twin&&) noexcept;
  ~Twin();

  // ---- Control-cycle interface (what the SIL runner uses) ----
  const SensorSample& sensors() const { return sensors_; }  // at the current cycle boundary
  // One control period with the given commands. Throws std::invalid_argument on non-finite inputs.
  // Stepping on after finished() is allowed (fixtures); the outcome stays frozen.
  void step_cycle(const CycleInputs& inputs);
  bool finished() const;
  RunResult result() const;  // the monitor's result, with the trajectory hash and t_end_s filled in

  // ---- Information ----
  const TwinConfig& config() const { return config_; }
  const RobotInertia& inertia() const { return inertia_; }
  GroundTruth ground_truth() const;
  JointState joint_state() const;
  int64_t cycle() const { return cycle_; }
  double time_s() const;  // since the transition start
  bool support_active() const { return support_active_; }
  size_t trunk_links() const { return n_links_; }
  size_t trunk_joints() const { return n_links_ - 1; }
  int degrees_of_freedom() const;
  int64_t physics_steps() const { return monitor_.result().physics_steps; }
  const RunMonitor& monitor() const { return monitor_; }
  // SHA-256 of the trajectory so far (definition in trajectory_hash.hpp), 64 lowercase hex digits.
  std::string trajectory_sha256() const;

  // ---- State ----
  TwinState save_state() const;
  void restore_state(const TwinState& state);  // throws std::invalid_argument if the shapes differ
  // Settle once, run many: continue a state saved before t = 0 by a twin whose config differs from this
  // one only in the transition (ts_s, hold_s and the outcome rules), under this twin's config. Throws
  // std::invalid_argument if the state is not from before t = 0 or its shape differs.
  void continue_settled_state(const TwinState& state);
  // Test fixtures: put the robot in any state at the current time (before the first step_cycle, the
  // trajectory hash then starts from this state).
  void set_joint_state(const JointState& state);

  // One physics step with the current commands, outside the cycle structure (benchmarks), of the size a
  // cycle starting now would use (dt_support_s while the support is present, else dt_s).
  void physics_step_for_benchmark();

 private:
  // Defined in twin_internal.hpp, for the stage files: twin_build.cpp (building), twin.cpp (the cycle and
  // the physics step), twin_observe.cpp (observation, energies, hash), twin_snapshot.cpp (state).
  struct PointDef;
  struct Kinematics;
  struct AbaScratch;

  void build_multibody();
  void place_initial_posture();
  void read_kinematics(Kinematics& k) const;
  void joint_cos_sin(int bullet_link, double& c, double& s) const;
  void physics_step(double t_s, double dt_s, double stiffness_Nm_rad);
  void update_sensors();
  void fill_trajectory_sample(const Kinematics& k, std::vector<double>& out) const;
  double mechanical_energy_J(const Kinematics& k, double stiffness_Nm_rad) const;
  void check_decided_success(const Kinematics& k);  // TwinConfig::decide_success_s, at a cycle boundary
  void maybe_hash_initial();
  // The discs' stiffness at `tension_N`: the calibration, times the real discs' scale when it is not 1.
  double disc_stiffness_Nm_rad(double tension_N) const;
  MonitorConfig monitor_config() const;

  TwinConfig config_;
  RobotInertia inertia_;
  size_t n_links_ = 0;
  int substeps_support_ = 0, substeps_ = 0;
  int64_t settle_cycles_ = 0, end_cycle_ = 0;

  std::unique_ptr<btMultiBody> mb_;
  std::unique_ptr<AbaScratch> aba_;
  std::unique_ptr<ImplicitContactSolver> contact_solver_;

  std::vector<PointDef> points_;
  std::unique_ptr<Kinematics> kin_;  // per-step work buffers (no allocation while stepping)
  std::vector<double> body_fx_, body_fy_, body_tz_, joint_torque_;
  std::vector<double> cycle_fx_sum_, cycle_fy_sum_;  // per contact point, over the current cycle
  int last_cycle_substeps_ = 0;

  int64_t cycle_ = 0;
  double tension_N_ = 0.0;
  double tension_command_N_ = 0.0;
  bool tension_command_saturated_ = false;
  double hip_torque_Nm_ = 0.0;        // the command, then (with damping) the cycle's mean applied torque
  double hip_damping_Nms_rad_ = 0.0;  // the cycle's drive damping
  double hip_damping_limit_Nm_ = 0.0;
  double hip_damping_torque_sum_Nm_ = 0.0;
  // A drive that is not ideal (TwinConfig::hip_drive): the cycle's command after its dead time, the lag's
  // torque, and the cycle's sum of what it applied (the sensor's mean).
  bool hip_drive_ideal_ = true;
  std::vector<double> hip_delay_line_;
  size_t hip_delay_head_ = 0;
  double hip_command_Nm_ = 0.0;
  double hip_drive_torque_Nm_ = 0.0;
  double hip_drive_decay_ = 0.0;
  double hip_applied_sum_Nm_ = 0.0;
  bool support_active_ = false;
  RestClock rest_clock_;  // TwinConfig::decide_success_s
  bool decided_ = false;
  double stiffness_now_ = 0.0;
  RunMonitor monitor_;
  TrajectoryHasher hasher_;
  SensorSample sensors_;
  std::vector<double> sample_;  // the trajectory-hash sample of the current cycle boundary
  std::vector<double> impact_speed_;  // the hip's and trunk joints' speeds at a landing
};

}  // namespace trunk::sim
