#include "hil/bus_observer.hpp"

#include <algorithm>

#include "e2e/e2e.hpp"
#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace trunk::sim {

namespace meta = can::meta;

void BusObserver::on_frame(const fw::CanFrame& f, int64_t now_us) {
  ++frames_;
  if (f.id == meta::kHostCmd.frame_id && f.dlc == meta::kHostCmd.dlc) {
    ++host_cmd_frames_;
    if (can::e2e_crc(meta::kHostCmd.e2e_data_id, f.data, f.dlc) != f.data[0]) {
      ++host_cmd_bad_crc_;
      return;
    }
    trunk_can_host_cmd_t c{};
    trunk_can_host_cmd_unpack(&c, f.data, f.dlc);
    start_awaits_auth_ = false;
    if (c.command == TRUNK_CAN_HOST_CMD_COMMAND_START_CHOICE) {
      start_awaits_auth_ = true;
      start_.k_low_Nm_rad = static_cast<double>(trunk_can_host_cmd_k_low_decode(c.k_low));
      start_.ts_s = static_cast<double>(trunk_can_host_cmd_ts_decode(c.ts));
      start_.k_high_Nm_rad = static_cast<double>(trunk_can_host_cmd_k_high_decode(c.k_high));
    }
  } else if (f.id == meta::kHostAuth.frame_id && f.dlc == meta::kHostAuth.dlc) {
    // The START counts once its authenticator is on the bus, as the firmware applies it (the twin holds no
    // key: the firmware's FW_STATUS tells whether it verified).
    if (start_awaits_auth_) {
      start_awaits_auth_ = false;
      start_seen_ = true;
      status_after_start_ = false;
    }
  } else if (f.id == meta::kFwStatus.frame_id && f.dlc == meta::kFwStatus.dlc) {
    trunk_can_fw_status_t s{};
    trunk_can_fw_status_unpack(&s, f.data, f.dlc);
    fw_state_ = s.state;
    fw_cmd_result_ = s.cmd_result;
    fw_fault_flags_ = s.fault_flags;
    ++fw_status_frames_;
    if (start_seen_) status_after_start_ = true;
  } else if (f.id == meta::kHbFw.frame_id && f.dlc == meta::kHbFw.dlc) {
    trunk_can_hb_fw_t hb{};
    trunk_can_hb_fw_unpack(&hb, f.data, f.dlc);
    hb_fw_fault_ = hb.fault != 0;
    ++hb_fw_frames_;
  } else if (f.id == meta::kHipCmd.frame_id) {
    if (f.dlc == meta::kHipCmd.dlc) {
      trunk_can_hip_cmd_t h{};
      trunk_can_hip_cmd_unpack(&h, f.data, f.dlc);
      last_hip_torque_cmd_Nm_ = static_cast<double>(trunk_can_hip_cmd_torque_cmd_decode(h.torque_cmd));
    }
    ++hip_this_cycle_;
    hip_at_us_ = now_us;
    last_command_us_ = now_us;
  } else if (f.id == meta::kWinchCmd.frame_id) {
    ++winch_this_cycle_;
    winch_at_us_ = now_us;
    last_command_us_ = now_us;
  }
}

void BusObserver::begin_cycle(int64_t t_sync_us) {
  in_cycle_ = true;
  t_sync_us_ = t_sync_us;
  hip_this_cycle_ = winch_this_cycle_ = 0;
}

void BusObserver::end_cycle() {
  if (!in_cycle_) return;
  in_cycle_ = false;
  for (int n : {hip_this_cycle_, winch_this_cycle_}) {
    if (n == 0) ++missing_frames_;
    if (n > 1) late_frames_ += static_cast<uint64_t>(n - 1);
  }
  if (hip_this_cycle_ > 0 && winch_this_cycle_ > 0) {
    response_us_.push_back(static_cast<double>(std::max(hip_at_us_, winch_at_us_) - t_sync_us_));
  }
}

}  // namespace trunk::sim
