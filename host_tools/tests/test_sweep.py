"""`./trunk sweep`: rows equal single `trunk-sim run --json` results, resume after SIGKILL, concurrent
sweeps into one database, Dask engines, bad input. Tiny grids with short holds keep it fast."""
from __future__ import annotations

import json
import os
import re
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

from trunk_tools import build_tree
from trunk_tools.build_tree import REPO_ROOT, child_env
from trunk_tools.sweep.db import row_result
from trunk_tools.sweep.grid import KEY_NAMES

HOST_TOOLS = REPO_ROOT / "host_tools"
SHORT = ["--hold", "0.3", "--settle", "0.3"]


def sweep_env(build_dir: Path) -> dict:
    return dict(child_env(), TRUNK_BUILD_DIR=str(build_dir))


def sweep(build_dir: Path, *args: str, timeout: float = 300) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "trunk_tools.sweep", "--no-progress", *args], capture_output=True,
                          text=True, timeout=timeout, env=sweep_env(build_dir), cwd=HOST_TOOLS)


@pytest.fixture(scope="module")
def binding(build_dir: Path) -> Path:
    d = build_tree.native_module_dir(build_dir)
    if not list(d.glob("trunk_sil_native*.so")):
        pytest.fail(f"the SIL binding is missing in {d}: build first (./trunk setup)")
    return d


def rows(db: Path) -> list[sqlite3.Row]:
    con = sqlite3.connect(db)
    con.row_factory = sqlite3.Row
    try:
        return con.execute("SELECT * FROM runs ORDER BY model, k_low, ts").fetchall()
    finally:
        con.close()


def cli_run(trunk_sim: Path, *args: str) -> dict:
    proc = subprocess.run([str(trunk_sim), "run", *args, "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def test_rows_equal_single_trunk_sim_runs(build_dir, binding, trunk_sim, tmp_path):
    db = tmp_path / "s.sqlite"
    p = sweep(build_dir, "--model", "A,rigid", "--kp", "200,1200", "--ts", "0.05:0.07:0.01", *SHORT, "--db", str(db))
    assert p.returncode == 0, p.stderr
    got = rows(db)
    assert len(got) == 2 * 3 + 3  # model A: 2 K_low x 3 Ts; rigid: 3 Ts (no K_low axis)
    assert sorted({r["ts"] for r in got}) == [0.05, 0.06, 0.07]  # exactly the doubles of "0.05", ...
    for r in got:
        args = ["--model", r["model"], "--ts", repr(r["ts"]), *SHORT]
        if r["model"] != "rigid":
            args += ["--kp", repr(r["k_low"])]
        single = cli_run(trunk_sim, *args)
        stored = row_result(r)
        single.pop("wall_s")
        stored.pop("wall_s")
        assert stored == single, (r["model"], r["k_low"], r["ts"])
        assert r["error"] is None and r["code_version"] and len(r["binary_sha256"]) == 64
    # the same parameters give the same trajectory, different ones a different one
    assert len({r["trajectory_sha256"] for r in got}) == len(got)


def test_sweep_axes_beyond_the_article_are_stored_as_parameters(build_dir, binding, tmp_path):
    db = tmp_path / "s.sqlite"
    p = sweep(build_dir, "--kp", "300", "--ts", "0.1", "--tension-tau", "0,0.05", "--hip-torque-limit", "0,400",
              *SHORT, "--db", str(db))
    assert p.returncode == 0, p.stderr
    got = rows(db)
    assert {(r["tension_tau"], r["hip_torque_limit"]) for r in got} == {(0.0, 0.0), (0.0, 400.0), (0.05, 0.0), (0.05, 400.0)}
    limited = [r for r in got if r["hip_torque_limit"] == 400.0]
    assert all(r["peak_hip_torque_Nm"] <= 400.0 + 1e-3 for r in limited)  # the firmware saturates at the limit
    free = [r for r in got if r["hip_torque_limit"] == 0.0 and r["tension_tau"] == 0.0][0]
    assert free["peak_hip_torque_Nm"] > 400.0  # ... which binds: without it the peak is higher


def _children(pid: int) -> set[int]:
    out = set()
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                stat = (d / "stat").read_text()
            except OSError:
                continue
            if int(stat.rsplit(")", 1)[1].split()[1]) == pid:
                out.add(int(d.name))
    return out


def _alive(pid: int) -> bool:
    try:
        stat = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return False
    return stat.rsplit(")", 1)[1].split()[0] != "Z"


def test_resume_after_sigkill_runs_only_the_missing_points(build_dir, binding, tmp_path):
    db = tmp_path / "s.sqlite"
    args = ["--model", "A", "--kp", "200,800", "--ts", "0.05:0.20:0.01", *SHORT, "--db", str(db),
            "--workers", "1", "--chunk-seconds", "0.001"]  # one run per batch: a commit every run
    total = 2 * 16
    proc = subprocess.Popen([sys.executable, "-m", "trunk_tools.sweep", "--no-progress", *args],
                            env=sweep_env(build_dir), cwd=HOST_TOOLS, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True)
    try:
        deadline = time.monotonic() + 120
        n = 0
        while time.monotonic() < deadline:
            if db.exists():
                try:
                    n = sqlite3.connect(db).execute("SELECT count(*) FROM runs").fetchone()[0]
                except sqlite3.OperationalError:
                    n = 0
            if n >= 4:
                break
            time.sleep(0.02)
        assert 4 <= n < total, f"the sweep stored {n} rows before the kill"
        workers = _children(proc.pid)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
        # the pool's workers end by themselves once their parent is gone
        deadline = time.monotonic() + 10
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.1)
        assert not any(_alive(w) for w in workers), "pool workers outlived the killed sweep"
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    before = con.execute("SELECT count(*) FROM runs").fetchone()[0]
    con.close()
    assert before < total
    p = sweep(build_dir, *args)
    assert p.returncode == 0, p.stderr
    assert f"ran {total - before} runs" in p.stdout  # only the missing ones
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    keys = con.execute(f"SELECT {', '.join(KEY_NAMES)} FROM runs").fetchall()
    assert len(keys) == total and len(set(keys)) == total
    assert {(k[1], k[2]) for k in keys} == {(kl, round(0.05 + 0.01 * i, 2)) for kl in (200.0, 800.0) for i in range(16)}
    assert con.execute("SELECT count(*) FROM runs WHERE outcome IS NULL OR trajectory_sha256 IS NULL").fetchone()[0] == 0
    # and once complete, a third start runs nothing
    p = sweep(build_dir, *args)
    assert p.returncode == 0 and "ran 0 runs" in p.stdout


def test_two_sweeps_into_one_database(build_dir, binding, tmp_path):
    db = tmp_path / "s.sqlite"
    base = [*SHORT, "--db", str(db), "--workers", "1", "--chunk-seconds", "0.001", "--no-progress"]
    cmd = [sys.executable, "-m", "trunk_tools.sweep", "--model", "A", "--kp", "300"]
    a = subprocess.Popen(cmd + ["--ts", "0.05:0.16:0.01", *base], env=sweep_env(build_dir), cwd=HOST_TOOLS,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    b = subprocess.Popen(cmd + ["--ts", "0.10:0.21:0.01", *base], env=sweep_env(build_dir), cwd=HOST_TOOLS,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    for p in (a, b):
        _, err = p.communicate(timeout=300)
        assert p.returncode == 0, err
    con = sqlite3.connect(db)
    assert con.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    ts = [r[0] for r in con.execute("SELECT ts FROM runs ORDER BY ts")]
    assert ts == [round(0.05 + 0.01 * i, 2) for i in range(17)]  # the union, each point once


@pytest.mark.parametrize("args, words", [
    (["--ts", "5:0.05:0.01"], "above stop"),
    (["--ts", "0.05:5:0"], "step must be > 0"),
    (["--ts", "0.05:5:-0.01"], "step must be > 0"),
    (["--ts", "0.05:abc:0.01"], "not a number"),
    (["--ts", "0.05:5"], "start:stop:step"),
    (["--ts", "nan"], "finite"),
    (["--kp", "abc"], "not a number"),
    (["--model", "Z"], "unknown trunk model"),
    (["--ts", "0.0505"], "multiple of 0.001"),
    (["--kp", "20"], "calibration"),
    (["--ts", "0"], "> 0"),
    (["--ts", "61"], "outside"),
    (["--kd", "-1"], ">= 0"),
    (["--workers", "0"], "--workers"),
])
def test_bad_input_gets_one_clear_line_and_nonzero_exit(build_dir, binding, tmp_path, args, words):
    base = {"--model": "A", "--kp": "200", "--ts": "0.1"}
    it = iter(args)
    for k in it:
        base[k] = next(it)
    flat = [x for kv in base.items() for x in kv]
    p = sweep(build_dir, *flat, "--db", str(tmp_path / "s.sqlite"))
    assert p.returncode == 2
    err = p.stderr.strip().splitlines()
    assert len(err) == 1, p.stderr
    assert err[0].startswith("trunk sweep: error:")
    assert words.lower() in err[0].lower()
    assert not (tmp_path / "s.sqlite").exists()  # nothing is created for a sweep that cannot run


def test_kp_is_required_for_jointed_models_not_for_rigid(build_dir, binding, tmp_path):
    p = sweep(build_dir, "--model", "A", "--ts", "0.1", "--db", str(tmp_path / "a.sqlite"))
    assert p.returncode == 2 and "--kp is required" in p.stderr
    p = sweep(build_dir, "--model", "rigid", "--ts", "0.1", *SHORT, "--db", str(tmp_path / "r.sqlite"))
    assert p.returncode == 0, p.stderr
    (r,) = rows(tmp_path / "r.sqlite")
    assert r["k_low"] == 5000.0 and r["peak_trunk_torque_Nm"] == "[]"  # as trunk-sim --model rigid


def test_dask_local_cluster_and_scheduler_give_the_same_rows(build_dir, binding, tmp_path):
    grid = ["--model", "A", "--kp", "400", "--ts", "0.05,0.08", *SHORT]
    ref, local = tmp_path / "pool.sqlite", tmp_path / "dask.sqlite"
    assert sweep(build_dir, *grid, "--db", str(ref), "--workers", "1").returncode == 0
    p = sweep(build_dir, *grid, "--db", str(local), "--workers", "1", "--dask-local")
    assert p.returncode == 0, p.stderr
    assert "Dask LocalCluster" in p.stdout
    assert re.search(r"Dask LocalCluster: 1 worker\(s\), dashboard at http://\S+:\d+/status", p.stderr), p.stderr
    from distributed import LocalCluster
    with LocalCluster(n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None) as cluster:
        remote = tmp_path / "sched.sqlite"
        p = sweep(build_dir, *grid, "--db", str(remote), "--scheduler", cluster.scheduler_address)
        assert p.returncode == 0, p.stderr
        assert f"Dask scheduler {cluster.scheduler_address}" in p.stdout
    sha = [[r["trajectory_sha256"] for r in rows(db)] for db in (ref, local, remote)]
    assert len(sha[0]) == 2 and sha[0] == sha[1] == sha[2]
