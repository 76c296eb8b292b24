#include "sha256.hpp"

#include <gtest/gtest.h>

#include <string>

namespace trunk::sim {
namespace {

std::string sha_of(const std::string& s) {
  Sha256 h;
  h.update(s.data(), s.size());
  return h.hex_digest();
}

// Published vectors: FIPS 180-2 appendix B ("abc", the 448-bit two-block message, a million 'a'), and the
// empty message (NIST CSRC examples).
TEST(Sha256, EmptyMessage) {
  EXPECT_EQ(sha_of(""), "e3b0c44298fc1c149afbf4c8996fb92427ae41e4649b934ca495991b7852b855");
}

TEST(Sha256, Abc) {
  EXPECT_EQ(sha_of("abc"), "ba7816bf8f01cfea414140de5dae2223b00361a396177a9cb410ff61f20015ad");
}

TEST(Sha256, TwoBlockMessage) {
  EXPECT_EQ(sha_of("abcdbcdecdefdefgefghfghighijhijkijkljklmklmnlmnomnopnopq"),
            "248d6a61d20638b8e5c026930c3e6039a33ce45964ff2167f6ecedd419db06c1");
}

TEST(Sha256, MillionAsFedInOddChunks) {
  Sha256 h;
  const std::string chunk(997, 'a');
  size_t fed = 0;
  while (fed + chunk.size() <= 1000000) {
    h.update(chunk.data(), chunk.size());
    fed += chunk.size();
  }
  const std::string rest(1000000 - fed, 'a');
  h.update(rest.data(), rest.size());
  EXPECT_EQ(h.hex_digest(), "cdc76e5c9914fb9281a1c7e284d73e67f1809a48a497200e046d39ccc7112cd0");
}

TEST(Sha256, DigestDoesNotDisturbTheRunningHash) {
  Sha256 h;
  h.update("ab", 2);
  (void)h.digest();
  h.update("c", 1);
  EXPECT_EQ(h.hex_digest(), sha_of("abc"));
}

TEST(Sha256, CopyForksTheHash) {
  Sha256 a;
  a.update("ab", 2);
  Sha256 b = a;
  a.update("c", 1);
  b.update("d", 1);
  EXPECT_EQ(a.hex_digest(), sha_of("abc"));
  EXPECT_EQ(b.hex_digest(), sha_of("abd"));
}

}  // namespace
}  // namespace trunk::sim
