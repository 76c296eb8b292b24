#include "sil/host_command.hpp"

#include <cmath>
#include <cstring>

#include "e2e/e2e.hpp"
#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace trunk::sim {

bool make_host_command(const HostCommandArgs& args, uint8_t alive_counter, fw::CanFrame& out) {
  trunk_can_host_cmd_t msg{};
  msg.command = static_cast<uint8_t>(args.command);
  if (args.command == HostCommand::Start) {
    const auto k_low = static_cast<float>(args.k_low_Nm_rad);
    const auto ts = static_cast<float>(args.ts_s);
    const auto k_high = static_cast<float>(args.k_high_Nm_rad);
    if (!trunk_can_host_cmd_k_low_is_in_phys_range(k_low) || !trunk_can_host_cmd_ts_is_in_phys_range(ts) ||
        !trunk_can_host_cmd_k_high_is_in_phys_range(k_high)) {
      return false;  // also catches NaN: every comparison with NaN is false
    }
    msg.k_low = trunk_can_host_cmd_k_low_encode(k_low);
    msg.ts = trunk_can_host_cmd_ts_encode(ts);
    msg.k_high = trunk_can_host_cmd_k_high_encode(k_high);
  }
  fw::CanFrame f{};
  f.id = can::meta::kHostCmd.frame_id;
  f.dlc = can::meta::kHostCmd.dlc;
  if (trunk_can_host_cmd_pack(f.data, &msg, sizeof f.data) != f.dlc) return false;
  if (!can::e2e_protect(can::meta::kHostCmd.e2e_data_id, f.data, f.dlc, alive_counter)) return false;
  out = f;
  return true;
}

}  // namespace trunk::sim
