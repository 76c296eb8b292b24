"""The tuner against brute force (`./trunk bench`): its wall time and SIL runs to its answer, beside the
full-grid Monte Carlo of the same robots over the same grid (every cell, every robot) and that grid's answer
(the quickest cell whose Wilson lower bound reaches the same --min-success).

    python -m trunk_tools.tune.bench [--quick] [--build DIR] [--json]
"""
from __future__ import annotations

import argparse
import io
import json
import sys
import tempfile
import time
from pathlib import Path

# The robot: each link's mass ±15 %, the head ±30 %, Kd ±30 %, a winch lag of 0–40 ms.
SPREAD = "masses=15%,head-mass=30%,kd=30%,tension-tau=0:0.04"
PROBLEM = ["--model", "A", "--kp", "100:400:100", "--ts", "0.08:0.30:0.01", "--robots", "60", "--min-success", "0.8",
           "--trials", "15", "--polish", "8", "--verify-robots", "200", "--spread", SPREAD]
QUICK = ["--model", "A", "--kp", "200", "--ts", "0.1,0.15", "--robots", "40", "--min-success", "0.8",
         "--trials", "2", "--polish", "1", "--verify-robots", "10", "--spread", SPREAD]


def tune_figures(build: Path | None, quick: bool, log=sys.stderr) -> dict:
    from ..sweep.executors import make_pool
    from .cli import build_parser, prepare, solve
    from .montecarlo import MonteCarlo, Setting, wilson
    with tempfile.TemporaryDirectory(prefix="tune-bench-") as tmp:
        argv = [*(QUICK if quick else PROBLEM), "--study", str(Path(tmp) / "bench.db")]
        if build is not None:
            argv += ["--build", str(build)]
        args = build_parser().parse_args(argv)
        print(f"tune bench: the tuner on model A, {SPREAD}", file=log, flush=True)
        t0 = time.perf_counter()
        doc = solve(args, io.StringIO())
        tuner_wall = time.perf_counter() - t0
        c = prepare(args)
        settings = [Setting(k, t, c.k_high) for k in c.kp for t in c.ts]
        print(f"tune bench: the full-grid Monte Carlo, {len(settings)} cells x {c.n_robots} robots", file=log, flush=True)
        pool = make_pool(str(c.mdir), c.workers)
        try:
            mc = MonteCarlo(pool, c.base_point, c.robots, pool.workers)
            t1 = time.perf_counter()
            outs = mc.many(settings, range(c.n_robots))
            grid_wall = time.perf_counter() - t1
        finally:
            pool.close(cancel=True)
    ok = [(s, wilson(o.k, o.n)[0]) for s, o in zip(settings, outs) if wilson(o.k, o.n)[0] >= args.min_success]
    grid_best = min(ok, key=lambda x: (x[0].ts, -x[1], x[0].k_low))[0].as_dict() if ok else None
    rec = doc.get("recommended")

    def setting(d: dict | None) -> str | None:  # a figure is a number or a text (bench_table)
        return None if d is None else f"K_low {d['k_low']:g}, Ts {d['ts']:g}"

    det = doc.get("deterministic_optimum")
    return {"tune/tuner_wall_s": tuner_wall, "tune/tuner_sil_runs": doc["sil_runs"],
            "tune/tuner_trials": doc["trials"], "tune/full_grid_wall_s": grid_wall, "tune/full_grid_sil_runs": mc.runs,
            "tune/same_answer": (rec is None and grid_best is None) or bool(
                rec and grid_best and rec["k_low"] == grid_best["k_low"] and rec["ts"] == grid_best["ts"]),
            "tune/recommended": setting(rec), "tune/full_grid_answer": setting(grid_best),
            "tune/recommended_verified_p": doc["verification"]["p"] if rec else None,
            "tune/deterministic_optimum": setting(det),
            "tune/deterministic_optimum_verified_p": det["verification"]["p"] if det else None}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="tune bench", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a tiny problem (the command works; no figure means much)")
    ap.add_argument("--build", type=Path, default=None, help="CMake build folder (default build/)")
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON document")
    args = ap.parse_args(argv)
    f = tune_figures(args.build, args.quick)
    print(json.dumps(f) if args.json else "\n".join(f"{k:40s} {v}" for k, v in f.items()))
    return 0


if __name__ == "__main__":
    sys.exit(main())
