// The robot's key for trunk-fw on Linux: a file of one line of 32 hex digits (`./trunk keygen` writes it),
// readable by its owner alone, as ssh and the host tools ask of a private key. What the target keeps in its
// key page (firmware/arm, .robot_key) trunk-fw reads from here; the key is never printed.
#pragma once

#include <string>

#include "crypto/aes_cmac.hpp"

namespace trunk::fw {

// The key from `path`, or false with a one-line reason (with its fix) in `error`.
bool read_key_file(const std::string& path, crypto::AesKey& key, std::string& error);

// A random 32-bit boot nonce from the OS (getrandom); false if it has none to give.
bool os_boot_nonce(uint32_t& nonce);

}  // namespace trunk::fw
