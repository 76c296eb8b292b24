// The verification of authenticated host commands (SecOC style; the protocol: can_protocol/README.md,
// "Authenticated commands and arming"). A HOST_CMD's 8 bytes and the HOST_AUTH after it are verified against
// the freshness value (this boot's random nonce, and a counter that must exceed the last accepted one) and a
// 40-bit truncated AES-128-CMAC under the robot's key. Failures are counted; `max_failures` in a row lock
// authenticated commands out for `lockout_cycles` (frames are then refused unverified). Pure, no heap.
#pragma once

#include <cstddef>
#include <cstdint>

#include "crypto/aes_cmac.hpp"

namespace trunk::fw {

// The published test key of SIL, HIL and PIL (RFC 4493's example key; trunk_can_protocol.secoc.TEST_KEY).
inline constexpr crypto::AesKey kTestKey = {0x2b, 0x7e, 0x15, 0x16, 0x28, 0xae, 0xd2, 0xa6,
                                             0xab, 0xf7, 0x15, 0x88, 0x09, 0xcf, 0x4f, 0x3c};

class CommandAuthenticator {
 public:
  static constexpr size_t kMacBytes = 5;          // HOST_AUTH.Mac: 40 bits
  static constexpr uint32_t kFreshnessMax = 0xFFFFFFu;  // HOST_AUTH.Freshness: 24 bits
  static constexpr size_t kMacInputBytes = 2 + 8 + 4 + 3;  // HOST_CMD id, its bytes, nonce, counter

  struct Config {
    crypto::AesKey key = kTestKey;
    uint32_t max_failures = 3;       // in a row, then the lockout
    uint32_t lockout_cycles = 1000;  // 1 s at 1 kHz
  };
  // A key of all 0x00 or all 0xFF (an erased or never written flash page) is no key; both counts > 0.
  static bool config_valid(const Config& config);

  enum class Verdict : uint8_t { Ok, Failed, Stale, LockedOut };

  explicit CommandAuthenticator(const Config& config);

  void set_boot_nonce(uint32_t nonce) { nonce_ = nonce; }
  uint32_t boot_nonce() const { return nonce_; }

  // host_cmd: the HOST_CMD frame's 8 bytes; host_auth: the HOST_AUTH frame's 8 bytes. Ok consumes the
  // counter; the others count as a failure (LockedOut is not verified and does not count towards a lockout).
  Verdict verify(const uint8_t (&host_cmd)[8], const uint8_t (&host_auth)[8], uint64_t cycle);
  // A HOST_AUTH without a command waiting, or a command whose HOST_AUTH never came: counted, no failure.
  void note_missing() { ++rejected_; }

  uint32_t last_freshness() const { return last_freshness_; }
  bool locked_out(uint64_t cycle) const { return locked_out_ && cycle < lockout_until_; }
  uint32_t rejected() const { return rejected_; }  // every frame refused: failed, stale, locked out, missing
  bool uses_test_key() const { return test_key_; }

  // The MAC input, and HOST_AUTH's bytes as a host makes them: one place for the wire layout, for the
  // C++ hosts (sim/sil/host_authenticator) and the tests. false only if the AES key schedule fails.
  static void mac_input(const uint8_t (&host_cmd)[8], uint32_t nonce, uint32_t freshness,
                        uint8_t (&out)[kMacInputBytes]);
  static bool sign(const crypto::AesKey& key, const uint8_t (&host_cmd)[8], uint32_t nonce, uint32_t freshness,
                   uint8_t (&host_auth)[8]);

 private:
  void fail(uint64_t cycle);

  crypto::AesKey key_;
  uint32_t max_failures_;
  uint32_t lockout_cycles_;
  bool test_key_;
  uint32_t nonce_ = 0;
  uint32_t last_freshness_ = 0;  // 0: none accepted this boot (a counter of 0 is never accepted)
  uint32_t failures_in_a_row_ = 0;
  bool locked_out_ = false;
  uint64_t lockout_until_ = 0;
  uint32_t rejected_ = 0;
};

}  // namespace trunk::fw
