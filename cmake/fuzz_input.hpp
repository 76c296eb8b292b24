// A fuzz input read as a stream of values: every read past the end gives 0, so any byte string is
// a valid program for a fuzz target (libFuzzer's FuzzedDataProvider, without its clang-only header,
// so the same targets also build with gcc for the corpus replay).
#pragma once

#include <cstddef>
#include <cstdint>

namespace trunk::fuzz {

class FuzzInput {
 public:
  FuzzInput(const uint8_t* data, size_t size) : data_(data), size_(size) {}
  bool empty() const { return pos_ >= size_; }
  uint8_t u8() { return pos_ < size_ ? data_[pos_++] : 0; }
  uint16_t u16() { return static_cast<uint16_t>(u8() | (u8() << 8)); }
  uint32_t u32() { return static_cast<uint32_t>(u16()) | (static_cast<uint32_t>(u16()) << 16); }
  // A value in [lo, hi] (hi >= lo).
  uint32_t range(uint32_t lo, uint32_t hi) { return lo + u32() % (hi - lo + 1u); }

 private:
  const uint8_t* data_;
  size_t size_;
  size_t pos_ = 0;
};

}  // namespace trunk::fuzz
