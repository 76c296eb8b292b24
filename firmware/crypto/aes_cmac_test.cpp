// AES-128-CMAC against RFC 4493's examples (typed in from the RFC) and against the host's library for every
// message length 0..64 (can_protocol/auth_vectors.json, written by make_auth_vectors.py with `cryptography`).
#include "crypto/aes_cmac.hpp"

#include <gtest/gtest.h>

#include <fstream>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

namespace trunk::fw::crypto {
namespace {

std::vector<uint8_t> hex(const std::string& s) {
  std::vector<uint8_t> out;
  for (size_t i = 0; i + 1 < s.size(); i += 2) out.push_back(static_cast<uint8_t>(std::stoul(s.substr(i, 2), nullptr, 16)));
  return out;
}

std::string hex(const uint8_t* p, size_t n) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  for (size_t i = 0; i < n; ++i) {
    s += digits[p[i] >> 4];
    s += digits[p[i] & 15];
  }
  return s;
}

std::string mac_hex(const std::string& key_hex, const std::vector<uint8_t>& msg) {
  AesKey key{};
  const std::vector<uint8_t> k = hex(key_hex);
  std::copy(k.begin(), k.end(), key.begin());
  uint8_t mac[kCmacBytes];
  EXPECT_TRUE(aes_cmac(key, msg.data(), msg.size(), mac));
  return hex(mac, sizeof mac);
}

TEST(AesCmac, Rfc4493Examples) {
  const std::string key = "2b7e151628aed2a6abf7158809cf4f3c";
  const std::vector<uint8_t> m = hex(
      "6bc1bee22e409f96e93d7e117393172aae2d8a571e03ac9c9eb76fac45af8e51"
      "30c81c46a35ce411e5fbc1191a0a52eff69f2445df4f9b17ad2b417be66c3710");
  EXPECT_EQ(mac_hex(key, {}), "bb1d6929e95937287fa37d129b756746");
  EXPECT_EQ(mac_hex(key, {m.begin(), m.begin() + 16}), "070a16b46b4d4144f79bdd9dd04a287c");
  EXPECT_EQ(mac_hex(key, {m.begin(), m.begin() + 40}), "dfa66747de9ae63030ca32611497c827");
  EXPECT_EQ(mac_hex(key, m), "51f0bebf7e3b9d92fc49741779363cfe");
}

TEST(AesCmac, EqualsTheHostLibraryAtEveryLengthUpTo64) {
  std::ifstream in(TRUNK_AUTH_VECTORS);
  ASSERT_TRUE(in) << TRUNK_AUTH_VECTORS;
  const nlohmann::json doc = nlohmann::json::parse(in);
  size_t checked = 0;
  std::vector<bool> lengths(65, false);
  for (const auto& v : doc.at("cmac")) {
    const std::vector<uint8_t> msg = hex(v.at("msg").get<std::string>());
    EXPECT_EQ(mac_hex(v.at("key"), msg), v.at("mac").get<std::string>()) << "length " << msg.size();
    if (msg.size() < lengths.size()) lengths[msg.size()] = true;
    ++checked;
  }
  EXPECT_GE(checked, 69u);
  for (size_t n = 0; n < lengths.size(); ++n) EXPECT_TRUE(lengths[n]) << "no vector of length " << n;
}

TEST(AesCmac, AnyFlippedBitOfKeyOrMessageChangesTheTag) {
  AesKey key = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16};
  uint8_t msg[17] = {0x00, 0xA0, 1, 2, 3, 4, 5, 6, 7, 8, 0xDE, 0xAD, 0xBE, 0xEF, 0, 0, 1};
  uint8_t ref[kCmacBytes], mac[kCmacBytes];
  ASSERT_TRUE(aes_cmac(key, msg, sizeof msg, ref));
  for (size_t bit = 0; bit < 8 * sizeof msg; ++bit) {
    msg[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
    ASSERT_TRUE(aes_cmac(key, msg, sizeof msg, mac));
    EXPECT_FALSE(constant_time_equal(ref, mac, sizeof mac)) << "message bit " << bit;
    msg[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
  }
  for (size_t bit = 0; bit < 8 * key.size(); ++bit) {
    key[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
    ASSERT_TRUE(aes_cmac(key, msg, sizeof msg, mac));
    EXPECT_FALSE(constant_time_equal(ref, mac, sizeof mac)) << "key bit " << bit;
    key[bit / 8] ^= static_cast<uint8_t>(1u << (bit % 8));
  }
}

TEST(ConstantTimeEqual, ComparesEveryByte) {
  const uint8_t a[5] = {1, 2, 3, 4, 5};
  uint8_t b[5] = {1, 2, 3, 4, 5};
  EXPECT_TRUE(constant_time_equal(a, b, 5));
  EXPECT_TRUE(constant_time_equal(a, b, 0));
  for (size_t i = 0; i < 5; ++i) {
    b[i] ^= 0x80;
    EXPECT_FALSE(constant_time_equal(a, b, 5)) << i;
    b[i] ^= 0x80;
  }
}

}  // namespace
}  // namespace trunk::fw::crypto
