// Board support for the emulated target: Arm's MPS2 with the AN386 image (Cortex-M4 with FPU, as QEMU's
// `-M mps2-an386` emulates it): the core's SysTick, the first CMSDK APB UART, and Arm semihosting
// (printing and the exit code reach the host when QEMU runs with -semihosting-config enable=on).
// On the physical board the same roles are played by SysTick, the CAN peripheral and a debug probe.
#pragma once

#include <cstdint>

namespace trunk::board {

// ---- SysTick, free running at the core clock (the AN386 image's 25 MHz) ----
inline constexpr uint32_t kSysTickMax = 0x00FFFFFFu;  // 24-bit down-counter
inline constexpr uint32_t kCoreClock_Hz = 25000000u;
// Under QEMU's `-icount shift=0` one instruction takes 1 ns of emulated time, so one SysTick count
// (40 ns at 25 MHz) is 40 instructions; target_test.cpp checks this against a block of NOPs.
inline constexpr uint32_t kInstructionsPerSysTick = 1000000000u / kCoreClock_Hz;

struct SysTickRegs {
  volatile uint32_t ctrl, load, val, calib;
};
inline SysTickRegs& systick() { return *reinterpret_cast<SysTickRegs*>(0xE000E010u); }

inline void systick_start() {
  systick().load = kSysTickMax;
  systick().val = 0u;
  systick().ctrl = 0x5u;  // enable, core clock, no interrupt
}
inline uint32_t systick_now() { return systick().val; }
// Counts elapsed between two readings (the counter counts down and wraps at 2^24).
inline uint32_t systick_elapsed(uint32_t earlier, uint32_t later) { return (earlier - later) & kSysTickMax; }

// ---- CMSDK APB UART0 (QEMU's first -serial) ----
struct UartRegs {
  volatile uint32_t data, state, ctrl, intstatus, bauddiv;
};
inline UartRegs& uart0() { return *reinterpret_cast<UartRegs*>(0x40004000u); }
inline constexpr uint32_t kUartStateTxFull = 1u << 0;
inline constexpr uint32_t kUartStateRxFull = 1u << 1;
inline constexpr uint32_t kUartCtrlTxEnable = 1u << 0;
inline constexpr uint32_t kUartCtrlRxEnable = 1u << 1;
inline constexpr uint32_t kUartMinBaudDiv = 16u;  // the CMSDK UART's smallest divider

inline void uart0_start() {
  uart0().bauddiv = kUartMinBaudDiv;
  uart0().ctrl = kUartCtrlTxEnable | kUartCtrlRxEnable;
}

// ---- Arm semihosting ----
inline uint32_t semihost_call(uint32_t op, const void* arg) {
  register uint32_t r0 asm("r0") = op;
  register const void* r1 asm("r1") = arg;
  asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}
inline void semihost_write(const char* text) { semihost_call(0x04u, text); }  // SYS_WRITE0
// SYS_EXIT: ApplicationExit (QEMU exits 0) or RunTimeErrorUnknown (QEMU exits 1).
[[noreturn]] inline void semihost_exit(bool success) {
  semihost_call(0x18u, reinterpret_cast<const void*>(success ? 0x20026u : 0x20023u));
  for (;;) {
  }
}

// ---- The boot nonce of the authenticated commands (app/command_authenticator.hpp) ----
// The physical board (STM32F4) draws it from its true RNG (stm32f4_rng.hpp). The emulated AN386 has no
// RNG: the nonce there is the host's time through semihosting (SYS_TIME, seconds) mixed with SysTick —
// different at every PIL boot, not unpredictable, which is all PIL needs (it uses the test key anyway).
inline uint32_t emulated_boot_nonce() {
  const uint32_t seconds = semihost_call(0x11u, nullptr);  // SYS_TIME
  return (seconds * 2654435761u) ^ systick_now();
}

// ---- The robot's key: a flash page of its own (cortex_m4f.ld, .robot_key), written at flashing ----
// The image carries the published test key there; flashing a robot replaces the page (README).
extern const uint8_t robot_key_page[16];

// ---- The stack, painted at reset (startup.cpp) ----
inline constexpr uint32_t kStackPaint = 0xC0FFEE11u;
// Bytes of the stack region ever written since reset (the high-water mark), and the region's size.
uint32_t stack_high_water_bytes();
uint32_t stack_size_bytes();

}  // namespace trunk::board
