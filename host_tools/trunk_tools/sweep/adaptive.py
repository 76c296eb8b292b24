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

`evaluate_map` replays the procedure on a complete map (labels looked up, not run) and reports the runs
it needs and the agreement of its inferred map with the full one (report/adaptive_check.py runs it on a
database).
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

from .labels import UNKNOWN, is_success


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
                   if is_success(inferred[r][j]) == is_success(full[r][j]))
    return {"points": n_rows * n, "runs": runs, "rounds": rounds, "agree_labels": agree, "agree_success": agree_ok,
            "run_columns": [sorted(r) for r in rows]}
