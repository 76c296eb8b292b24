#include "run_result_json.hpp"

#include <cmath>
#include <iomanip>
#include <sstream>

namespace trunk::sim {

std::string json_number(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream os;
  os << std::setprecision(17) << v;
  return os.str();
}

std::string json_string(const std::string& s) {
  std::string out = "\"";
  for (char c : s) {
    if (c == '"' || c == '\\') {
      out += '\\';
      out += c;
    } else if (static_cast<unsigned char>(c) < 0x20) {
      out += ' ';
    } else {
      out += c;
    }
  }
  return out + "\"";
}

std::string json_optional(const std::optional<double>& v) { return v ? json_number(*v) : "null"; }

std::string run_json_open(const RunResult& run, const TwinConfig& tw, const RunJsonExtras& x) {
  std::ostringstream js;
  js << "{\"outcome\": " << json_string(outcome_name(run.outcome)) << ", \"success\": " << (run.success ? "true" : "false")
     << ", \"failure_detail\": " << json_string(run.failure_detail) << ", \"t_failure_s\": " << json_optional(run.t_failure_s)
     << ", \"peak_hip_torque_Nm\": " << json_number(run.peak_hip_torque_Nm)
     << ", \"peak_hip_torque_t_s\": " << json_number(run.peak_hip_torque_t_s) << ", \"peak_trunk_torque_Nm\": [";
  for (size_t i = 0; i < run.peak_trunk_torque_Nm.size(); ++i) js << (i ? ", " : "") << json_number(run.peak_trunk_torque_Nm[i]);
  js << "], \"static\": " << (run.is_static ? "true" : "false") << ", \"t_upright_s\": " << json_optional(run.t_upright_s)
     << ", \"t_end_s\": " << json_number(run.t_end_s) << ", \"steps\": " << run.physics_steps << ", \"cycles\": " << x.cycles
     << ", \"wall_s\": " << json_number(x.wall_s) << ", \"total_mass_kg\": " << json_number(run.total_mass_kg)
     << ", \"settled_vertical_force_N\": " << json_number(run.settled_vertical_force_N)
     << ", \"trajectory_sha256\": " << json_string(run.trajectory_sha256)
     << ", \"firmware_state\": " << json_string(x.firmware_state) << ", \"firmware_faults\": " << x.firmware_faults
     << ", \"firmware_rx_rejected\": " << (x.firmware_rx_rejected ? std::to_string(*x.firmware_rx_rejected) : "null")
     << ", \"params\": {\"model\": " << json_string(tw.robot.trunk.name) << ", \"k_low\": " << json_optional(x.k_low_Nm_rad)
     << ", \"ts\": " << json_number(tw.ts_s) << ", \"k_high\": " << json_optional(x.k_high_Nm_rad)
     << ", \"kd\": " << json_number(tw.trunk_damping_Nms_rad) << ", \"tension_tau\": " << json_number(tw.tension_tau_s)
     << ", \"support\": " << json_string(support_mode_name(tw.support)) << ", \"dt\": " << json_number(tw.dt_s)
     << ", \"dt_support\": " << json_number(tw.dt_support_s)
     << ", \"control_period_us\": " << std::llround(tw.control_period_s * 1e6) << "}";
  return js.str();
}

}  // namespace trunk::sim
