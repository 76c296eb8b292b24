"""`trunk export --mcap`: a SIL trace (a real trunk-sim run) and a HIL recording (a candump.log of DBC-encoded
frames, an lcm.log of the lcm-gen'd types) written as MCAP, read back with the mcap reader: topics, message
counts, schemas, times and decoded values against the sources."""
from __future__ import annotations

import json
import math
import os
import subprocess
import sys

import lcm
import pytest
from mcap.reader import make_reader

from trunk_can_protocol import dbc as dbc_mod
from trunk_can_protocol.e2e import protect
from trunk_tools import build_tree
from trunk_tools.export.mcap_export import ExportError, export_mcap
from trunk_tools.hil.lcm_link import import_types
from trunk_tools.sim.trace import read_trace

T0_WALL_S = 1_700_000_000.0  # the recording's t = 0 in wall time


@pytest.fixture(scope="module")
def types(build_dir):
    return import_types(build_tree.lcm_python_dir(build_dir))


@pytest.fixture(scope="module")
def sim_trace(trunk_sim, tmp_path_factory):
    out = tmp_path_factory.mktemp("sim") / "trace.csv"
    subprocess.run([str(trunk_sim), "run", "--model", "A", "--kp", "200", "--ts", "0.15", "--settle", "0.2",
                    "--trace", str(out), "--json"], check=True, capture_output=True)
    return out


def twin_state(types, cycle, t_s):
    s = types.lcmt_twin_state()
    s.utime, s.cycle, s.t_s, s.phase, s.outcome = int((T0_WALL_S + t_s) * 1e6), cycle, t_s, "running", "running"
    s.hip_angle_rad = 0.01 * cycle
    s.n_joints, s.n_links, s.n_bodies = 1, 2, 3
    s.trunk_joint_angle_rad, s.trunk_joint_velocity_rad_s, s.trunk_joint_torque_Nm = [0.5], [0.0], [-2.0 * cycle]
    s.link_pitch_rad = [0.0, 0.1]
    s.body_x_m = s.body_y_m = s.body_angle_rad = [0.0, 0.0, 0.0]
    s.tension_N = float("nan") if cycle == 1 else 1000.0  # NaN goes to MCAP as null
    s.n_contacts = 2
    s.contact_name = ["heel", "toe"]
    s.contact_active = s.contact_touching = [True, False]
    s.contact_x_m = s.contact_y_m = s.contact_fx_N = s.contact_fx_mean_N = s.contact_fy_mean_N = [0.0, 0.0]
    s.contact_fy_N = [100.0, 50.0 * cycle]
    return s


@pytest.fixture(scope="module")
def recording(types, tmp_path_factory):
    """candump.log: HIP_FB and HIP_CMD every ms from t = -2 ms, FW_STATUS twice, one frame not in the DBC;
    lcm.log: 5 twin states (t = -2..2 ms, received 0.3 ms after each cycle), the parameters, a status."""
    rec = tmp_path_factory.mktemp("hil")
    db = dbc_mod.load_db()
    hip_fb, hip_cmd, fw_status = (db.get_message_by_name(n) for n in ("HIP_FB", "HIP_CMD", "FW_STATUS"))
    cmd_id = dbc_mod.e2e_config(db, hip_cmd).data_id
    lines = []
    for k in range(5):
        t = T0_WALL_S + (k - 2) * 1e-3
        fb = hip_fb.encode({"Angle": 0.001 * k, "Velocity": 0.5, "Torque": 12.5 * k, "DriveState": 1,
                            "AliveCounter": k})
        lines.append(f"({t:.6f}) vcan0 {hip_fb.frame_id:03X}#{fb.hex().upper()}")
        cmd = protect(cmd_id, hip_cmd.encode({"Crc": 0, "AliveCounter": 0, "Enable": 1, "QuickStop": 0, "TorqueCmd": -3.5 * k}), k)
        lines.append(f"({t + 2e-4:.6f}) vcan0 {hip_cmd.frame_id:03X}#{cmd.hex().upper()}")
    for k, state in enumerate(("Idle", "Running")):
        st = fw_status.encode({"State": state, "CmdResult": "Accepted", "FaultFlags": 0, "RxRejected": 0,
                               "RxUnknown": 0, "StatusCounter": k})
        lines.append(f"({T0_WALL_S + 5e-4 + k * 1e-3:.6f}) vcan0 {fw_status.frame_id:03X}#{st.hex().upper()}")
    lines.append(f"({T0_WALL_S + 3e-3:.6f}) vcan0 7FF#DEAD")
    lines.sort(key=lambda s: float(s[1:s.index(")")]))
    (rec / "candump.log").write_text("\n".join(lines) + "\n")

    log = lcm.EventLog(str(rec / "lcm.log"), "w", overwrite=True)
    p = types.lcmt_run_params()
    p.utime, p.mode, p.time_scale, p.model, p.n_links = int((T0_WALL_S - 0.5) * 1e6), "lockstep", 1.0, "A", 2
    p.link_length_m, p.link_mass_kg, p.ts_s, p.support = [0.5, 0.5], [20.0, 20.0], 0.15, "arm+ground"
    log.write_event(int((T0_WALL_S - 0.5) * 1e6), "TRUNK_RUN_PARAMS", p.encode())
    st = types.lcmt_hil_status()
    st.utime, st.state, st.mode, st.message = int(T0_WALL_S * 1e6), "running", "lockstep", ""
    for k in range(5):  # in receive order, as lcm-logger writes
        t_s = (k - 2) * 1e-3
        log.write_event(int(round((T0_WALL_S + t_s + 3e-4) * 1e6)), "TRUNK_TWIN_STATE",
                        twin_state(types, k, t_s).encode())
        if k == 2:
            log.write_event(int(T0_WALL_S * 1e6) + 400, "TRUNK_HIL_STATUS", st.encode())
            log.write_event(int(T0_WALL_S * 1e6) + 500, "SOMEONE_ELSE", b"\x00" * 16)  # not a trunk_lcm type
    log.close()
    return rec


def read_back(path):
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        msgs = [(ch.topic, schema, m.log_time, m.publish_time, json.loads(m.data))
                for schema, ch, m in reader.iter_messages(log_time_order=False)]
    return summary, msgs


def test_hil_recording_and_sil_trace_as_mcap(recording, sim_trace, types, tmp_path):
    out = tmp_path / "run.mcap"
    s = export_mcap(out, trace=sim_trace, recording=recording, lcm_types_dir=build_tree.lcm_python_dir())
    summary, msgs = read_back(out)
    counts = {}
    for topic, *_ in msgs:
        counts[topic] = counts.get(topic, 0) + 1
    n_rows = len(read_trace(sim_trace).t)
    assert counts == {"/can/HIP_FB": 5, "/can/HIP_CMD": 5, "/can/FW_STATUS": 2, "/can/unknown": 1,
                      "/lcm/TRUNK_RUN_PARAMS": 1, "/lcm/TRUNK_TWIN_STATE": 5, "/lcm/TRUNK_HIL_STATUS": 1,
                      "/sim/trace": n_rows}
    assert s["topics"] == counts and s["skipped_lcm"] == {"SOMEONE_ELSE": 1}
    # The summary's statistics agree with what is in the file, and every channel has its JSON schema.
    by_id = {c.id: c.topic for c in summary.channels.values()}
    assert {by_id[i]: n for i, n in summary.statistics.channel_message_counts.items()} == counts
    for ch in summary.channels.values():
        assert ch.message_encoding == "json"
        schema = summary.schemas[ch.schema_id]
        assert schema.encoding == "jsonschema" and json.loads(schema.data)["type"] == "object"
    # Written in log-time order.
    times = [m[2] for m in msgs]
    assert times == sorted(times)

    can = [m for m in msgs if m[0] == "/can/HIP_FB"]
    assert [m[4]["Torque"] for m in can] == pytest.approx([0.0, 12.5, 25.0, 37.5, 50.0])
    assert can[2][2] == round(T0_WALL_S * 1e9) and can[2][4]["e2e"] is None
    cmds = [m[4] for m in msgs if m[0] == "/can/HIP_CMD"]
    assert [c["TorqueCmd"] for c in cmds] == pytest.approx([0.0, -3.5, -7.0, -10.5, -14.0])
    assert [c["e2e"] for c in cmds] == ["Initial", "Ok", "Ok", "Ok", "Ok"]
    status = [m[4] for m in msgs if m[0] == "/can/FW_STATUS"]
    assert [(x["State"], x["State_name"]) for x in status] == [(1, "Idle"), (2, "Running")]
    fw_schema = next(json.loads(sc.data) for _, sc, *_ in msgs if sc.name == "trunk_can.FW_STATUS")
    assert "Running" in fw_schema["properties"]["State_name"]["enum"]
    hip_schema = next(json.loads(sc.data) for _, sc, *_ in msgs if sc.name == "trunk_can.HIP_FB")
    assert "[N.m]" in hip_schema["properties"]["Torque"]["description"]
    unknown = next(m[4] for m in msgs if m[0] == "/can/unknown")
    assert unknown["id"] == 0x7FF and unknown["data"] == "dead"

    states = [m for m in msgs if m[0] == "/lcm/TRUNK_TWIN_STATE"]
    assert [m[4]["cycle"] for m in states] == [0, 1, 2, 3, 4]
    assert [m[4]["trunk_joint_torque_Nm"][0] for m in states] == [0.0, -2.0, -4.0, -6.0, -8.0]
    assert states[3][4]["contact_fy_N"] == [100.0, 150.0] and states[1][4]["tension_N"] is None
    assert states[0][2] == round((T0_WALL_S - 2e-3 + 3e-4) * 1e6) * 1000  # lcm-logger's receive time
    assert states[0][3] == int((T0_WALL_S - 2e-3) * 1e6) * 1000            # the message's utime
    st_schema = next(json.loads(sc.data) for t, sc, *_ in msgs if t == "/lcm/TRUNK_TWIN_STATE")
    assert st_schema["properties"]["contact_fy_N"] == {"type": "array", "items": {"type": ["number", "null"]}}
    assert st_schema["properties"]["cycle"] == {"type": "integer"}
    params = next(m[4] for m in msgs if m[0] == "/lcm/TRUNK_RUN_PARAMS")
    assert params["ts_s"] == 0.15 and params["model"] == "A" and params["link_length_m"] == [0.5, 0.5]

    # The SIL trace on the recording's time base: its t = 0 at the twin's state of t_s = 0 (received at
    # T0 + 0.3 ms), every column a field.
    src = read_trace(sim_trace)
    rows = [m for m in msgs if m[0] == "/sim/trace"]
    zero = next(i for i, t in enumerate(src.t) if t == 0.0)
    assert rows[zero][2] == (int(T0_WALL_S * 1e6) + 300) * 1000
    assert rows[zero + 100][2] - rows[zero][2] == round(float(src.t[zero + 100]) * 1e9)
    for i in (0, zero, n_rows - 1):
        assert rows[i][4]["hip_torque_Nm"] == pytest.approx(float(src["hip_torque_Nm"][i]), rel=0, abs=0)
        assert rows[i][4]["phase"] == src.phase[i]
    nan_cols = [c for c in src.columns if math.isnan(float(src[c][0]))]
    assert all(rows[0][4][c] is None for c in nan_cols)


def test_a_trace_alone_starts_at_zero(sim_trace, tmp_path):
    out = tmp_path / "sil.mcap"
    old_umask = os.umask(0o022)
    try:
        export_mcap(out, trace=sim_trace)
    finally:
        os.umask(old_umask)
    assert out.stat().st_mode & 0o777 == 0o644  # a normal file, not the temp file's 0600
    _, msgs = read_back(out)
    src = read_trace(sim_trace)
    assert len(msgs) == len(src.t) and msgs[0][2] == 0
    assert msgs[-1][2] == round(float(src.t[-1] - src.t[0]) * 1e9)


def test_bad_inputs_are_one_line_errors_and_leave_no_file(tmp_path, sim_trace):
    env_py = [sys.executable, "-m", "trunk_tools.export"]
    cases = [
        ["--mcap", str(tmp_path / "x.mcap")],                                     # nothing to export
        ["--mcap", str(tmp_path / "x.mcap"), "--hil", str(tmp_path / "none")],    # no such folder
        ["--mcap", str(tmp_path / "x.mcap"), "--trace", str(tmp_path / "no.csv")],
        ["--mcap", str(tmp_path / "nodir" / "x.mcap"), "--trace", str(sim_trace)],
    ]
    for args in cases:
        p = subprocess.run(env_py + args, capture_output=True, text=True, env=build_tree.child_env())
        assert p.returncode == 2, (args, p.stderr)
        assert p.stdout == "" and p.stderr.startswith("trunk export: error: ") and p.stderr.count("\n") == 1
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "rec").mkdir()
    with pytest.raises(ExportError, match="neither candump.log nor lcm.log"):
        export_mcap(tmp_path / "y.mcap", recording=tmp_path / "rec")


def test_an_existing_file_is_replaced_only_when_the_new_one_is_complete(tmp_path, sim_trace):
    out = tmp_path / "run.mcap"
    out.write_bytes(b"the user's old file")
    (tmp_path / "bad.csv").write_text("t_s,hip_torque_Nm\n0.0,1.0\n0.001,oops\n")
    with pytest.raises(ExportError, match="not a number"):
        export_mcap(out, trace=tmp_path / "bad.csv")
    assert out.read_bytes() == b"the user's old file"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["bad.csv", "run.mcap"]


def test_json_summary_is_one_document(tmp_path, sim_trace):
    p = subprocess.run([sys.executable, "-m", "trunk_tools.export", "--mcap", str(tmp_path / "r.mcap"),
                        "--trace", str(sim_trace), "--json"], capture_output=True, text=True,
                       env=build_tree.child_env(), check=True)
    doc = json.loads(p.stdout)
    assert doc["topics"] == {"/sim/trace": len(read_trace(sim_trace).t)} and doc["mcap"] == str(tmp_path / "r.mcap")
