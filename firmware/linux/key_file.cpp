#include "linux/key_file.hpp"

#include <sys/random.h>
#include <sys/stat.h>

#include <cctype>
#include <cstdio>
#include <fstream>
#include <sstream>

namespace trunk::fw {

bool read_key_file(const std::string& path, crypto::AesKey& key, std::string& error) {
  struct stat st {};
  if (::stat(path.c_str(), &st) != 0) {
    error = "cannot read the key file " + path + " (make one with ./trunk keygen)";
    return false;
  }
  if ((st.st_mode & 077) != 0) {
    char mode[8];
    std::snprintf(mode, sizeof mode, "%04o", static_cast<unsigned>(st.st_mode & 07777));
    error = "the key file " + path + " is readable by others (mode " + mode + "): chmod 600 " + path;
    return false;
  }
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  if (!in) {
    error = "cannot read the key file " + path;
    return false;
  }
  std::string hex;
  for (char c : text.str()) {
    if (!std::isspace(static_cast<unsigned char>(c))) hex += c;
  }
  if (hex.size() != 2 * key.size() || hex.find_first_not_of("0123456789abcdefABCDEF") != std::string::npos) {
    error = "the key file " + path + " does not hold one line of 32 hex digits (a 128-bit key; ./trunk keygen)";
    return false;
  }
  for (size_t i = 0; i < key.size(); ++i) key[i] = static_cast<uint8_t>(std::stoul(hex.substr(2 * i, 2), nullptr, 16));
  return true;
}

bool os_boot_nonce(uint32_t& nonce) {
  return ::getrandom(&nonce, sizeof nonce, 0) == static_cast<ssize_t>(sizeof nonce);
}

}  // namespace trunk::fw
