#include "crypto/aes_cmac.hpp"

#include <cstring>

#include "mbedtls/aes.h"
#include "mbedtls/platform_util.h"

namespace trunk::fw::crypto {
namespace {

constexpr size_t kBlock = 16;
constexpr uint8_t kRb = 0x87;  // the constant of the subkey doubling for 128-bit blocks (SP 800-38B)

// out = in · x in GF(2^128): shift left one bit, reduce by Rb if the top bit fell off.
void gf_double(const uint8_t (&in)[kBlock], uint8_t (&out)[kBlock]) {
  const uint8_t carry = static_cast<uint8_t>(in[0] >> 7);
  for (size_t i = 0; i + 1 < kBlock; ++i) out[i] = static_cast<uint8_t>((in[i] << 1) | (in[i + 1] >> 7));
  out[kBlock - 1] = static_cast<uint8_t>(in[kBlock - 1] << 1);
  // Branch-free: the reduction does not depend on the key's bits by timing.
  out[kBlock - 1] ^= static_cast<uint8_t>(kRb & static_cast<uint8_t>(0u - carry));
}

}  // namespace

bool aes_cmac(const AesKey& key, const uint8_t* message, size_t length, uint8_t (&mac)[kCmacBytes]) {
  mbedtls_aes_context aes;
  mbedtls_aes_init(&aes);
  uint8_t l[kBlock] = {};
  uint8_t k1[kBlock];
  uint8_t k2[kBlock];
  uint8_t x[kBlock] = {};
  uint8_t last[kBlock];
  bool ok = mbedtls_aes_setkey_enc(&aes, key.data(), 128) == 0 && mbedtls_aes_crypt_ecb(&aes, MBEDTLS_AES_ENCRYPT, l, l) == 0;
  if (ok) {
    gf_double(l, k1);
    gf_double(k1, k2);
    // n blocks; the last is complete (xor K1) or padded with 10...0 (xor K2). An empty message is one
    // padded block.
    const size_t n = length == 0 ? 1 : (length + kBlock - 1) / kBlock;
    const size_t tail = length - (n - 1) * kBlock;  // 0..16 bytes in the last block
    for (size_t b = 0; ok && b + 1 < n; ++b) {
      for (size_t i = 0; i < kBlock; ++i) x[i] ^= message[b * kBlock + i];
      ok = mbedtls_aes_crypt_ecb(&aes, MBEDTLS_AES_ENCRYPT, x, x) == 0;
    }
    if (tail == kBlock) {
      for (size_t i = 0; i < kBlock; ++i) last[i] = static_cast<uint8_t>(message[(n - 1) * kBlock + i] ^ k1[i]);
    } else {
      std::memset(last, 0, sizeof last);
      if (tail > 0) std::memcpy(last, message + (n - 1) * kBlock, tail);
      last[tail] = 0x80;
      for (size_t i = 0; i < kBlock; ++i) last[i] ^= k2[i];
    }
    for (size_t i = 0; i < kBlock; ++i) x[i] ^= last[i];
    ok = ok && mbedtls_aes_crypt_ecb(&aes, MBEDTLS_AES_ENCRYPT, x, mac) == 0;
  }
  if (!ok) std::memset(mac, 0, sizeof mac);
  mbedtls_platform_zeroize(l, sizeof l);
  mbedtls_platform_zeroize(k1, sizeof k1);
  mbedtls_platform_zeroize(k2, sizeof k2);
  mbedtls_platform_zeroize(x, sizeof x);
  mbedtls_platform_zeroize(last, sizeof last);
  mbedtls_aes_free(&aes);
  return ok;
}

bool constant_time_equal(const uint8_t* a, const uint8_t* b, size_t n) {
  volatile uint8_t diff = 0;
  for (size_t i = 0; i < n; ++i) diff = static_cast<uint8_t>(diff | (a[i] ^ b[i]));
  return diff == 0;
}

}  // namespace trunk::fw::crypto
