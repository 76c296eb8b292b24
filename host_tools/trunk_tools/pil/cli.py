"""`./trunk pil`: one transition with the firmware image on the emulated Cortex-M4F (QEMU mps2-an386)
against the twin on the host, cycle by cycle over the board's UART speaking SLCAN.

    ./trunk pil --model A --kp 200 --ts 0.15 [--json] [--compare-sil] [any trunk-sim run twin option]

Reports the outcome, the cycles, the instructions per control step on the target (min/median/max, from
SysTick under QEMU's -icount shift=0, to 40 instructions), the estimate for a 168 MHz M4F, the stack's
high-water mark and trajectory_sha256. --compare-sil also runs the same transition in SIL (trunk-sim)
and says whether the trajectories are equal bit for bit (exit 1 if not). The image runs its default
firmware configuration, so firmware options (--hip-torque-limit, another --control-hz) are refused.
Exit status: 0 done, 1 the target or the comparison failed, 2 bad options.
"""
from __future__ import annotations

import argparse
import json
import shutil
import signal
import subprocess
import sys
from pathlib import Path

from .. import build_tree
from ..sim import trunk_sim


def trunk_pil(build: Path | str | None) -> Path:
    return build_tree.build_dir(build) / "sim" / "pil" / "trunk-pil"


def firmware_image(build: Path | str | None) -> Path:
    return build_tree.build_dir(build) / "firmware" / "arm" / "trunk_fw_image.elf"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="trunk pil", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", default=None, help="the CMake build folder (default build/)")
    ap.add_argument("--qemu", default="qemu-system-arm", help="the QEMU Arm system emulator")
    ap.add_argument("--json", action="store_true", help="print one JSON document on stdout")
    ap.add_argument("--compare-sil", action="store_true", help="also run SIL and compare trajectory_sha256")
    a, twin_args = ap.parse_known_args(argv)
    exe, image = trunk_pil(a.build), firmware_image(a.build)
    for p in (exe, image):
        if not p.is_file():
            print(f"trunk pil: error: {p} is missing (run ./trunk setup)", file=sys.stderr)
            return 2
    if shutil.which(a.qemu) is None:
        print(f"trunk pil: error: {a.qemu} not found (./trunk setup installs qemu-system-arm)", file=sys.stderr)
        return 2
    cmd = [str(exe), "--image", str(image), "--qemu", a.qemu, *twin_args, "--json"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, text=True)

    def forward(signum: int, _frame: object) -> None:
        proc.send_signal(signum)  # trunk-pil kills QEMU and exits

    for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(s, forward)
    out, _ = proc.communicate()
    if proc.returncode != 0:
        return proc.returncode
    result = json.loads(out)
    ok = True
    if a.compare_sil:
        try:
            sil = trunk_sim.run(a.build, twin_args)
        except trunk_sim.TrunkSimError as e:
            print(f"trunk pil: SIL run failed: {e}", file=sys.stderr)
            return 1
        equal = sil["trajectory_sha256"] == result["trajectory_sha256"]
        result["pil"]["sil_trajectory_sha256"] = sil["trajectory_sha256"]
        result["pil"]["equal_to_sil"] = equal
        ok = equal and sil["outcome"] == result["outcome"]
    if a.json:
        print(json.dumps(result))
    else:
        p = result["pil"]
        ips = p["instructions_per_step"]
        est = p["at_168_MHz"]
        print(f"outcome {result['outcome']}, {result['cycles']} cycles, firmware {result['firmware_state']}")
        print(f"instructions per control step on the M4F: min {ips['min']}, median {ips['median']}, "
              f"max {ips['max']} (to {ips['resolution']})")
        print(f"at 168 MHz (CPI {est['cycles_per_instruction_assumed']} assumed): median {est['median_step_us']:.2f} us, "
              f"max {est['max_step_us']:.2f} us = {100 * est['max_fraction_of_1kHz_cycle']:.2f} % of the 1 kHz cycle")
        print(f"stack high-water mark {p['stack_high_water_bytes']} of {p['stack_bytes']} bytes")
        print(f"trajectory_sha256 {result['trajectory_sha256']}")
        if a.compare_sil:
            print("equal to SIL bit for bit" if p["equal_to_sil"] else
                  f"DIFFERS from SIL ({p['sil_trajectory_sha256']})")
    return 0 if ok else 1
