// The C++ hosts' side of the authenticated commands (SIL, the sweeps, PIL): hears FW_AUTH for the
// firmware's boot nonce and last accepted counter, and signs a HOST_CMD with the HOST_AUTH that follows it
// (the protocol: can_protocol/README.md; the Python host's twin: trunk_can_protocol.secoc). Resynchronises
// from every FW_AUTH, so a firmware's reboot or another host's commands never lock it out.
#pragma once

#include <cstdint>

#include "crypto/aes_cmac.hpp"
#include "hal/can_frame.hpp"

namespace trunk::sim {

class HostAuthenticator {
 public:
  explicit HostAuthenticator(const fw::crypto::AesKey& key) : key_(key) {}

  // Takes FW_AUTH frames; ignores every other frame.
  void observe(const fw::CanFrame& frame);
  bool heard_firmware() const { return heard_; }
  uint32_t boot_nonce() const { return nonce_; }

  // The HOST_AUTH for `host_cmd` with the next counter; false (nothing sent) before any FW_AUTH.
  bool sign(const fw::CanFrame& host_cmd, fw::CanFrame& host_auth);

 private:
  fw::crypto::AesKey key_;
  bool heard_ = false;
  uint32_t nonce_ = 0;
  uint32_t counter_ = 0;
};

}  // namespace trunk::sim
