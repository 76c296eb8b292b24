// The STM32F4's true random number generator (reference manual RM0090, section 24), for the boot nonce
// on the physical board. Not compiled for the emulated board (QEMU's mps2-an386 has no RNG; board.hpp).
#pragma once

#include <cstdint>

namespace trunk::board::stm32f4 {

struct RngRegs {
  volatile uint32_t cr, sr, dr;
};
inline RngRegs& rng() { return *reinterpret_cast<RngRegs*>(0x50060800u); }
inline volatile uint32_t& rcc_ahb2enr() { return *reinterpret_cast<volatile uint32_t*>(0x40023834u); }
inline constexpr uint32_t kRccAhb2RngEn = 1u << 6;
inline constexpr uint32_t kRngCrEnable = 1u << 2;
inline constexpr uint32_t kRngSrDataReady = 1u << 0, kRngSrClockError = 1u << 1, kRngSrSeedError = 1u << 2;

// A 32-bit random word, or false after `tries` polls without one (the RNG's clock or seed failed: the
// caller does not arm — no nonce, no authenticated command this boot).
inline bool random_word(uint32_t& out, uint32_t tries = 100000u) {
  rcc_ahb2enr() |= kRccAhb2RngEn;
  rng().cr |= kRngCrEnable;
  for (uint32_t i = 0; i < tries; ++i) {
    const uint32_t sr = rng().sr;
    if ((sr & (kRngSrClockError | kRngSrSeedError)) != 0u) return false;
    if ((sr & kRngSrDataReady) != 0u) {
      out = rng().dr;  // RM0090: discard a word equal to the previous one (FIPS continuous test) —
      return true;     // one word per boot, so there is no previous one here
    }
  }
  return false;
}

}  // namespace trunk::board::stm32f4
