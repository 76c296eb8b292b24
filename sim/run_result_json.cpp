#include "run_result_json.hpp"

#include "robot_constants.hpp"

#include <charconv>
#include <cmath>
#include <limits>

namespace trunk::sim {

namespace {

using Json = nlohmann::ordered_json;

Json optional_value(const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); }

}  // namespace

double float_shortest_decimal(double v) {
  if (!(std::fabs(v) <= std::numeric_limits<float>::max())) return v;  // NaN, infinite or beyond float
  const float f = static_cast<float>(v);
  if (static_cast<double>(f) != v) return v;
  char text[32];
  const std::to_chars_result written = std::to_chars(text, text + sizeof text, f);
  double shortest = v;
  std::from_chars(text, written.ptr, shortest);
  return shortest;
}

Json run_json(const RunResult& run, const TwinConfig& tw, const RunJsonExtras& x) {
  Json j;
  j["outcome"] = outcome_name(run.outcome);
  j["success"] = run.success;
  j["failure_detail"] = run.failure_detail;
  j["t_failure_s"] = optional_value(run.t_failure_s);
  // The torque the twin applies is the hip drive's command, a float in the HIP_CMD frame.
  j["peak_hip_torque_Nm"] = float_shortest_decimal(run.peak_hip_torque_Nm);
  j["peak_hip_torque_t_s"] = run.peak_hip_torque_t_s;
  j["peak_trunk_torque_Nm"] = run.peak_trunk_torque_Nm;
  j["static"] = run.is_static;
  j["t_upright_s"] = optional_value(run.t_upright_s);
  j["t_end_s"] = run.t_end_s;
  j["steps"] = run.physics_steps;
  j["cycles"] = x.cycles;
  j["wall_s"] = x.wall_s;
  j["total_mass_kg"] = run.total_mass_kg;
  j["settled_vertical_force_N"] = run.settled_vertical_force_N;
  j["trajectory_sha256"] = run.trajectory_sha256;
  j["firmware_state"] = x.firmware_state;
  j["firmware_faults"] = x.firmware_faults;
  j["firmware_rx_rejected"] = x.firmware_rx_rejected ? Json(*x.firmware_rx_rejected) : Json(nullptr);
  Json& p = j["params"];
  p["model"] = tw.robot.trunk.name;
  p["k_low"] = optional_value(x.k_low_Nm_rad);
  p["ts"] = tw.ts_s;
  p["k_high"] = optional_value(x.k_high_Nm_rad);
  p["kd"] = tw.trunk_damping_Nms_rad;
  p["tension_tau"] = tw.tension_tau_s;
  p["support"] = support_mode_name(tw.support);
  p["dt"] = tw.dt_s;
  p["dt_support"] = tw.dt_support_s;
  p["control_period_us"] = std::llround(tw.control_period_s * 1e6);
  return j;
}

void add_end_posture_json(nlohmann::ordered_json& j, const RunResult& run, const std::string& drive_state) {
  j["drive_state"] = drive_state;
  j["end_trunk_pitch_deg"] = run.end_trunk_pitch_rad * 180.0 / kPi;
  j["end_support_active"] = run.end_support_active;
  nlohmann::ordered_json impact = nullptr;
  if (run.impact_point_speed_m_s) {
    impact = {{"point_speed_m_s", *run.impact_point_speed_m_s},
              {"head_speed_m_s", run.impact_head_speed_m_s.value_or(0.0)},
              {"joint_speed_m_s", run.impact_joint_speed_m_s}};
  }
  j["impact"] = impact;
}

std::string json_text(const Json& j) { return j.dump(-1, ' ', false, Json::error_handler_t::replace); }

}  // namespace trunk::sim
