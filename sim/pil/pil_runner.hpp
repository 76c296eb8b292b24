// PIL: the firmware image on the emulated Cortex-M4F (QEMU mps2-an386, firmware/arm/main.cpp) against the
// twin on the host, cycle by cycle, over the board's UART speaking SLCAN (hal/slcan_port.hpp): the SIL
// cycle (sil_runner.hpp) with the firmware on its target instead of in-process.
//
//   start    QEMU boots the image with its UART on a Unix socket this process listens on; `O` opens
//            the adapter's channel
//   cycle k  host: at t = 0 HOST_CMD Start before the SYNC; twin: SYNC, HIP_FB, WINCH_FB, POSTURE,
//            heartbeats -> line; the firmware steps once the cycle is in (its lockstep rule) and answers;
//            the twin waits for HIP_CMD and WINCH_CMD (at most wait_s), then steps the physics
//   end      `H`: the image prints its report (SysTick counts per step, stack high-water mark) through
//            semihosting and QEMU exits
//
// The target runs the firmware's default FirmwareConfig (the image's), so the SIL run to compare with
// is trunk-sim run with the same twin parameters and no firmware options.
#pragma once

#include <cstdint>
#include <string>

#include "sil/sil_runner.hpp"

namespace trunk::sim {

struct PilConfig {
  SilConfig sil{};               // twin, START parameters; sil.firmware must stay the default
  std::string qemu = "qemu-system-arm";
  std::string image;             // trunk_fw_image.elf
  double wait_s = 20.0;          // longest wait for a cycle's commands (emulation on a busy machine)
};

// What the target reported at the end (firmware/arm/main.cpp's JSON line).
struct PilTargetReport {
  bool received = false;
  uint64_t steps = 0;
  uint64_t step_systick_min = 0, step_systick_median = 0, step_systick_max = 0;
  uint64_t instructions_per_systick = 0;
  uint64_t stack_high_water_bytes = 0, stack_bytes = 0;
  uint64_t firmware_state = 0, fault_flags = 0, rx_rejected = 0;  // the node at the end
  uint64_t frames_in = 0, frames_out = 0, lines_refused = 0, rx_overflows = 0;
  std::string raw;  // the line as printed
};

struct PilResult {
  SilResult sil;                 // the run as SIL reports it (the firmware's end state from the target's report)
  PilTargetReport target;
  uint64_t host_refusals = 0;    // BEL answers the host received
  std::string qemu_command;
};

// Throws std::invalid_argument (one line) for a bad configuration, std::runtime_error when the target
// does not start, answer in time or report.
PilResult run_pil(const PilConfig& config);

// Set from a signal handler: the run stops at the next wait, QEMU is killed (async-signal-safe).
void pil_request_stop();

}  // namespace trunk::sim
