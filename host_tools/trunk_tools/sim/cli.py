"""`./trunk sim run ...`: one SIL transition (the C++ program trunk-sim), plus figures.

Every option of `trunk-sim run` is passed through (see `./trunk sim run --help`) by the same call as the
Python API's (trunk_tools.run: sim/api.py); this wrapper adds
  --plot FILE.png      hip and trunk torques and angles over time
  --animate FILE.gif   the robot as a stick figure through the run
"""
from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from ..outputs import OutputError
from ..outputs import check as check_outputs
from . import api, trunk_sim
from .run_plots import default_title, save_run_animation, save_run_plot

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
    pre.add_argument("--can-log", type=Path)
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
    fault_files = [rest[i + 1] for i, x in enumerate(rest[:-1]) if x in ("--fault-file", "--robot-file")]
    try:
        check_outputs([("--plot", ns.plot, "plot"), ("--animate", ns.animate, "animation"), ("--trace", ns.trace, "csv"),
                       ("--can-log", ns.can_log, "candump")], inputs=fault_files)
    except OutputError as e:
        print(f"trunk sim: error: {e}", file=sys.stderr)
        return 2
    # the same call as trunk_tools.run(...): the options as trunk-sim takes them
    try:
        result = api.run_args([a for a in rest[1:] if a != "--json"], trace=ns.trace or bool(ns.plot or ns.animate),
                              build=ns.build, can_log=ns.can_log)
    except ValueError as e:
        print(f"trunk-sim: error: {e}", file=sys.stderr)
        return 2
    except trunk_sim.TrunkSimError as e:
        print(f"trunk sim: {e}", file=sys.stderr)
        return 1
    if "--json" in rest:
        print(result.json_text)
    else:
        print(result.summary())
    title = default_title(result.json)
    if ns.plot:
        save_run_plot(result.trace, ns.plot, result.params["ts"], title, result.json)
        print(f"plot: {ns.plot}", file=sys.stderr)
    if ns.animate:
        save_run_animation(result.trace, ns.animate, title)
        print(f"animation: {ns.animate}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
