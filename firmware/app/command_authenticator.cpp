#include "app/command_authenticator.hpp"

#include <cstring>

namespace trunk::fw {
namespace {

constexpr uint16_t kHostCmdId = 0x0A0;  // HOST_CMD's frame id, the first two bytes of the MAC input

bool all_bytes(const crypto::AesKey& key, uint8_t value) {
  for (uint8_t b : key) {
    if (b != value) return false;
  }
  return true;
}

}  // namespace

bool CommandAuthenticator::config_valid(const Config& c) {
  return !all_bytes(c.key, 0x00) && !all_bytes(c.key, 0xFF) && c.max_failures > 0 && c.lockout_cycles > 0;
}

CommandAuthenticator::CommandAuthenticator(const Config& c)
    : key_(c.key), max_failures_(c.max_failures), lockout_cycles_(c.lockout_cycles),
      test_key_(crypto::constant_time_equal(c.key.data(), kTestKey.data(), kTestKey.size())) {
}

void CommandAuthenticator::mac_input(const uint8_t (&host_cmd)[8], uint32_t nonce, uint32_t freshness,
                                     uint8_t (&out)[kMacInputBytes]) {
  out[0] = static_cast<uint8_t>(kHostCmdId >> 8);
  out[1] = static_cast<uint8_t>(kHostCmdId & 0xFFu);
  std::memcpy(out + 2, host_cmd, 8);
  for (int i = 0; i < 4; ++i) out[10 + i] = static_cast<uint8_t>(nonce >> (24 - 8 * i));
  for (int i = 0; i < 3; ++i) out[14 + i] = static_cast<uint8_t>(freshness >> (16 - 8 * i));
}

bool CommandAuthenticator::sign(const crypto::AesKey& key, const uint8_t (&host_cmd)[8], uint32_t nonce,
                                uint32_t freshness, uint8_t (&host_auth)[8]) {
  uint8_t input[kMacInputBytes];
  mac_input(host_cmd, nonce, freshness, input);
  uint8_t tag[crypto::kCmacBytes];
  const bool ok = crypto::aes_cmac(key, input, sizeof input, tag);
  // HOST_AUTH: Freshness in bits 0..23 (little endian, the DBC's), then MAC bytes 0..4 in bytes 3..7.
  host_auth[0] = static_cast<uint8_t>(freshness);
  host_auth[1] = static_cast<uint8_t>(freshness >> 8);
  host_auth[2] = static_cast<uint8_t>(freshness >> 16);
  for (size_t i = 0; i < kMacBytes; ++i) host_auth[3 + i] = tag[i];
  return ok;
}

void CommandAuthenticator::fail(uint64_t cycle) {
  ++rejected_;
  if (++failures_in_a_row_ >= max_failures_) {
    locked_out_ = true;
    lockout_until_ = cycle + lockout_cycles_;
    failures_in_a_row_ = 0;
  }
}

CommandAuthenticator::Verdict CommandAuthenticator::verify(const uint8_t (&host_cmd)[8], const uint8_t (&host_auth)[8],
                                                           uint64_t cycle) {
  if (locked_out(cycle)) {
    ++rejected_;
    return Verdict::LockedOut;
  }
  locked_out_ = false;
  const uint32_t freshness = static_cast<uint32_t>(host_auth[0]) | (static_cast<uint32_t>(host_auth[1]) << 8) |
                             (static_cast<uint32_t>(host_auth[2]) << 16);
  if (freshness <= last_freshness_) {
    fail(cycle);
    return Verdict::Stale;
  }
  uint8_t input[kMacInputBytes];
  mac_input(host_cmd, nonce_, freshness, input);
  uint8_t tag[crypto::kCmacBytes];
  const bool computed = crypto::aes_cmac(key_, input, sizeof input, tag);
  if (!computed || !crypto::constant_time_equal(tag, host_auth + 3, kMacBytes)) {
    fail(cycle);
    return Verdict::Failed;
  }
  last_freshness_ = freshness;
  failures_in_a_row_ = 0;
  return Verdict::Ok;
}

}  // namespace trunk::fw
