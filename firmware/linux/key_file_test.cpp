#include "linux/key_file.hpp"

#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstdio>
#include <fstream>
#include <string>

namespace trunk::fw {
namespace {

std::string write_file(const std::string& name, const std::string& text, mode_t mode) {
  const std::string path = ::testing::TempDir() + name;
  std::ofstream(path) << text;
  ::chmod(path.c_str(), mode);
  return path;
}

TEST(KeyFile, ReadsOneLineOf32HexDigitsFromAnOwnerOnlyFile) {
  const std::string path = write_file("key_ok", "2B7E151628aed2a6abf7158809cf4f3c\n", 0600);
  crypto::AesKey key{};
  std::string error;
  ASSERT_TRUE(read_key_file(path, key, error)) << error;
  EXPECT_EQ(key[0], 0x2B);
  EXPECT_EQ(key[15], 0x3C);
}

TEST(KeyFile, RefusesAFileOthersCanReadWithTheFix) {
  const std::string path = write_file("key_open", "2b7e151628aed2a6abf7158809cf4f3c\n", 0644);
  crypto::AesKey key{};
  std::string error;
  EXPECT_FALSE(read_key_file(path, key, error));
  EXPECT_NE(error.find("mode 0644"), std::string::npos) << error;
  EXPECT_NE(error.find("chmod 600 " + path), std::string::npos) << error;
  EXPECT_EQ(error.find("2b7e"), std::string::npos);  // never the key itself
}

TEST(KeyFile, RefusesMalformedOrMissingFiles) {
  crypto::AesKey key{};
  std::string error;
  for (const char* text : {"", "2b7e", "2b7e151628aed2a6abf7158809cf4f3c00", "zz7e151628aed2a6abf7158809cf4f3c"}) {
    const std::string path = write_file("key_bad", text, 0600);
    EXPECT_FALSE(read_key_file(path, key, error)) << text;
    EXPECT_NE(error.find("32 hex digits"), std::string::npos) << error;
  }
  EXPECT_FALSE(read_key_file(::testing::TempDir() + "no_such_key", key, error));
  EXPECT_NE(error.find("keygen"), std::string::npos) << error;
}

TEST(BootNonce, TheOsGivesDifferentNonces) {
  uint32_t a = 0, b = 0, c = 0;
  ASSERT_TRUE(os_boot_nonce(a) && os_boot_nonce(b) && os_boot_nonce(c));
  EXPECT_FALSE(a == b && b == c);  // 2^-64 to fail by chance
}

}  // namespace
}  // namespace trunk::fw
