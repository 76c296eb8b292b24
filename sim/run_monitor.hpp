// Classifies a run's outcome and collects its metrics (model.md, Run protocol). Fed by the twin at every
// physics step (the state at the step's start and the forces acting over it) and at every control-cycle
// boundary; frozen at the first failure.
//
// Outcomes:
//   success        no failure, and at t_end the trunk is upright (head >= upright_head_fraction * trunk
//                  length above the hip) with the whole-body COM over the foot (x_heel <= x_com <= x_toe)
//   fell_forward   a fall-detection point (hip, trunk joint, head) touched the ground ahead of the heel,
//                  or (pitch limit set) the lower body pitched forward beyond the limit
//   fell_backward  same, behind (or at) the heel / pitched backward
//   not_upright    nothing fell, but at t_end the trunk is not upright or the COM is not over the foot
//   diverged       non-finite state, or the mechanical energy above divergence_energy_J
// Metrics over 0 <= t <= t_end (the transition and hold; settling excluded): peak |tau_h| and its time,
// peak |tau_i| per trunk joint and its time, static (the COM stayed over the foot at every step at which
// the support carried no load) or dynamic, t_upright (first step with the hip->head direction within
// upright_tolerance_rad of vertical), the vertical contact-force sum at t = 0.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace trunk::sim {

enum class RunOutcome { Running, Success, FellForward, FellBackward, NotUpright, Diverged };
const char* outcome_name(RunOutcome outcome);  // "running", "success", "fell_forward", ...

struct RunResult {
  RunOutcome outcome = RunOutcome::Running;
  bool success = false;
  std::string failure_detail;         // which point touched ("head", "hip", "joint2"), "pitch_limit",
                                      // "non_finite_state" or "energy_bound"; empty otherwise
  std::optional<double> t_failure_s;  // time of the failing step
  double t_end_s = 0.0;               // time at which the run ended (t_end or the failure's cycle end)
  double peak_hip_torque_Nm = 0.0;
  double peak_hip_torque_t_s = 0.0;
  std::vector<double> peak_trunk_torque_Nm;  // one per trunk joint
  std::vector<double> peak_trunk_torque_t_s;
  bool is_static = true;
  std::optional<double> t_upright_s;
  double total_mass_kg = 0.0;
  double settled_vertical_force_N = 0.0;  // sum of the contacts' vertical forces at t = 0 (mean over
                                          // the last settling cycle; instantaneous if settle_s = 0)
  int64_t physics_steps = 0;
  int64_t cycles = 0;
  // A fall's landing (outcome fell_*, a point touched): speeds at the step it touched, m/s, of the point
  // that touched, of the head and of each trunk joint (the hip first, then joints 1..n-1).
  std::optional<double> impact_point_speed_m_s;
  std::optional<double> impact_head_speed_m_s;
  std::vector<double> impact_joint_speed_m_s;
  // Filled by Twin::result(): the trajectory's hash, the trunk's hip->head line above the horizontal at
  // the end (rad: 0 on four legs, pi/2 upright) and whether the stand (support) was still under the robot.
  std::string trajectory_sha256;
  double end_trunk_pitch_rad = 0.0;
  bool end_support_active = false;
};

struct MonitorConfig {
  double t_end_s = 0.0;
  double trunk_length_m = 1.0;
  size_t trunk_joints = 0;
  double upright_head_fraction = 0.8;
  double upright_tolerance_rad = 0.0873;
  double lower_body_pitch_limit_rad = 0.0;  // 0 = off
  double divergence_energy_J = 1e5;
  double total_mass_kg = 0.0;
};

// The state at the start of one physics step, as the twin computed it for the step's forces.
struct StepObservation {
  double t_s = 0.0;
  double hip_torque_Nm = 0.0;
  const double* trunk_joint_torque_Nm = nullptr;  // MonitorConfig::trunk_joints values
  double com_x_m = 0.0;
  double heel_x_m = 0.0;
  double toe_x_m = 0.0;
  double hip_x_m = 0.0, hip_y_m = 0.0;
  double head_x_m = 0.0, head_y_m = 0.0;
  double lower_body_pitch_rad = 0.0;     // counter-clockwise: negative = leaning forward
  bool support_loaded = false;           // any support point carries a force
  const char* fall_point_touching = nullptr;  // name of the first fall-detection point below ground, if any
  double fall_point_x_m = 0.0;
  // Only with fall_point_touching: speeds (m/s) of that point, the head, the hip and the trunk joints
  // (trunk_joints + 1 values, the hip first).
  double fall_point_speed_m_s = 0.0;
  double head_speed_m_s = 0.0;
  const double* joint_speed_m_s = nullptr;
};

class RunMonitor {
 public:
  RunMonitor() = default;
  explicit RunMonitor(const MonitorConfig& config);

  void observe_step(const StepObservation& obs);
  // At a cycle boundary: divergence check (finite, energy). t_s is the boundary's time.
  void observe_cycle(double t_s, bool state_finite, double mechanical_energy_J);
  // At t_end, with the final state: success or not_upright (if nothing failed before).
  void finish(double t_s, double hip_y_m, double head_y_m, double com_x_m, double heel_x_m, double toe_x_m);
  void record_settled_vertical_force(double force_N) { result_.settled_vertical_force_N = force_N; }
  void count_step() { ++result_.physics_steps; }
  void count_cycle() { ++result_.cycles; }

  // The run's judging rules, changed while keeping what was observed so far (a settled state continued
  // under another run's end time: settling never depends on them).
  void reconfigure(const MonitorConfig& config) {
    config_ = config;
    upright_tan_ = upright_tan(config);
  }
  const MonitorConfig& config() const { return config_; }

  bool failed() const { return failed_; }
  bool finished() const { return result_.outcome != RunOutcome::Running; }
  const RunResult& result() const { return result_; }

 private:
  void fail(RunOutcome outcome, double t_s, const std::string& detail);
  static double upright_tan(const MonitorConfig& config);  // tan(upright_tolerance_rad), once per config

  MonitorConfig config_{};
  RunResult result_{};
  bool failed_ = false;
  double upright_tan_ = 0.0;
};

}  // namespace trunk::sim
