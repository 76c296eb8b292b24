"""`./trunk tune` on cases whose answer is known, on a small grid around model A's boundary (K_low 200
succeeds from Ts 0.11 s) with few robots and a modest --min-success, so the whole file runs in a few minutes on
2 cores: zero uncertainty gives the deterministic optimum; a growing spread moves the answer away from the
boundary; the re-measured probability agrees with the search's interval; a killed study resumes without
repeating its finished trials; the same command gives the same answer; bad input is one line and exit 2."""
from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
import time
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
DATA = Path(__file__).resolve().parent / "data" / "tune"
PY = sys.executable

# A small problem: one K_low row and a neighbour, Ts on the 10 ms grid across the boundary.
SMALL = ["--model", "A", "--kp", "200,300", "--ts", "0.08:0.26:0.01", "--robots", "20", "--min-success", "0.8",
         "--verify-robots", "40", "--trials", "5", "--polish", "6", "--workers", "2"]


def tune(*args: str, build: Path, timeout: float = 600) -> subprocess.CompletedProcess:
    return subprocess.run([PY, "-m", "trunk_tools.entry", "trunk_tools.tune", "--build", str(build), *args],
                          capture_output=True, text=True, timeout=timeout, cwd=ROOT)


def answer(*args: str, build: Path) -> dict:
    r = tune(*args, "--json", build=build)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout)


def complete_trials(db: Path) -> list[tuple[int, int, int, str]]:
    """(number, K_low index, Ts index, phase, SIL runs) of the study file's complete trials."""
    con = sqlite3.connect(db)
    try:
        rows = con.execute("SELECT t.number, t.trial_id FROM trials t WHERE t.state = 'COMPLETE' ORDER BY t.number").fetchall()
        out = []
        for number, tid in rows:
            attrs = {k: json.loads(v) for k, v in con.execute(
                "SELECT key, value_json FROM trial_user_attributes WHERE trial_id = ?", (tid,))}
            out.append((number, attrs["k_low_i"], attrs["ts_i"], attrs["phase"], attrs["sil_runs"]))
        return out
    finally:
        con.close()


def test_zero_uncertainty_gives_the_deterministic_optimum(build_dir, tmp_path):
    a = answer(*SMALL, "--spread", "kd=0%,masses=0%", "--study", str(tmp_path / "t.db"), build=build_dir)
    d = a["deterministic_optimum"]
    assert a["recommended"]["k_low"] == d["k_low"]
    assert abs(a["recommended"]["ts"] - d["ts"]) <= 0.01 + 1e-9
    assert a["margin"]["grid_steps"] == 0 or abs(a["margin"]["ts_margin_s"]) <= 0.01 + 1e-9
    assert a["verification"]["p"] == 1.0 and d["verification"]["p"] == 1.0  # every robot is the model
    assert a["sil_runs"] > 0 and a["trials"] >= 5


def test_growing_spread_moves_away_from_the_boundary(build_dir, tmp_path):
    ts = []
    for i, spread in enumerate(("kd=0%,masses=0%,head-mass=0%", "kd=10%,masses=5%,head-mass=10%",
                                "kd=20%,masses=10%,head-mass=20%")):
        a = answer(*SMALL, "--spread", spread, "--study", str(tmp_path / f"s{i}.db"), build=build_dir)
        assert a["recommended"], a.get("error")
        ts.append(a["recommended"]["ts"])
        if i:
            # the re-measurement on fresh robots agrees with the search's interval (two 95 % intervals of
            # the same probability overlap)
            assert a["verification"]["intervals_overlap"], (a["success"], a["verification"])
    assert ts == sorted(ts), ts
    assert ts[-1] > ts[0], ts


def test_same_command_same_answer(build_dir, tmp_path):
    args = [*SMALL, "--spread", "kd=30%,masses=15%", "--seed", "7"]
    a = answer(*args, "--study", str(tmp_path / "a.db"), build=build_dir)
    b = answer(*args, "--study", str(tmp_path / "b.db"), build=build_dir)
    assert a["recommended"] == b["recommended"]
    assert a["verification"] == b["verification"]
    assert [t[:3] for t in complete_trials(tmp_path / "a.db")] == [t[:3] for t in complete_trials(tmp_path / "b.db")]
    # the finished study answers again without a search run
    c = answer(*args, "--study", str(tmp_path / "a.db"), build=build_dir)
    assert c["recommended"] == a["recommended"] and c["sil_runs_by_phase"]["search"] == 0


def test_killed_study_resumes_without_repeating_finished_trials(build_dir, tmp_path):
    db = tmp_path / "k.db"
    args = [PY, "-m", "trunk_tools.entry", "trunk_tools.tune", "--build", str(build_dir), *SMALL, "--trials", "8",
            "--spread", "kd=30%,masses=15%", "--study", str(db)]
    p = subprocess.Popen(args, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, cwd=ROOT)
    try:
        deadline = time.monotonic() + 240
        while time.monotonic() < deadline:
            time.sleep(0.5)
            try:
                if len(complete_trials(db)) >= 3:
                    break
            except (sqlite3.Error, KeyError):
                pass
        else:
            pytest.fail("no 3 trials in time")
        os.kill(p.pid, signal.SIGKILL)
        p.wait(timeout=30)
    finally:
        if p.poll() is None:
            p.kill()
    before = complete_trials(db)
    a = answer(*SMALL, "--trials", "8", "--spread", "kd=30%,masses=15%", "--study", str(db), build=build_dir)
    after = complete_trials(db)
    assert after[: len(before)] == before  # the finished trials kept as they were
    assert sum(1 for t in after if t[3] in ("search", "start")) == 8
    measured = [(i, j) for _, i, j, _, runs in after if runs > 0]
    assert len(measured) == len(set(measured))  # no cell measured twice
    assert a["recommended"]


def test_fit_beside_the_robot_file(build_dir, tmp_path):
    a = answer("--robot-file", str(DATA / "identified.json"), *SMALL, "--trials", "3", "--polish", "2",
               "--study", str(tmp_path / "f.db"), build=build_dir)
    assert a["uncertainty"]["source"] == "fit"
    assert a["uncertainty"]["file"].endswith("identified.fit.json")
    assert a["uncertainty"]["rejected_draws"] == 0


def test_report(build_dir, tmp_path):
    out = tmp_path / "report"
    a = answer(*SMALL, "--trials", "3", "--polish", "2", "--spread", "kd=30%", "--study", str(tmp_path / "r.db"),
               "--report", str(out), "--map-robots", "6", "--map-cells", "4", build=build_dir)
    for f in ("index.html", "tune_map.png", "tune_bounds.png", "tune_history.png", "tune.json"):
        assert (out / f).stat().st_size > 0, f
    assert a["sil_runs_by_phase"]["map"] == 2 * 4 * 6


def write(tmp_path: Path, name: str, text: str) -> Path:
    p = tmp_path / name
    p.write_text(text)
    return p


BAD = [
    (["--spread", "kd=20"], "is not NAME=P% or NAME=LO:HI"),
    (["--spread", "kd=20%,kd=10%"], "given twice"),
    (["--spread", "wheel-radius=10%"], "unknown parameter 'wheel-radius'"),
    (["--spread", "tension-tau=0:20"], "outside its physical range"),
    (["--spread", "hip-encoder-offset=-1:0"], "outside its physical range"),
    (["--spread", "tension-tau=10%"], "nominal tension-tau is 0"),
    (["--spread", "kd=0.1:0.05"], "LO <= HI"),
    (["--uncertainty", "/nonexistent/fit.json"], "cannot be read"),
    (["--spread", "kd=10%", "--robots", "20", "--min-success", "0.99"], "use at least 381 robots"),
    (["--spread", "kd=10%", "--min-success", "1.5"], "--min-success must be in (0, 1)"),
    (["--spread", "kd=10%", "--kp", "200:100:100"], "--kp"),
    (["--spread", "kd=10%", "--ts", "0.1505"], "not a multiple"),
    (["--spread", "kd=10%", "--model", "rigid"], "not a jointed trunk"),
    ([], "give the uncertainty"),
]


def refused(build: Path, capsys, *argv: str) -> str:
    """The command's main in this process (bad input stops before anything runs): its one stderr line."""
    from trunk_tools.tune.cli import main
    code = main(["--build", str(build), *argv])
    err = capsys.readouterr().err
    assert code == 2, (code, err)
    lines = [l for l in err.splitlines() if l.strip()]
    assert len(lines) == 1, err
    return lines[0]


@pytest.mark.parametrize("extra,needle", BAD)
def test_bad_input_is_one_line_and_exit_2(build_dir, tmp_path, capsys, extra, needle):
    assert needle in refused(build_dir, capsys, "--study", str(tmp_path / "x.db"), *extra)


def test_bad_input_through_the_front_door(build_dir, tmp_path):
    r = tune("--study", str(tmp_path / "x.db"), "--spread", "kd=20", build=build_dir, timeout=120)
    assert r.returncode == 2 and len(r.stderr.strip().splitlines()) == 1 and "Traceback" not in r.stderr, r.stderr


@pytest.mark.parametrize("content,needle", [
    ("{not json", "not valid JSON"),
    ('{"parameters": {"kd": {"estimate": 10}}}', "needs \"covariance\""),
    ('{"parameters": {"kd": {"estimate": 10}}, "covariance": {"names": ["kd"], "matrix": [[-1]]}}',
     "not positive semi-definite"),
    ('{"parameters": {"kd": {"estimate": 10}}, "covariance": {"names": ["kd", "x"], "matrix": [[1]]}}',
     "covariance names 'x'"),
    ('{"parameters": {"gear": {"estimate": 10}}, "covariance": {"names": [], "matrix": []}}', "unknown parameter 'gear'"),
    ('{"model": "B", "parameters": {}, "covariance": {"names": [], "matrix": []}}', "a fit of model B"),
])
def test_corrupt_fit_is_one_line_and_exit_2(build_dir, tmp_path, capsys, content, needle):
    fit = write(tmp_path, "bad.fit.json", content)
    assert needle in refused(build_dir, capsys, "--uncertainty", str(fit), "--study", str(tmp_path / "x.db"))


def test_robot_file_without_a_fit_beside_it(build_dir, tmp_path, capsys):
    robot = write(tmp_path, "bench.json", '{"kd": 12.0}')
    assert "bench.fit.json" in refused(build_dir, capsys, "--robot-file", str(robot), "--study", str(tmp_path / "x.db"))


def test_wilson_interval_and_the_robots_a_probability_needs():
    from trunk_tools.tune.montecarlo import robots_needed, wilson
    lo, hi = wilson(39, 40)
    assert abs(lo - 0.8712) < 1e-3 and abs(hi - 0.9956) < 1e-3  # the textbook Wilson score interval
    assert wilson(0, 10)[0] == 0.0 and wilson(10, 10)[1] == 1.0
    n = robots_needed(0.99)
    assert wilson(n, n)[0] >= 0.99 > wilson(n - 1, n - 1)[0]


def test_spread_draws_stay_within_their_bounds(build_dir):
    import numpy as np
    from trunk_tools.tune.uncertainty import make
    u = make("A", {}, "kd=20%,masses=15%,tension-tau=0.01:0.05", None, build_dir)
    robots = u.draw(200, np.random.default_rng(3))
    assert all(8.0 <= r["kd"] <= 12.0 and 0.01 <= r["tension-tau"] <= 0.05 for r in robots)
    assert all(len(r["masses"]) == 4 and all(8.5 <= m <= 11.5 for m in r["masses"]) for r in robots)
    assert len({r["masses"][0] for r in robots}) == 200  # each link drawn independently
    fields, text = u.point_fields(robots[0])
    assert fields["kd"] == robots[0]["kd"] and fields["tension_tau"] == robots[0]["tension-tau"]
    assert json.loads(text) == {"masses": robots[0]["masses"]}


def test_python_api(build_dir, tmp_path):
    import trunk_tools
    a = trunk_tools.tune(model="A", spread="kd=0%", min_success=0.8, robots=20, verify_robots=5, trials=2, polish=1,
                         kp="200", ts="0.10,0.11,0.12", study=tmp_path / "api.db", workers=2, build=build_dir)
    assert a["recommended"] == {"k_low": 200.0, "ts": 0.11, "k_high": 5000.0}
    with pytest.raises(ValueError, match="unknown parameter"):
        trunk_tools.tune(model="A", spread="gear=1%", study=tmp_path / "api.db", build=build_dir)


def test_fit_draws_outside_the_physical_range_are_drawn_again(build_dir, tmp_path):
    import numpy as np
    from trunk_tools.tune.uncertainty import make
    fit = write(tmp_path, "lag.fit.json", json.dumps({
        "model": "A", "parameters": {"tension-tau": {"estimate": 0.005, "std": 0.01},
                                     "masses[2]": {"estimate": 11.0, "std": 1.0}},
        "covariance": {"names": ["tension-tau", "masses[2]"], "matrix": [[1e-4, 0.0], [0.0, 1.0]]}}))
    u = make("A", {}, None, fit, build_dir)
    robots = u.draw(300, np.random.default_rng(5))
    assert u.rejected > 50  # about a third of the normal lies below 0 s
    assert all(r["tension-tau"] >= 0.0 for r in robots)
    assert all(r["masses"][:2] == [10.0, 10.0] and r["masses"][3] == 10.0 for r in robots)  # the others nominal
    assert abs(np.mean([r["masses"][2] for r in robots]) - 11.0) < 0.2
