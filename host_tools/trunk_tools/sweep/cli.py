"""`./trunk sweep`: SIL runs over a parameter grid, stored one row per run in SQLite.

    ./trunk sweep --model A --kp 100:2000:100 --ts 0.05:5.0:0.01 [--kd 10] [--db out/sweeps.sqlite]
                  [--workers N] [--scheduler tcp://HOST:PORT | --dask-local] [--adaptive]
                  [--tension-tau 0:0.2:0.02] [--hip-torque-limit 300:1000:100]

Ranges are start:stop:step (inclusive), a comma list, or one value; --model takes a comma list.
Every run executes in-process in native code (the trunk_sil_native binding, a batch of points per
call) on every core; the main process alone writes the database, one transaction per finished batch,
so a sweep killed at any moment and started again runs only the points still missing. Rows made by
another binary count as present unless --rerun-stale. --adaptive refines the success/failure
boundaries instead of running the whole grid (adaptive.py) and says how many runs it saved.

On a Dask cluster: start a scheduler (`.venv/bin/dask scheduler`) and, on every machine, workers from a
checkout with the same build at the same path, one thread each (a run is single-threaded native code):
`PYTHONPATH=host_tools .venv/bin/dask worker tcp://HOST:8786 --nthreads 1 --nworkers N`; then
`./trunk sweep ... --scheduler tcp://HOST:8786`. Each row records the binary its worker ran.
"""
from __future__ import annotations

import argparse
import os
import random
import shlex
import signal
import sys
import time
from collections import defaultdict
from pathlib import Path

from ..robot_file import RobotFileError, read as read_robot_file, split_for_sweep
from ..outputs import OutputError
from ..outputs import check as check_outputs
from ..sim import trunk_sim
from . import db as sweep_db
from .adaptive import AdaptiveParams, refine_many
from .grid import (KEY_NAMES, MODELS, SweepError, SweepSpec, check_resolution, native_point, parse_range, point_key,
                   predicted_work, settle_key, to_float)
from .labels import label_of, row_label
from .native import NativeMissing, code_version, load, module_dir

PROG = "trunk sweep"
# Seconds per physics step and per control cycle of one run on one core, before the database has
# any measurement (fitted from its rows afterwards): measured on the project's 2-core machine.
DEFAULT_COST = {"jointed": (2.0e-6, 4.0e-6), "rigid": (1.0e-6, 2.0e-6)}


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    g = ap.add_argument_group("the grid")
    g.add_argument("--model", default="A", help="trunk models, comma list of A, B, C, rigid (default A)")
    g.add_argument("--kp", help="K_low range in N·m/rad (required unless every model is rigid)")
    g.add_argument("--ts", required=True, help="Ts range in s")
    g.add_argument("--kd", default="10", help="trunk damping Kd range, N·m·s/rad (default 10)")
    g.add_argument("--tension-tau", default="0", help="winch lag tau_T range in s (default 0: ideal)")
    g.add_argument("--hip-torque-limit", default="0", help="hip torque limit range in N·m, 0 = none (default)")
    f = ap.add_argument_group("fixed parameters (as trunk-sim run)")
    f.add_argument("--robot-file", type=Path, default=None, metavar="FILE.json",
                   help="a robot that is not the model's (./trunk sim run --help): its values of the options here "
                        "are their defaults (the command line wins), the rest goes to every run; the database "
                        "holds one robot")
    f.add_argument("--k-high", default="5000", help="K_high, stiffness before and after [N·m/rad] (default 5000)")
    f.add_argument("--support", default=None,
                   help="what supports the robot until t = Ts: arm+ground, arm, ground, trunk, both or none "
                        "(default arm+ground)")
    f.add_argument("--friction", default=None, help="friction law: two-branch or regularised (default two-branch)")
    f.add_argument("--settle", default=None, help="settling time before t = 0 [s] (default 1)")
    f.add_argument("--hold", default=None, help="simulated time after 8·Ts [s] (default 2)")
    f.add_argument("--decide-success", default=None,
                   help="end a success early once, after Ts, it has been upright, over its foot and at rest for "
                        "this long [s]; 0 = simulate to 8·Ts + hold as trunk-sim run does (default 2)")
    f.add_argument("--pitch-limit-deg", default=None, help="lower-body pitch beyond which the run is a fall [deg] "
                   "(default: off)")
    f.add_argument("--upright-fraction", default=None,
                   help="head at least F·trunk length above the hip counts as upright (default 0.8)")
    f.add_argument("--dt", default=None, help="physics step after the support is removed [s] (default 0.001)")
    f.add_argument("--dt-support", default=None, help="physics step while the support is present [s] (default 0.001)")
    f.add_argument("--control-hz", default=None, help="control rate of firmware and twin [Hz] (default 1000)")
    r = ap.add_argument_group("running")
    r.add_argument("--db", type=Path, default=Path("out/sweeps.sqlite"), help="SQLite database (default out/sweeps.sqlite)")
    r.add_argument("--workers", type=int, default=None, help="worker processes (default: every core)")
    r.add_argument("--scheduler", default=None, help="run on the Dask cluster at tcp://HOST:PORT")
    r.add_argument("--dask-local", action="store_true", help="run on a Dask LocalCluster instead of a process pool")
    r.add_argument("--adaptive", action="store_true", help="refine the outcome boundaries instead of the full grid")
    r.add_argument("--coarse", type=int, default=AdaptiveParams.coarse, help="adaptive: first-pass Ts stride")
    r.add_argument("--zoom-stride", type=int, default=AdaptiveParams.zoom_stride,
                   help="adaptive: first-pass Ts stride for Ts <= --zoom-ts")
    r.add_argument("--zoom-ts", type=float, default=AdaptiveParams.zoom_ts,
                   help=f"adaptive: Ts below which --zoom-stride applies [s] (default {AdaptiveParams.zoom_ts:g})")
    r.add_argument("--rerun-stale", action="store_true", help="re-run points stored by another binary (rows replaced)")
    r.add_argument("--retry-errors", action="store_true", help="re-run points whose run failed with an error")
    r.add_argument("--chunk-seconds", type=float, default=1.0, help="work per batch handed to a worker (default 1 s)")
    r.add_argument("--dry-run", action="store_true", help="print what would run and its expected duration; runs nothing, creates no file")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--build", type=Path, default=None, help="CMake build folder (default build/ or $TRUNK_BUILD_DIR)")
    return ap


def _one(option: str, text: str, name: str) -> float:
    vals = parse_range(option, text)
    if len(vals) != 1:
        raise SweepError(f"{option} takes one value")
    check_resolution(name, option, vals)
    return to_float(vals[0])


def build_spec(args, defaults: dict) -> SweepSpec:
    models = [m.strip() for m in args.model.split(",") if m.strip()]
    if not models:
        raise SweepError("--model: no model given")
    for m in models:
        if m not in MODELS:
            raise SweepError(f"--model: unknown trunk model '{m}' (expected {', '.join(MODELS)})")
    if len(set(models)) != len(models):
        raise SweepError("--model: a model is listed twice")

    def axis(option: str, text: str, name: str, positive: bool = False, nonneg: bool = False) -> list[float]:
        vals = parse_range(option, text)
        check_resolution(name, option, vals)
        for v in vals:
            if positive and v <= 0:
                raise SweepError(f"{option}: values must be > 0, got {v}")
            if nonneg and v < 0:
                raise SweepError(f"{option}: values must be >= 0, got {v}")
        return [to_float(v) for v in vals]

    jointed = [m for m in models if m != "rigid"]
    if jointed and args.kp is None:
        raise SweepError(f"--kp is required for model {', '.join(jointed)} (K_low range in N.m/rad)")
    k_low = axis("--kp", args.kp, "k_low", positive=True) if args.kp is not None else []
    ts = axis("--ts", args.ts, "ts", positive=True)
    kd = axis("--kd", args.kd, "kd", nonneg=True)
    tau = axis("--tension-tau", args.tension_tau, "tension_tau", nonneg=True)
    lim = axis("--hip-torque-limit", args.hip_torque_limit, "hip_torque_limit", nonneg=True)

    fixed = {n: defaults[n] for n in KEY_NAMES if n not in ("model", "k_low", "ts", "kd", "tension_tau", "hip_torque_limit")}
    fixed["k_high"] = _one("--k-high", args.k_high, "k_high")
    for opt, name in (("support", "support"), ("friction", "friction")):
        v = getattr(args, opt)
        if v is not None:
            fixed[name] = v
    for opt, name in (("settle", "settle"), ("hold", "hold"), ("decide_success", "decide_success"),
                      ("pitch_limit_deg", "pitch_limit_deg"),
                      ("upright_fraction", "upright_fraction"), ("dt", "dt"), ("dt_support", "dt_support")):
        v = getattr(args, opt)
        if v is not None:
            fixed[name] = _one("--" + opt.replace("_", "-"), v, name)
    if args.control_hz is not None:
        hz = _one("--control-hz", args.control_hz, "control_hz")
        if hz <= 0:
            raise SweepError("--control-hz must be > 0")
        period = 1e6 / hz
        if abs(period - round(period)) > 1e-9:
            raise SweepError("--control-hz must give a whole number of microseconds")
        fixed["control_period_us"] = int(round(period))
    spec = SweepSpec(models, k_low, ts, kd, tau, lim, fixed)
    spec.check_size()  # before any point is made
    return spec


def validate_points(mod, spec: SweepSpec) -> None:
    """Every distinct value once (the checks are per parameter), in a full point: clear errors before
    any run instead of a failed batch later."""
    for g in spec.groups():
        ks = spec.k_axis(g)
        probes = {(ks[0], spec.ts[0]), (ks[-1], spec.ts[-1])}
        probes |= {(k, spec.ts[0]) for k in ks} | {(ks[0], t) for t in spec.ts}
        for k, t in sorted(probes):
            p = dict(g, k_low=k, ts=t)
            try:
                mod.validate(native_point(p))
            except ValueError as e:
                raise SweepError(f"model {g['model']}, K_low {k:g}, Ts {t:g}: {e}") from None


# ---------------------------------------------------------------------------------------------------
# Throughput model


def connect_db(path: Path, dry_run: bool):
    """The sweep database; for a dry run without creating or changing a file: the database read-only, or,
    where there is none yet, an empty one in a temporary folder removed at exit."""
    if not dry_run:
        return sweep_db.connect(path)
    if Path(path).exists():
        return sweep_db.connect(path, readonly=True)
    import atexit
    import shutil
    import tempfile
    tmp = tempfile.mkdtemp(prefix="trunk-sweep-dry-run-")
    atexit.register(shutil.rmtree, tmp, True)
    return sweep_db.connect(Path(tmp) / "empty.sqlite")


def cost_model(con) -> dict[str, tuple[float, float]]:
    """Seconds per physics step and per cycle of one run on one core, per model, fitted (least squares,
    no intercept) from the database's rows; defaults where it has too few."""
    out = {}
    for model in MODELS:
        rows = con.execute("SELECT steps, cycles, wall_s FROM runs WHERE model = ? AND error IS NULL AND wall_s > 0 "
                           "ORDER BY id DESC LIMIT 2000", (model,)).fetchall()
        default = DEFAULT_COST["rigid" if model == "rigid" else "jointed"]
        if len(rows) < 20:
            out[model] = default
            continue
        sxx = sum(r[0] * r[0] for r in rows); syy = sum(r[1] * r[1] for r in rows)
        sxy = sum(r[0] * r[1] for r in rows)
        sxw = sum(r[0] * r[2] for r in rows); syw = sum(r[1] * r[2] for r in rows)
        det = sxx * syy - sxy * sxy
        if det <= 0:
            out[model] = default
            continue
        a = (sxw * syy - syw * sxy) / det
        b = (syw * sxx - sxw * sxy) / det
        if a <= 0 or b <= 0:  # collinear data: one rate for both
            r = sum(x[2] for x in rows) / sum(x[0] + 2 * x[1] for x in rows)
            a, b = r, 2 * r
        out[model] = (a, b)
    return out


def predicted_wall(p: dict, costs: dict) -> float:
    steps, cycles = predicted_work(p)
    a, b = costs[p["model"]]
    return a * steps + b * cycles


def fmt_duration(s: float) -> str:
    if s < 90:
        return f"{s:.0f} s"
    if s < 5400:
        return f"{s / 60:.1f} min"
    return f"{s / 3600:.2f} h"


# ---------------------------------------------------------------------------------------------------
# Running and storing


class Progress:
    """A cost-weighted progress bar on stderr (tqdm): the ETA follows the predicted work, which grows
    with Ts, not the run count."""

    def __init__(self, enabled: bool, desc: str):
        self.bar = None
        self.runs = 0
        self.total_runs = 0
        self.t0 = time.monotonic()
        if enabled:
            from tqdm import tqdm
            self.desc = desc
            self.bar = tqdm(total=0.0, desc=desc, file=sys.stderr, dynamic_ncols=True, mininterval=0.5,
                            bar_format="{desc} {percentage:3.0f}%|{bar}| [{elapsed}<{remaining}]")

    def add(self, runs: int, work: float) -> None:
        self.total_runs += runs
        if self.bar is not None:
            self.bar.total = (self.bar.total or 0.0) + work
            self._post()
            self.bar.refresh()

    def done(self, runs: int, work: float) -> None:
        self.runs += runs
        if self.bar is not None:
            self._post()
            self.bar.update(work)

    def _post(self) -> None:
        el = max(time.monotonic() - self.t0, 1e-9)
        self.bar.set_description_str(f"{self.desc} {self.runs}/{self.total_runs} runs, {self.runs / el:.1f} runs/s",
                                     refresh=False)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


class Sweeper:
    """Runs points through the pool and stores their rows (the single writer)."""

    def __init__(self, mod, mod_dir: str, con, version, sweep_id: int, pool, costs: dict, chunk_s: float,
                 replace: bool, progress: Progress):
        self.mod, self.mod_dir, self.con, self.version = mod, mod_dir, con, version
        self.sweep_id, self.pool, self.costs, self.chunk_s = sweep_id, pool, costs, chunk_s
        self.replace, self.progress = replace, progress
        self.stored = 0
        self.ran = 0
        self.wall_sum = 0.0
        self.foreign_binaries: set[str] = set()

    def chunks(self, points: list[dict]) -> list[list[dict]]:
        by_group: dict[tuple, list[dict]] = defaultdict(list)
        for p in points:
            by_group[settle_key(p)].append(p)
        out: list[list[dict]] = []
        for pts in by_group.values():
            cur: list[dict] = []
            acc = 0.0
            for p in pts:
                cur.append(p)
                acc += predicted_wall(p, self.costs)
                if acc >= self.chunk_s:
                    out.append(cur)
                    cur, acc = [], 0.0
            if cur:
                out.append(cur)
        random.Random(0).shuffle(out)  # even mix of cheap and dear chunks: a steady rate, an honest ETA
        return out

    def run(self, points: list[dict]) -> dict[tuple, dict]:
        """Run the points, store each chunk's rows in one transaction; results by point key."""
        results: dict[tuple, dict] = {}
        if not points:
            return results
        self.progress.add(len(points), sum(predicted_wall(p, self.costs) for p in points))
        from .executors import run_chunks

        def on_done(chunk: list[dict], payload: dict) -> None:
            res = payload["results"]
            if payload["binary_sha256"] != self.version.binary_sha256:
                self.foreign_binaries.add(payload["binary_sha256"])
            version = self.version if payload["binary_sha256"] == self.version.binary_sha256 else \
                type(self.version)(self.version.describe, self.version.commit, payload["binary_sha256"],
                                   self.version.settle_snapshot)
            rows = []
            for p, r in zip(chunk, res):
                if r.get("invalid"):
                    raise SweepError(f"model {p['model']}, K_low {p['k_low']:g}, Ts {p['ts']:g}: {r['error']}")
                rows.append(sweep_db.result_row(p, r, version, self.sweep_id, payload["worker"]))
                results[point_key(p)] = r
                if "wall_s" in r and r["wall_s"]:
                    self.wall_sum += r["wall_s"]
            self.stored += sweep_db.insert_rows(self.con, rows, replace=self.replace, sweep_id=self.sweep_id)
            self.ran += len(rows)
            self.progress.done(len(chunk), sum(predicted_wall(p, self.costs) for p in chunk))

        run_chunks(self.pool, self.chunks(points), on_done, prepare=native_point)
        return results


def run_adaptive(sw: Sweeper, spec: SweepSpec, have: dict[tuple, object], params: AdaptiveParams,
                 fresh: set[tuple]) -> dict:
    """Refine every settling group's map at once (each round's points in one batch)."""
    groups = spec.groups()
    maps = [(len(spec.k_axis(g)), spec.ts) for g in groups]
    known: list[dict[tuple[int, int], str]] = []
    for g in groups:
        kn = {}
        for r, k in enumerate(spec.k_axis(g)):
            for j, t in enumerate(spec.ts):
                key = point_key(dict(g, k_low=k, ts=t))
                if key in have and key not in fresh:
                    kn[(r, j)] = row_label(have[key])
        known.append(kn)

    def lookup(triples):
        pts = [dict(groups[m], k_low=spec.k_axis(groups[m])[r], ts=spec.ts[j]) for m, r, j in triples]
        res = sw.run(pts)
        return {t: label_of(res[point_key(p)].get("outcome", "error"), res[point_key(p)].get("success"),
                            res[point_key(p)].get("static")) for t, p in zip(triples, pts)}

    state = refine_many(maps, lookup, params, known)
    grid = sum(n * len(ts) for n, ts in maps)
    used = sum(len(row) for rows in state for row in rows)
    work_grid = sum(predicted_wall(p, sw.costs) for p in spec.points())
    work_used = sum(predicted_wall(dict(groups[m], k_low=spec.k_axis(groups[m])[r], ts=spec.ts[j]), sw.costs)
                    for m, rows in enumerate(state) for r, row in enumerate(rows) for j in row)
    return {"grid": grid, "used": used, "work_grid": work_grid, "work_used": work_used}


def robot_defaults(ap: argparse.ArgumentParser, argv: list[str] | None) -> str:
    """A --robot-file's values of the sweep's own options become their defaults (so the command line wins);
    returns the rest as the points' `robot` text ("" without a robot file). RobotFileError, ValueError."""
    pre = argparse.ArgumentParser(add_help=False)
    pre.add_argument("--robot-file", type=Path, default=None, help=argparse.SUPPRESS)
    pre.add_argument("--build", type=Path, default=None, help=argparse.SUPPRESS)
    ns, _ = pre.parse_known_args(argv)
    if ns.robot_file is None:
        return ""
    robot = read_robot_file(ns.robot_file)
    # trunk-sim's own check of the whole file (keys, types, ranges): the same line as `sim run` gives
    trunk_sim.check(ns.build, ["--robot-file", str(ns.robot_file), "--ts", "1", "--kp", "1000"])
    own, rest = split_for_sweep(robot)
    ap.set_defaults(**own)
    return rest


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()

    def fail(msg: str, code: int = 2) -> int:
        print(f"{PROG}: error: {msg}", file=sys.stderr)
        return code

    try:
        robot = robot_defaults(ap, argv if argv is not None else sys.argv[1:])
    except (RobotFileError, ValueError) as e:
        return fail(str(e))
    except trunk_sim.TrunkSimError as e:
        return fail(str(e), 1)
    args = ap.parse_args(argv)

    if args.workers is not None and args.workers < 1:
        return fail("--workers must be >= 1")
    if not (args.chunk_seconds > 0):
        return fail("--chunk-seconds must be > 0")
    if args.adaptive and (args.coarse < 1 or args.zoom_stride < 1):
        return fail("--coarse and --zoom-stride must be >= 1")
    if args.scheduler and args.dask_local:
        return fail("--scheduler and --dask-local exclude each other")
    try:  # a dry run too: the plan is for the database a real run would write
        check_outputs([("--db", args.db, "sqlite")])
    except OutputError as e:
        return fail(str(e))
    mod_dir = module_dir(args.build)
    try:
        mod = load(mod_dir)
    except NativeMissing as e:
        return fail(str(e))
    try:
        spec = build_spec(args, mod.default_point())
        if robot:
            spec.fixed["robot"] = robot
        validate_points(mod, spec)
    except SweepError as e:
        return fail(str(e))

    try:
        con = connect_db(args.db, args.dry_run)
        sweep_db.check_robot(con, robot, args.db)
    except sweep_db.SweepDbError as e:
        return fail(str(e))
    except (OSError, RuntimeError, sweep_db.sqlite3.Error) as e:
        return fail(f"cannot open the database {args.db}: {e}")
    version = code_version(mod)
    groups = spec.groups()
    have = sweep_db.existing(con, groups)
    points = spec.points()
    grid_keys = {point_key(p) for p in points}
    present = {k: r for k, r in have.items() if k in grid_keys}
    stale = {k for k, r in present.items() if r["binary_sha256"] != version.binary_sha256}
    errors = {k for k, r in present.items() if r["outcome"] == "error"}
    redo = (stale if args.rerun_stale else set()) | (errors if args.retry_errors else set())
    costs = cost_model(con)
    workers = args.workers or os.cpu_count() or 1

    print(f"{PROG}: {len(points)} grid points in {len(groups)} settling group(s); {len(present)} already stored"
          + (f" ({len(stale)} by another binary{', re-run' if args.rerun_stale else ', kept: --rerun-stale re-runs them'})"
             if stale else "")
          + (f", {len(errors)} with errors{' (re-run)' if args.retry_errors else ''}" if errors else "")
          + f"; code {version.label}" + ("" if version.settle_snapshot else ", each run settles afresh"),
          file=sys.stderr)
    missing = [p for p in points if point_key(p) not in present or point_key(p) in redo]
    work = sum(predicted_wall(p, costs) for p in missing)
    est = work / workers
    if args.adaptive:
        print(f"{PROG}: adaptive refinement; the full grid's {len(missing)} missing runs would take up to "
              f"{fmt_duration(est)} on {workers} worker(s)", file=sys.stderr)
    else:
        print(f"{PROG}: {len(missing)} runs to make, expected at most {fmt_duration(est)} on {workers} worker(s)",
              file=sys.stderr)
    if args.dry_run:
        return 0

    params = AdaptiveParams(args.coarse, args.zoom_stride, args.zoom_ts)
    options = {k: v for k, v in vars(args).items() if k not in ("build", "db")}
    options["db"] = str(args.db)
    if args.robot_file is not None:
        options["robot_file"] = str(args.robot_file)
    def on_term(signum, frame):
        raise KeyboardInterrupt
    # Installed before the sweep's row exists: a SIGTERM/SIGHUP at any moment ends it as `interrupted`
    # (a SIGKILL cannot be caught: the next sweep on the database marks that row `killed`).
    old_handlers = {s: signal.signal(s, on_term) for s in (signal.SIGTERM, signal.SIGHUP)}
    sweep_id = sweep_db.start_sweep(con, " ".join(shlex.quote(a) for a in (argv if argv is not None else sys.argv[1:])),
                                    spec.to_json(), args.adaptive,
                                    dict(options, adaptive_params=params.to_json()), version.label, len(points))
    t0 = time.monotonic()
    progress = Progress(not args.no_progress and bool(args.adaptive or missing), "sweep")
    status, summary, code = "interrupted", "", 0
    pool = sw = None

    try:
        if missing or args.adaptive:
            from .executors import make_pool
            pool = make_pool(str(mod_dir), workers, args.scheduler, args.dask_local)
            sw = Sweeper(mod, str(mod_dir), con, version, sweep_id, pool, costs, args.chunk_seconds,
                         replace=bool(redo), progress=progress)
            if args.adaptive:
                st = run_adaptive(sw, spec, present, params, redo)
                saved = st["grid"] - st["used"]
                summary = (f"adaptive: {st['used']} of {st['grid']} grid points run or reused, {saved} runs saved "
                           f"({100 * saved / max(st['grid'], 1):.1f} %); predicted work "
                           f"{fmt_duration(st['work_used'])} of the full grid's {fmt_duration(st['work_grid'])} "
                           "(one core)")
            else:
                sw.run(missing)
        status = "done"
    except SweepError as e:
        status, code = "failed", fail(str(e))
    except KeyboardInterrupt:
        code = 130
    except Exception as e:  # a worker died, the cluster went away, the disk is full, ...
        status, code = "failed", fail(f"{type(e).__name__}: {e}", 1)
    finally:
        for sig, handler in old_handlers.items():
            signal.signal(sig, handler)
        progress.close()
        if pool is not None:
            pool.close(cancel=status != "done")
        try:
            sweep_db.finish_sweep(con, sweep_id, sw.ran if sw else 0, status)
        except sweep_db.sqlite3.Error:
            pass
    if code == 130:
        print(f"{PROG}: interrupted: the runs finished so far are stored; run the same command to continue",
              file=sys.stderr)
    if code:
        return code
    el = time.monotonic() - t0
    n = sw.ran if sw else 0
    workers = pool.workers if pool else workers
    rate = (f", {n / el:.1f} runs/s ({n / el / workers:.2f} per worker), mean run "
            f"{sw.wall_sum / max(n, 1) * 1e3:.0f} ms") if n else ""
    print(f"{PROG}: ran {n} runs in {fmt_duration(el)}" + (f" on a {pool.name} of {workers} worker(s)" if pool else "")
          + f"{rate}; {sw.stored if sw else 0} new rows in {args.db}")
    if summary:
        print(f"{PROG}: {summary}")
    if sw and sw.foreign_binaries:
        print(f"{PROG}: warning: {len(sw.foreign_binaries)} worker binary(ies) differ from the local build; "
              "their rows carry their own binary hash", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
