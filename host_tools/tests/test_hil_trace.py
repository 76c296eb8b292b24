"""LCM types and the HIL trace, without a VM: the .lcm files compile with the venv's lcm-gen; an LCM log of
twin states becomes a trunk-sim-style trace; the host script's quick read of t_s matches the full decode."""
from __future__ import annotations

import math
import subprocess
import sys
from pathlib import Path

import lcm
import pytest

from trunk_tools.build_tree import REPO_ROOT
from trunk_tools.hil.lcm_link import twin_state_t_s
from trunk_tools.hil.trace import (load_run, main, read_states, states_to_rows, theta_d, trace_from_lcm_log,
                                   write_csv)
from trunk_tools.sim.trace import TraceError, read_trace

LCM_DIR = REPO_ROOT / "sim" / "lcm"


@pytest.fixture(scope="module")
def types(tmp_path_factory):
    out = tmp_path_factory.mktemp("lcmtypes")
    gen = Path(sys.executable).parent / "lcm-gen"
    subprocess.run([str(gen), "--python", "--ppath", str(out), *map(str, sorted(LCM_DIR.glob("*.lcm")))], check=True)
    sys.path.insert(0, str(out))
    import trunk_lcm

    yield out, trunk_lcm
    sys.path.remove(str(out))


def state(trunk_lcm, cycle, t_s, names=("heel", "toe", "hip", "joint1", "head")):
    s = trunk_lcm.lcmt_twin_state()
    s.utime, s.cycle, s.t_s, s.phase, s.outcome = 1, cycle, t_s, "running", "running"
    s.hip_angle_rad = 0.1 * cycle
    s.n_joints, s.n_links = 1, 2
    s.trunk_joint_angle_rad, s.trunk_joint_velocity_rad_s, s.trunk_joint_torque_Nm = [0.01 * cycle], [0.0], [-2.0]
    s.link_pitch_rad = [0.0, 0.0]
    s.n_bodies = 3
    s.body_x_m = s.body_y_m = s.body_angle_rad = [0.0, 0.0, 0.0]
    s.stiffness_Nm_rad, s.tension_N, s.support_active = 5000.0, 1000.0, cycle < 2
    s.n_contacts = len(names)
    s.contact_name = list(names)
    s.contact_active = s.contact_touching = [True] * len(names)
    s.contact_x_m = [float(i) for i in range(len(names))]
    s.contact_y_m = s.contact_fx_mean_N = s.contact_fy_mean_N = [0.0] * len(names)
    s.contact_fx_N = [0.0] * len(names)
    s.contact_fy_N = [100.0 * i for i in range(len(names))]
    return s


def write_log(path, messages):
    log = lcm.EventLog(str(path), "w", overwrite=True)
    for i, (channel, msg) in enumerate(messages):
        log.write_event(1000 * i, channel, msg.encode())
    log.close()


def test_quick_t_s_read_matches_the_generated_decoder(types):
    _, trunk_lcm = types
    data = state(trunk_lcm, 7, -0.123456789).encode()
    assert twin_state_t_s(data) == trunk_lcm.lcmt_twin_state.decode(data).t_s == -0.123456789


def test_theta_d_closed_form():
    assert theta_d(-0.1, 0.15) == 0.0 and theta_d(0.0, 0.15) == 0.0
    assert theta_d(0.075, 0.15) == pytest.approx(math.pi / 4)  # half way: θmax/2
    assert theta_d(0.15, 0.15) == theta_d(1.0, 0.15) == pytest.approx(math.pi / 2)
    assert theta_d(0.05, 0.15) == pytest.approx(math.pi / 4 * (1 - math.cos(math.pi / 3)))


def test_lcm_log_becomes_a_trace_with_the_sim_columns(types, tmp_path):
    py_dir, trunk_lcm = types
    other = trunk_lcm.lcmt_hil_status()
    other.utime, other.state, other.mode, other.message = 1, "running", "lockstep", ""
    msgs = [("TRUNK_HIL_STATUS", other)] + [("TRUNK_TWIN_STATE", state(trunk_lcm, k, -0.002 + 0.001 * k))
                                           for k in range(5)]
    msgs.append(("TRUNK_TWIN_STATE", state(trunk_lcm, 4, 0.002)))  # a repeated cycle: the last one counts
    write_log(tmp_path / "lcm.log", msgs)
    tr = trace_from_lcm_log(tmp_path / "lcm.log", 0.15, py_dir)
    assert list(tr.t) == pytest.approx([-0.002, -0.001, 0.0, 0.001, 0.002])
    assert tr.joint_count() == 1 and tr.points() == ["heel", "toe", "hip", "joint1", "head"]
    assert tr["hip_angle_rad"][3] == pytest.approx(0.3) and tr["head_fy_N"][0] == 400.0
    assert tr["hip_target_rad"][4] == pytest.approx(theta_d(0.002, 0.15))
    assert list(tr["support_active"]) == [1, 1, 0, 0, 0]
    assert math.isnan(tr["kp_setpoint_Nm_rad"][0])  # the firmware's own set-point is not on LCM
    # The CSV reads back with the trace reader of `sim run`.
    csv_path = write_csv(tmp_path / "lcm.log", 0.15, tmp_path / "trace.csv", py_dir)
    back = read_trace(csv_path)
    assert list(back.t) == pytest.approx(list(tr.t)) and back.phase == ["running"] * 5


def test_bad_logs_are_reported(types, tmp_path):
    py_dir, trunk_lcm = types
    write_log(tmp_path / "empty.log", [])
    with pytest.raises(TraceError, match="no TRUNK_TWIN_STATE"):
        read_states(tmp_path / "empty.log", py_dir)
    write_log(tmp_path / "mixed.log", [("TRUNK_TWIN_STATE", state(trunk_lcm, 0, 0.0)),
                                       ("TRUNK_TWIN_STATE", state(trunk_lcm, 1, 0.001, names=("heel", "toe")))])
    with pytest.raises(TraceError, match="different robots"):
        states_to_rows(read_states(tmp_path / "mixed.log", py_dir), 0.15)
    with pytest.raises(TraceError):
        read_states(tmp_path / "missing.log", py_dir)


def params(trunk_lcm, ts_s=0.2, model="B"):
    p = trunk_lcm.lcmt_run_params()
    p.utime, p.mode, p.time_scale, p.model, p.n_links = 5, "lockstep", 1.0, model, 2
    p.link_length_m, p.link_mass_kg, p.ts_s, p.support = [0.6, 0.4], [24.0, 16.0], ts_s, "arm+ground"
    return p


def test_ts_comes_from_the_logs_run_params(types, tmp_path):
    py_dir, trunk_lcm = types
    states = [("TRUNK_TWIN_STATE", state(trunk_lcm, k, 0.05 * k)) for k in range(4)]
    again = params(trunk_lcm)
    again.utime = 99  # the twin publishes them again with the result: the same run
    write_log(tmp_path / "lcm.log", [("TRUNK_RUN_PARAMS", params(trunk_lcm))] + states + [("TRUNK_RUN_PARAMS", again)])
    tr = trace_from_lcm_log(tmp_path / "lcm.log", None, py_dir)
    assert list(tr["hip_target_rad"]) == pytest.approx([theta_d(0.05 * k, 0.2) for k in range(4)])
    assert theta_d(0.1, 0.2) != theta_d(0.1, 0.15)  # Ts matters for these samples
    # --ts overrides the log
    tr = trace_from_lcm_log(tmp_path / "lcm.log", 0.15, py_dir)
    assert list(tr["hip_target_rad"]) == pytest.approx([theta_d(0.05 * k, 0.15) for k in range(4)])
    # The CLI needs no --ts, and says which run it was in the plot's default title.
    rc = main([str(tmp_path / "lcm.log"), "--lcm-types", str(py_dir), "--csv", str(tmp_path / "t.csv")])
    assert rc == 0 and read_trace(tmp_path / "t.csv")["hip_target_rad"][2] == pytest.approx(theta_d(0.1, 0.2))
    states_, ts_s, p = load_run(tmp_path / "lcm.log", None, py_dir)
    assert ts_s == 0.2 and p.model == "B" and len(states_) == 4


def test_a_log_without_run_params_needs_ts(types, tmp_path, capsys):
    py_dir, trunk_lcm = types
    write_log(tmp_path / "old.log", [("TRUNK_TWIN_STATE", state(trunk_lcm, k, 0.001 * k)) for k in range(3)])
    with pytest.raises(TraceError, match="no TRUNK_RUN_PARAMS.*give the run's Ts with --ts"):
        trace_from_lcm_log(tmp_path / "old.log", None, py_dir)
    assert main([str(tmp_path / "old.log"), "--lcm-types", str(py_dir), "--csv", str(tmp_path / "t.csv")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hil-trace: error: ") and "--ts" in err and err.count("\n") == 1
    assert not (tmp_path / "t.csv").exists()
    assert main([str(tmp_path / "old.log"), "--lcm-types", str(py_dir), "--ts", "0.15", "--csv",
                 str(tmp_path / "t.csv")]) == 0
    assert main([str(tmp_path / "old.log"), "--lcm-types", str(py_dir), "--ts", "-1"]) == 2


def test_a_log_of_several_runs_is_ambiguous(types, tmp_path):
    py_dir, trunk_lcm = types
    write_log(tmp_path / "two.log", [("TRUNK_RUN_PARAMS", params(trunk_lcm, 0.2)),
                                     ("TRUNK_TWIN_STATE", state(trunk_lcm, 0, 0.0)),
                                     ("TRUNK_RUN_PARAMS", params(trunk_lcm, 0.3))])
    with pytest.raises(TraceError, match="2 runs with different parameters"):
        trace_from_lcm_log(tmp_path / "two.log", None, py_dir)
    assert len(trace_from_lcm_log(tmp_path / "two.log", 0.3, py_dir).t) == 1
