"""What changed between two sweep databases: the points both ran, whose label (outcome, successes split into
static and dynamic) differs, how far the peak hip torque moved, and how many trajectories are the same bits.
The check after a change of the twin or the firmware that should not move any outcome (or moves them on
purpose: then it counts which), over a whole study rather than the invariant's few runs.

    python -m trunk_tools.report.db_diff OLD.sqlite NEW.sqlite [--ignore decide_success] [--show 20] [--json]
    python -m trunk_tools.report.db_diff OLD.sqlite NEW.sqlite --maps [--ignore dt --ignore dt_support]

Points are matched on every key column (the run's parameters) except those given to --ignore, e.g. to
compare a study run with --decide-success 1 against one with 2.

--maps compares the maps instead (K_low x Ts per settling group, as the report draws them): every grid
point that has a label in both, run or inferred by adaptive refinement. An adaptive study's runs sit on the
boundaries, where any change of the numerics moves some; the maps say what share of the article's grid
moved, the measure model.md's step-size criterion uses (fewer than 1 % of the outcomes).

Exit status: 0 no label differs, 1 some do, 2 bad input (a file that is not a sweep database, an unknown
column, a key that --ignore makes ambiguous, no point or map in common).
"""
from __future__ import annotations

import argparse
import json
import statistics
import sys
from dataclasses import asdict, dataclass, field

from ..sweep import db as sweep_db
from ..sweep.grid import KEY_NAMES, SETTLE_NAMES
from ..sweep.labels import NOT_RUN, is_success, row_label
from .data import Map, load_maps

# A point in the output: its model, K_low, Ts and Kd (the rest of the key is usually the same for a study).
SHOWN_KEYS = ("model", "k_low", "ts", "kd")


@dataclass
class Diff:
    in_both: int = 0
    only_old: int = 0
    only_new: int = 0
    labels_differ: int = 0
    success_to_failure: int = 0
    failure_to_success: int = 0
    same_trajectory: int = 0
    peak_hip_torque_change_max_percent: float | None = None
    peak_hip_torque_change_median_percent: float | None = None
    changed: list[dict] = field(default_factory=list)  # every point whose label differs, old and new label


class DiffError(ValueError):
    """Two databases that cannot be compared as asked: one line for the user."""


def _count_change(d: "Diff | MapDiff", old_label: str, new_label: str) -> bool:
    """Count a point's label change in d (labels_differ and its direction); True if it changed."""
    if old_label == new_label:
        return False
    d.labels_differ += 1
    d.success_to_failure += is_success(old_label) and not is_success(new_label)
    d.failure_to_success += is_success(new_label) and not is_success(old_label)
    return True


def _rows(path, match: tuple[str, ...]) -> dict[tuple, object]:
    con = sweep_db.connect(path, readonly=True)
    try:
        out: dict[tuple, object] = {}
        for key, row in sweep_db.existing(con).items():
            k = tuple(v for n, v in zip(KEY_NAMES, key) if n in match)
            if k in out:
                raise DiffError(f"{path}: two runs share the key without the ignored columns "
                                f"({dict(zip(match, k))}): compare on more columns")
            out[k] = row
        return out
    finally:
        con.close()


def diff(old_path, new_path, ignore: tuple[str, ...] = ()) -> Diff:
    unknown = [c for c in ignore if c not in KEY_NAMES]
    if unknown:
        raise DiffError(f"unknown key column(s) {', '.join(unknown)} (the key: {', '.join(KEY_NAMES)})")
    match = tuple(n for n in KEY_NAMES if n not in ignore)
    old, new = _rows(old_path, match), _rows(new_path, match)
    if old and new and not old.keys() & new.keys():
        raise DiffError("no point is in both databases: --ignore the key columns that differ between them "
                        "(e.g. decide_success)")
    d = Diff(only_old=len(old.keys() - new.keys()), only_new=len(new.keys() - old.keys()))
    changes: list[float] = []
    for k in sorted(old.keys() & new.keys(), key=repr):
        a, b = old[k], new[k]
        d.in_both += 1
        la, lb = row_label(a), row_label(b)
        if _count_change(d, la, lb):
            point = {n: v for n, v in zip(match, k) if n in SHOWN_KEYS}
            d.changed.append({**point, "old": la, "new": lb})
        if a["trajectory_sha256"] is not None and a["trajectory_sha256"] == b["trajectory_sha256"]:
            d.same_trajectory += 1
        pa, pb = a["peak_hip_torque_Nm"], b["peak_hip_torque_Nm"]
        if pa is not None and pb is not None and pa != 0:
            changes.append(100.0 * abs(pb - pa) / abs(pa))
    if changes:
        d.peak_hip_torque_change_max_percent = max(changes)
        d.peak_hip_torque_change_median_percent = statistics.median(changes)
    return d


@dataclass
class MapDiff:
    name: str
    group: dict                 # the settling group's parameters, as in the old database
    points: int = 0             # grid points labelled in both (run or inferred)
    unlabelled: int = 0         # grid points of both maps without a label in one (run neighbours that disagree)
    labels_differ: int = 0
    success_to_failure: int = 0
    failure_to_success: int = 0
    changed: list[dict] = field(default_factory=list)  # model, Kd, K_low, Ts, old and new label, run or inferred


@dataclass
class MapsDiff:
    maps: list[MapDiff] = field(default_factory=list)
    only_old: int = 0           # maps of one database without a match in the other
    only_new: int = 0
    points: int = 0
    unlabelled: int = 0
    labels_differ: int = 0
    success_to_failure: int = 0
    failure_to_success: int = 0


def _maps(path, match: tuple[str, ...]) -> dict[tuple, Map]:
    out: dict[tuple, Map] = {}
    for m in load_maps(path):
        k = tuple(m.group[n] for n in match)
        if k in out:
            raise DiffError(f"{path}: two maps share the key without the ignored columns "
                            f"({dict(zip(match, k))}): compare on more columns")
        out[k] = m
    return out


def diff_maps(old_path, new_path, ignore: tuple[str, ...] = ()) -> MapsDiff:
    axes = [c for c in ignore if c in ("k_low", "ts")]
    if axes:
        raise DiffError(f"--maps compares over K_low and Ts, the maps' axes: --ignore {axes[0]} makes no sense there")
    unknown = [c for c in ignore if c not in SETTLE_NAMES]
    if unknown:
        raise DiffError(f"unknown key column(s) {', '.join(unknown)} (the key: {', '.join(KEY_NAMES)})")
    sweep_db.connect(old_path, readonly=True).close()  # a file that is no sweep database: its one-line error
    sweep_db.connect(new_path, readonly=True).close()
    match = tuple(n for n in SETTLE_NAMES if n not in ignore)
    old, new = _maps(old_path, match), _maps(new_path, match)
    common = [k for k in old if k in new]
    if old and new and not common:
        raise DiffError("no map is in both databases: --ignore the key columns that differ between them "
                        "(e.g. dt and dt_support)")
    d = MapsDiff(only_old=len(old.keys() - new.keys()), only_new=len(new.keys() - old.keys()))
    for key in common:
        a, b = old[key], new[key]
        md = MapDiff(a.name(), dict(a.group))
        rows_b = {k: r for r, k in enumerate(b.k)}
        cols_b = {t: j for j, t in enumerate(b.ts)}
        for r, k in enumerate(a.k):
            for j, t in enumerate(a.ts):
                if k not in rows_b or t not in cols_b:
                    continue
                rb, jb = rows_b[k], cols_b[t]
                la, lb = a.labels[r, j], b.labels[rb, jb]
                if la == NOT_RUN or lb == NOT_RUN:
                    md.unlabelled += 1
                    continue
                md.points += 1
                if _count_change(md, la, lb):
                    md.changed.append({"model": a.group["model"], "kd": a.group["kd"], "k_low": k, "ts": t,
                                       "old": la, "new": lb, "old_inferred": bool(a.inferred[r, j]),
                                       "new_inferred": bool(b.inferred[rb, jb])})
        d.maps.append(md)
        d.points += md.points
        d.unlabelled += md.unlabelled
        d.labels_differ += md.labels_differ
        d.success_to_failure += md.success_to_failure
        d.failure_to_success += md.failure_to_success
    return d


def _percent(n: int, of: int) -> str:
    return f"{100.0 * n / of:.2f} %" if of else "n/a"


def maps_text(d: MapsDiff, show: int) -> str:
    lines = []
    for m in d.maps:
        lines.append(f"{m.name}: {m.points} grid points, {m.labels_differ} labels differ "
                     f"({_percent(m.labels_differ, m.points)}; {m.success_to_failure} success -> failure, "
                     f"{m.failure_to_success} failure -> success)"
                     + (f"; {m.unlabelled} without a label in one" if m.unlabelled else ""))
    lines.append(f"all {len(d.maps)} maps: {d.points} grid points, {d.labels_differ} labels differ "
                 f"({_percent(d.labels_differ, d.points)}; {d.success_to_failure} success -> failure, "
                 f"{d.failure_to_success} failure -> success); {d.unlabelled} without a label in one; "
                 f"{d.only_old} maps only in the old database, "
                 f"{d.only_new} only in the new")
    changed = [c for m in d.maps for c in m.changed]
    for c in changed[:show]:
        how = "/".join("inferred" if c[f"{s}_inferred"] else "run" for s in ("old", "new"))
        lines.append(f"  model {c['model']}, Kd {c['kd']:g}, K_low {c['k_low']:g}, Ts {c['ts']:g}: "
                     f"{c['old']} -> {c['new']} ({how})")
    if len(changed) > show:
        lines.append(f"  ... and {len(changed) - show} more (--show N, or --json for all)")
    return "\n".join(lines)


def text(d: Diff, show: int) -> str:
    lines = [f"{d.in_both} points in both ({d.only_old} only in the old database, {d.only_new} only in the new); "
             f"{d.labels_differ} labels differ ({d.success_to_failure} success -> failure, "
             f"{d.failure_to_success} failure -> success); {d.same_trajectory} trajectories the same bits"]
    if d.peak_hip_torque_change_max_percent is not None:
        lines.append(f"peak hip torque |change|: max {d.peak_hip_torque_change_max_percent:.2f} %, "
                     f"median {d.peak_hip_torque_change_median_percent:.3f} %")
    for c in d.changed[:show]:
        where = ", ".join(f"{n} {c[n]}" for n in SHOWN_KEYS if n in c)
        lines.append(f"  {where}: {c['old']} -> {c['new']}")
    if len(d.changed) > show:
        lines.append(f"  ... and {len(d.changed) - show} more (--show N, or --json for all)")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m trunk_tools.report.db_diff", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("old", help="the sweep database before the change")
    ap.add_argument("new", help="the sweep database after it")
    ap.add_argument("--ignore", action="append", default=[], metavar="COLUMN",
                    help="a key column not to match on (repeatable), e.g. decide_success")
    ap.add_argument("--show", type=int, default=20, metavar="N", help="points with a changed label to list (default 20)")
    ap.add_argument("--maps", action="store_true",
                    help="compare the maps (every grid point labelled in both, run or inferred), not the runs")
    ap.add_argument("--json", action="store_true", help="print one JSON document (every changed point) and nothing else")
    args = ap.parse_args(argv)
    if args.show < 0:
        print("db_diff: error: --show must be >= 0", file=sys.stderr)
        return 2
    try:
        if args.maps:
            md = diff_maps(args.old, args.new, tuple(args.ignore))
            print(json.dumps(asdict(md)) if args.json else maps_text(md, args.show))
            return 1 if md.labels_differ else 0
        d = diff(args.old, args.new, tuple(args.ignore))
    except (DiffError, sweep_db.SweepDbError) as e:
        print(f"db_diff: error: {e}", file=sys.stderr)
        return 2
    print(json.dumps(asdict(d)) if args.json else text(d, args.show))
    return 1 if d.labels_differ else 0


if __name__ == "__main__":
    sys.exit(main())
