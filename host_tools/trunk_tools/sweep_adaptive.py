"""Adaptive sweeps: map the boundaries between outcomes by refinement instead of running every point.

Per settling group (model, Kd, tau_T, hip limit, ...), the map is the grid K_low (rows) x Ts (columns)
and a point's *label* is its outcome, successes split into static and dynamic ones (what the maps
show). Each row is refined along Ts:

1. run a coarse set of columns: every `coarse` -th Ts, every `zoom_stride`-th for Ts <= zoom_ts (the
   article's zoom, where the quick transitions are), and the last one;
2. between two consecutive run points a < b of a row (b - a > 1), run the middle one if their labels
   differ, or if a neighbouring row (K_low one step up or down) has a label change between run points
   overlapping (a, b) -- a boundary seen next door may cross this row between points that agree;
3. repeat 2 until nothing is left to run.

Then every label change in a row lies between adjacent grid points, and each point not run is given
the label its two run neighbours share (`infer`). The runs stored are ordinary rows of the full grid:
a later full sweep into the same database runs only the points refinement skipped.

`evaluate` replays the procedure against a database that holds the full grid (labels looked up, not
run) and reports the runs it needs and the agreement of its inferred map with the full one:
`python -m trunk_tools.sweep_adaptive --db full.sqlite`.
"""
from __future__ import annotations

import argparse
import sys
from dataclasses import dataclass
from typing import Callable

UNKNOWN = "?"


def label_of(outcome: str | None, success, static) -> str:
    if outcome is None:
        return UNKNOWN
    if outcome == "success":
        return "success_static" if static else "success_dynamic"
    return outcome


def row_label(row) -> str:
    return label_of(row["outcome"], row["success"], row["static"])


@dataclass
class AdaptiveParams:
    coarse: int = 16          # Ts stride (in grid steps) of the first pass
    zoom_stride: int = 4      # ... for Ts <= zoom_ts
    zoom_ts: float = 0.75
    neighbours: bool = True   # refine where the next row has a boundary

    def to_json(self) -> dict:
        return {"coarse": self.coarse, "zoom_stride": self.zoom_stride, "zoom_ts": self.zoom_ts,
                "neighbours": self.neighbours}


def initial_columns(ts: list[float], p: AdaptiveParams) -> list[int]:
    n = len(ts)
    cols = {0, n - 1}
    cols.update(j for j in range(0, n, max(1, p.coarse)))
    cols.update(j for j in range(0, n, max(1, p.zoom_stride)) if ts[j] <= p.zoom_ts + 1e-12)
    return sorted(cols)


def _boundaries(labels: dict[int, str]) -> list[tuple[int, int]]:
    """Consecutive run points of one row whose labels differ."""
    js = sorted(labels)
    return [(a, b) for a, b in zip(js, js[1:]) if labels[a] != labels[b]]


def next_points(rows: list[dict[int, str]], p: AdaptiveParams) -> list[tuple[int, int]]:
    """(row, column) pairs to run next, from the labels known so far (row -> {column: label})."""
    todo: set[tuple[int, int]] = set()
    bounds = [_boundaries(r) for r in rows]
    for r, labels in enumerate(rows):
        js = sorted(labels)
        for a, b in zip(js, js[1:]):
            if b - a <= 1:
                continue
            split = labels[a] != labels[b]
            if not split and p.neighbours:
                for rr in (r - 1, r + 1):
                    if 0 <= rr < len(rows) and any(c1 < b and c2 > a for c1, c2 in bounds[rr]):
                        split = True
                        break
            if split:
                todo.add((r, (a + b) // 2))
    return sorted(todo)


def refine(n_rows: int, ts: list[float], lookup: Callable[[list[tuple[int, int]]], dict[tuple[int, int], str]],
           p: AdaptiveParams, known: dict[tuple[int, int], str] | None = None) -> tuple[list[dict[int, str]], int]:
    """Run the refinement of one map. lookup(points) runs (or looks up) the labels of the given
    (row, column) points. Returns the rows' labels and the number of rounds."""
    rows: list[dict[int, str]] = [dict() for _ in range(n_rows)]
    for (r, j), lab in (known or {}).items():
        rows[r][j] = lab
    first = [(r, j) for r in range(n_rows) for j in initial_columns(ts, p) if j not in rows[r]]
    rounds = 0
    batch = first
    while True:
        if batch:
            got = lookup(batch)
            for (r, j) in batch:
                rows[r][j] = got[(r, j)]
        rounds += 1
        batch = [(r, j) for r, j in next_points(rows, p) if j not in rows[r]]
        if not batch:
            return rows, rounds


def refine_many(maps: list[tuple[int, list[float]]],
                lookup: Callable[[list[tuple[int, int, int]]], dict[tuple[int, int, int], str]],
                p: AdaptiveParams, known: list[dict[tuple[int, int], str]] | None = None) -> list[list[dict[int, str]]]:
    """refine() over several maps at once, each round's points of every map in one batch (parallelism).
    maps: (rows, ts) per map; lookup takes (map, row, column) triples."""
    state = [[dict() for _ in range(n)] for n, _ in maps]
    for m, kn in enumerate(known or [{} for _ in maps]):
        for (r, j), lab in kn.items():
            state[m][r][j] = lab
    batch = [(m, r, j) for m, (n, ts) in enumerate(maps) for r in range(n) for j in initial_columns(ts, p)
             if j not in state[m][r]]
    while True:
        if batch:
            got = lookup(batch)
            for key in batch:
                m, r, j = key
                state[m][r][j] = got[key]
        batch = [(m, r, j) for m in range(len(maps)) for r, j in next_points(state[m], p) if j not in state[m][r]]
        if not batch:
            return state


def infer(row: dict[int, str], n: int) -> list[str]:
    """The labels of one row's n columns: run points as they are, the others from their two run
    neighbours when these agree (UNKNOWN when they do not, or outside the run points)."""
    out = [UNKNOWN] * n
    js = sorted(row)
    for j in js:
        out[j] = row[j]
    for a, b in zip(js, js[1:]):
        if row[a] == row[b]:
            for j in range(a + 1, b):
                out[j] = row[a]
    return out


# ---------------------------------------------------------------------------------------------------
# Evaluation against a full grid


def evaluate_map(full: list[list[str]], ts: list[float], p: AdaptiveParams) -> dict:
    """Replay refinement on a complete map (rows of labels): runs needed, agreement of the inferred map."""
    n_rows, n = len(full), len(ts)

    def lookup(points):
        return {(r, j): full[r][j] for r, j in points}

    rows, rounds = refine(n_rows, ts, lookup, p)
    runs = sum(len(r) for r in rows)
    inferred = [infer(r, n) for r in rows]
    agree = sum(1 for r in range(n_rows) for j in range(n) if inferred[r][j] == full[r][j])
    agree_ok = sum(1 for r in range(n_rows) for j in range(n)
                   if (inferred[r][j].startswith("success")) == (full[r][j].startswith("success")))
    return {"points": n_rows * n, "runs": runs, "rounds": rounds, "agree_labels": agree, "agree_success": agree_ok,
            "run_columns": [sorted(r) for r in rows]}


def compare_databases(full_db, adaptive_db) -> int:
    """Agreement of an adaptive sweep's maps (report_data, inference included) with full grids."""
    from .report_data import NOT_RUN, load_maps
    from .sweep_grid import SETTLE_NAMES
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
                ok += x.startswith("success") == y.startswith("success")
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
    from . import sweep_db
    from .sweep_grid import SETTLE_NAMES
    ap = argparse.ArgumentParser(prog="python -m trunk_tools.sweep_adaptive",
                                 description="Replay --adaptive against a database holding full grids.")
    ap.add_argument("--db", required=True)
    ap.add_argument("--coarse", type=int, default=AdaptiveParams.coarse)
    ap.add_argument("--zoom-stride", type=int, default=AdaptiveParams.zoom_stride)
    ap.add_argument("--zoom-ts", type=float, default=AdaptiveParams.zoom_ts)
    ap.add_argument("--no-neighbours", action="store_true")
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
