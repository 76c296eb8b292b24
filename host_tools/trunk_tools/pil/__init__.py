"""The firmware on its target core: target tests and processor-in-the-loop runs on the emulated
Cortex-M4F (QEMU `-M mps2-an386`), see firmware/arm/ and sim/pil/."""
from __future__ import annotations

# How QEMU runs a bare-metal image here: the Cortex-M4F board, no monitor or display, semihosting for
# printing and the exit status, and the emulated clock driven by the instruction count (one
# instruction = 1 ns of emulated time), so SysTick readings are deterministic.
QEMU_BOARD_ARGS = ["-M", "mps2-an386", "-nographic", "-monitor", "none",
                   "-semihosting-config", "enable=on,target=native", "-icount", "shift=0"]
