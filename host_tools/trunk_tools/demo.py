"""`./trunk demo`: one representative transition with its figures under out/.

Runs model A (K_low 200 N·m/rad, Ts 0.15 s, Kd 10) with the firmware in the loop over the CAN
protocol (SIL), writes the JSON result, the torque/angle plot and the stick-figure animation, and
prints where they are. Also prints the bus load the DBC implies.
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from pathlib import Path

from . import REPO_ROOT
from .plots import animate_run, plot_run
from .trace import read_trace


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="trunk demo", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--build", type=Path, default=REPO_ROOT / "build", help="CMake build directory")
    ap.add_argument("--out", type=Path, default=REPO_ROOT / "out", help="output folder (default: out/)")
    args = ap.parse_args(argv)
    exe = args.build / "sim" / "apps" / "trunk-sim"
    if not exe.exists():
        print(f"trunk demo: {exe} is missing: run ./trunk setup", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    params = ["--model", "A", "--kp", "200", "--ts", "0.15", "--kd", "10"]
    trace_path = args.out / "demo_trace.csv"
    print("trunk demo: SIL run, model A, K_low 200 N·m/rad, Ts 0.15 s, Kd 10 (firmware + twin over CAN)")
    proc = subprocess.run([str(exe), "run", *params, "--json", "--trace", str(trace_path)],
                          capture_output=True, text=True)
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr)
        return proc.returncode
    result = json.loads(proc.stdout)
    (args.out / "demo_result.json").write_text(json.dumps(result, indent=2) + "\n")
    trace = read_trace(trace_path)
    title = f"model A, K_low 200, Ts 0.15 s, Kd 10: {result['outcome']}"
    plot = plot_run(trace, args.out / "demo_plot.png", 0.15, title)
    gif = animate_run(trace, args.out / "demo_animation.gif", title)
    print(f"  outcome {result['outcome']} ({'static' if result['static'] else 'dynamic'}), "
          f"peak hip torque {result['peak_hip_torque_Nm']:.1f} N·m at t = {result['peak_hip_torque_t_s']:.3f} s")
    print(f"  {result['steps']} physics steps, {result['t_end_s']:.2f} s simulated in {result['wall_s'] * 1e3:.1f} ms "
          f"({result['t_end_s'] / max(result['wall_s'], 1e-9):.0f}x real time, trace recording included)")
    from .bus_load import main as bus_load_main
    print("\nbus load of the protocol (worst case, from the DBC):")
    bus_load_main(["--max-percent", "60"])
    print("\nwritten:")
    for p in (args.out / "demo_result.json", trace_path, plot, gif):
        print(f"  {p}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
