// SHA-256 (FIPS 180-4), incremental, from OpenSSL's libcrypto (EVP interface). The context is a value:
// copying it forks the hash (used when a settled twin is cloned to start many runs). libcrypto's
// failures (out of memory) are std::runtime_error.
#pragma once

#include <array>
#include <cstddef>
#include <cstdint>
#include <memory>
#include <string>

struct evp_md_ctx_st;  // OpenSSL's EVP_MD_CTX, kept out of this header

namespace trunk::sim {

class Sha256 {
 public:
  using Digest = std::array<uint8_t, 32>;

  Sha256();
  Sha256(const Sha256& other);
  Sha256& operator=(const Sha256& other);
  Sha256(Sha256&&) noexcept = default;
  Sha256& operator=(Sha256&&) noexcept = default;
  ~Sha256() = default;

  void update(const void* data, size_t n_bytes);
  // Digest of everything given so far; the context itself is left unchanged (more updates may follow).
  Digest digest() const;
  std::string hex_digest() const;

  static std::string to_hex(const Digest& d);

 private:
  struct FreeContext {
    void operator()(evp_md_ctx_st* ctx) const;
  };
  std::unique_ptr<evp_md_ctx_st, FreeContext> ctx_;
};

}  // namespace trunk::sim
