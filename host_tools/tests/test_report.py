"""`./trunk report`: builds its figures and page from a small sweep database; adaptive maps infer the
points they skipped."""
from __future__ import annotations

import re
import sqlite3
import subprocess
import sys

import pytest

from test_sweep import HOST_TOOLS, SHORT, sweep, sweep_env

from trunk_tools.report.data import load_maps
from trunk_tools.sweep.labels import NOT_RUN


@pytest.fixture(scope="module")
def small_db(build_dir, tmp_path_factory):
    db = tmp_path_factory.mktemp("report") / "s.sqlite"
    grids = [
        ["--model", "A,B,rigid", "--kp", "200,1200", "--ts", "0.05:0.15:0.05"],
        ["--model", "A", "--kp", "200,1200", "--ts", "0.05:0.15:0.05", "--kd", "1,50"],
        ["--model", "A", "--kp", "200", "--ts", "0.1", "--tension-tau", "0.02,0.1"],
    ]
    for g in grids:
        p = sweep(build_dir, *g, *SHORT, "--db", str(db))
        assert p.returncode == 0, p.stderr
    return db


def report(build_dir, *args):
    return subprocess.run([sys.executable, "-m", "trunk_tools.report", "--build", str(build_dir), *args],
                          capture_output=True, text=True, timeout=600, env=sweep_env(build_dir), cwd=HOST_TOOLS)


def test_report_builds_every_figure_and_the_page(build_dir, small_db, tmp_path):
    out = tmp_path / "rep"
    p = report(build_dir, "--db", str(small_db), "--out", str(out), "--trace", "A:200:0.1")
    assert p.returncode == 0, p.stderr
    page = (out / "index.html").read_text()
    imgs = re.findall(r'<img src="([^"]+)"', page)
    for name in imgs:
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n", name
    names = set(imgs)
    for expected in ("map_A_kd10.png", "map_B_kd10.png", "map_rigid_kd10.png", "zoom_ts075.png", "kd_A.png",
                     "quickest_ts.png", "peak_hip_torque.png", "trace_A_kd10_k200_ts0.1.png",
                     "beyond_tension_tau.png"):
        assert expected in names, expected
    # the table: one line per map; the re-run trace reproduced the stored trajectory
    assert page.count("<tr><td>") == 1 + 1 + 1 + 2 + 2  # A, B, rigid, A at Kd 1 and 50, A at two tau_T
    assert "differs from the stored row" not in page


def test_report_counts_match_the_database(build_dir, small_db):
    maps = load_maps(small_db)
    con = sqlite3.connect(small_db)
    for m in maps:
        n_ok = con.execute("SELECT count(*) FROM runs WHERE model = ? AND kd = ? AND tension_tau = ? AND success = 1",
                           (m.model, m.group["kd"], m.group["tension_tau"])).fetchone()[0]
        assert int(m.success().sum()) == n_ok  # a full (non-adaptive) grid: nothing inferred
        assert not m.inferred.any() and NOT_RUN not in set(m.labels.ravel())


def test_adaptive_map_infers_the_points_it_skipped(build_dir, tmp_path):
    db = tmp_path / "a.sqlite"
    p = sweep(build_dir, "--model", "A", "--kp", "300", "--ts", "1.0:1.3:0.01", *SHORT, "--db", str(db),
              "--adaptive", "--coarse", "8")
    assert p.returncode == 0, p.stderr
    assert "runs saved" in p.stdout
    (m,) = load_maps(db)
    n_rows = sqlite3.connect(db).execute("SELECT count(*) FROM runs").fetchone()[0]
    assert m.labels.size == 31 and n_rows < 31
    assert int(m.inferred.sum()) == 31 - n_rows  # every skipped point has a label from its neighbours
    # the full grid afterwards runs exactly the skipped points
    p = sweep(build_dir, "--model", "A", "--kp", "300", "--ts", "1.0:1.3:0.01", *SHORT, "--db", str(db))
    assert p.returncode == 0 and f"ran {31 - n_rows} runs" in p.stdout


def test_report_errors(build_dir, tmp_path, small_db):
    p = report(build_dir, "--db", str(tmp_path / "none.sqlite"), "--out", str(tmp_path / "r"))
    assert p.returncode == 2 and p.stderr.startswith("trunk report: error:") and len(p.stderr.splitlines()) == 1
    p = report(build_dir, "--db", str(small_db), "--out", str(tmp_path / "r"), "--trace", "A:999:0.1")
    assert p.returncode == 2 and "no such run" in p.stderr


# ----------------------------------------------------------------------------------------------------
# The figures, from their objects; the page, coherent with what the database holds

def _legend_texts(fig) -> list[str]:
    return [t.get_text() for leg in fig.legends for t in leg.get_texts()]


def test_maps_tick_the_sampled_values_and_dot_every_run(build_dir, small_db):
    import matplotlib.pyplot as plt

    import trunk_tools
    from trunk_tools.report import figures

    fig = trunk_tools.feasibility_map(small_db, "A")
    ax = fig.axes[0]
    assert [float(t) for t in ax.get_xticks()] == [0.05, 0.1, 0.15]
    assert [float(t) for t in ax.get_yticks()] == [200.0, 1200.0]
    assert [t.get_text() for t in ax.get_xticklabels()] == ["0.05", "0.1", "0.15"]
    (dots,) = [ln for ln in ax.get_lines() if ln.get_marker() == "."]
    assert sorted(zip(dots.get_xdata(), dots.get_ydata())) == sorted(
        (t, k) for k in (200.0, 1200.0) for t in (0.05, 0.1, 0.15))  # a full grid: every point was run
    assert "run (a sampled point)" in _legend_texts(fig)
    assert ax.get_ylabel() == "K_low [N·m/rad]"
    plt.close(fig)
    assert figures.sampled_ticks([0.05 + 0.01 * i for i in range(496)])[-1] == pytest.approx(5.0)
    assert len(figures.sampled_ticks([0.05 + 0.01 * i for i in range(496)])) <= 13
    with pytest.raises(ValueError, match="no map for model C"):
        trunk_tools.feasibility_map(small_db, "C")


def test_a_database_without_rigid_runs_claims_nothing_about_them(build_dir, tmp_path):
    from trunk_tools.report import figures
    from trunk_tools.report.cli import zoom_caption

    db = tmp_path / "norigid.sqlite"
    p = sweep(build_dir, "--model", "A", "--kp", "200", "--ts", "0.1,0.15", *SHORT, "--db", str(db))
    assert p.returncode == 0, p.stderr
    maps = load_maps(db)
    fig = figures.zoom_figure(maps, None, pyplot=False)
    assert not any("rigid" in t for t in _legend_texts(fig))  # no band drawn, no legend entry for one
    assert "No rigid-trunk runs in the database" in zoom_caption(None)
    out = tmp_path / "rep"
    p = report(build_dir, "--db", str(db), "--out", str(out), "--trace", "A:200:0.1")
    assert p.returncode == 0, p.stderr
    page = (out / "index.html").read_text()
    assert "never succeeds" not in page
    assert "No rigid-trunk runs in the database" in page
    assert "rigid trunk at the same Ts" in page and "(re-run; not in the database)" in page
    assert "N.m" not in page and not re.search(r"\d\.\d*0000\b", page)


def test_zoom_legend_has_the_rigid_band_only_where_drawn(small_db):
    from trunk_tools.report import figures
    from trunk_tools.report.cli import zoom_caption

    maps = load_maps(small_db)
    rigid = [m for m in maps if m.model == "rigid"][0]
    jointed = [m for m in maps if m.model in ("A", "B") and m.group["kd"] == 10.0 and m.group["tension_tau"] == 0.0]
    ok = [t for t, s in zip(rigid.ts, rigid.success()[0]) if s]
    fig = figures.zoom_figure(jointed, rigid, pyplot=False)
    texts = _legend_texts(fig)
    assert ("Ts at which the rigid trunk succeeds" in texts) == bool(ok)
    cap = zoom_caption(rigid)
    assert (f"quickest success is Ts = {min(ok):g} s" in cap) if ok else ("fails at every one" in cap)


def test_peak_torque_axis_is_plain_numbers(small_db):
    from trunk_tools.report import figures

    maps = load_maps(small_db)
    jointed = [m for m in maps if m.model in ("A", "B") and m.group["kd"] == 10.0 and m.group["tension_tau"] == 0.0]
    fig = figures.peak_hip_figure(jointed, None, pyplot=False)
    fig.canvas.draw() if hasattr(fig.canvas, "draw") else None
    ax = fig.axes[0]
    assert ax.get_ylabel() == "peak |hip torque| [N·m]" and ax.get_ylim()[0] == 0
    fmt = ax.yaxis.get_major_formatter()
    assert fmt(800.0, 0) == "800" and fmt(1200.0, 0) == "1200"  # no offset, no 1e3
    assert ax.xaxis.get_major_formatter()(0.1, 0) == "0.1"  # a log axis read as numbers
