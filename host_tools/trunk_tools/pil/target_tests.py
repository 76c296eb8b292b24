"""Runs the firmware core's target tests (firmware/arm/target_test.cpp) on the emulated Cortex-M4F and the
same file's host build, and compares: both must pass every test, with the same digest of every float the
core computed (the same bits on x86-64 and on the M4F). Prints both outputs; exit 0 when they agree, 1 when
a test fails or the digests differ, 2 for bad arguments (a missing program or image).

    python -m trunk_tools.pil.target_tests --qemu qemu-system-arm --image build/firmware/arm/trunk_fw_target_test.elf \\
        --host build/firmware/trunk_fw_target_test_host
"""
from __future__ import annotations

import argparse
import re
import shutil
import subprocess
import sys
from pathlib import Path

from . import QEMU_BOARD_ARGS

TIMEOUT_S = 240


def run(cmd: list[str]) -> tuple[int, str]:
    try:
        p = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT_S)
    except subprocess.TimeoutExpired:
        return 124, f"(timed out after {TIMEOUT_S} s)\n"
    return p.returncode, p.stdout + p.stderr


def digest(output: str) -> str | None:
    m = re.search(r"^digest ([0-9a-f]{16})$", output, re.M)
    return m.group(1) if m else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--qemu", default="qemu-system-arm", help="the QEMU Arm system emulator")
    ap.add_argument("--image", required=True, type=Path, help="trunk_fw_target_test.elf (the ARM build)")
    ap.add_argument("--host", required=True, type=Path, help="trunk_fw_target_test_host (the host build)")
    a = ap.parse_args(argv)
    qemu = shutil.which(a.qemu)
    if qemu is None:
        print(f"target_tests: error: {a.qemu} not found (./trunk setup installs qemu-system-arm)", file=sys.stderr)
        return 2
    for p in (a.image, a.host):
        if not p.is_file():
            print(f"target_tests: error: {p} does not exist (build first)", file=sys.stderr)
            return 2
    rc_t, out_t = run([qemu, *QEMU_BOARD_ARGS, "-serial", "none", "-kernel", str(a.image)])
    rc_h, out_h = run([str(a.host)])
    print("---- target (QEMU mps2-an386, Cortex-M4F) ----\n" + out_t, end="")
    print("---- host ----\n" + out_h, end="")
    ok = True
    if rc_t != 0 or "failed 0" not in out_t:
        print(f"target_tests: the target run failed (exit status {rc_t})")
        ok = False
    if rc_h != 0 or "failed 0" not in out_h:
        print(f"target_tests: the host run failed (exit status {rc_h})")
        ok = False
    d_t, d_h = digest(out_t), digest(out_h)
    if d_t is None or d_t != d_h:
        print(f"target_tests: digests differ: target {d_t}, host {d_h}")
        ok = False
    else:
        print(f"target_tests: target and host computed the same bits (digest {d_t})")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
