"""./trunk faults: the fault matrix in SIL (or in HIL with --hil), each row judged against the specified
reactions."""
from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from . import outputs
from .faults import matrix, matrix_plot, spec
from .sim import trunk_sim


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="trunk faults",
        description="Run every fault of the specified reactions (host_tools/trunk_tools/faults/reactions.json, "
                    "the README's 'Faults and safety' table) at each onset of one transition (idle before the "
                    "START, the swing before Ts, the stiffness ramp, the hold) in SIL, and print, per row: the "
                    "fault, its onset, what the firmware detected (flag, ms from the onset), its reaction, the "
                    "final state, the transition's outcome, the peak hip torque and whether that is as "
                    "specified. Exit 1 if any row is not. --hil: the same rows as lockstep HIL runs (trunk-fw, the "
                    "fault gateway, trunk-twin on two SocketCAN buses) in one session - one micro-VM boot where "
                    "the kernel has no CAN; slow (minutes per row under emulation): an on-demand command.")
    p.add_argument("--build", type=Path, default=None, help="the CMake build directory (default: build/)")
    p.add_argument("--workers", type=int, default=2, help="runs in parallel (default 2)")
    p.add_argument("--json", action="store_true", help='print {"faults": [rows]} and nothing else')
    p.add_argument("--only", metavar="TEXT", help="only the faults whose spec contains TEXT (e.g. HIP_FB)")
    p.add_argument("--onset", action="append", choices=("idle", "swing", "ramp", "hold"),
                   help="only this onset (repeatable; default all four)")
    p.add_argument("--reactions", type=Path, default=matrix.REACTIONS, metavar="FILE.json",
                   help="the specified reactions to judge against (default: the project's reactions.json)")
    p.add_argument("--hil", action="store_true",
                   help="run the rows in HIL (lockstep, the fault gateway) instead of SIL; each row also says "
                        "whether SIL gives the same verdict")
    p.add_argument("--transport", choices=("auto", "native", "vm"), default="auto",
                   help="--hil: where the SocketCAN bus comes from (as ./trunk hil; default auto)")
    p.add_argument("--no-compare", action="store_true",
                   help="skip the comparison runs (each safe_state row again under --fault-reaction zero-torque, "
                        "the reaction before the graded one); by default a row that ends worse than it is not as "
                        "specified")
    p.add_argument("--out", type=Path, default=Path("out/report"), metavar="DIR",
                   help="folder for the picture fault_matrix.png and the rows fault_matrix.json (default out/report, "
                        "the report's folder: ./trunk report shows them there); created")
    p.add_argument("--no-plot", action="store_true", help="write neither the picture nor the rows' file")
    p.add_argument("--readme-table", action="store_true",
                   help="print the README's table of specified reactions (generated from reactions.json) and exit")
    a = p.parse_args(argv)
    if a.workers < 1:
        p.error("--workers must be >= 1")
    try:
        doc = matrix.load(a.reactions)
    except (matrix.MatrixError, spec.FaultSpecError, KeyError, TypeError) as e:
        print(f"trunk faults: error: {e}", file=sys.stderr)
        return 2
    if a.readme_table:
        print(matrix.readme_table(doc))
        return 0
    if not (a.hil or a.no_plot):  # before the runs: the picture and the rows' file, never the reactions read
        files = [("--out", a.out / "fault_matrix.png", "plot"), ("--out", a.out / "fault_matrix.json", "json")]
        try:
            outputs.check([("--out", a.out, "folder")] + (files if a.out.is_dir() else []), inputs=[a.reactions])
        except outputs.OutputError as e:
            print(f"trunk faults: error: {e}", file=sys.stderr)
            return 2
    selected = matrix.cases(doc, a.only, a.onset)
    if not selected:
        print("trunk faults: error: no fault matches --only/--onset", file=sys.stderr)
        return 2
    if a.hil:
        return run_hil(a, doc, selected)
    if not a.no_plot:
        try:
            a.out.mkdir(parents=True, exist_ok=True)
        except OSError as e:
            print(f"trunk faults: error: --out {a.out}: cannot create the folder ({e.strerror})", file=sys.stderr)
            return 2
    try:
        rows, wall_s = matrix.run(a.build, doc, selected, a.workers, compare=not a.no_compare)
    except trunk_sim.TrunkSimError as e:
        print(f"trunk faults: error: {e}", file=sys.stderr)
        return 2
    ok = sum(r.as_specified for r in rows)
    summary = matrix.summary(rows)
    runs = 1 + len(rows) + summary["compared"]
    document = {"transition": doc["transition"], "summary": summary, "faults": matrix.rows_json(rows)}
    if not a.no_plot:
        title = f"fault reactions, {' '.join(doc['transition'])}: {ok}/{len(rows)} rows as specified"
        png = matrix_plot.save(rows, a.out / "fault_matrix.png", title)
        outputs.write_text(a.out / "fault_matrix.json", json.dumps(document, indent=1) + "\n")
        print(f"trunk faults: wrote {png} and {a.out / 'fault_matrix.json'}", file=sys.stderr)
    if a.json:
        print(json.dumps(document))
    else:
        print(matrix.table(rows))
        print()
        print(matrix.summary_text(summary))
        print(f"{ok}/{len(rows)} rows as specified ({100.0 * ok / len(rows):.1f} %), {runs} SIL runs in "
              f"{wall_s:.1f} s on {a.workers} workers")
    return 0 if ok == len(rows) else 1


def run_hil(a: argparse.Namespace, doc: dict, selected: list) -> int:
    from .hil import cli as hil
    from .hil import fault_matrix as hil_matrix

    try:
        rows, wall_s, facts = hil_matrix.run(a.build, doc, selected, a.transport)
    except hil.NoBus as e:
        print(f"trunk faults: error: no SocketCAN bus for --hil: {e}", file=sys.stderr)
        return 2
    except trunk_sim.TrunkSimError as e:
        print(f"trunk faults: error: {e}", file=sys.stderr)
        return 2
    ok = sum(bool(r["as_specified"]) for r in rows)
    same = sum(bool(r["same_verdict"]) for r in rows)
    if a.json:
        print(json.dumps({"faults": rows, "hil": {**facts, "wall_s": wall_s}}))
    else:
        print(hil_matrix.table(rows))
        print(f"\n{ok}/{len(rows)} HIL rows as specified ({100.0 * ok / len(rows):.1f} %), {same}/{len(rows)} with "
              f"SIL's verdict; {len(rows)} HIL runs via {facts['transport']} in {wall_s:.0f} s")
    return 0 if ok == len(rows) else 1


if __name__ == "__main__":
    sys.exit(main())
