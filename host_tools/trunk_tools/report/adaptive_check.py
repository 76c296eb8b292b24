"""How well adaptive refinement (sweep/adaptive.py) maps the outcomes, checked on a database holding full grids:
replayed there (each settling group's complete map, labels looked up, not run), or, with --adaptive-db,
the maps a real --adaptive sweep stored (inferred points included) compared with the full ones.

    python -m trunk_tools.report.adaptive_check --db FULL [--adaptive-db ADAPTIVE]
"""
from __future__ import annotations

import argparse
import sys

from ..sweep import db as sweep_db
from ..sweep.adaptive import AdaptiveParams, evaluate_map
from ..sweep.grid import SETTLE_NAMES
from ..sweep.labels import NOT_RUN, is_success, row_label
from .data import load_maps


def compare_databases(full_db, adaptive_db) -> int:
    """Agreement of an adaptive sweep's maps (report/data.py, inference included) with full grids."""
    full = {tuple(m.group[n] for n in SETTLE_NAMES): m for m in load_maps(full_db)}
    tot = agree = agree_ok = runs = 0
    for m in load_maps(adaptive_db):
        f = full.get(tuple(m.group[n] for n in SETTLE_NAMES))
        if f is None:
            continue
        fr = {k: r for r, k in enumerate(f.k)}
        fc = {t: j for j, t in enumerate(f.ts)}
        n = a = ok = 0
        for r, k in enumerate(m.k):
            for j, t in enumerate(m.ts):
                if k not in fr or t not in fc or f.labels[fr[k], fc[t]] == NOT_RUN:
                    continue
                x, y = m.labels[r, j], f.labels[fr[k], fc[t]]
                n += 1
                a += x == y
                ok += is_success(x) == is_success(y)
        if n == 0:
            continue
        print(f"{m.name()}: {n} points compared, adaptive ran {len(m.rows)}; agreement {100 * a / n:.2f} % (labels), "
              f"{100 * ok / n:.2f} % (success/failure)")
        tot, agree, agree_ok, runs = tot + n, agree + a, agree_ok + ok, runs + len(m.rows)
    if not tot:
        print("no map in common")
        return 1
    print(f"all: {tot} points, adaptive ran {runs} ({100 * runs / tot:.1f} %); agreement {100 * agree / tot:.2f} % "
          f"(labels), {100 * agree_ok / tot:.2f} % (success/failure)")
    return 0


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m trunk_tools.report.adaptive_check",
                                 description="Replay --adaptive against a database holding full grids.")
    ap.add_argument("--db", required=True, help="the sweep database holding the full grids to replay against")
    ap.add_argument("--coarse", type=int, default=AdaptiveParams.coarse,
                    help=f"first-pass Ts stride, in grid steps (default {AdaptiveParams.coarse})")
    ap.add_argument("--zoom-stride", type=int, default=AdaptiveParams.zoom_stride,
                    help=f"first-pass Ts stride for Ts <= --zoom-ts (default {AdaptiveParams.zoom_stride})")
    ap.add_argument("--zoom-ts", type=float, default=AdaptiveParams.zoom_ts,
                    help=f"Ts below which --zoom-stride applies [s] (default {AdaptiveParams.zoom_ts:g})")
    ap.add_argument("--no-neighbours", action="store_true",
                    help="do not refine where the next row has a boundary")
    ap.add_argument("--adaptive-db", default=None,
                    help="instead of replaying: compare the maps of a real --adaptive sweep in this database "
                         "(inferred points included) with the full grids in --db")
    args = ap.parse_args(argv)
    if args.adaptive_db:
        return compare_databases(args.db, args.adaptive_db)
    p = AdaptiveParams(args.coarse, args.zoom_stride, args.zoom_ts, not args.no_neighbours)
    con = sweep_db.connect(args.db, readonly=True)
    groups: dict[tuple, dict] = {}
    for row in con.execute("SELECT * FROM runs"):
        g = groups.setdefault(tuple(row[n] for n in SETTLE_NAMES), {})
        g[(row["k_low"], row["ts"])] = row
    tot = {"points": 0, "runs": 0, "agree_labels": 0, "agree_success": 0, "cost_full": 0.0, "cost_adaptive": 0.0}
    for key, pts in groups.items():
        ks = sorted({k for k, _ in pts})
        tss = sorted({t for _, t in pts})
        if len(pts) != len(ks) * len(tss):
            print(f"group {dict(zip(SETTLE_NAMES, key))}: not a full grid ({len(pts)} of {len(ks) * len(tss)}), skipped")
            continue
        full = [[row_label(pts[(k, t)]) for t in tss] for k in ks]
        ev = evaluate_map(full, tss, p)
        cost = [[pts[(k, t)]["wall_s"] or 0.0 for t in tss] for k in ks]
        c_full = sum(map(sum, cost))
        c_ad = sum(cost[r][j] for r, cols in enumerate(ev["run_columns"]) for j in cols)
        name = f"model {key[0]} kd {key[1]:g} tau {key[3]:g} limit {key[4]:g}"
        print(f"{name}: {ev['points']} points, adaptive runs {ev['runs']} ({100 * ev['runs'] / ev['points']:.1f} %), "
              f"rounds {ev['rounds']}, agreement {100 * ev['agree_labels'] / ev['points']:.2f} % (labels), "
              f"{100 * ev['agree_success'] / ev['points']:.2f} % (success/failure), "
              f"run time {c_ad:.0f} s of {c_full:.0f} s")
        for k in ("points", "runs", "agree_labels", "agree_success"):
            tot[k] += ev[k]
        tot["cost_full"] += c_full
        tot["cost_adaptive"] += c_ad
    if tot["points"]:
        print(f"all: {tot['points']} points, {tot['runs']} runs ({100 * tot['runs'] / tot['points']:.1f} %), saved "
              f"{tot['points'] - tot['runs']}; agreement {100 * tot['agree_labels'] / tot['points']:.2f} % (labels), "
              f"{100 * tot['agree_success'] / tot['points']:.2f} % (success/failure); run time (sum of wall_s) "
              f"{tot['cost_adaptive']:.0f} s of {tot['cost_full']:.0f} s")
    return 0


if __name__ == "__main__":
    sys.exit(main())
