"""`./trunk paper`: the article's whole study set, then the report.

Studies (model.md, "Studies the article makes"):
  1. the feasibility maps of models A, B, C and the rigid trunk at Kd = 10: K_low 100:2000:100,
     Ts 0.05:5.0:0.01 (the rigid trunk: one row over Ts);
  2. the same map of model A at Kd = 1 and Kd = 50.
With --beyond, also the winch time constant tau_T and the hip torque limit studies (model A, a coarser
grid). With --robust, also the tuner's probability-of-success maps of models A, B and C under the issue's
robot uncertainty (./trunk tune, a cheap setting: few robots, a coarse map), beside the report. It prints its expected duration first (from the throughput measured in the database, or the
default figures of the project's machine), resumes like any sweep, and ends with `trunk report`.
"""
from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

from .outputs import OutputError
from .outputs import check as check_outputs
from .report import cli as report
from . import robot_file
from .sweep import cli as sweep
from .sweep import db as sweep_db
from .sweep.adaptive import AdaptiveParams, evaluate_map
from .sweep.grid import SETTLE_NAMES, point_key
from .sweep.labels import row_label
from .sweep.native import NativeMissing, load, module_dir

PROG = "trunk paper"
KP, TS = "100:2000:100", "0.05:5.0:0.01"
STUDIES = [
    ("feasibility maps, Kd 10", ["--model", "A,B,C,rigid", "--kp", KP, "--ts", TS, "--kd", "10"]),
    ("model A, Kd 1 and 50", ["--model", "A", "--kp", KP, "--ts", TS, "--kd", "1,50"]),
]
BEYOND = [
    ("model A, winch time constant", ["--model", "A", "--kp", "100:2000:100", "--ts", "0.05:2.0:0.01",
                                      "--tension-tau", "0.01,0.02,0.05,0.1"]),
    ("model A, hip torque limit", ["--model", "A", "--kp", "100:2000:100", "--ts", "0.05:2.0:0.01",
                                   "--hip-torque-limit", "400,600,800,1000"]),
]
# Share of the full grid's run time that --adaptive needs: 9.2 % on the real Kd-10 maps of A, B, C and
# the rigid trunk (a real adaptive sweep against their full grids: 3672 of 30256 runs, 539 s of 5850 s
# of run time, every one of the 30256 labels the same); replaced by the replay of any complete map the
# database holds.
ADAPTIVE_WORK_SHARE = 0.10



def _without(args: list[str], option: str) -> list[str]:
    """`args` without `option` and its value."""
    i = args.index(option)
    return args[:i] + args[i + 2:]

def adaptive_share_from_db(con, params: AdaptiveParams) -> float | None:
    """Replay the refinement on every complete map in the database: its share of the run time."""
    groups: dict[tuple, dict] = {}
    for row in con.execute("SELECT * FROM runs WHERE error IS NULL"):
        groups.setdefault(tuple(row[n] for n in SETTLE_NAMES), {})[(row["k_low"], row["ts"])] = row
    full_cost = used_cost = 0.0
    for pts in groups.values():
        ks = sorted({k for k, _ in pts})
        tss = sorted({t for _, t in pts})
        if len(tss) < 100 or len(pts) != len(ks) * len(tss):
            continue
        ev = evaluate_map([[row_label(pts[(k, t)]) for t in tss] for k in ks], tss, params)
        full_cost += sum(r["wall_s"] for r in pts.values())
        used_cost += sum(pts[(ks[r], tss[j])]["wall_s"] for r, cols in enumerate(ev["run_columns"]) for j in cols)
    return used_cost / full_cost if full_cost > 0 else None


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--db", type=Path, default=Path("out/sweeps.sqlite"),
                    help="sweep database, resumed where it holds runs (default out/sweeps.sqlite)")
    ap.add_argument("--out", type=Path, default=Path("out/report"), help="the report's folder (default out/report)")
    ap.add_argument("--adaptive", action="store_true", help="refine the boundaries instead of the full grids")
    ap.add_argument("--beyond", action="store_true", help="also the tau_T and hip torque limit studies")
    ap.add_argument("--workers", type=int, default=None, help="worker processes (default: every core)")
    ap.add_argument("--scheduler", default=None, help="run on the Dask cluster at tcp://HOST:PORT")
    ap.add_argument("--dry-run", action="store_true", help="print the plan and its expected duration only; creates no file")
    ap.add_argument("--no-progress", action="store_true", help="no progress bars")
    ap.add_argument("--decide-success", default=None, metavar="S",
                    help="end a success once upright and at rest for S s (default 2; 0 = every run to 8·Ts + hold)")
    ap.add_argument("--robot-file", type=Path, default=None, metavar="FILE.json",
                    help="the studies of a robot that is not the model's (e.g. an identified one) into a database "
                         "of its own; its kd replaces the main maps' Kd 10, the other studies keep their axes")
    ap.add_argument("--robust", action="store_true", help="also the tuner's success-probability maps of A, B and C "
                    "under the robot uncertainty (./trunk tune; minutes per model), in OUT/robust_<model>/")
    ap.add_argument("--build", type=Path, default=None, help="CMake build folder (default build/ or $TRUNK_BUILD_DIR)")
    args = ap.parse_args(argv)
    if args.workers is not None and args.workers < 1:
        print(f"{PROG}: error: --workers must be >= 1", file=sys.stderr)
        return 2
    try:  # before the studies: hours of sweeps must not end at a report folder that cannot be written
        check_outputs([("--db", args.db, "sqlite"), ("--out", args.out, "folder")])
    except OutputError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    try:
        mod = load(module_dir(args.build))
    except NativeMissing as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    studies = STUDIES + (BEYOND if args.beyond else [])
    robot = ""
    if args.robot_file is not None:
        try:
            robot_keys = robot_file.read(args.robot_file)
            robot = sweep.robot_defaults(sweep.build_parser(), ["--robot-file", str(args.robot_file)]
                                         + (["--build", str(args.build)] if args.build else []))
        except (robot_file.RobotFileError, ValueError) as e:
            print(f"{PROG}: error: {e}", file=sys.stderr)
            return 2
        if "kd" in robot_keys:  # the main maps are the robot's, at its own Kd
            studies = [(name, _without(a, "--kd") if a[a.index("--kd") + 1] == "10" else a) if "--kd" in a
                       else (name, a) for name, a in studies]
        studies = [(name, a + ["--robot-file", str(args.robot_file)]) for name, a in studies]
    if args.decide_success is not None:
        studies = [(name, a + ["--decide-success", args.decide_success]) for name, a in studies]
    workers = args.workers or os.cpu_count() or 1
    if args.scheduler:
        from distributed import Client
        with Client(args.scheduler, timeout="20s") as c:
            workers = max(1, sum(w.get("nthreads", 1) for w in c.scheduler_info()["workers"].values()))

    # expected duration: the missing points' predicted work over the workers
    try:
        con = sweep.connect_db(args.db, args.dry_run)
    except (sweep_db.SweepDbError, OSError, sweep_db.sqlite3.Error) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    try:
        sweep_db.check_robot(con, robot, args.db)
    except sweep_db.SweepDbError as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    costs = sweep.cost_model(con)
    parser = sweep.build_parser()
    defaults = mod.default_point()
    total_pts = missing_pts = 0
    work = 0.0
    for _, a in studies:
        spec = sweep.build_spec(parser.parse_args(a), defaults)
        have = sweep_db.existing(con, spec.groups())
        for p in spec.points():
            total_pts += 1
            if point_key(p) not in have:
                missing_pts += 1
                work += sweep.predicted_wall(p, costs)
    share = adaptive_share_from_db(con, AdaptiveParams()) if args.adaptive else None
    con.close()
    full_s = work / workers
    print(f"{PROG}: {len(studies)} studies, {total_pts} grid points, {missing_pts} not yet in {args.db}")
    print(f"{PROG}: expected duration on {workers} worker(s): full grid at most {sweep.fmt_duration(full_s)}; "
          f"with --adaptive about {sweep.fmt_duration(full_s * (share or ADAPTIVE_WORK_SHARE))} "
          f"({100 * (share or ADAPTIVE_WORK_SHARE):.0f} % of the work, "
          f"{'replayed on this database' if share else 'as measured on model A'})"
          + (" -- running adaptive" if args.adaptive else ""), flush=True)
    if args.dry_run:
        return 0
    common = ["--db", str(args.db)]
    if args.build:
        common += ["--build", str(args.build)]
    if args.workers:
        common += ["--workers", str(args.workers)]
    if args.scheduler:
        common += ["--scheduler", args.scheduler]
    if args.adaptive:
        common.append("--adaptive")
    if args.no_progress:
        common.append("--no-progress")
    for name, a in studies:
        print(f"{PROG}: study: {name}", flush=True)
        rc = sweep.main(a + common)
        if rc != 0:
            print(f"{PROG}: the study '{name}' stopped (exit {rc}); run ./trunk paper again to continue",
                  file=sys.stderr)
            return rc
    rargs = ["--db", str(args.db), "--out", str(args.out)] + (["--build", str(args.build)] if args.build else [])
    rc = report.main(rargs)
    if rc != 0 or not args.robust:
        return rc
    return robust(args)


# The robust maps: the tuner under the robot (each link's mass ±15 %, the head ±30 %, Kd ±30 %, a winch
# lag of 0-40 ms), cheap: a success probability of 0.8 shown with 60 robots, a map of 8 x 8 cells of 20 robots.
ROBUST = ["--spread", "masses=15%,head-mass=30%,kd=30%,tension-tau=0:0.04", "--min-success", "0.8", "--robots", "60",
          "--trials", "20", "--polish", "8", "--verify-robots", "200", "--map-robots", "20", "--map-cells", "8"]


def robust(args) -> int:
    from .tune import cli as tune
    for model in ("A", "B", "C"):
        print(f"{PROG}: robust map: model {model}", flush=True)
        targs = ["--model", model, *ROBUST, "--study", str(args.db.with_name("robust.db")),
                 "--report", str(args.out / f"robust_{model}")]
        targs += (["--build", str(args.build)] if args.build else []) + (["--workers", str(args.workers)]
                                                                         if args.workers else [])
        targs += ["--scheduler", args.scheduler] if args.scheduler else []
        rc = tune.main(targs)
        if rc not in (0, 1):  # 1: no setting reaches the probability (the map is still written)
            return rc
    return 0


if __name__ == "__main__":
    sys.exit(main())
