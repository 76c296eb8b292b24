// The verifier against frames made as the host makes them (the MAC input of the protocol, the CMAC of
// crypto/), and against the host library's own HOST_AUTH vectors (can_protocol/auth_vectors.json).
#include "app/command_authenticator.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>

namespace trunk::fw {
namespace {

using Verdict = CommandAuthenticator::Verdict;

constexpr uint8_t kCmd[8] = {0x5A, 0x41, 0xD0, 0x07, 0x96, 0x00, 0x50, 0xC3};

// HOST_AUTH's bytes for `cmd` under `key`, as the host sends them.
void host_auth(const crypto::AesKey& key, const uint8_t (&cmd)[8], uint32_t nonce, uint32_t freshness,
               uint8_t (&out)[8]) {
  uint8_t input[CommandAuthenticator::kMacInputBytes];
  CommandAuthenticator::mac_input(cmd, nonce, freshness, input);
  uint8_t tag[crypto::kCmacBytes];
  ASSERT_TRUE(crypto::aes_cmac(key, input, sizeof input, tag));
  out[0] = static_cast<uint8_t>(freshness);
  out[1] = static_cast<uint8_t>(freshness >> 8);
  out[2] = static_cast<uint8_t>(freshness >> 16);
  for (int i = 0; i < 5; ++i) out[3 + i] = tag[i];
}

CommandAuthenticator make(uint32_t nonce) {
  CommandAuthenticator a{CommandAuthenticator::Config{}};
  a.set_boot_nonce(nonce);
  return a;
}

TEST(CommandAuthenticator, AcceptsTheHostsFrameOnceAndOnlyNewerCountersAfter) {
  CommandAuthenticator a = make(0xCAFE0001u);
  uint8_t auth[8];
  host_auth(kTestKey, kCmd, 0xCAFE0001u, 1, auth);
  EXPECT_EQ(a.verify(kCmd, auth, 0), Verdict::Ok);
  EXPECT_EQ(a.last_freshness(), 1u);
  EXPECT_EQ(a.verify(kCmd, auth, 1), Verdict::Stale);  // the same frame again: a replay
  host_auth(kTestKey, kCmd, 0xCAFE0001u, 7, auth);
  EXPECT_EQ(a.verify(kCmd, auth, 2), Verdict::Ok);     // counters may skip (lost frames)
  host_auth(kTestKey, kCmd, 0xCAFE0001u, 5, auth);
  EXPECT_EQ(a.verify(kCmd, auth, 3), Verdict::Stale);  // an older one, validly signed
  EXPECT_EQ(a.rejected(), 2u);
}

TEST(CommandAuthenticator, RefusesAnotherBootsNonceAWrongKeyAndAnyChangedByte) {
  uint8_t auth[8];
  {
    CommandAuthenticator a = make(2);
    host_auth(kTestKey, kCmd, 1, 1, auth);  // recorded under boot nonce 1
    EXPECT_EQ(a.verify(kCmd, auth, 0), Verdict::Failed);
  }
  {
    CommandAuthenticator a = make(1);
    crypto::AesKey other = kTestKey;
    other[0] ^= 1;
    host_auth(other, kCmd, 1, 1, auth);
    EXPECT_EQ(a.verify(kCmd, auth, 0), Verdict::Failed);
  }
  for (size_t bit = 0; bit < 64; ++bit) {
    CommandAuthenticator a = make(1);
    host_auth(kTestKey, kCmd, 1, 1, auth);
    uint8_t cmd[8];
    std::copy(kCmd, kCmd + 8, cmd);
    cmd[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
    EXPECT_EQ(a.verify(cmd, auth, 0), Verdict::Failed) << "HOST_CMD bit " << bit;
  }
  for (size_t bit = 24; bit < 64; ++bit) {  // the MAC's bits (a changed counter is a changed input too)
    CommandAuthenticator a = make(1);
    host_auth(kTestKey, kCmd, 1, 1, auth);
    auth[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
    EXPECT_EQ(a.verify(kCmd, auth, 0), Verdict::Failed) << "HOST_AUTH bit " << bit;
  }
}

TEST(CommandAuthenticator, ABurstOfFailuresLocksOutThenItVerifiesAgain) {
  CommandAuthenticator::Config c;
  c.max_failures = 3;
  c.lockout_cycles = 1000;
  CommandAuthenticator a(c);
  a.set_boot_nonce(9);
  uint8_t forged[8] = {1, 0, 0, 0, 0, 0, 0, 0};
  uint8_t good[8];
  host_auth(kTestKey, kCmd, 9, 1, good);
  EXPECT_EQ(a.verify(kCmd, forged, 10), Verdict::Failed);
  EXPECT_EQ(a.verify(kCmd, forged, 11), Verdict::Failed);
  EXPECT_FALSE(a.locked_out(11));
  EXPECT_EQ(a.verify(kCmd, forged, 12), Verdict::Failed);
  EXPECT_TRUE(a.locked_out(12));
  EXPECT_EQ(a.verify(kCmd, good, 500), Verdict::LockedOut);  // even a good frame: not verified
  EXPECT_EQ(a.last_freshness(), 0u);
  EXPECT_TRUE(a.locked_out(1011));
  EXPECT_FALSE(a.locked_out(1012));
  EXPECT_EQ(a.verify(kCmd, good, 1012), Verdict::Ok);
  EXPECT_EQ(a.rejected(), 4u);
}

TEST(CommandAuthenticator, AKeyOfAnErasedPageIsNoKey) {
  CommandAuthenticator::Config c;
  EXPECT_TRUE(CommandAuthenticator::config_valid(c));
  c.key.fill(0x00);
  EXPECT_FALSE(CommandAuthenticator::config_valid(c));
  c.key.fill(0xFF);
  EXPECT_FALSE(CommandAuthenticator::config_valid(c));
  c = CommandAuthenticator::Config{};
  c.max_failures = 0;
  EXPECT_FALSE(CommandAuthenticator::config_valid(c));
  EXPECT_TRUE(CommandAuthenticator(CommandAuthenticator::Config{}).uses_test_key());
  c = CommandAuthenticator::Config{};
  c.key[15] ^= 0x01;
  EXPECT_FALSE(CommandAuthenticator(c).uses_test_key());
}

std::string hexs(const uint8_t* p, size_t n) {
  static const char* d = "0123456789abcdef";
  std::string s;
  for (size_t i = 0; i < n; ++i) { s += d[p[i] >> 4]; s += d[p[i] & 15]; }
  return s;
}

TEST(CommandAuthenticator, VerifiesTheHostLibrarysFramesAndBuildsItsMacInput) {
  std::ifstream in(TRUNK_AUTH_VECTORS);
  ASSERT_TRUE(in) << TRUNK_AUTH_VECTORS;
  const nlohmann::json doc = nlohmann::json::parse(in);
  size_t n = 0;
  for (const auto& v : doc.at("host_auth")) {
    auto bytes = [](const std::string& h, uint8_t* out, size_t len) {
      for (size_t i = 0; i < len; ++i) out[i] = static_cast<uint8_t>(std::stoul(h.substr(2 * i, 2), nullptr, 16));
    };
    CommandAuthenticator::Config c;
    bytes(v.at("key"), c.key.data(), 16);
    uint8_t cmd[8], auth[8];
    bytes(v.at("host_cmd"), cmd, 8);
    bytes(v.at("host_auth"), auth, 8);
    const uint32_t nonce = v.at("nonce");
    const uint32_t fresh = v.at("freshness");
    uint8_t input[CommandAuthenticator::kMacInputBytes];
    CommandAuthenticator::mac_input(cmd, nonce, fresh, input);
    EXPECT_EQ(hexs(input, sizeof input), v.at("mac_input").get<std::string>());
    CommandAuthenticator a(c);
    a.set_boot_nonce(nonce);
    EXPECT_EQ(a.verify(cmd, auth, 0), Verdict::Ok) << v.dump();
    ++n;
  }
  EXPECT_GE(n, 24u);
}

}  // namespace
}  // namespace trunk::fw
