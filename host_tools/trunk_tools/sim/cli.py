"""`./trunk sim run ...`: one SIL transition (the C++ program trunk-sim), plus figures.

Every option of `trunk-sim run` is passed through (see `./trunk sim run --help`); this wrapper adds
  --plot FILE.png      hip and trunk torques and angles over time
  --animate FILE.gif   the robot as a stick figure through the run
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from pathlib import Path

from . import trunk_sim

EXTRA_HELP = """
figures (added by ./trunk sim):
  --plot FILE.png         hip and trunk torques and angles over 0..2*Ts and beyond
  --animate FILE.gif      the robot as a stick figure through the run, ground, support and forces
"""


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--build", type=Path, default=Path("build"))
    pre.add_argument("--plot", type=Path)
    pre.add_argument("--animate", type=Path)
    pre.add_argument("--trace", type=Path)
    ns, rest = pre.parse_known_args(argv)
    try:
        exe = trunk_sim.executable(ns.build)
    except trunk_sim.TrunkSimError as e:
        raise SystemExit(f"trunk sim: {e}") from None
    if not rest or rest[0] in ("-h", "--help") or "--help" in rest or "-h" in rest:
        subprocess.run([str(exe), *(rest or ["--help"])], check=False)
        print(EXTRA_HELP, end="")
        return 0
    if rest[0] != "run":
        print(f"trunk sim: error: unknown command '{rest[0]}' (try: ./trunk sim run --help)", file=sys.stderr)
        return 2
    for p in (ns.plot, ns.animate):
        if p is not None and not p.parent.exists():
            print(f"trunk sim: error: folder '{p.parent}' does not exist", file=sys.stderr)
            return 2
    with tempfile.TemporaryDirectory() as tmp:
        trace = ns.trace
        if trace is None and (ns.plot or ns.animate):
            trace = Path(tmp) / "trace.csv"
        cmd = [str(exe), *rest]
        if trace is not None:
            cmd += ["--trace", str(trace)]
        want_json = "--json" in rest
        if (ns.plot or ns.animate) and not want_json:
            cmd.append("--json")
        proc = subprocess.run(cmd, capture_output=True, text=True)
        sys.stderr.write(proc.stderr)
        if proc.returncode != 0:
            sys.stdout.write(proc.stdout)
            return proc.returncode
        if not (ns.plot or ns.animate):
            sys.stdout.write(proc.stdout)
            return 0
        result = json.loads(proc.stdout)
        if want_json:
            sys.stdout.write(proc.stdout)
        from .run_plots import animate_run, plot_run
        from .trace import read_trace

        tr = read_trace(trace)
        p = result["params"]
        title = f"model {p['model']}, K_low {p['k_low']:g}, Ts {p['ts']:g} s, Kd {p['kd']:g}: {result['outcome']}"
        if ns.plot:
            plot_run(tr, ns.plot, p["ts"], title)
            print(f"plot: {ns.plot}", file=sys.stderr)
        if ns.animate:
            animate_run(tr, ns.animate, title)
            print(f"animation: {ns.animate}", file=sys.stderr)
        if not want_json:
            print(f"outcome {result['outcome']}, peak hip torque {result['peak_hip_torque_Nm']:.1f} N·m")
    return 0


if __name__ == "__main__":
    sys.exit(main())
