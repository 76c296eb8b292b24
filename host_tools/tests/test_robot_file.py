"""A robot that is not the model (`--robot-file`) and the SIL's CAN log (`--can-log`): the file's options act
as the same options given on the command line (which wins), bad files are one line and exit 2, the physical
parameters show up in the frames on the bus as their physics says, the sweep keeps one robot per database."""
from __future__ import annotations

import json
import sqlite3
import subprocess
import sys
from pathlib import Path

import can
import pytest

import trunk_tools
from trunk_tools.build_tree import REPO_ROOT, child_env
from trunk_can_protocol import dbc as dbc_mod

RUN = ["--kp", "600", "--ts", "0.3", "--hold", "0.3"]
DB = dbc_mod.load_db()


def run_json(exe: Path, *args: str) -> dict:
    proc = subprocess.run([str(exe), "run", *args, "--json"], capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout)


def robot(tmp_path: Path, data, name: str = "robot.json") -> Path:
    p = tmp_path / name
    p.write_text(data if isinstance(data, str) else json.dumps(data))
    return p


def test_the_files_options_are_the_command_lines(trunk_sim, tmp_path):
    f = robot(tmp_path, {"kd": 12.5, "tension-tau": 0.03, "contact-stiffness": 2e4, "keep-support": False})
    by_file = run_json(trunk_sim, *RUN, "--robot-file", str(f))
    by_options = run_json(trunk_sim, *RUN, "--kd", "12.5", "--tension-tau", "0.03", "--contact-stiffness", "20000")
    assert by_file["trajectory_sha256"] == by_options["trajectory_sha256"]
    assert by_file["params"]["kd"] == 12.5


def test_the_command_line_wins_over_the_file(trunk_sim, tmp_path):
    f = robot(tmp_path, {"kd": 12.5, "hip-torque-scale": 1.2})
    both = run_json(trunk_sim, *RUN, "--robot-file", str(f), "--kd", "10", "--hip-torque-scale", "1")
    after = run_json(trunk_sim, *RUN, "--kd", "10", "--hip-torque-scale", "1", "--robot-file", str(f))
    nominal = run_json(trunk_sim, *RUN)
    assert both["trajectory_sha256"] == after["trajectory_sha256"] == nominal["trajectory_sha256"]


def test_link_masses_of_a_preset_carry_their_weight(trunk_sim, tmp_path):
    f = robot(tmp_path, {"masses": [30, 25, 20, 10], "head-mass": 6})
    r = run_json(trunk_sim, *RUN, "--robot-file", str(f))
    m = 45 + 30 + 25 + 20 + 10 + 6  # lower body, links, head
    assert r["total_mass_kg"] == pytest.approx(m)
    assert r["settled_vertical_force_N"] == pytest.approx(m * 9.81, rel=0.005)  # m g on the contacts


@pytest.mark.parametrize("data, words", [
    ({"kdd": 1}, "unknown key 'kdd'"),
    ({"kd": "12"}, "'kd' needs a number"),
    ({"kd": -1}, "--kd must be in [0, 10000]"),
    ({"contact-stiffness": 5}, "--contact-stiffness must be in [100"),
    ({"hip-drive-delay": 0.0025}, "hip-drive-delay"),
    ({"masses": [10, 10]}, "model A has 4 links, got 2 masses"),
    ({"masses": [10, 10, 10, 0.0]}, "each link mass must be in"),
    ({"keep-support": 1}, "'keep-support' needs true or false"),
    ({"ts": 0.3}, "'ts' is not the robot's"),
    ([1, 2], "needs a JSON object"),
    ("{kd: 1", "not valid JSON"),
])
def test_a_bad_robot_file_is_one_line_and_exit_2(trunk_sim, tmp_path, data, words):
    f = robot(tmp_path, data)
    proc = subprocess.run([str(trunk_sim), "run", *RUN, "--robot-file", str(f)], capture_output=True, text=True,
                          timeout=60)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and words in lines[0], proc.stderr
    assert proc.stdout == ""


def test_a_missing_robot_file_through_the_front_door(tmp_path):
    proc = subprocess.run([str(REPO_ROOT / "trunk"), "sim", "run", *RUN, "--robot-file", str(tmp_path / "no.json")],
                          capture_output=True, text=True, timeout=120, env=child_env())
    assert proc.returncode == 2
    assert proc.stderr.strip().splitlines()[-1].endswith("no.json: cannot be read")


def frames(log: Path) -> list[can.Message]:
    return list(can.CanutilsLogReader(str(log)))


def decoded(msgs: list[can.Message], name: str) -> list[dict]:
    m = DB.get_message_by_name(name)
    return [DB.decode_message(x.arbitration_id, x.data, decode_choices=False) for x in msgs if x.arbitration_id == m.frame_id]


def test_the_can_log_holds_the_runs_frames_in_candump_format(trunk_sim, tmp_path):
    log = tmp_path / "run.log"
    r = run_json(trunk_sim, *RUN, "--can-log", str(log))
    msgs = frames(log)
    ids = [m.arbitration_id for m in msgs]
    sync = DB.get_message_by_name("SYNC").frame_id if "SYNC" in [m.name for m in DB.messages] else 0x080
    assert ids.count(sync) == r["cycles"]  # one SYNC per control cycle
    cmds = decoded([m for m in msgs], "HOST_CMD")
    assert [c["Command"] for c in cmds] == [4, 1]  # the Arm, then the START
    assert ids.count(DB.get_message_by_name("HOST_AUTH").frame_id) == 2  # each with its authenticator
    assert ids.count(DB.get_message_by_name("FW_AUTH").frame_id) >= 1  # the nonce the host signed against
    assert all(b.timestamp >= a.timestamp for a, b in zip(msgs, msgs[1:]))
    assert not list(tmp_path.glob("*.tmp-*")), "the temporary file is renamed into place"


def test_a_run_that_is_refused_writes_no_can_log(trunk_sim, tmp_path):
    log = tmp_path / "run.log"
    proc = subprocess.run([str(trunk_sim), "run", "--kp", "600", "--ts", "0.3005", "--can-log", str(log)],
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2 and not log.exists() and not list(tmp_path.iterdir())


def test_the_encoder_offset_is_in_hip_fb_exactly(tmp_path):
    log, trace = tmp_path / "run.log", tmp_path / "run.csv"
    r = trunk_tools.run(kp=600, ts=0.3, hold=0.3, hip_encoder_offset=0.02, can_log=log, trace=trace)
    angles = [d["Angle"] for d in decoded(frames(log), "HIP_FB")]
    true = r.trace["hip_angle_rad"]  # the joint's angle at each cycle's end: the next cycle's HIP_FB reads it
    assert len(angles) == len(true) == r.cycles
    diff = [a - t for a, t in zip(angles[1:], true[:-1])]
    # HIP_FB's quantisation (1e-5 rad), its float32 encoding and the trace's 9 digits
    assert max(abs(d - 0.02) for d in diff) <= 0.5e-5 + 2e-7


def test_a_torque_constant_of_two_doubles_the_measured_drive_torque(tmp_path):
    log = tmp_path / "run.log"
    r = trunk_tools.run(kp=600, ts=0.3, hold=0.3, hip_torque_scale=2.0, can_log=log, trace=False)
    # the firmware sees a drive whose torque does not follow its command (firmware/app/fault_flags.hpp)
    assert r.firmware_faults & (1 << 11) and r.firmware_state == "Fault"
    msgs = frames(log)
    cmd_id, fb_id = DB.get_message_by_name("HIP_CMD").frame_id, DB.get_message_by_name("HIP_FB").frame_id
    pairs, cmd = [], None
    for m in msgs:  # the torque commanded in one cycle is measured in the next cycle's HIP_FB
        if m.arbitration_id == cmd_id:
            cmd = DB.decode_message(cmd_id, m.data, decode_choices=False)
        elif m.arbitration_id == fb_id and cmd is not None:
            fb = DB.decode_message(fb_id, m.data, decode_choices=False)
            if cmd["Enable"] and not cmd["QuickStop"] and abs(cmd["TorqueCmd"]) > 5:
                pairs.append((cmd["TorqueCmd"], fb["Torque"]))
    assert len(pairs) > 100
    assert all(abs(t - 2 * c) <= 0.05 + 1e-9 for c, t in pairs)  # 2x, to HIP_FB's 0.1 N.m quantisation


def test_the_parameters_table_is_model_mds(build_dir):
    table = trunk_tools.robot_parameters(build_dir)
    model_md = {"kd": 10.0, "head-mass": 5.0, "contact-stiffness": 1e4, "contact-damping": 1e3,
                "friction-coefficient": 0.4, "tension-tau": 0.0, "disc-stiffness-scale": 1.0, "hip-drive-delay": 0.0,
                "hip-drive-tau": 0.0, "hip-torque-scale": 1.0, "hip-encoder-offset": 0.0}
    assert {n: p.default for n, p in table.items()} == model_md
    for p in table.values():
        assert p.min <= p.default <= p.max and p.unit


def test_the_api_takes_a_robot_file_and_its_parameters(tmp_path):
    f = robot(tmp_path, {"contact-stiffness": 2e4, "hip-drive-tau": 0.005})
    a = trunk_tools.run(kp=600, ts=0.3, hold=0.3, robot_file=f, trace=False)
    b = trunk_tools.run(kp=600, ts=0.3, hold=0.3, contact_stiffness=2e4, hip_drive_tau=0.005, trace=False)
    assert a.trajectory_sha256 == b.trajectory_sha256
    with pytest.raises(ValueError, match="--hip-drive-tau must be in"):
        trunk_tools.run(kp=600, ts=0.3, hip_drive_tau=5.0, trace=False)


def sweep(db: Path, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "trunk_tools.sweep", "--model", "A", "--kp", "600", "--ts", "0.3",
                           "--hold", "0.3", "--db", str(db), "--workers", "1", "--no-progress", *args],
                          capture_output=True, text=True, timeout=300, env=child_env())


def test_a_sweep_of_a_robot_file_equals_its_single_run_and_keeps_its_own_database(trunk_sim, tmp_path):
    f = robot(tmp_path, {"kd": 12.5, "contact-stiffness": 2e4, "hip-torque-scale": 1.1})
    db = tmp_path / "robot.sqlite"
    proc = sweep(db, "--robot-file", str(f))
    assert proc.returncode == 0, proc.stderr
    row = sqlite3.connect(db).execute("SELECT kd, trajectory_sha256 FROM runs").fetchall()
    single = run_json(trunk_sim, *RUN, "--robot-file", str(f), "--decide-success", "2")
    assert row == [(12.5, single["trajectory_sha256"])]
    # --kd on the command line wins; the nominal robot's sweep is refused on this database
    assert sweep(db, "--robot-file", str(f), "--kd", "10").returncode == 0
    assert sqlite3.connect(db).execute("SELECT COUNT(*) FROM runs WHERE kd = 10").fetchone()[0] == 1
    refused = sweep(db)
    assert refused.returncode == 2 and "holds runs of the robot" in refused.stderr
    bad = sweep(tmp_path / "bad.sqlite", "--robot-file", str(robot(tmp_path, {"mass": 1}, "bad.json")))
    assert bad.returncode == 2 and "unknown key 'mass'" in bad.stderr.strip().splitlines()[-1]
