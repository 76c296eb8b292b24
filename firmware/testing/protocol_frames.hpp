// The robot's and the host's frames as the protocol defines them, written with the generated codec (not
// the node's code), for everything that checks the firmware node from outside: the unit tests' FakeRobot,
// the node's fuzzer and the target tests. No test framework, no heap: it builds for the M4F too.
#pragma once

#include <cstddef>
#include <cstdint>

#include "app/command_authenticator.hpp"
#include "crypto/aes_cmac.hpp"
#include "e2e/e2e.hpp"
#include "hal/can_frame.hpp"
#include "trunk_can.h"
#include "trunk_can_meta.hpp"

namespace trunk::fw::testing {

// A frame of message m: its identifier and DLC, the payload zero.
inline CanFrame frame_of(const can::MessageMeta& m) {
  CanFrame f;
  f.id = m.frame_id;
  f.dlc = m.dlc;
  return f;
}

// Message m packed by its generated codec function.
template <class Message>
CanFrame packed_frame(const can::MessageMeta& m, int (*pack)(uint8_t*, const Message*, size_t), const Message& msg) {
  CanFrame f = frame_of(m);
  pack(f.data, &msg, sizeof f.data);
  return f;
}

inline CanFrame sync_frame(const trunk_can_sync_t& s) { return packed_frame(can::meta::kSync, trunk_can_sync_pack, s); }
inline CanFrame hip_fb_frame(const trunk_can_hip_fb_t& h) {
  return packed_frame(can::meta::kHipFb, trunk_can_hip_fb_pack, h);
}
inline CanFrame posture_1_frame(const trunk_can_posture_1_t& p) {
  return packed_frame(can::meta::kPosture1, trunk_can_posture_1_pack, p);
}

// WINCH_FB and HOST_CMD carry E2E: protected with their own alive counter.
inline CanFrame winch_fb_frame(const trunk_can_winch_fb_t& w) {
  CanFrame f = packed_frame(can::meta::kWinchFb, trunk_can_winch_fb_pack, w);
  can::e2e_protect(can::meta::kWinchFb.e2e_data_id, f.data, f.dlc, w.alive_counter);
  return f;
}
inline CanFrame host_cmd_frame(const trunk_can_host_cmd_t& c) {
  CanFrame f = packed_frame(can::meta::kHostCmd, trunk_can_host_cmd_pack, c);
  can::e2e_protect(can::meta::kHostCmd.e2e_data_id, f.data, f.dlc, c.alive_counter);
  return f;
}

// The HOST_AUTH a host sends after `cmd` (can_protocol/README.md): freshness, then the truncated MAC.
inline CanFrame host_auth_frame(const CanFrame& cmd, const crypto::AesKey& key, uint32_t nonce, uint32_t freshness) {
  uint8_t bytes[8];
  for (size_t i = 0; i < 8; ++i) bytes[i] = cmd.data[i];
  CanFrame f = frame_of(can::meta::kHostAuth);
  CommandAuthenticator::sign(key, bytes, nonce, freshness, f.data);
  return f;
}

}  // namespace trunk::fw::testing
