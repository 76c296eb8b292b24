// AES-128-CMAC (NIST SP 800-38B, RFC 4493) on mbedTLS's AES block cipher, and a constant-time compare.
// No heap, no exceptions; the AES context and the subkeys live on the stack and are wiped on return.
// Checked against RFC 4493's examples and, for every message length 0..64, against the host's library
// (can_protocol/auth_vectors.json, written with Python's `cryptography`).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>

namespace trunk::fw::crypto {

inline constexpr size_t kAesKeyBytes = 16;
inline constexpr size_t kCmacBytes = 16;
using AesKey = std::array<uint8_t, kAesKeyBytes>;

// The full tag of `message` (length bytes, may be 0) under `key`. Returns false only if the AES key
// schedule fails (it does not for a 128-bit key); `mac` is then all zero.
bool aes_cmac(const AesKey& key, const uint8_t* message, size_t length, uint8_t (&mac)[kCmacBytes]);

// a[0..n) == b[0..n) in time that does not depend on where they differ (a MAC check must not tell a
// forger how many leading bytes were right).
bool constant_time_equal(const uint8_t* a, const uint8_t* b, size_t n);

}  // namespace trunk::fw::crypto
