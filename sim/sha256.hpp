// SHA-256 (FIPS 180-4), incremental. Small and dependency-free so that the twin's trajectory hash is the
// same wherever the twin is built. The context is a plain value: copying it forks the hash (used when a
// settled twin is cloned to start many runs).
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <string>

namespace trunk::sim {

class Sha256 {
 public:
  using Digest = std::array<uint8_t, 32>;

  Sha256() { reset(); }
  void reset();
  void update(const void* data, size_t n_bytes);
  // Digest of everything given so far; the context itself is left unchanged (more updates may follow).
  Digest digest() const;
  std::string hex_digest() const;
  uint64_t bytes_hashed() const { return length_bytes_; }

  static std::string to_hex(const Digest& d);

 private:
  void compress(const uint8_t block[64]);

  std::array<uint32_t, 8> h_{};
  std::array<uint8_t, 64> buffer_{};
  size_t buffer_len_ = 0;
  uint64_t length_bytes_ = 0;
};

}  // namespace trunk::sim
