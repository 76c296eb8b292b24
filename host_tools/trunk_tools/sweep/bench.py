"""Sweep throughput: runs per second on one core (in-process, the binding called directly) and its
scaling over pool workers, on a fixed sample of the article's grid (model A, Kd 10, K_low and Ts drawn
uniformly over 100..2000 and 0.05..5.0 with a fixed seed: the same mix of short failures and long
successes as the real study). Prints the figures; `--json` for a machine-readable line.

    python -m trunk_tools.sweep.bench [--points 40] [--workers 1,2] [--build DIR]
    ./trunk bench --sweep
"""
from __future__ import annotations

import argparse
import json
import os
import random
import sys
import time
from pathlib import Path

from .executors import make_pool, run_chunks
from .grid import native_point
from .native import NativeMissing, load, module_dir


def sample_points(mod, n: int, seed: int = 1) -> list[dict]:
    rng = random.Random(seed)
    d = mod.default_point()
    pts = []
    for _ in range(n):
        p = dict(d, model="A", k_low=100.0 * rng.randint(1, 20), ts=rng.randint(5, 500) / 100)
        pts.append(native_point(p))
    return pts


def sim_seconds(results: list[dict]) -> float:
    return sum(r["t_end_s"] + 1.0 for r in results)  # + settling


def bench_inprocess(mod, pts: list[dict]) -> dict:
    mod.run_batch(pts[:2])  # warm caches
    t0 = time.perf_counter()
    res = mod.run_batch(pts)
    el = time.perf_counter() - t0
    return {"runs": len(pts), "wall_s": el, "runs_per_s": len(pts) / el, "sim_s_per_wall_s": sim_seconds(res) / el,
            "mean_run_ms": 1e3 * el / len(pts)}


def chunked(points: list[dict], workers: int, per_worker: int = 8) -> list[list[dict]]:
    """The points in about per_worker chunks per worker, each of consecutive points (as a sweep hands them
    out: seconds of work per task, so that a Dask worker's per-task cost is small beside it)."""
    size = max(1, -(-len(points) // (per_worker * workers)))
    return [points[i:i + size] for i in range(0, len(points), size)]


def bench_pool(mod_dir: str, pts: list[dict], workers: int, dask_local: bool = False, chunk: bool = True) -> dict:
    """A process pool's throughput, or with dask_local a Dask LocalCluster's of as many worker processes
    (its start-up and the workers' first import are not timed). The work goes in chunks (chunk=False: one
    point per task, the per-task cost measured with it)."""
    pool = make_pool(mod_dir, workers, dask_local=dask_local)
    try:
        # start-up and every worker's import, not timed (as many warm-up tasks as window slots)
        run_chunks(pool, [[p] for p in pts[:2] * workers], lambda c, r: None)
        t0 = time.perf_counter()
        n = 0

        def done(chunk, payload):
            nonlocal n
            n += len(payload["results"])
        work = pts * workers  # the same work per worker at every pool size
        run_chunks(pool, chunked(work, workers) if chunk else [[p] for p in work], done)
        el = time.perf_counter() - t0
    finally:
        pool.close()
    return {"workers": workers, "runs": n, "wall_s": el, "runs_per_s": n / el, "runs_per_s_per_worker": n / el / workers}


def dask_against_pool(mod_dir: str, pts: list[dict], workers: int, reps: int = 3) -> dict:
    """The Dask LocalCluster's runs/s against the process pool's, both of `workers` processes, both started and
    warm, measured in turns (pool, Dask, pool, ...) on the same chunks so that a shared machine's load falls on
    both alike; medians of `reps` turns each and their ratio."""
    import statistics
    pools = {"pool": make_pool(mod_dir, workers), "dask": make_pool(mod_dir, workers, dask_local=True)}
    rates: dict[str, list[float]] = {"pool": [], "dask": []}
    try:
        for p in pools.values():  # start-up and every worker's import, not timed
            run_chunks(p, [[x] for x in pts[:2] * workers], lambda c, r: None)
        work = chunked(pts * workers, workers)
        for _ in range(reps):
            for name, p in pools.items():
                t0 = time.perf_counter()
                run_chunks(p, work, lambda c, r: None)
                rates[name].append(len(pts) * workers / (time.perf_counter() - t0))
    finally:
        for p in pools.values():
            p.close()
    pool, dask = statistics.median(rates["pool"]), statistics.median(rates["dask"])
    return {"pool_runs_per_s": pool, "dask_runs_per_s": dask, "dask_over_pool": dask / pool, "turns": reps,
            "chunks": len(chunked(pts * workers, workers))}


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="sweep bench", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--points", type=int, default=40, help="runs in the sample (default 40)")
    ap.add_argument("--workers", default=None, help="pool sizes, comma list (default 1..cores)")
    ap.add_argument("--build", type=Path, default=None, help="CMake build folder (default build/ or $TRUNK_BUILD_DIR)")
    ap.add_argument("--json", action="store_true", help="print the figures as one JSON document on stdout (the text on stderr)")
    args = ap.parse_args(argv)
    if args.points < 2:
        ap.error("--points must be >= 2")
    cores = os.cpu_count() or 1
    try:
        sizes = [int(x) for x in args.workers.split(",")] if args.workers else list(range(1, cores + 1))
    except ValueError:
        ap.error("--workers takes a comma list of integers")
    if any(s < 1 for s in sizes):
        ap.error("--workers: sizes must be >= 1")
    mdir = module_dir(args.build)
    try:
        mod = load(mdir)
    except NativeMissing as e:
        print(f"sweep bench: error: {e}", file=sys.stderr)
        return 2
    text = sys.stderr if args.json else sys.stdout
    pts = sample_points(mod, args.points)
    one = bench_inprocess(mod, pts)
    print(f"sweep throughput, {args.points} runs of model A over the article's grid (seeded sample), "
          f"{cores} cores; settle-once snapshot: {'yes' if mod.uses_settle_snapshot() else 'no (each run settles)'}", file=text)
    print(f"  in-process, one core: {one['runs_per_s']:.2f} runs/s, mean run {one['mean_run_ms']:.0f} ms, "
          f"{one['sim_s_per_wall_s']:.0f}x real time", file=text)
    scaling = []
    for w in sizes:
        r = bench_pool(str(mdir), pts, w)
        scaling.append(r)
        print(f"  pool of {w}: {r['runs_per_s']:.2f} runs/s ({r['runs_per_s_per_worker']:.2f} per worker, "
              f"speed-up {r['runs_per_s'] / scaling[0]['runs_per_s']:.2f} over 1 worker)", file=text)
    if args.json:
        print(json.dumps({"in_process": one, "pool": scaling, "cores": cores}))
    return 0


if __name__ == "__main__":
    sys.exit(main())
