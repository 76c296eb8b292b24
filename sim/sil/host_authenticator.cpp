#include "sil/host_authenticator.hpp"

#include "app/command_authenticator.hpp"
#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace trunk::sim {

void HostAuthenticator::observe(const fw::CanFrame& f) {
  if (f.id != can::meta::kFwAuth.frame_id || f.dlc != can::meta::kFwAuth.dlc) return;
  trunk_can_fw_auth_t a{};
  trunk_can_fw_auth_unpack(&a, f.data, f.dlc);
  if (!heard_ || a.boot_nonce != nonce_) {
    nonce_ = a.boot_nonce;
    counter_ = a.freshness;
  } else if (a.freshness > counter_) {
    counter_ = a.freshness;
  }
  heard_ = true;
}

bool HostAuthenticator::sign(const fw::CanFrame& host_cmd, fw::CanFrame& host_auth) {
  if (!heard_ || counter_ >= fw::CommandAuthenticator::kFreshnessMax) return false;
  uint8_t cmd[8];
  for (size_t i = 0; i < 8; ++i) cmd[i] = host_cmd.data[i];
  host_auth = fw::CanFrame{};
  host_auth.id = can::meta::kHostAuth.frame_id;
  host_auth.dlc = can::meta::kHostAuth.dlc;
  return fw::CommandAuthenticator::sign(key_, cmd, nonce_, ++counter_, host_auth.data);
}

}  // namespace trunk::sim
