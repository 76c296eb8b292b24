"""`./trunk demo`: one representative transition through the HIL bench, with its figures under out/.

Model A, K_low 200 N·m/rad, Ts 0.15 s, Kd 10:
  1. SIL (firmware + twin in one process over the in-memory bus): the reference result, in a second.
  2. HIL lockstep: trunk-fw and trunk-twin as two nodes on a SocketCAN bus (native vcan0, or the
     micro-VM where the kernel has no CAN; this takes a few minutes under software emulation), with the
     candump and LCM recordings, the plot and the stick-figure animation.
Prints where everything is. `--sil-only` skips the HIL part.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from . import build_tree, outputs
from .sim import trunk_sim
from .sim.run_plots import save_run_animation, save_run_plot
from .sim.trace import read_trace

CASE = ["--model", "A", "--kp", "200", "--ts", "0.15", "--kd", "10"]


def run_sil(build: Path, out: Path) -> dict | None:
    trace_path = out / "sil_trace.csv"
    try:
        result = trunk_sim.run(build, CASE, trace=trace_path)
    except trunk_sim.TrunkSimError as e:
        print(f"trunk demo: error: {e}", file=sys.stderr)
        return None
    outputs.write_text(out / "sil_result.json", json.dumps(result, indent=2) + "\n")
    trace = read_trace(trace_path)
    title = f"SIL, model A, K_low 200, Ts 0.15 s, Kd 10: {result['outcome']}"
    save_run_plot(trace, out / "sil_plot.png", 0.15, title, result)
    save_run_animation(trace, out / "sil_animation.gif", title)
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="trunk demo", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", type=Path, default=build_tree.build_dir(), help="CMake build directory")
    ap.add_argument("--out", type=Path, default=build_tree.OUT_DIR, help="output folder (default: out/)")
    ap.add_argument("--sil-only", action="store_true", help="skip the HIL run")
    args = ap.parse_args(argv)
    try:
        trunk_sim.executable(args.build)
    except trunk_sim.TrunkSimError as e:
        print(f"trunk demo: error: {e}", file=sys.stderr)
        return 2
    out = args.out.resolve()
    try:
        outputs.check([("--out", out, "folder")])
    except outputs.OutputError as e:
        print(f"trunk demo: error: {e}", file=sys.stderr)
        return 2
    out.mkdir(parents=True, exist_ok=True)

    print("trunk demo 1/2: SIL, model A, K_low 200 N·m/rad, Ts 0.15 s, Kd 10 (firmware + twin over the CAN protocol)")
    sil = run_sil(args.build, out)
    if sil is None:
        return 1
    print(f"  outcome {sil['outcome']} ({'static' if sil['static'] else 'dynamic'}), peak hip torque "
          f"{sil['peak_hip_torque_Nm']:.1f} N·m at t = {sil['peak_hip_torque_t_s']:.3f} s, "
          f"trajectory {sil['trajectory_sha256'][:16]}…")
    written = [out / n for n in ("sil_result.json", "sil_trace.csv", "sil_plot.png", "sil_animation.gif")]

    status = 0
    if not args.sil_only:
        hil_dir = out / "hil"
        hil_dir.mkdir(parents=True, exist_ok=True)
        print("\ntrunk demo 2/2: HIL lockstep, trunk-fw and trunk-twin on a SocketCAN bus "
              "(the micro-VM where the kernel has no CAN: a few minutes)")
        cmd = [sys.executable, "-m", "trunk_tools.hil", "--build", str(args.build), *CASE, "--lockstep",
               "--record", str(hil_dir), "--plot", str(hil_dir / "plot.png"),
               "--animate", str(hil_dir / "animation.gif")]
        status = subprocess.run(cmd, env=build_tree.child_env()).returncode
        if status == 0:
            written += [hil_dir / n for n in ("plot.png", "animation.gif", "candump.log", "lcm.log", "result.json")]
        else:
            print(f"trunk demo: the HIL run did not go as planned (exit {status}); see above", file=sys.stderr)

    print("\nwritten:")
    for p in written:
        if p.exists():
            print(f"  {p}")
    return status


if __name__ == "__main__":
    sys.exit(main())
