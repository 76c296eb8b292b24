"""`python -m trunk_tools.report.db_diff`: two sweep databases compared point by point. Two sweeps of the same
grid with the same build are the same bits (determinism across processes); an outcome changed in one is
found and counted; `--decide-success` ends runs earlier without changing a label; bad input is one line.
`--maps`: the maps of two adaptive sweeps agree on every grid point, a changed run changes its map there, maps
of two step sizes compare once dt is ignored."""
from __future__ import annotations

import json
import shutil
import sqlite3
import subprocess
import sys

import pytest

from test_sweep import HOST_TOOLS, SHORT, sweep, sweep_env

GRID = ["--model", "A", "--kp", "200,1200", "--ts", "0.05:0.15:0.05"]


def db_diff(build_dir, *args):
    return subprocess.run([sys.executable, "-m", "trunk_tools.report.db_diff", *map(str, args)], capture_output=True,
                          text=True, timeout=120, env=sweep_env(build_dir), cwd=HOST_TOOLS)


def sweep_twice(build_dir, d, grid):
    for name in ("a", "b"):
        p = sweep(build_dir, *grid, *SHORT, "--db", str(d / f"{name}.sqlite"))
        assert p.returncode == 0, p.stderr
    return d / "a.sqlite", d / "b.sqlite"


@pytest.fixture(scope="module")
def two_sweeps(build_dir, tmp_path_factory):
    return sweep_twice(build_dir, tmp_path_factory.mktemp("db_diff"), GRID)


def test_the_same_grid_swept_twice_is_the_same_bits(build_dir, two_sweeps):
    a, b = two_sweeps
    r = db_diff(build_dir, a, b, "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["in_both"] == 6 and d["only_old"] == d["only_new"] == 0
    assert d["labels_differ"] == 0 and d["same_trajectory"] == 6
    assert d["peak_hip_torque_change_max_percent"] == 0.0


def test_a_changed_outcome_is_found_and_counted(build_dir, two_sweeps, tmp_path):
    a, b = two_sweeps
    changed = tmp_path / "changed.sqlite"
    shutil.copy(b, changed)
    con = sqlite3.connect(changed)
    # Every success of the copy becomes a backward fall (as a change of the twin might make it).
    n_success = con.execute("SELECT COUNT(*) FROM runs WHERE outcome = 'success'").fetchone()[0]
    con.execute("UPDATE runs SET outcome = 'fell_backward', success = 0, static = 0 WHERE outcome = 'success'")
    con.commit()
    con.close()
    assert n_success > 0
    r = db_diff(build_dir, a, changed, "--json")
    assert r.returncode == 1, r.stderr
    d = json.loads(r.stdout)
    assert d["labels_differ"] == d["success_to_failure"] == n_success and d["failure_to_success"] == 0
    assert all(c["new"] == "fell_backward" and c["old"].startswith("success") for c in d["changed"])
    text = db_diff(build_dir, a, changed, "--show", "1")
    assert text.returncode == 1 and f"{n_success} labels differ ({n_success} success -> failure" in text.stdout


def test_deciding_successes_early_keeps_every_label(build_dir, tmp_path):
    # Slow transitions whose trunk comes to rest long before t_end = 8 Ts + 2 s (about 14.5 s of 21 s).
    grid = ["--model", "A", "--kp", "2000", "--ts", "2.38:2.40:0.01"]
    full, early = tmp_path / "full.sqlite", tmp_path / "early.sqlite"
    for db, s in ((full, "0"), (early, "2")):
        p = sweep(build_dir, *grid, "--decide-success", s, "--db", str(db))
        assert p.returncode == 0, p.stderr
    r = db_diff(build_dir, full, early)
    assert r.returncode == 2 and "no point is in both databases" in r.stderr and "decide_success" in r.stderr
    r = db_diff(build_dir, full, early, "--ignore", "decide_success", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert d["in_both"] == 3 and d["labels_differ"] == 0
    con = sqlite3.connect(early)
    decided = con.execute("SELECT COUNT(*) FROM runs WHERE outcome = 'success' AND t_end_s < 8 * ts + hold - 1e-6"
                          ).fetchone()[0]
    con.close()
    assert decided >= 1  # the early end happened, and then the trajectory is shorter: not the same bits
    assert d["same_trajectory"] == 3 - decided


@pytest.mark.parametrize("args, message", [
    (["{a}", "{bad}"], "not an SQLite database"),
    (["{a}", "{a}", "--ignore", "colour"], "unknown key column(s) colour"),
    (["{a}", "{a}", "--ignore", "ts"], "two runs share the key"),
    (["{a}", "{a}", "--show", "-1"], "--show must be >= 0"),
    (["{a}", "{bad}", "--maps"], "not an SQLite database"),
    (["{a}", "{a}", "--maps", "--ignore", "ts"], "the maps' axes"),
    (["{a}", "{a}", "--maps", "--ignore", "colour"], "unknown key column(s) colour"),
])
def test_bad_input_is_one_line_and_exit_2(build_dir, two_sweeps, tmp_path, args, message):
    a, _ = two_sweeps
    bad = tmp_path / "bad.sqlite"
    bad.write_text("not a database")
    r = db_diff(build_dir, *[x.format(a=a, bad=bad) for x in args])
    assert r.returncode == 2 and r.stdout == ""
    assert len(r.stderr.strip().splitlines()) == 1 and message in r.stderr, r.stderr


# --maps: the maps as the report draws them, inferred points included.
ADAPTIVE_GRID = ["--model", "A", "--kp", "200,1200", "--ts", "0.05:0.6:0.01", "--adaptive", "--zoom-stride", "8"]
N_GRID = 2 * 56


@pytest.fixture(scope="module")
def two_adaptive_sweeps(build_dir, tmp_path_factory):
    return sweep_twice(build_dir, tmp_path_factory.mktemp("db_diff_maps"), ADAPTIVE_GRID)


def _runs(db) -> int:
    con = sqlite3.connect(db)
    n = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
    con.close()
    return n


def test_maps_of_the_same_adaptive_sweep_agree_on_every_grid_point(build_dir, two_adaptive_sweeps):
    a, b = two_adaptive_sweeps
    r = db_diff(build_dir, a, b, "--maps", "--json")
    assert r.returncode == 0, r.stderr
    d = json.loads(r.stdout)
    assert len(d["maps"]) == 1 and d["only_old"] == d["only_new"] == 0
    # Every point of the grid has a label, most of them inferred: more points than runs.
    assert d["points"] == d["maps"][0]["points"] == N_GRID > _runs(a) and d["unlabelled"] == 0
    assert d["labels_differ"] == 0 and d["maps"][0]["changed"] == []


def test_a_changed_run_changes_the_map_there(build_dir, two_adaptive_sweeps, tmp_path):
    a, b = two_adaptive_sweeps
    changed = tmp_path / "changed.sqlite"
    shutil.copy(b, changed)
    con = sqlite3.connect(changed)
    k, ts, outcome = con.execute("SELECT k_low, ts, outcome FROM runs ORDER BY ts DESC LIMIT 1").fetchone()
    new = "fell_forward" if outcome != "fell_forward" else "fell_backward"
    con.execute("UPDATE runs SET outcome = ?, success = 0, static = 0 WHERE k_low = ? AND ts = ?", (new, k, ts))
    con.commit()
    con.close()
    r = db_diff(build_dir, a, changed, "--maps", "--json")
    assert r.returncode == 1, r.stderr
    d = json.loads(r.stdout)
    assert d["labels_differ"] >= 1 and d["labels_differ"] == len(d["maps"][0]["changed"])
    here = [c for c in d["maps"][0]["changed"] if c["k_low"] == k and c["ts"] == ts]
    assert len(here) == 1 and here[0]["new"] == new and not here[0]["old_inferred"] and not here[0]["new_inferred"]
    if outcome == "success":
        assert d["success_to_failure"] >= 1
    else:  # one failure for another
        assert d["success_to_failure"] == d["failure_to_success"] == 0
    # Its run neighbours no longer agree with it: the points between them are unlabelled now, and counted.
    assert d["points"] + d["unlabelled"] == N_GRID
    text = db_diff(build_dir, a, changed, "--maps", "--show", "0")
    assert text.returncode == 1
    assert f"all 1 maps: {d['points']} grid points, {d['labels_differ']} labels differ" in text.stdout


def test_maps_of_another_step_size_compare_once_dt_is_ignored(build_dir, two_adaptive_sweeps, tmp_path):
    a, _ = two_adaptive_sweeps
    half = tmp_path / "half.sqlite"
    p = sweep(build_dir, *ADAPTIVE_GRID, *SHORT, "--dt", "0.25e-3", "--dt-support", "0.25e-3", "--db", str(half))
    assert p.returncode == 0, p.stderr
    r = db_diff(build_dir, a, half, "--maps")
    assert r.returncode == 2 and "no map is in both databases" in r.stderr and "dt_support" in r.stderr
    r = db_diff(build_dir, a, half, "--maps", "--ignore", "dt", "--ignore", "dt_support", "--json")
    assert r.returncode in (0, 1), r.stderr
    d = json.loads(r.stdout)
    assert d["points"] == N_GRID and d["labels_differ"] == len(d["maps"][0]["changed"])
    assert (r.returncode == 1) == (d["labels_differ"] > 0)
