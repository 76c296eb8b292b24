#include "sha256.hpp"

#include <openssl/evp.h>

#include <stdexcept>

namespace trunk::sim {

namespace {

EVP_MD_CTX* new_context() {
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  if (ctx == nullptr) throw std::runtime_error("SHA-256: EVP_MD_CTX_new failed");
  return ctx;
}

}  // namespace

void Sha256::FreeContext::operator()(evp_md_ctx_st* ctx) const { EVP_MD_CTX_free(ctx); }

Sha256::Sha256() : ctx_(new_context()) {
  if (EVP_DigestInit_ex(ctx_.get(), EVP_sha256(), nullptr) != 1) throw std::runtime_error("SHA-256: init failed");
}

Sha256::Sha256(const Sha256& other) : ctx_(new_context()) {
  if (EVP_MD_CTX_copy_ex(ctx_.get(), other.ctx_.get()) != 1) throw std::runtime_error("SHA-256: copy failed");
}

Sha256& Sha256::operator=(const Sha256& other) {
  if (this != &other) *this = Sha256(other);
  return *this;
}

void Sha256::update(const void* data, size_t n_bytes) {
  if (EVP_DigestUpdate(ctx_.get(), data, n_bytes) != 1) throw std::runtime_error("SHA-256: update failed");
}

Sha256::Digest Sha256::digest() const {
  Sha256 finishing(*this);  // EVP_DigestFinal_ex ends a context: finish a copy
  Digest d{};
  unsigned int n = 0;
  if (EVP_DigestFinal_ex(finishing.ctx_.get(), d.data(), &n) != 1 || n != d.size()) {
    throw std::runtime_error("SHA-256: final failed");
  }
  return d;
}

std::string Sha256::hex_digest() const { return to_hex(digest()); }

std::string Sha256::to_hex(const Digest& d) {
  static const char* digits = "0123456789abcdef";
  std::string s;
  s.reserve(2 * d.size());
  for (uint8_t b : d) {
    s.push_back(digits[b >> 4]);
    s.push_back(digits[b & 0xF]);
  }
  return s;
}

}  // namespace trunk::sim
