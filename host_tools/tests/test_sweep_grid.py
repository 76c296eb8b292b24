"""Sweep ranges (decimal-safe, inclusive) and the adaptive refinement, on synthetic maps whose
boundaries are known by construction."""
from __future__ import annotations

from decimal import Decimal

import pytest

from trunk_tools.sweep.adaptive import AdaptiveParams, evaluate_map, infer, initial_columns, refine
from trunk_tools.sweep.grid import SweepError, SweepSpec, check_resolution, parse_range


def test_range_is_inclusive_and_exact():
    ts = [float(v) for v in parse_range("--ts", "0.05:5.0:0.01")]
    assert len(ts) == 496
    assert ts == [float(f"{k / 100:.2f}") for k in range(5, 501)]  # the doubles of "0.05" ... "5.00"
    assert ts[1] == 0.06 and ts[-1] == 5.0
    assert [float(v) for v in parse_range("--kp", "100:2000:100")] == [100.0 * k for k in range(1, 21)]
    # stop not on the step: every start + k*step <= stop
    assert parse_range("--x", "0:1:0.3") == [Decimal("0"), Decimal("0.3"), Decimal("0.6"), Decimal("0.9")]
    assert parse_range("--x", "2.5") == [Decimal("2.5")]
    assert parse_range("--x", "3,1,2") == [Decimal(1), Decimal(2), Decimal(3)]


@pytest.mark.parametrize("text, words", [
    ("5:0.05:0.01", "above stop"), ("0:1:0", "step must be > 0"), ("1:2:x", "not a number"), ("", "empty"),
    ("1:2", "start:stop:step"), ("inf", "finite"), ("1,1", "twice"), ("1:2:3:4", "start:stop:step"),
])
def test_bad_ranges(text, words):
    with pytest.raises(SweepError, match=words):
        parse_range("--ts", text)


def test_resolution_of_the_start_command():
    check_resolution("ts", "--ts", parse_range("--ts", "0.05:0.1:0.001"))
    with pytest.raises(SweepError, match="0.001"):
        check_resolution("ts", "--ts", [Decimal("0.0505")])
    with pytest.raises(SweepError, match="0.1"):
        check_resolution("k_low", "--kp", [Decimal("100.05")])


def test_rigid_trunk_has_one_k_row():
    spec = SweepSpec(["A", "rigid"], [100.0, 200.0], [0.1, 0.2, 0.3], [10.0], [0.0], [0.0],
                     {"k_high": 5000.0})
    pts = spec.points()
    assert spec.size() == len(pts) == 2 * 3 + 3
    assert {p["k_low"] for p in pts if p["model"] == "rigid"} == {5000.0}


# ---- adaptive refinement ------------------------------------------------------------------------

def synthetic_map(n_rows: int, n_cols: int, label) -> list[list[str]]:
    return [[label(r, j) for j in range(n_cols)] for r in range(n_rows)]


def test_initial_columns_cover_ends_coarse_and_zoom():
    ts = [0.05 + 0.01 * j for j in range(496)]
    cols = initial_columns(ts, AdaptiveParams(coarse=16, zoom_stride=4, zoom_ts=0.75))
    assert cols[0] == 0 and cols[-1] == 495
    assert all(j in cols for j in range(0, 496, 16))
    assert all(j in cols for j in range(0, 71, 4))  # Ts <= 0.75 s is index 70
    assert 72 not in cols  # beyond the zoom only the coarse stride


def test_boundaries_are_found_exactly_and_runs_are_saved():
    # success for a band of Ts that moves with K_low; failure kinds on either side
    def label(r, j):
        lo, hi = 20 + 3 * r, 150 + 5 * r
        return "fell_forward" if j < lo else ("success_dynamic" if j <= hi else "fell_backward")
    n_rows, n = 20, 496
    full = synthetic_map(n_rows, n, label)
    ts = [0.05 + 0.01 * j for j in range(n)]
    ev = evaluate_map(full, ts, AdaptiveParams())
    assert ev["agree_labels"] == ev["points"]  # every boundary located to one grid step
    assert ev["runs"] < 0.25 * ev["points"]


def test_island_between_coarse_points_is_caught_through_the_neighbouring_row():
    # a success island 3 columns wide in rows 5..9 whose columns shift by 4 per row: in rows 6..8 it
    # sits between coarse points (stride 16) of those rows, but its edges are seen in row 5 and 9,
    # whose island lies on a coarse column.
    def label(r, j):
        if 5 <= r <= 9:
            c = 96 + 4 * (r - 5) if r not in (5, 9) else 96 if r == 5 else 112
            if c - 1 <= j <= c + 1:
                return "success_static"
        return "not_upright"
    full = synthetic_map(12, 200, label)
    ts = [1.0 + 0.01 * j for j in range(200)]  # all beyond the zoom
    with_nb = evaluate_map(full, ts, AdaptiveParams(coarse=16, neighbours=True))
    without = evaluate_map(full, ts, AdaptiveParams(coarse=16, neighbours=False))
    assert with_nb["agree_labels"] == with_nb["points"]
    assert without["agree_labels"] < without["points"]  # what the neighbour rule is for


def test_infer_fills_between_agreeing_neighbours_only():
    row = {0: "a", 4: "a", 5: "b", 9: "b"}
    assert infer(row, 11) == ["a"] * 5 + ["b"] * 5 + ["?"]


def test_refine_uses_known_labels_and_runs_nothing_twice():
    full = synthetic_map(3, 64, lambda r, j: "x" if j < 30 + r else "y")
    ts = [2.0 + 0.01 * j for j in range(64)]
    asked: list[tuple[int, int]] = []

    def lookup(points):
        asked.extend(points)
        return {(r, j): full[r][j] for r, j in points}

    p = AdaptiveParams(coarse=8)
    rows, _ = refine(3, ts, lookup, p)
    assert len(asked) == len(set(asked))
    asked.clear()
    known = {(r, j): lab for r, row in enumerate(rows) for j, lab in row.items()}
    rows2, _ = refine(3, ts, lookup, p, known)
    assert asked == [] and rows2 == rows  # a resumed refinement with every label known runs nothing
