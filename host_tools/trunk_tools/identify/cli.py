"""`./trunk identify`: the twin's physical parameters fitted to recorded runs (CAN logs alone).

    ./trunk identify run1.log run2.asc ... [--model A] [--robot-file base.json] [--fit kd,tension-tau,...]
                     [--bounds kd=5:20,...] [--out identified.json] [--report DIR] [--json]
                     [--workers N] [--scheduler tcp://HOST:PORT]

Each log (candump -L .log, .asc, .blf, also .gz) is one transition as the bus carried it: its HOST_CMD Start
gives K_low, Ts and K_high (t = 0), HIP_FB, WINCH_FB and POSTURE_* the signals fitted cycle by cycle. The
twin and the firmware replay each run in SIL (the native binding, on the sweep's process pool or Dask) for
candidate parameters; scipy's bounded least squares fits them from several seeded starts. By default every
parameter that least squares can fit is tried, and those the runs cannot identify are reported, kept at
their nominal values, with the experiment that would identify them.

Outputs: --out FILE.json a robot file (only robot-file keys: usable by `sim run`, `sweep`, `paper`, `hil`),
and beside it FILE.fit.json, the document --json prints: per parameter nominal, estimate, ci95, std,
identifiable, unit; the covariance and correlation of the identified ones; per run the RMS before and after.
--report DIR: index.html with the parameter table, the correlation heat map, measured vs simulated before and
after the fit and the residuals. Progress goes to stderr.
"""
from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from ..robot_file import RobotFileError
from ..robot_file import parameters as robot_parameters
from ..robot_file import read as read_robot_file
from ..outputs import OutputError, check as check_outputs, open_writing
from ..sweep.grid import SweepError
from ..sweep.native import NativeMissing, load, module_dir
from .core import Options, identify
from .fit import FitError, parse_bounds, progress_line
from .replay import Replayer, ReplayError
from .series import RunLogError, read_run

PROG = "trunk identify"


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("logs", nargs="+", metavar="LOG", help="recorded runs: CAN logs (.log candump -L, .asc, .blf)")
    ap.add_argument("--model", default="A", choices=["A", "B", "C", "rigid"],
                    help="the trunk preset the runs came from (default A; a robot file's 'model' wins)")
    ap.add_argument("--robot-file", type=Path, default=None, metavar="BASE.json",
                    help="the robot to start from (its values are the nominals; default model.md's)")
    ap.add_argument("--fit", default=None, metavar="NAMES",
                    help="comma list of the parameters to fit, robot-file keys (masses[0] for a link's mass); "
                         "default: every identifiable one")
    ap.add_argument("--bounds", default=None, metavar="NAME=LO:HI,...",
                    help="narrower bounds than the physical ranges, in the parameters' units")
    ap.add_argument("--out", type=Path, default=None, metavar="FILE.json",
                    help="the identified robot file (and FILE.fit.json beside it: the --json document)")
    ap.add_argument("--report", type=Path, default=None, metavar="DIR", help="folder for index.html and its PNGs")
    ap.add_argument("--json", action="store_true", help="print the result as one JSON document on stdout")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: every core)")
    ap.add_argument("--scheduler", default=None, metavar="ADDR", help="replay on the Dask cluster at tcp://HOST:PORT")
    ap.add_argument("--starts", type=int, default=2, help="least-squares starts: the nominal and seeded ones (default 2)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the extra starts (default 0)")
    ap.add_argument("--max-evaluations", type=int, default=15,
                    help="least-squares evaluations per start, each one Jacobian of replays (default 15)")
    ap.add_argument("--build", type=Path, default=None, help="CMake build folder (default build/ or $TRUNK_BUILD_DIR)")
    return ap


def fit_path(out: Path) -> Path:
    name = out.name[:-5] if out.name.lower().endswith(".json") else out.name
    return out.with_name(name + ".fit.json")


def public(doc: dict) -> dict:
    return {k: v for k, v in doc.items() if not k.startswith("_")}


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    say = progress_line(PROG)

    def fail(msg: str) -> int:
        if args.json:
            print(json.dumps({"error": msg}))
        print(f"{PROG}: error: {msg}", file=sys.stderr)
        return 2

    try:
        if args.workers is not None and args.workers < 1:
            raise FitError("--workers must be >= 1")
        if args.starts < 1 or args.max_evaluations < 1:
            raise FitError("--starts and --max-evaluations must be >= 1")
        outputs = []
        if args.out is not None:
            outputs += [("--out", args.out, "json"), ("--out", fit_path(args.out), "json")]
        if args.report is not None:
            outputs.append(("--report", args.report, "folder"))
        check_outputs(outputs, inputs=[*args.logs, args.robot_file])
        fit = [n.strip() for n in args.fit.split(",") if n.strip()] if args.fit is not None else None
        if fit is not None and not fit:
            raise FitError("--fit: no parameter named")
        if fit is not None and len(set(fit)) != len(fit):
            raise FitError("--fit: a parameter is named twice")
        bounds = parse_bounds(args.bounds)
        base = read_robot_file(args.robot_file) if args.robot_file is not None else {}
        model = base.get("model", args.model)
        if not isinstance(model, str) or model not in ("A", "B", "C", "rigid"):
            raise FitError(f"robot file {args.robot_file}: unknown model {model!r}")
        table = robot_parameters(args.build)
        from .fit import parameter_space, candidate_names
        parameter_space(model, base, table, fit if fit is not None else candidate_names(model, table), bounds)
        from .core import LINKS
        links = len(base["masses"]) if isinstance(base.get("masses"), list) else LINKS[model]
        runs = []
        for p in args.logs:
            runs.append(read_run(p, links))
            r = runs[-1]
            say(f"{p}: K_low {r.k_low:g}, Ts {r.ts:g} s, K_high {r.k_high:g}; {r.series.cycles} cycles after the Start")
        mod_dir = module_dir(args.build)
        mod = load(mod_dir)
        # the base robot must run: its file's errors are trunk-sim's lines
        from .replay import make_point
        for r in runs:
            try:
                mod.validate(make_point(base, model, r.k_low, r.ts, r.k_high))
            except ValueError as e:
                where = f"robot file {args.robot_file}: " if args.robot_file else ""
                raise ReplayError(f"{where}{r.path}: {e}") from None
    except (FitError, RunLogError, OutputError, RobotFileError, ReplayError, SweepError,
            NativeMissing) as e:
        return fail(str(e))

    workers = args.workers or (os.cpu_count() or 1)
    try:
        replayer = Replayer(str(mod_dir), workers, args.scheduler)
    except SweepError as e:
        return fail(str(e))
    try:
        doc = identify(runs, base, table, replayer, Options(model=model, fit=fit, bounds=bounds, starts=args.starts,
                                                            seed=args.seed, max_nfev=args.max_evaluations), say)
    except (ReplayError, FitError) as e:
        return fail(str(e))
    finally:
        replayer.close()

    if args.out is not None:
        doc["robot_file"] = str(args.out)
    if args.report is not None:
        from .report import write_report
        page = write_report(args.report, doc, runs)
        say(f"report: {page}")
    if args.out is not None:
        # both written in full beside their destinations before either is renamed over its own
        with open_writing(args.out, "w", encoding="utf-8") as robot_f, \
                open_writing(fit_path(args.out), "w", encoding="utf-8") as fit_f:
            robot_f.write(json.dumps(doc["identified_robot"], indent=1, sort_keys=True) + "\n")
            fit_f.write(json.dumps(public(doc), indent=1, allow_nan=False) + "\n")
        say(f"wrote {args.out} and {fit_path(args.out)}")
    for name, p in doc["parameters"].items():
        if p.get("fitted") or p["identifiable"]:
            lo, hi = p["ci95"]
            say(f"{name}: {p['nominal']:.6g} -> {p['estimate']:.6g} [{lo:.6g}, {hi:.6g}] {p['unit']}"
                + ("" if p["identifiable"] else " (not identifiable)"))
    dropped = [n for n, p in doc["parameters"].items() if not p["identifiable"]]
    if dropped:
        say(f"not identifiable from these runs: {', '.join(dropped)}")
    say(f"cost {doc['cost']['before']:.6g} -> {doc['cost']['after']:.6g}; {doc['cost']['replays']} replays in "
        f"{doc['cost']['wall_s']:.1f} s")
    if args.json:
        print(json.dumps(public(doc), allow_nan=False))
    return 0
