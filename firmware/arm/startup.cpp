// Minimal Cortex-M start-up: vector table, reset handler (copy .data, zero .bss, run static
// constructors, call main), and the traps a bare-metal C++ image needs.
#include <cstdint>

extern "C" {
extern uint32_t _sidata, _sdata, _edata, _sbss, _ebss, _estack;
extern void (*__init_array_start[])();
extern void (*__init_array_end[])();
int main();
void Reset_Handler();
void Default_Handler();
void SysTick_Handler();

// A pure virtual function called through a half-built object: stop here (debugger), no
// libstdc++ terminate machinery.
void __cxa_pure_virtual() {
  for (;;) {
  }
}
}

void Default_Handler() {
  for (;;) {
  }
}

void Reset_Handler() {
  for (uint32_t *src = &_sidata, *dst = &_sdata; dst < &_edata;) *dst++ = *src++;
  for (uint32_t* dst = &_sbss; dst < &_ebss;) *dst++ = 0;
  for (void (**ctor)() = __init_array_start; ctor < __init_array_end; ++ctor) (*ctor)();
  main();
  for (;;) {
  }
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
