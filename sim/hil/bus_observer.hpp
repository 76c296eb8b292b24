// What the HIL twin learns from the bus as a participant, besides its own commands: the host's
// HOST_CMD (a START, once its HOST_AUTH follows, is the lockstep trigger of t = 0), the firmware's FW_STATUS and HB_FW, and the
// arrival of each cycle's HIP_CMD / WINCH_CMD (late and missing frames, response time).
//
// Cycle accounting: begin_cycle(t_sync_us) at each SYNC the twin sends; end_cycle() closes it:
// a command stream without a frame in the cycle is one missing frame, each frame beyond the first is
// a late one (it answered an earlier SYNC).
#pragma once

#include <cstdint>
#include <vector>

#include "hal/can_frame.hpp"

namespace trunk::sim {

struct HostStart {
  double k_low_Nm_rad = 0.0;
  double ts_s = 0.0;
  double k_high_Nm_rad = 0.0;
};

class BusObserver {
 public:
  // now_us: the caller's clock for arrival times.
  void on_frame(const fw::CanFrame& frame, int64_t now_us);

  void begin_cycle(int64_t t_sync_us);
  void end_cycle();

  // HOST_CMD Start with a valid CRC and the HOST_AUTH right after it, seen since the last clear_start().
  bool start_seen() const { return start_seen_; }
  const HostStart& start() const { return start_; }
  void clear_start() { start_seen_ = false; status_after_start_ = false; }

  // FW_STATUS received after the last START.
  bool status_after_start() const { return status_after_start_; }
  uint8_t fw_state() const { return fw_state_; }        // DBC FW_STATUS.State of the last FW_STATUS
  uint8_t fw_cmd_result() const { return fw_cmd_result_; }
  uint16_t fw_fault_flags() const { return fw_fault_flags_; }
  bool fw_status_seen() const { return fw_status_frames_ > 0; }
  bool hb_fw_fault() const { return hb_fw_fault_; }
  uint64_t hb_fw_frames() const { return hb_fw_frames_; }
  uint64_t host_cmd_frames() const { return host_cmd_frames_; }
  uint64_t host_cmd_bad_crc() const { return host_cmd_bad_crc_; }

  uint64_t late_frames() const { return late_frames_; }
  uint64_t missing_frames() const { return missing_frames_; }
  uint64_t frames() const { return frames_; }
  // Per closed cycle with both commands: SYNC sent -> the later of HIP_CMD / WINCH_CMD, µs.
  const std::vector<double>& response_us() const { return response_us_; }
  int64_t last_command_us() const { return last_command_us_; }
  double last_hip_torque_cmd_Nm() const { return last_hip_torque_cmd_Nm_; }  // as decoded, E2E unchecked

 private:
  bool start_seen_ = false;
  bool start_awaits_auth_ = false;  // a START HOST_CMD, its HOST_AUTH not yet seen
  bool status_after_start_ = false;
  HostStart start_{};
  uint8_t fw_state_ = 0, fw_cmd_result_ = 0;
  uint16_t fw_fault_flags_ = 0;
  uint64_t fw_status_frames_ = 0;
  bool hb_fw_fault_ = false;
  uint64_t hb_fw_frames_ = 0;
  uint64_t host_cmd_frames_ = 0, host_cmd_bad_crc_ = 0;
  uint64_t frames_ = 0;

  bool in_cycle_ = false;
  int64_t t_sync_us_ = 0;
  int hip_this_cycle_ = 0, winch_this_cycle_ = 0;
  int64_t hip_at_us_ = 0, winch_at_us_ = 0;
  int64_t last_command_us_ = -1;
  double last_hip_torque_cmd_Nm_ = 0.0;
  uint64_t late_frames_ = 0, missing_frames_ = 0;
  std::vector<double> response_us_;
};

}  // namespace trunk::sim
