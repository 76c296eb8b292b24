"""`./trunk identify` on known truth: hidden robot files (parameters moved from nominal) play the physical trunk,
`trunk-sim run --can-log` records their runs (with hip encoder noise), and identification from those logs alone
must recover each parameter it calls identifiable within its interval and a stated tolerance, predict a run it
was not given better than the nominal twin, identify the nominal robot as itself; the replay decodes as the log
does, bit for bit; bad input is one line and exit 2."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from trunk_tools.build_tree import REPO_ROOT, child_env
from trunk_tools.identify.replay import Replayer, make_point
from trunk_tools.identify.series import difference, read_run
from trunk_tools.sweep.native import load, module_dir

HOLD = "0.6"       # s after 8 Ts: short runs keep the suite quick
NOISE = "noise:hip_encoder:rad=0.0005@-0.5"
# The hidden robot: what a bench trunk differs in (within the ±30 % of the issue; a torque constant 1.3 times
# the nominal would trip the firmware's torque-tracking fault, so the drive's is moved less).
HIDDEN = {"kd": 13.0, "disc-stiffness-scale": 0.8, "tension-tau": 0.03, "hip-torque-scale": 1.06,
          "hip-encoder-offset": 0.004, "head-mass": 6.0}
# Stated tolerances: relative, absolute for the parameters whose nominal is 0 (the winch lag's is 5 % of the truth)
TOL = {"kd": 0.10, "disc-stiffness-scale": 0.05, "tension-tau": 0.0015, "hip-torque-scale": 0.02,
       "hip-encoder-offset": 0.0005, "hip-drive-tau": 0.001, "hip-drive-delay": 0.0}
ABSOLUTE = ("tension-tau", "hip-encoder-offset", "hip-drive-tau", "hip-drive-delay")
# Two more hidden robots, the moves in other directions: their runs (the same three) fall in other ways.
# "softer": Kd -20 %, discs +20 %, a 20 ms winch lag, torque constant -5 %, encoder offset -3 mrad, head -20 %,
# contact damping -20 %. "heavier-tip": Kd +15 %, discs -10 %, a 40 ms winch lag, torque constant +4 %, offset
# +2 mrad, head +10 %, link masses +5 % / -5 % / 0 / +5 %, friction -25 %.
OTHERS = {
    "softer": {"kd": 8.0, "disc-stiffness-scale": 1.2, "tension-tau": 0.02, "hip-torque-scale": 0.95,
               "hip-encoder-offset": -0.003, "head-mass": 4.0, "contact-damping": 800.0},
    "heavier-tip": {"kd": 11.5, "disc-stiffness-scale": 0.9, "tension-tau": 0.04, "hip-torque-scale": 1.04,
                    "hip-encoder-offset": 0.002, "head-mass": 5.5, "masses": [10.5, 9.5, 10.0, 10.5],
                    "friction-coefficient": 0.3},
}
RUNS = [("600", "0.3"), ("1000", "0.25"), ("400", "0.4")]
HELD_OUT = ("800", "0.35")


def record(trunk_sim: Path, out: Path, kp: str, ts: str, robot: Path | None, noise: bool = True) -> dict:
    cmd = [str(trunk_sim), "run", "--kp", kp, "--ts", ts, "--hold", HOLD, "--can-log", str(out), "--json"]
    if robot is not None:
        cmd += ["--robot-file", str(robot)]
    if noise:
        cmd += ["--fault", NOISE]
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def identify(*args: str, timeout: int = 600) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "trunk_tools.identify", *args], capture_output=True, text=True,
                          timeout=timeout, env=child_env(), cwd=REPO_ROOT)


@pytest.fixture(scope="module")
def hidden(trunk_sim: Path, tmp_path_factory) -> dict:
    d = tmp_path_factory.mktemp("hidden")
    robot = d / "hidden.json"
    robot.write_text(json.dumps(HIDDEN))
    logs = [d / f"run{i}.log" for i in range(len(RUNS))]
    for log, (kp, ts) in zip(logs, RUNS):
        record(trunk_sim, log, kp, ts, robot)
    held = d / "held_out.log"
    truth = record(trunk_sim, held, *HELD_OUT, robot)
    out = d / "identified.json"
    proc = identify(*map(str, logs), "--out", str(out), "--json", "--workers", "2", "--starts", "1",
                    "--report", str(d / "report"))
    assert proc.returncode == 0, proc.stderr
    return {"dir": d, "logs": logs, "held": held, "truth": truth, "doc": json.loads(proc.stdout), "out": out,
            "stderr": proc.stderr}


def truth_of(robot: dict, name: str, nominal: float) -> float:
    if name.startswith("masses["):
        return robot["masses"][int(name[7:-1])] if "masses" in robot else nominal
    return robot.get(name, nominal)  # the rest of a hidden robot is model.md's


def check_identified(robot: dict, doc: dict) -> list[str]:
    """Every parameter called identifiable: the truth inside its interval and within the stated tolerance
    (relative; absolute for those whose nominal is 0). Returns the names called identifiable."""
    named = [n for n, p in doc["parameters"].items() if p["identifiable"]]
    for n in named:
        p = doc["parameters"][n]
        truth = truth_of(robot, n, p["nominal"])
        lo, hi = p["ci95"]
        assert lo <= truth <= hi, (n, truth, p)
        tol = TOL.get(n, 0.10)
        err = abs(p["estimate"] - truth) if n in ABSOLUTE else abs(p["estimate"] / truth - 1)
        assert err <= tol, (n, p["estimate"], truth)
    return named


@pytest.fixture(scope="module", params=sorted(OTHERS))
def other(request, trunk_sim: Path, tmp_path_factory) -> dict:
    robot = OTHERS[request.param]
    d = tmp_path_factory.mktemp(request.param)
    (d / "hidden.json").write_text(json.dumps(robot))
    logs = [d / f"run{i}.log" for i in range(len(RUNS))]
    for log, (kp, ts) in zip(logs, RUNS):
        record(trunk_sim, log, kp, ts, d / "hidden.json")
    out = d / "identified.json"
    proc = identify(*map(str, logs), "--out", str(out), "--json", "--workers", "2", "--starts", "1")
    assert proc.returncode == 0, proc.stderr
    return {"name": request.param, "robot": robot, "doc": json.loads(proc.stdout), "out": out}


def test_the_other_hidden_robots_are_never_called_identified_with_a_wrong_narrow_interval(other):
    # measured: the fit ends in a false minimum for both (reduced chi^2 900 with estimates narrow and wrong:
    # head mass 5.88 [5.81, 5.94] kg for 5.5, or its main parameters stalled): the command must say so, not
    # report the wrong values as identified
    doc = other["doc"]
    check_identified(other["robot"], doc)
    if not any(p["identifiable"] for p in doc["parameters"].values()):
        assert doc["cost"]["chi2_reduced"] is None or doc["cost"]["chi2_reduced"] > 300, doc["cost"]
        assert all(p["why"] for p in doc["parameters"].values())
        # and what it writes is the nominal robot, not a false minimum's (nor a dead time it cannot tell)
        robot = json.loads(other["out"].read_text())
        assert robot == {}, robot
        d = doc["parameters"]["hip-drive-delay"]
        assert d["estimate"] == d["nominal"] and d["ci95"][0] <= d["nominal"] <= d["ci95"][1], d


def test_the_other_hidden_robots_are_recovered(other):
    # measured: the main parameters' fit ends in a false minimum for both (reduced chi^2 1.1e4 and 900); the fit
    # of every candidate from the nominal with coarse Jacobian steps in the mass valley finds the truth (4.5, 6.7)
    named = check_identified(other["robot"], other["doc"])
    assert set(named) >= {"kd", "disc-stiffness-scale", "tension-tau", "hip-torque-scale", "hip-encoder-offset"}


def test_the_replay_decodes_as_the_log_bit_for_bit(trunk_sim, build_dir, tmp_path):
    log = tmp_path / "run.log"
    record(trunk_sim, log, "600", "0.3", None, noise=False)
    run = read_run(log)
    mod = load(module_dir(build_dir))
    r = Replayer(str(module_dir(build_dir)))
    sim = r.run([make_point({}, "A", run.k_low, run.ts, run.k_high, run.series.cycles, run.series.period_s)], 4,
                run.series.period_s)[0]
    from trunk_tools.identify.replay import as_series
    s = as_series(sim["series"])
    for k, v in run.series.values.items():
        w = s.values[k][:len(v)]
        assert np.array_equal(np.isnan(v), np.isnan(w)), k
        assert np.array_equal(v[np.isfinite(v)], w[np.isfinite(w)]), k
    # and the replay's own run is run_batch's, the same bits
    plain = mod.run_batch([make_point({}, "A", run.k_low, run.ts, run.k_high, run.series.cycles,
                                      run.series.period_s)])[0]
    assert plain["trajectory_sha256"] == sim["result"]["trajectory_sha256"]


def test_each_identifiable_parameter_is_recovered_within_its_interval_and_tolerance(hidden):
    doc = hidden["doc"]
    named = check_identified(HIDDEN, doc)
    assert set(named) >= {"kd", "disc-stiffness-scale", "tension-tau", "hip-torque-scale", "hip-encoder-offset"}, (
        doc["parameters"])
    # the contract issue 23 reads
    assert set(doc) >= {"parameters", "covariance", "correlation", "robot_file", "model", "runs", "cost"}
    assert doc["covariance"]["names"] == [n for n in doc["parameters"] if doc["parameters"][n]["identifiable"]
                                         and doc["parameters"][n]["fitted"] and n != "hip-drive-delay"]
    k = len(doc["covariance"]["names"])
    assert np.array(doc["covariance"]["matrix"]).shape == (k, k)
    assert np.allclose(np.diag(doc["correlation"]["matrix"]), 1.0)


def test_the_outputs_are_a_robot_file_and_its_fit_document(hidden, trunk_sim):
    robot = json.loads(hidden["out"].read_text())
    fit = json.loads((hidden["dir"] / "identified.fit.json").read_text())
    assert fit["robot_file"] == str(hidden["out"]) and fit["parameters"] == hidden["doc"]["parameters"]
    for k in robot:
        assert k in HIDDEN or k in fit["parameters"] or k == "masses"
    # usable as it is: trunk-sim takes it
    proc = subprocess.run([str(trunk_sim), "run", "--kp", "600", "--ts", "0.3", "--hold", "0.1", "--robot-file",
                           str(hidden["out"])], capture_output=True, text=True, timeout=60)
    assert proc.returncode == 0, proc.stderr
    assert (hidden["dir"] / "report" / "index.html").exists()
    assert (hidden["dir"] / "report" / "correlation.png").exists()


def test_a_held_out_run_is_predicted_several_times_better_than_by_the_nominal_twin(hidden, build_dir):
    run = read_run(hidden["held"])
    robot = json.loads(hidden["out"].read_text())
    r = Replayer(str(module_dir(build_dir)))
    pts = [make_point(rb, "A", run.k_low, run.ts, run.k_high, run.series.cycles, run.series.period_s)
           for rb in ({}, robot)]
    nominal, ident = r.run(pts, 4, run.series.period_s)
    from trunk_tools.identify.replay import as_series

    def err(sim: dict) -> float:
        s = as_series(sim["series"])
        total = 0.0
        for k in ("POSTURE_1.Link1Pitch", "POSTURE_1.Link2Pitch", "POSTURE_1.Link3Pitch", "POSTURE_1.Link4Pitch"):
            v, w = run.series.values[k], s.values[k][:run.series.cycles]
            ok = np.isfinite(v) & np.isfinite(w)
            total += float(np.mean(difference(k, w[ok], v[ok]) ** 2))
        return total ** 0.5
    e_nom, e_id = err(nominal), err(ident)
    assert e_id * 3 < e_nom, (e_id, e_nom)
    assert ident["result"]["outcome"] == hidden["truth"]["outcome"]


def test_the_nominal_robot_identifies_to_itself(trunk_sim, tmp_path):
    logs = []
    for i, (kp, ts) in enumerate(RUNS[:2]):
        logs.append(tmp_path / f"n{i}.log")
        record(trunk_sim, logs[-1], kp, ts, None)
    proc = identify(*map(str, logs), "--fit", "kd,disc-stiffness-scale,tension-tau,hip-encoder-offset", "--json",
                    "--workers", "2", "--starts", "1")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    for n, p in doc["parameters"].items():
        if not p["fitted"]:
            continue
        assert p["identifiable"], (n, p)
        lo, hi = p["ci95"]
        assert lo <= p["nominal"] <= hi, (n, p)
        assert abs(p["estimate"] - p["nominal"]) <= (0.0005 if p["nominal"] == 0 else 0.03 * p["nominal"]), (n, p)


@pytest.mark.parametrize("make, args, words", [
    (None, ["--fit", "kd"], "no such file"),
    ("corrupt", ["--fit", "kd"], "corrupt.log"),
    ("nostart", ["--fit", "kd"], "no HOST_CMD Start"),
    ("good", ["--fit", "kdd"], "unknown parameter 'kdd'"),
    ("good", ["--bounds", "hip-drive-delay=0:0.002"], "discrete"),
    ("good", ["--bounds", "kd=20:5"], "finite LO < HI"),
    ("good", ["--bounds", "kd=abc"], "not NAME=LO:HI"),
    ("good", ["--bounds", "kd=2e4:3e4"], "outside its physical range"),
    ("junk.blf", ["--fit", "kd"], "not a BLF file"),
    ("empty", ["--fit", "kd"], "empty file"),
    ("good", ["--workers", "0"], "--workers must be >= 1"),
    ("good", ["--fit", "kd", "--out", "identified.txt"], "a json is .json"),
])
def test_bad_input_is_one_line_and_exit_2(trunk_sim, tmp_path, make, args, words):
    log = tmp_path / ("corrupt.log" if make == "corrupt" else "junk.blf" if make == "junk.blf" else "run.log")
    args = [str(tmp_path / a) if a.endswith(".txt") else a for a in args]
    if make == "junk.blf":
        log.write_bytes(bytes(range(256)) * 8)
    elif make == "empty":
        log.write_text("")
    elif make == "corrupt":
        log.write_text("(0001.000000) can0 080#\nthis is not candump\n")
    elif make == "nostart":
        log.write_text("(0001.000000) can0 080#\n(0001.001000) can0 080#\n")
    elif make == "good":
        record(trunk_sim, log, "600", "0.3", None, noise=False)
    proc = identify(str(log), *args)
    assert proc.returncode == 2, proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr and proc.stdout == ""
    # with --json the same failure is one JSON document on stdout, the same line on stderr
    proc = identify(str(log), *args, "--json")
    assert proc.returncode == 2 and len(proc.stderr.strip().splitlines()) == 1, proc.stderr
    doc = json.loads(proc.stdout)
    assert list(doc) == ["error"] and words in doc["error"], proc.stdout


def test_the_same_logs_and_seed_give_the_same_estimate_bit_for_bit(hidden):
    args = [str(hidden["logs"][0]), "--fit", "kd,tension-tau", "--starts", "2", "--seed", "7",
            "--max-evaluations", "3", "--json", "--workers", "2"]
    a, b = identify(*args), identify(*args)
    assert a.returncode == 0 and b.returncode == 0, a.stderr + b.stderr
    da, db = json.loads(a.stdout), json.loads(b.stdout)
    assert da["parameters"] == db["parameters"] and da["covariance"] == db["covariance"]


def test_a_robot_the_replays_cannot_explain_is_called_identified_in_nothing(trunk_sim, tmp_path):
    # a drive lag of 4 ms makes the closed loop amplify the encoder's noise: even the truth's replays leave the
    # runs hundreds of sigma away, so no interval of such a fit means anything and none is claimed
    robot = tmp_path / "laggy.json"
    robot.write_text(json.dumps({"hip-drive-tau": 0.004, "kd": 8.0, "masses": [12, 9, 11, 8]}))
    logs = [tmp_path / "a.log", tmp_path / "b.log"]
    for log, (kp, ts) in zip(logs, RUNS[:2]):
        record(trunk_sim, log, kp, ts, robot)
    proc = identify(*map(str, logs), "--fit", "kd,hip-drive-tau", "--starts", "1", "--max-evaluations", "4",
                    "--json", "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    doc = json.loads(proc.stdout)
    assert doc["cost"]["chi2_reduced"] > 1e4
    assert not any(p["identifiable"] for p in doc["parameters"].values())
    assert doc["covariance"]["names"] == []
    assert "does not explain the runs" in doc["parameters"]["kd"]["why"]


def test_the_front_door_prints_one_json_document_and_keeps_a_users_file_on_failure(hidden, tmp_path):
    out = tmp_path / "mine.json"
    out.write_text('{"kd": 11}\n')
    bad = subprocess.run([str(REPO_ROOT / "trunk"), "identify", str(hidden["logs"][0]), "--fit", "kd",
                          "--bounds", "kd=1:2:3", "--out", str(out)], capture_output=True, text=True, timeout=300,
                         env=child_env())
    assert bad.returncode == 2 and out.read_text() == '{"kd": 11}\n'
    good = subprocess.run([str(REPO_ROOT / "trunk"), "identify", str(hidden["logs"][0]), "--fit", "kd", "--starts",
                           "1", "--max-evaluations", "2", "--json", "--out", str(out)], capture_output=True, text=True,
                          timeout=300, env=child_env())
    assert good.returncode == 0, good.stderr
    doc = json.loads(good.stdout)  # the whole of stdout
    assert doc["robot_file"] == str(out) and set(json.loads(out.read_text())) == {"kd"}
    assert not [p for p in tmp_path.iterdir() if p.name not in ("mine.json", "mine.fit.json")]


@pytest.mark.parametrize("suffix", [".asc", ".blf"])
def test_an_asc_or_blf_log_reads_as_its_candump_log(hidden, tmp_path, suffix):
    import can
    src = hidden["logs"][0]
    dst = tmp_path / f"run{suffix}"
    writer = can.ASCWriter(str(dst)) if suffix == ".asc" else can.BLFWriter(str(dst))
    for m in can.CanutilsLogReader(str(src)):
        writer.on_message_received(m)
    writer.stop()
    a, b = read_run(src), read_run(dst)
    assert (a.k_low, a.ts, a.k_high, a.series.cycles) == (b.k_low, b.ts, b.k_high, b.series.cycles)
    for k, v in a.series.values.items():
        assert np.array_equal(v, b.series.values[k], equal_nan=True), k


def test_the_drives_dead_time_is_found_in_whole_periods_beside_its_lag(trunk_sim, tmp_path):
    robot = tmp_path / "delayed.json"
    robot.write_text(json.dumps({"hip-drive-delay": 0.002, "hip-drive-tau": 0.001}))
    log = tmp_path / "run.log"
    record(trunk_sim, log, "600", "0.3", robot)
    proc = identify(str(log), "--fit", "hip-drive-tau,hip-drive-delay,kd", "--starts", "1", "--json",
                    "--workers", "2")
    assert proc.returncode == 0, proc.stderr
    p = json.loads(proc.stdout)["parameters"]
    assert p["hip-drive-delay"]["estimate"] == 0.002 and p["hip-drive-delay"]["identifiable"], p["hip-drive-delay"]
    assert abs(p["hip-drive-tau"]["estimate"] - 0.001) <= 0.0005, p["hip-drive-tau"]
    lo, hi = p["hip-drive-tau"]["ci95"]
    assert lo <= 0.001 <= hi


def test_the_identified_robots_maps_differ_from_the_nominal_where_the_hidden_robots_do(hidden, tmp_path):
    # the workflow: identify -> sweep (as paper does) with --robot-file -> report.db_diff --maps; on a grid
    # where the hidden robot's outcome differs from the nominal's (K_low 1000, Ts 0.25 falls), the identified
    # robot's map must differ from the nominal map at the same points and in the same way as the truth's
    grid = ["--model", "A", "--kp", "600:1000:400", "--ts", "0.25:0.3:0.05", "--workers", "2", "--no-progress"]
    truth = tmp_path / "truth.json"
    truth.write_text(json.dumps(HIDDEN))
    dbs = {}
    for name, robot in (("nominal", None), ("identified", hidden["out"]), ("truth", truth)):
        dbs[name] = tmp_path / f"{name}.sqlite"
        cmd = [str(REPO_ROOT / "trunk"), "sweep", *grid, "--db", str(dbs[name])]
        if robot is not None:
            cmd += ["--robot-file", str(robot)]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=300, env=child_env())
        assert proc.returncode == 0, proc.stderr

    def maps_diff(new: str) -> tuple[int, list]:
        # kd and the winch lag are the sweep's own key columns: a robot that moves them is compared over them
        proc = subprocess.run([sys.executable, "-m", "trunk_tools.report.db_diff", str(dbs["nominal"]), str(dbs[new]),
                               "--maps", "--ignore", "kd", "--ignore", "tension_tau", "--json"],
                              capture_output=True, text=True, timeout=120, env=child_env(), cwd=REPO_ROOT)
        assert proc.returncode in (0, 1), proc.stderr
        doc = json.loads(proc.stdout)
        return proc.returncode, sorted((c["k_low"], c["ts"], c["old"], c["new"]) for m in doc["maps"]
                                       for c in m["changed"])
    rc_truth, truth_changed = maps_diff("truth")
    rc_ident, ident_changed = maps_diff("identified")
    assert rc_truth == 1 and truth_changed, truth_changed
    assert rc_ident == 1 and ident_changed == truth_changed, (ident_changed, truth_changed)
