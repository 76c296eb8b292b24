// Unsigned decimal text without printf (which would bring newlib's heap-using stdio into the image).
#pragma once

#include <cstddef>
#include <cstdint>

namespace trunk::board {

inline constexpr size_t kDecimalTextSize = 21;  // 2^64 - 1 has 20 digits, plus NUL

// Writes v into buf (kDecimalTextSize chars) and returns where its text starts.
inline const char* decimal_text(uint64_t v, char* buf) {
  size_t n = kDecimalTextSize - 1;
  buf[n] = '\0';
  do {
    buf[--n] = static_cast<char>('0' + v % 10u);
    v /= 10u;
  } while (v != 0u);
  return buf + n;
}

}  // namespace trunk::board
