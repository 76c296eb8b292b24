#include "hil/hil_report.hpp"

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "hil/lcm_link.hpp"
#include "run_result_json.hpp"

namespace trunk::sim {

namespace {

using Json = nlohmann::ordered_json;

Json percentiles_json(const Percentiles& p) {
  return Json{{"p50", p.p50}, {"p99", p.p99}, {"max", p.max}, {"count", p.count}};
}

Json optional_json(const std::optional<double>& v) { return v ? Json(*v) : Json(nullptr); }

}  // namespace

Percentiles percentiles(std::vector<double> v) {
  Percentiles p;
  p.count = v.size();
  if (v.empty()) return p;
  std::sort(v.begin(), v.end());
  auto rank = [&](double q) {
    const auto i = static_cast<size_t>(std::ceil(q * static_cast<double>(v.size())));
    return v[std::min(v.size() - 1, i == 0 ? 0 : i - 1)];
  };
  p.p50 = rank(0.5);
  p.p99 = rank(0.99);
  p.max = v.back();
  return p;
}

std::string report_json(const HilReport& r) {
  // The keys of `trunk-sim run --json` (one writer: run_result_json.hpp), then the HIL session's.
  RunJsonExtras extras;
  extras.cycles = r.cycles;
  extras.wall_s = r.wall_s;
  extras.firmware_state = r.fw_state_seen;
  extras.firmware_faults = r.fw_faults_seen;
  if (r.start) {
    extras.k_low_Nm_rad = r.start->k_low_Nm_rad;
    extras.k_high_Nm_rad = r.start->k_high_Nm_rad;
  }
  Json js = run_json(r.run, r.twin, extras);
  if (r.start) {  // the START carries them as floats
    js["params"]["k_low"] = float_shortest_decimal(static_cast<float>(r.start->k_low_Nm_rad));
    js["params"]["k_high"] = float_shortest_decimal(static_cast<float>(r.start->k_high_Nm_rad));
  }
  js["mode"] = hil_mode_name(r.mode);
  js["time_scale"] = r.time_scale;
  js["hil_ok"] = r.hil_ok;
  js["hil_failure"] = r.hil_failure;
  js["stopped"] = r.stopped;
  js["start_wait_ms"] = r.start_wait_ms;
  js["late_frames"] = r.late_frames;
  js["missing_frames"] = r.missing_frames;
  js["lockstep_timeouts"] = r.lockstep_timeouts;
  if (r.lockstep_turns) {
    js["lockstep_turns"] = true;
    js["start_answer"] = r.start_answer;
  }
  if (!r.plant_faults.empty()) js["plant_faults_injected"] = faults::injections_json(r.plant_faults);
  if (r.faulted) add_end_posture_json(js, r.run, r.drive_state);
  js["deadline_misses"] = r.deadline_misses;
  js["cycle_time_us"] = percentiles_json(r.sync_interval_us);
  js["cycle_jitter_us"] = percentiles_json(r.sync_interval_deviation_us);  // meaning per mode: hil_report.hpp
  js["firmware_response_us"] = percentiles_json(r.response_us);
  js["last_command_t_s"] = optional_json(r.last_command_t_s);
  js["drive_zero_torque_t_s"] = optional_json(r.drive_zero_torque_t_s);
  js["hb_fw_fault_seen"] = r.hb_fw_fault_seen;
  js["bus_frames_rx"] = r.bus_frames_rx;
  js["bus_errors"] = r.bus_errors;
  js["nodes"] = Json{{"hip_cmd_accepted", r.nodes.hip_cmd_accepted},
                     {"winch_cmd_accepted", r.nodes.winch_cmd_accepted},
                     {"rejected_dlc", r.nodes.rejected_dlc},
                     {"rejected_e2e", r.nodes.rejected_e2e},
                     {"send_failures", r.nodes.send_failures},
                     {"cycles_without_hip_cmd", r.nodes.cycles_without_hip_cmd},
                     {"cycles_without_winch_cmd", r.nodes.cycles_without_winch_cmd}};
  js["lcm_states_published"] = r.lcm_states_published;
  js["lcm_publish_failures"] = r.lcm_publish_failures;
  return json_text(js);
}

trunk_lcm::lcmt_run_result run_result_message(const HilReport& r) {
  trunk_lcm::lcmt_run_result m;
  m.utime = wall_utime();
  m.outcome = outcome_name(r.run.outcome);
  m.success = r.run.success;
  m.failure_detail = r.run.failure_detail;
  m.t_failure_s = r.run.t_failure_s.value_or(std::nan(""));
  m.peak_hip_torque_Nm = r.run.peak_hip_torque_Nm;
  m.peak_hip_torque_t_s = r.run.peak_hip_torque_t_s;
  m.n_joints = static_cast<int32_t>(r.run.peak_trunk_torque_Nm.size());
  m.peak_trunk_torque_Nm = r.run.peak_trunk_torque_Nm;
  m.is_static = r.run.is_static;
  m.t_upright_s = r.run.t_upright_s.value_or(std::nan(""));
  m.t_end_s = r.run.t_end_s;
  m.steps = r.run.physics_steps;
  m.cycles = r.cycles;
  m.wall_s = r.wall_s;
  m.total_mass_kg = r.run.total_mass_kg;
  m.settled_vertical_force_N = r.run.settled_vertical_force_N;
  m.trajectory_sha256 = r.run.trajectory_sha256;
  m.mode = hil_mode_name(r.mode);
  m.hil_ok = r.hil_ok;
  m.hil_failure = r.hil_failure;
  m.late_frames = static_cast<int64_t>(r.late_frames);
  m.missing_frames = static_cast<int64_t>(r.missing_frames);
  m.cycle_time_p50_us = r.sync_interval_us.p50;
  m.cycle_time_p99_us = r.sync_interval_us.p99;
  m.cycle_time_max_us = r.sync_interval_us.max;
  m.cycle_jitter_p50_us = r.sync_interval_deviation_us.p50;
  m.cycle_jitter_p99_us = r.sync_interval_deviation_us.p99;
  m.cycle_jitter_max_us = r.sync_interval_deviation_us.max;
  return m;
}

}  // namespace trunk::sim
