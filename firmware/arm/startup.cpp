// Minimal Cortex-M start-up: vector table, reset handler (enable the FPU, copy .data, zero .bss, paint
// the stack, run static constructors, call main), and the traps a bare-metal C++ image needs.
#include <cstdint>

#include "board.hpp"

extern "C" {
extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _sstack, _estack;
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
int main();
void Reset_Handler();
void Default_Handler();
void SysTick_Handler() __attribute__((weak, alias("Default_Handler")));

// A pure virtual function called through a half-built object: stop here (debugger), no
// libstdc++ terminate machinery.
void __cxa_pure_virtual() {
  for (;;) {
  }
}
}

// A fault or an unexpected interrupt: say so and stop (under emulation QEMU exits with status 1
// instead of hanging; on a board a debugger halts here).
void Default_Handler() {
  trunk::board::semihost_write("trunk target: fault or unexpected exception\n");
  trunk::board::semihost_exit(false);
}

namespace {
// Words of stack left unpainted below the reset handler's own frame.
constexpr uint32_t kPaintMarginWords = 16;
}  // namespace

void Reset_Handler() {
  // CPACR: full access to CP10/CP11 (the FPU) before any floating-point instruction.
  volatile uint32_t& cpacr = *reinterpret_cast<volatile uint32_t*>(0xE000ED88u);
  cpacr = cpacr | (0xFu << 20);
  asm volatile("dsb\n isb" ::: "memory");
  for (uint32_t *src = &_sidata, *dst = &_sdata; dst < &_edata;) *dst++ = *src++;
  for (uint32_t* dst = &_sbss; dst < &_ebss;) *dst++ = 0;
  uint32_t* sp = nullptr;
  asm volatile("mov %0, sp" : "=r"(sp));
  for (uint32_t* w = &_sstack; w < sp - kPaintMarginWords; ++w) *w = trunk::board::kStackPaint;
  for (void (**ctor)() = __init_array_start; ctor < __init_array_end; ++ctor) (*ctor)();
  main();
  for (;;) {
  }
}

uint32_t trunk::board::stack_high_water_bytes() {
  const uint32_t* w = &_sstack;
  while (w < &_estack && *w == kStackPaint) ++w;
  return static_cast<uint32_t>(reinterpret_cast<uintptr_t>(&_estack) - reinterpret_cast<uintptr_t>(w));
}

uint32_t trunk::board::stack_size_bytes() {
  return static_cast<uint32_t>(reinterpret_cast<uintptr_t>(&_estack) - reinterpret_cast<uintptr_t>(&_sstack));
}

namespace {
using Handler = void (*)();
constexpr int kCoreVectors = 16;  // initial SP, reset, NMI ... SysTick
}  // namespace

// Core exception vectors (device interrupts would follow; the CAN peripheral's among them).
extern "C" __attribute__((section(".isr_vector"), used)) const Handler g_vectors[kCoreVectors] = {
    reinterpret_cast<Handler>(&_estack),  // initial stack pointer
    Reset_Handler,
    Default_Handler,  // NMI
    Default_Handler,  // HardFault
    Default_Handler,  // MemManage
    Default_Handler,  // BusFault
    Default_Handler,  // UsageFault
    nullptr,
    nullptr,
    nullptr,
    nullptr,
    Default_Handler,  // SVCall
    Default_Handler,  // DebugMonitor
    nullptr,
    Default_Handler,  // PendSV
    SysTick_Handler,
};
