"""`./trunk tune`: the setting (K_low, Ts; K_high the model's) to put on a robot that is not the model, with a
measured margin.

    ./trunk tune --model A --spread kd=30%,tension-tau=0:0.04,masses=15%,head-mass=30% --objective quickest \\
        --min-success 0.99 [--seed N] [--robots N] [--trials N] [--study out/tune.db] [--report DIR] [--json]
    ./trunk tune --model A --robot-file identified.json ...   # the fit beside it: identified.fit.json

1. The robots: N drawn once from the uncertainty (the seed's; the same robots for every setting: common
   random numbers, so two settings are compared on the same robots).
2. The deterministic map of the nominal robot over the grid: its boundary (the quickest success per K_low)
   and its optimum; the search starts there.
3. The search: Optuna's seeded TPE over the grid cells, each trial a Monte Carlo of the setting over the N
   robots (stopped as soon as it cannot reach --min-success), constrained on the Wilson lower bound of the
   success probability; then a polish of the best cell's neighbours. The study lives in --study (SQLite): the
   same command resumes it.
4. The answer, re-measured on --verify-robots fresh robots: its success probability with its Wilson
   interval, its peak hip torque (median, 95th percentile), its margin to the deterministic boundary, and
   beside it the deterministic optimum's probability on the same fresh robots.
"""
from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np

from ..robot_file import RobotFileError, read as read_robot_file
from ..outputs import OutputError, check_database, check_folder, write_text
from ..sweep.api import _axis
from ..sweep.grid import SweepError
from ..sweep.native import NativeMissing, binary_sha256, load, module_dir
from .search import POLISH, Problem, SEARCH, START, best_feasible, completed, measured, run_search, storage, study_name
from .montecarlo import MonteCarlo, Outcomes, Setting, TuneError, robots_needed, wilson
from .uncertainty import UncertaintyError, fit_beside, make

PROG = "trunk tune"
DEFAULT_KP, DEFAULT_TS = "100:2000:100", "0.05:1.0:0.01"
DET_BLOCK = 8  # Ts values per K_low per round of the deterministic scan (one settling)


def build_parser() -> argparse.ArgumentParser:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--model", default=None, help="trunk preset A, B or C (default: the robot file's, else A)")
    ap.add_argument("--robot-file", type=Path, default=None, metavar="FILE.json",
                    help="the robot (a JSON object of trunk-sim's options without dashes); its fit FILE.fit.json, "
                    "if present, is the default uncertainty")
    u = ap.add_argument_group("uncertainty (one of them; --spread may add parameters the fit does not have)")
    u.add_argument("--uncertainty", type=Path, default=None, metavar="FIT.json",
                   help="a fit document (./trunk identify's identified.fit.json): robots drawn from the normal of "
                   "its estimates and covariance, draws outside the physical ranges drawn again")
    u.add_argument("--spread", default=None, metavar="SPEC",
                   help="robot-file keys, comma separated: NAME=P%% (uniform within ±P %% of the nominal; masses: "
                   "each link independently) or NAME=LO:HI (uniform), e.g. kd=30%%,tension-tau=0:0.04,masses=15%%")
    ap.add_argument("--objective", choices=("quickest", "lowest-peak-torque"), default="quickest",
                    help="quickest: the smallest Ts; lowest-peak-torque: the smallest 95th percentile of the peak hip "
                    "torque over the successful runs (default quickest)")
    ap.add_argument("--min-success", type=float, default=0.99,
                    help="the Wilson 95 %% lower bound of the success probability must reach this (default 0.99)")
    ap.add_argument("--seed", type=int, default=1, help="seed of the robots and the sampler (default 1)")
    ap.add_argument("--robots", type=int, default=None,
                    help="robots per trial (default: 1.25 x the fewest that can show --min-success, at least 100)")
    ap.add_argument("--verify-robots", type=int, default=1000,
                    help="fresh robots for the answer's re-measurement (default 1000)")
    ap.add_argument("--trials", type=int, default=60, help="TPE trials in the study (default 60; a setting that "
                    "cannot reach --min-success costs a few dozen runs)")
    ap.add_argument("--polish", type=int, default=24, help="at most this many trials on the best cell's neighbours "
                    "after the TPE trials (default 24)")
    ap.add_argument("--kp", default=DEFAULT_KP, help=f"the K_low grid, start:stop:step or a list (default {DEFAULT_KP})")
    ap.add_argument("--ts", default=DEFAULT_TS, help=f"the Ts grid (default {DEFAULT_TS})")
    ap.add_argument("--k-high", type=float, default=None, help="K_high (default the model's, 5000 N·m/rad)")
    ap.add_argument("--study", type=Path, default=Path("out/tune.db"),
                    help="the Optuna study's SQLite file (default out/tune.db; several studies may share it)")
    ap.add_argument("--report", type=Path, default=None, metavar="DIR",
                    help="write the maps (PNG) and index.html there: the success probability over (K_low, Ts) on a "
                    "coarse grid, the trials, the optimisation history")
    ap.add_argument("--map-robots", type=int, default=30, help="robots per cell of the report's map (default 30)")
    ap.add_argument("--map-cells", type=int, default=10, help="at most this many K_low and Ts values on the map's "
                    "grid (a subsample of the search grid; default 10)")
    ap.add_argument("--workers", type=int, default=None, help="local worker processes (default: the cores)")
    ap.add_argument("--scheduler", default=None, metavar="ADDR", help="run on the Dask scheduler at ADDR "
                    "(tcp://HOST:PORT or tls://...)")
    ap.add_argument("--dask-local", action="store_true", help="run on a Dask LocalCluster of --workers processes")
    ap.add_argument("--build", type=Path, default=None, help="CMake build folder (default build/)")
    ap.add_argument("--json", action="store_true", help="print the answer as one JSON document on stdout (progress "
                    "on stderr)")
    return ap


class Usage(ValueError):
    """Bad input: one line, exit 2."""


def grid(option: str, text: str, name: str) -> list[float]:
    """A grid axis as the sweep takes it (decimal-exact, on HOST_CMD's resolution)."""
    try:
        return _axis(option, name, text)
    except ValueError as e:
        raise Usage(str(e)) from None


def percentile(values, q: float):
    v = np.asarray([x for x in values if x is not None and math.isfinite(x)], dtype=float)
    return float(np.percentile(v, q)) if len(v) else None


def cell_attrs(s: Setting, i: int, j: int, o: Outcomes) -> dict:
    lo, hi = wilson(o.k, o.n)
    ok = [p for p, good in zip(o.peak_hip_torque_Nm, o.success) if good]
    return {"k_low": s.k_low, "ts": s.ts, "k_high": s.k_high, "k_low_i": i, "ts_i": j, "robots_run": o.n,
            "robots": o.robots_planned, "successes": o.k, "lower_bound": lo, "upper_bound": hi,
            "stopped_early": o.stopped_early, "peak_median_Nm": percentile(o.peak_hip_torque_Nm, 50),
            "peak_p95_Nm": percentile(o.peak_hip_torque_Nm, 95), "peak_p95_success_Nm": percentile(ok, 95),
            "sil_runs": o.n}


def deterministic_map(mc: MonteCarlo, kp: list[float], ts: list[float], k_high: float, full: bool,
                      log) -> dict:
    """The nominal robot over the grid: per K_low the quickest success (ascending Ts in blocks; the whole grid
    where `full`), every run's outcome and peak hip torque."""
    cells: dict[tuple[int, int], dict] = {}
    quickest: dict[int, int] = {}
    nxt = {i: 0 for i in range(len(kp))}
    while True:
        todo = []
        left = [i for i in range(len(kp)) if not ((i in quickest and not full) or nxt[i] >= len(ts))]
        size = len(ts) if full else max(DET_BLOCK, math.ceil(4 * mc.workers * DET_BLOCK / max(len(left), 1)))
        for i in left:
            block = range(nxt[i], min(len(ts), nxt[i] + size))
            todo += [(i, j) for j in block]
            nxt[i] = block.stop
        if not todo:
            break
        outs = mc.many([Setting(kp[i], ts[j], k_high) for i, j in todo], [0])
        for (i, j), o in zip(todo, outs):
            cells[(i, j)] = {"success": o.success[0], "peak_Nm": o.peak_hip_torque_Nm[0], "outcome": o.outcome[0]}
            if o.success[0] and (i not in quickest or j < quickest[i]):
                quickest[i] = j
        print(f"tune: deterministic map: {len(cells)} runs, quickest success found for {len(quickest)} of "
              f"{len(kp)} K_low", file=log, flush=True)
    return {"cells": [[i, j, c["success"], c["peak_Nm"], c["outcome"]] for (i, j), c in sorted(cells.items())],
            "quickest": {str(i): j for i, j in sorted(quickest.items())}}


def deterministic_optimum(det: dict, objective: str) -> tuple[int, int] | None:
    succ = [(i, j, p) for i, j, s, p, _ in det["cells"] if s]
    if not succ:
        return None
    if objective == "quickest":
        i, j, _ = min(succ, key=lambda c: (c[1], c[2] if c[2] is not None else math.inf, c[0]))
    else:
        i, j, _ = min(succ, key=lambda c: (c[2] if c[2] is not None else math.inf, c[1], c[0]))
    return i, j


def main(argv: list[str] | None = None) -> int:
    ap = build_parser()
    args = ap.parse_args(argv)
    log = sys.stderr
    try:
        return run(args, log)
    except (Usage, UncertaintyError, TuneError, OutputError, NativeMissing, RobotFileError, SweepError) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2


def run(args, log) -> int:
    doc = solve(args, log)
    if args.json:
        print(json.dumps(doc, indent=2))
    else:
        print_text(doc)
    return 0 if doc.get("recommended") else 1


def prepare(args) -> SimpleNamespace:
    """Everything the tuner needs, checked before anything runs: the problem, the robots (drawn from the seed:
    the search's and, independent of them, the verification's), the binding."""
    # --- the input, all of it checked before anything runs
    if not (0.0 < args.min_success < 1.0):
        raise Usage(f"--min-success must be in (0, 1), got {args.min_success:g}")
    for opt, v, lo in (("--trials", args.trials, 1), ("--polish", args.polish, 0), ("--verify-robots", args.verify_robots, 1),
                       ("--map-robots", args.map_robots, 1), ("--map-cells", args.map_cells, 2)):
        if v < lo:
            raise Usage(f"{opt} must be >= {lo}, got {v}")
    base: dict = read_robot_file(args.robot_file) if args.robot_file is not None else {}
    model = args.model or base.get("model") or "A"
    if isinstance(base.get("model"), str) and args.model and base["model"] != args.model:
        raise Usage(f"--model {args.model}: the robot file {args.robot_file} is of model {base['model']}")
    if model not in ("A", "B", "C"):
        raise Usage(f"--model: '{model}' is not a jointed trunk preset (A, B, C): the tuner chooses K_low and Ts")
    base.pop("model", None)
    fit_path = args.uncertainty
    if fit_path is None and args.spread is None:
        if args.robot_file is None:
            raise Usage("give the uncertainty: --spread NAME=P%,... or --uncertainty FIT.json (or --robot-file "
                        "FILE.json with its FILE.fit.json beside it)")
        beside = fit_beside(args.robot_file)
        if not beside.exists():
            raise Usage(f"--robot-file {args.robot_file}: no fit beside it ({beside}); give --uncertainty FIT.json "
                        "or --spread NAME=P%,...")
        fit_path = beside
    unc = make(model, base, args.spread, fit_path, args.build)
    kp = grid("--kp", args.kp, "k_low")
    ts = grid("--ts", args.ts, "ts")
    needed = robots_needed(args.min_success)
    n_robots = args.robots if args.robots is not None else max(100, math.ceil(1.25 * needed))
    if n_robots < 1:
        raise Usage(f"--robots must be >= 1, got {n_robots}")
    if n_robots < needed:
        raise Usage(f"--robots {n_robots}: even {n_robots} successes of {n_robots} give a Wilson lower bound of "
                    f"{wilson(n_robots, n_robots)[0]:.4f} < --min-success {args.min_success:g}; use at least "
                    f"{needed} robots")
    check_database("--study", args.study)
    if args.report is not None:
        check_folder("--report", args.report)
    if args.workers is not None and args.workers < 1:
        raise Usage(f"--workers must be >= 1, got {args.workers}")
    mdir = module_dir(args.build)
    mod = load(mdir)
    defaults = mod.default_point()
    k_high = args.k_high if args.k_high is not None else defaults["k_high"]
    base_point = dict(defaults, model=model)
    centre_fields = unc.point_fields(None)
    for probe in (Setting(kp[0], ts[0], k_high), Setting(kp[-1], ts[-1], k_high)):
        try:
            mod.validate(dict(base_point, **centre_fields[0], robot=centre_fields[1], **probe.as_dict()))
        except ValueError as e:
            raise Usage(f"K_low {probe.k_low:g}, Ts {probe.ts:g}: {e}") from None

    # --- the robots (common random numbers: drawn once, from the seed)
    robots = [unc.point_fields(r) for r in unc.draw(n_robots, np.random.default_rng([args.seed, 1]))]
    verify = [unc.point_fields(r) for r in unc.draw(args.verify_robots, np.random.default_rng([args.seed, 2]))]
    try:  # a drawn robot the twin refuses is bad input (a range the table does not hold, ...)
        mod.validate(dict(base_point, **robots[0][0], robot=robots[0][1], k_low=kp[0], ts=ts[0], k_high=k_high))
    except ValueError as e:
        raise Usage(f"a drawn robot: {e}") from None

    version = binary_sha256(mod)
    problem_doc = {"model": model, "robot": base, "uncertainty": unc.key(), "objective": args.objective,
                   "min_success": args.min_success, "seed": args.seed, "robots": n_robots, "kp": kp, "ts": ts,
                   "k_high": k_high, "binary": version[:16]}
    name = study_name(problem_doc)
    problem = Problem(args.objective, args.min_success, kp, ts)
    workers = args.workers or (os.cpu_count() or 1)
    args.study.parent.mkdir(parents=True, exist_ok=True)

    return SimpleNamespace(model=model, base=base, unc=unc, kp=kp, ts=ts, n_robots=n_robots, mdir=mdir, mod=mod, k_high=k_high, base_point=base_point, centre_fields=centre_fields, robots=robots, verify=verify, problem_doc=problem_doc, name=name, problem=problem, workers=workers)


def solve(args, log) -> dict:
    """The answer's document (what --json prints); Usage, UncertaintyError, TuneError, ... for bad input."""
    t0 = time.monotonic()
    c = prepare(args)
    model, base, unc, kp, ts, n_robots = c.model, c.base, c.unc, c.kp, c.ts, c.n_robots
    mdir, k_high, base_point, centre_fields = c.mdir, c.k_high, c.base_point, c.centre_fields
    robots, verify, problem_doc, name, problem, workers = c.robots, c.verify, c.problem_doc, c.name, c.problem, c.workers
    import optuna
    from optuna.samplers import TPESampler
    from ..sweep.executors import make_pool

    store = storage(args.study)

    sampler = TPESampler(seed=args.seed, multivariate=True, n_startup_trials=8)
    study = optuna.create_study(study_name=name, storage=store, sampler=sampler, direction="minimize",
                                load_if_exists=True)
    for k, v in (("problem", json.dumps(problem_doc, sort_keys=True)),):
        if k not in study.user_attrs:
            study.set_user_attr(k, v)
    print(f"{PROG}: study {name} in {args.study} ({len(completed(study))} trials so far); {n_robots} robots per "
          f"trial, grid {len(kp)} K_low x {len(ts)} Ts", file=log, flush=True)

    runs = {"deterministic": 0, "search": 0, "verification": 0, "map": 0}
    pool = make_pool(str(mdir), workers, args.scheduler, args.dask_local)
    try:
        workers = pool.workers
        mc_nominal = MonteCarlo(pool, base_point, [centre_fields], workers)
        mc = MonteCarlo(pool, base_point, robots, workers)
        mc_verify = MonteCarlo(pool, base_point, verify, workers)

        # --- the deterministic map (kept in the study: a rerun does not repeat it)
        det_key = f"deterministic:{'full' if args.objective != 'quickest' else 'scan'}"
        det = study.user_attrs.get(det_key)
        if det is None:
            det = deterministic_map(mc_nominal, kp, ts, k_high, args.objective != "quickest", log)
            study.set_user_attr(det_key, det)
        runs["deterministic"] = mc_nominal.runs
        det_opt = deterministic_optimum(det, args.objective)

        # --- the search
        def evaluate(i: int, j: int) -> dict:
            s = Setting(kp[i], ts[j], k_high)
            before = mc.runs
            o = mc.one(s, range(n_robots), args.min_success)
            a = cell_attrs(s, i, j, o)
            a["sil_runs"] = mc.runs - before
            return a

        counts = run_search(study, problem, evaluate, args.trials, args.polish, det_opt, log)
        runs["search"] = mc.runs
        best = best_feasible(study, problem)
        trials_all = completed(study)
        sil_study = sum(t.user_attrs.get("sil_runs", 0) for t in trials_all)

        doc: dict = {"model": model, "robot_file": str(args.robot_file) if args.robot_file else None,
                     "objective": args.objective, "min_success": args.min_success, "seed": args.seed,
                     "robots": n_robots, "verify_robots": args.verify_robots,
                     "grid": {"kp": args.kp, "ts": args.ts, "k_high": k_high},
                     "uncertainty": dict(unc.describe(), rejected_draws=unc.rejected,
                                         rejected_note="fit draws outside a physical range, drawn again"
                                         if unc.fit is not None else None),
                     "study": {"file": str(args.study), "name": name}}
        det_setting = Setting(kp[det_opt[0]], ts[det_opt[1]], k_high) if det_opt else None
        rec = Setting(best.user_attrs["k_low"], best.user_attrs["ts"], k_high) if best else None

        # --- the answer, re-measured on fresh robots (kept in the study too)
        to_verify = [s for s in (rec, det_setting) if s is not None]
        to_verify = list(dict.fromkeys(to_verify))
        ver: dict[Setting, dict] = {}
        missing = []
        for s in to_verify:
            key = f"verify:{s.k_low!r}:{s.ts!r}:{args.verify_robots}"
            if key in study.user_attrs:
                ver[s] = study.user_attrs[key]
            else:
                missing.append(s)
        if missing:
            print(f"{PROG}: re-measuring {len(missing)} setting(s) on {args.verify_robots} fresh robots", file=log, flush=True)
            for s, o in zip(missing, mc_verify.many(missing, range(args.verify_robots))):
                ver[s] = o.summary()
                study.set_user_attr(f"verify:{s.k_low!r}:{s.ts!r}:{args.verify_robots}", ver[s])
        runs["verification"] = mc_verify.runs

        quickest = {int(i): j for i, j in det["quickest"].items()}
        if rec is not None:
            a = best.user_attrs
            v = ver[rec]
            qi = quickest.get(a["k_low_i"])
            doc["recommended"] = rec.as_dict()
            doc["success"] = {"robots": a["robots_run"], "successes": a["successes"],
                              "p": a["successes"] / a["robots_run"], "wilson95": [a["lower_bound"], a["upper_bound"]],
                              "trial": best.number}
            lo_s, hi_s = a["lower_bound"], a["upper_bound"]
            doc["verification"] = dict(v, within_search_interval=bool(lo_s <= v["p"] <= hi_s),
                                       intervals_overlap=bool(v["wilson95"][0] <= hi_s and lo_s <= v["wilson95"][1]),
                                       meets_min_success=bool(v["wilson95"][0] >= args.min_success))
            if not doc["verification"]["meets_min_success"]:
                # the search picks the quickest cell that passed on its robots: near the threshold that is
                # optimistic (the winner's curse); the fresh robots say so
                doc["warning"] = (f"on {v['robots']} fresh robots the lower bound is {v['wilson95'][0]:.3f} < "
                                  f"--min-success {args.min_success:g}: the search's robots flattered this setting; "
                                  "use more --robots (or a slower Ts)")
            doc["peak_hip_torque_Nm"] = v["peak_hip_torque_Nm"]
            doc["margin"] = {"deterministic_quickest_ts": ts[qi] if qi is not None else None,
                             "ts_margin_s": round(rec.ts - ts[qi], 9) if qi is not None else None,
                             "grid_steps": a["ts_i"] - qi if qi is not None else None,
                             "note": "Ts above the nominal robot's quickest success at this K_low"}
        else:
            doc["recommended"] = None
            closest = max(trials_all, key=lambda t: t.user_attrs["lower_bound"], default=None)
            doc["error"] = (f"no setting of the grid reached a lower bound of {args.min_success:g} in "
                            f"{len(trials_all)} trials" + (f" (best: K_low {closest.user_attrs['k_low']:g}, Ts "
                                                            f"{closest.user_attrs['ts']:g}, "
                                                            f"{closest.user_attrs['lower_bound']:.3f})" if closest else ""))
        if det_setting is not None:
            doc["deterministic_optimum"] = dict(det_setting.as_dict(), verification=ver[det_setting],
                                                peak_hip_torque_nominal_Nm=next(
                                                    (c[3] for c in det["cells"] if (c[0], c[1]) == det_opt), None))
        else:
            doc["deterministic_optimum"] = None
        doc["trials"] = len(trials_all)
        doc["trials_by_phase"] = {ph: sum(1 for t in trials_all if t.user_attrs.get("phase") == ph)
                                  for ph in (START, SEARCH, POLISH)}
        doc["grid_cells_measured"] = len(measured(study))
        doc["sil_runs"] = runs["deterministic"] + runs["search"] + runs["verification"]
        doc["sil_runs_by_phase"] = dict(runs)
        doc["sil_runs_study_search"] = sil_study
        doc["full_grid_monte_carlo_runs"] = len(kp) * len(ts) * n_robots
        doc["this_process"] = {"trials_evaluated": counts["evaluated"], "trials_from_study": counts["cached"]}
        doc["pool"] = {"name": pool.name, "workers": workers}

        if args.report is not None:
            from .report import write_report
            doc["report"] = str(write_report(args.report, study, problem, det, doc, mc, args.map_robots,
                                             args.map_cells, log))
    finally:
        pool.close(cancel=True)
    doc["wall_s"] = time.monotonic() - t0
    if args.report is not None:
        write_text(Path(args.report) / "tune.json", json.dumps(doc, indent=2) + "\n")
    return doc


def _p(s: dict) -> str:
    lo, hi = s["wilson95"]
    return f"{s['successes']}/{s['robots']} = {s['p']:.3f} (95 % {lo:.3f}..{hi:.3f})"


def print_text(doc: dict) -> None:
    if doc.get("recommended"):
        r = doc["recommended"]
        print(f"recommended: K_low {r['k_low']:g} N·m/rad, Ts {r['ts']:g} s, K_high {r['k_high']:g} N·m/rad "
              f"({doc['objective']}, lower bound >= {doc['min_success']:g})")
        print(f"  search Monte Carlo: {_p(doc['success'])}")
        print(f"  re-measured on fresh robots: {_p(doc['verification'])}")
        if doc.get("warning"):
            print(f"  warning: {doc['warning']}")
        pk = doc["peak_hip_torque_Nm"]
        print(f"  peak hip torque: median {pk['median']:.1f} N·m, 95th percentile {pk['p95']:.1f} N·m")
        m = doc["margin"]
        if m["deterministic_quickest_ts"] is not None:
            print(f"  margin: Ts {m['ts_margin_s']:+g} s ({m['grid_steps']} grid steps) above the nominal robot's "
                  f"quickest success at this K_low ({m['deterministic_quickest_ts']:g} s)")
    else:
        print(f"no recommendation: {doc.get('error')}")
    d = doc.get("deterministic_optimum")
    if d:
        print(f"deterministic optimum: K_low {d['k_low']:g}, Ts {d['ts']:g}: on the same fresh robots "
              f"{_p(d['verification'])}")
    print(f"{doc['trials']} trials, {doc['sil_runs']} SIL runs here ({doc['sil_runs_by_phase']}), "
          f"{doc['wall_s']:.0f} s; full-grid Monte Carlo: {doc['full_grid_monte_carlo_runs']} runs")
    if doc.get("report"):
        print(f"report: {doc['report']}")


if __name__ == "__main__":
    sys.exit(main())
