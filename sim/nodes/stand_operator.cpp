#include "nodes/stand_operator.hpp"

#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace trunk::sim {

void StandOperator::on_frame(const fw::CanFrame& f) {
  namespace meta = can::meta;
  if (f.id == meta::kFwStatus.frame_id && f.dlc == meta::kFwStatus.dlc) {
    trunk_can_fw_status_t s{};
    trunk_can_fw_status_unpack(&s, f.data, f.dlc);
    fw_running_ = s.state == TRUNK_CAN_FW_STATUS_STATE_RUNNING_CHOICE;
    fw_fault_ = false;
  } else if (f.id == meta::kHbFw.frame_id && f.dlc == meta::kHbFw.dlc) {
    trunk_can_hb_fw_t hb{};
    trunk_can_hb_fw_unpack(&hb, f.data, f.dlc);
    cycles_since_heartbeat_ = 0;
    if (hb.fault != 0) fw_fault_ = true;
  }
}

}  // namespace trunk::sim
