#include "sil/sil_result_json.hpp"

#include "app/fault_flags.hpp"
#include "run_result_json.hpp"

namespace trunk::sim {

nlohmann::ordered_json sil_run_json(const SilResult& r, const SilConfig& config) {
  RunJsonExtras extras;
  extras.cycles = r.cycles;
  extras.wall_s = r.wall_s;
  extras.firmware_state = r.firmware_state;
  extras.firmware_faults = r.firmware_faults;
  extras.firmware_rx_rejected = r.firmware_rx.rejected;
  extras.k_low_Nm_rad = config.k_low_Nm_rad;
  extras.k_high_Nm_rad = config.k_high_Nm_rad;
  nlohmann::ordered_json j = run_json(r.run, config.twin, extras);
  if (!config.faults.empty()) {
    j["faults_injected"] = faults::injections_json(r.faults_injected);
    nlohmann::ordered_json events = nlohmann::ordered_json::array();
    for (const FirmwareFaultEvent& e : r.fault_events) {
      nlohmann::ordered_json ev;
      ev["t_s"] = e.t_s;
      nlohmann::ordered_json names = nlohmann::ordered_json::array();
      for (int bit = 0; bit < 16; ++bit) {
        if ((e.new_flags >> bit) & 1u) names.push_back(fw::fault_flag_name(static_cast<fw::FaultFlags>(1u << bit)));
      }
      ev["flags"] = names;
      ev["emcy_code"] = e.emcy_code;
      ev["state"] = e.state;
      events.push_back(ev);
    }
    j["firmware_fault_events"] = events;
    j["start_result"] = r.start_result;
    j["peak_hip_torque_cmd_Nm"] = float_shortest_decimal(r.peak_hip_torque_cmd_Nm);
    j["firmware_rx_rejected_e2e"] = r.firmware_rx.rejected_e2e;
    j["firmware_rx_rejected_dlc"] = r.firmware_rx.rejected_dlc;
    j["firmware_rx_host_cmd_too_fast"] = r.firmware_rx.host_cmd_too_fast;
    j["firmware_hip_held_cycles"] = r.hip_held_cycles;
    j["fault_reaction"] = r.fault_reaction;
    if (!r.attacks.empty()) {
      nlohmann::ordered_json attacks = nlohmann::ordered_json::array();
      for (const AttackRecord& a : r.attacks) attacks.push_back({{"spec", a.spec}, {"t_s", a.t_s}, {"result", a.result}});
      j["attacks"] = attacks;
    }
    add_end_posture_json(j, r.run, r.drive_state);
    j["firmware_monitor"] = {{"hip_rejected", r.monitor.hip_rejected},
                             {"hip_stuck", r.monitor.hip_stuck},
                             {"torque_mismatch", r.monitor.torque_mismatch},
                             {"tension_mismatch", r.monitor.tension_mismatch},
                             {"command_link", r.monitor.command_link}};
  }
  return j;
}

}  // namespace trunk::sim
