"""The CAN protocol: the DBC, the shared test vectors against cantools, priorities, ranges, meta generator."""
from __future__ import annotations

import json
import math
import subprocess
import sys

import pytest
from cantools.database.can.c_source import camel_to_snake_case

from trunk_can_protocol import DBC_PATH
from trunk_can_protocol import dbc as dbc_mod
from trunk_can_protocol import e2e

from trunk_tools.build_tree import REPO_ROOT, child_env

VECTORS_PATH = REPO_ROOT / "can_protocol" / "test_vectors.json"
GEN_META = REPO_ROOT / "can_protocol" / "gen_can_meta.py"


@pytest.fixture(scope="module")
def db():
    return dbc_mod.load_db()


@pytest.fixture(scope="module")
def vectors():
    return json.loads(VECTORS_PATH.read_text())["vectors"]


# ---- the DBC --------------------------------------------------------------------------------------------

REQUIRED_SIGNALS = {
    "SYNC": {"SyncCounter"},
    "HIP_CMD": {"Crc", "AliveCounter", "Enable", "QuickStop", "TorqueCmd"},
    "HIP_FB": {"Angle", "Velocity", "Torque", "DriveState"},
    "WINCH_CMD": {"Crc", "AliveCounter", "Enable", "TensionCmd"},
    "WINCH_FB": {"Tension"},
    "POSTURE_1": {"Link1Pitch", "Link2Pitch", "Link3Pitch", "Link4Pitch"},
    "POSTURE_2": {"Link5Pitch", "Link6Pitch", "Link7Pitch", "Link8Pitch"},
    "HOST_CMD": {"Crc", "AliveCounter", "Command", "KLow", "Ts", "KHigh"},
    "FW_STATUS": {"State", "CmdResult", "FaultFlags", "RxRejected", "RxUnknown"},
    "EMCY_FW": {"ErrorCode", "ErrorRegister", "FaultFlags"},
}


def test_dbc_loads_and_holds_the_required_frames(db):
    names = {m.name: m for m in db.messages}
    for frame, signals in REQUIRED_SIGNALS.items():
        assert frame in names, frame
        assert signals <= {s.name for s in names[frame].signals}, frame
    # Host commands: start (with K_low, Ts, K_high), abort, reset faults; no Kd (a trunk property).
    choices = {str(v) for v in names["HOST_CMD"].get_signal_by_name("Command").choices.values()}
    assert {"Start", "Abort", "ResetFaults"} <= choices
    assert not any("kd" in s.name.lower() for s in names["HOST_CMD"].signals)


def test_every_robot_node_has_a_heartbeat_and_an_emergency_frame(db):
    robot_nodes = {n.name for n in db.nodes} - {"HOST"}
    assert robot_nodes == {"FW", "HIP", "WINCH", "POSTURE"}
    for node in robot_nodes:
        hb = db.get_message_by_name(f"HB_{node}")
        emcy = db.get_message_by_name(f"EMCY_{node}")
        assert hb.senders == [node] and emcy.senders == [node]
        assert dbc_mod.timing(db, hb).send_type == "Cyclic"


def test_classical_can_2a_at_1_mbit(db):
    assert dbc_mod.bitrate_bps(db) == 1_000_000
    ids = [m.frame_id for m in db.messages]
    assert len(ids) == len(set(ids))
    for m in db.messages:
        assert not m.is_extended_frame and not m.is_fd, m.name
        assert 0 <= m.frame_id <= 0x7FF, m.name
        assert 0 <= m.length <= 8, m.name


def test_sync_then_emergency_have_the_highest_priority(db):
    sync = db.get_message_by_name("SYNC").frame_id
    emcy = [m.frame_id for m in db.messages if m.name.startswith("EMCY_")]
    others = [m.frame_id for m in db.messages if m.name != "SYNC" and not m.name.startswith("EMCY_")]
    assert len(emcy) == 4
    assert sync < min(emcy)
    assert max(emcy) < min(others)


def test_1khz_control_cycle_and_timing_attributes(db):
    for name in ("SYNC", "HIP_FB", "WINCH_FB", "HIP_CMD", "WINCH_CMD", "HB_FW"):
        assert dbc_mod.timing(db, db.get_message_by_name(name)).cycle_time_ms == 1, name
    for m in db.messages:
        t = dbc_mod.timing(db, m)  # raises if a frame has no usable period
        assert t.worst_case_period_ms > 0


def test_command_frames_are_e2e_protected(db):
    # The commands and the winch's feedback; HIP_FB has no room for a CRC (alive counter only).
    protected = ("HOST_CMD", "HIP_CMD", "WINCH_CMD", "WINCH_FB")
    ids = set()
    for name in protected:
        cfg = dbc_mod.e2e_config(db, db.get_message_by_name(name))
        assert cfg.protected and 1 <= cfg.max_delta <= 14, name
        ids.add(cfg.data_id)
    assert len(ids) == len(protected)
    for m in db.messages:
        if m.name not in protected:
            assert not dbc_mod.e2e_config(db, m).protected, m.name


# (message, signal, low, high, coarsest allowed step): the physics with margin.
REQUIRED_RANGES = [
    ("HIP_FB", "Angle", -2 * math.pi, 2 * math.pi, 1e-4),
    ("HIP_FB", "Velocity", -50.0, 50.0, 1e-2),
    ("HIP_FB", "Torque", -3000.0, 3000.0, 0.1),
    ("HIP_CMD", "TorqueCmd", -3000.0, 3000.0, 0.1),
    ("WINCH_FB", "Tension", 0.0, 5000.0, 0.1),
    ("WINCH_CMD", "TensionCmd", 0.0, 5000.0, 0.1),
    ("HOST_CMD", "Ts", 0.01, 60.0, 0.01),
    ("HOST_CMD", "KLow", 100.0, 5000.0, 1.0),
    ("HOST_CMD", "KHigh", 100.0, 5000.0, 1.0),
] + [("POSTURE_1" if i <= 4 else "POSTURE_2", f"Link{i}Pitch", -math.pi, math.pi, 1e-3) for i in range(1, 9)]


def raw_range(sig):
    if sig.is_signed:
        return -(1 << (sig.length - 1)), (1 << (sig.length - 1)) - 1
    return 0, (1 << sig.length) - 1


@pytest.mark.parametrize("message,signal,lo,hi,step", REQUIRED_RANGES)
def test_signal_ranges_and_resolutions_cover_the_physics(db, message, signal, lo, hi, step):
    sig = db.get_message_by_name(message).get_signal_by_name(signal)
    assert sig.scale <= step * (1 + 1e-12)
    assert sig.minimum <= lo and sig.maximum >= hi
    rmin, rmax = raw_range(sig)  # the field must really hold the range the DBC claims
    assert rmin * sig.scale + sig.offset <= lo + 1e-12
    assert rmax * sig.scale + sig.offset >= hi - 1e-12


def test_dbc_ranges_fit_their_raw_fields(db):
    for m in db.messages:
        for s in m.signals:
            rmin, rmax = raw_range(s)
            assert rmin * s.scale + s.offset <= s.minimum + 1e-9, (m.name, s.name)
            assert rmax * s.scale + s.offset >= s.maximum - 1e-9, (m.name, s.name)


# ---- the shared vectors --------------------------------------------------------------------------------

def test_vectors_cover_every_message_and_signal(db, vectors):
    for m in db.messages:
        mine = [v for v in vectors if v["message"] == m.name]
        assert len(mine) >= 3, m.name
        for v in mine:
            assert v["frame_id"] == m.frame_id and v["dlc"] == m.length
            assert set(v["signals"]) == {s.name for s in m.signals}, (m.name, v["case"])
            assert len(bytes.fromhex(v["data"])) == m.length


def test_vectors_encode_byte_for_byte_with_cantools(db, vectors):
    for v in vectors:
        msg = db.get_message_by_name(v["message"])
        assert msg.encode(v["signals"], strict=True).hex().upper() == v["data"], (v["message"], v["case"])


def test_vectors_decode_within_half_a_step_with_cantools(db, vectors):
    for v in vectors:
        msg = db.get_message_by_name(v["message"])
        data = bytes.fromhex(v["data"])
        decoded = msg.decode(data, decode_choices=False)
        raw = msg.decode(data, decode_choices=False, scaling=False)
        for sig in msg.signals:
            want = v["signals"][sig.name]
            assert abs(decoded[sig.name] - want) <= sig.scale / 2 + 1e-12, (v["message"], v["case"], sig.name)
            assert raw[sig.name] == round((want - sig.offset) / sig.scale), (v["message"], v["case"], sig.name)


def test_hand_encoded_frames(db):
    # Independent of every tool: little endian, two's complement, by hand.
    hip_cmd = db.get_message_by_name("HIP_CMD")
    data = hip_cmd.encode({"Crc": 0xC2, "AliveCounter": 1, "Enable": 1, "QuickStop": 0, "TorqueCmd": -1.0})
    assert data == bytes([0xC2, 0x11, 0xF6, 0xFF])  # -1.0 N·m = raw -10 = 0xFFF6
    hip_fb = db.get_message_by_name("HIP_FB")
    data = hip_fb.encode({"Angle": -0.00003, "Velocity": 1.0, "Torque": -0.1, "DriveState": 1, "AliveCounter": 10})
    assert data.hex().upper() == "FDFFFFF401FFFFA1"


def test_vector_crcs_match_the_python_e2e(db, vectors):
    protected = 0
    for v in vectors:
        msg = db.get_message_by_name(v["message"])
        cfg = dbc_mod.e2e_config(db, msg)
        data = bytes.fromhex(v["data"])
        if not cfg.protected:
            assert "e2e_data_id" not in v
            continue
        protected += 1
        assert v["e2e_data_id"] == cfg.data_id
        assert e2e.e2e_crc(cfg.data_id, data) == data[0] == v["signals"]["Crc"]
        assert e2e.counter_of(data) == v["signals"]["AliveCounter"]
        assert e2e.Receiver(cfg.data_id, msg.length, cfg.max_delta).check(data) is e2e.E2EStatus.Initial
        # Re-protecting gives the same bytes.
        assert e2e.protect(cfg.data_id, data, e2e.counter_of(data)) == data
    assert protected >= 9


# ---- loading errors and the meta generator ---------------------------------------------------------------

def test_load_db_reports_missing_and_corrupt_files(tmp_path):
    with pytest.raises(dbc_mod.DbcError, match="not found"):
        dbc_mod.load_db(tmp_path / "nope.dbc")
    bad = tmp_path / "bad.dbc"
    bad.write_text('VERSION ""\nBO_ this is not a dbc\n')
    with pytest.raises(dbc_mod.DbcError, match="cannot parse"):
        dbc_mod.load_db(bad)


def run_gen_meta(dbc_path, tmp_path):
    return subprocess.run([sys.executable, str(GEN_META), "--dbc", str(dbc_path), "--meta",
                           str(tmp_path / "meta.hpp"), "--reflect", str(tmp_path / "reflect.hpp")],
                          capture_output=True, text=True, timeout=120, env=child_env())


def test_meta_generator_emits_every_message(db, tmp_path):
    r = run_gen_meta(DBC_PATH, tmp_path)
    assert r.returncode == 0, r.stderr
    meta = (tmp_path / "meta.hpp").read_text()
    assert 'kHipCmd{"HIP_CMD", 0x202u, 4u, SendType::Cyclic, 1u, 0u, 4610u, 2u}' in meta
    assert 'kHostCmd{"HOST_CMD", 0x0A0u, 8u, SendType::Event, 0u, 100u, 4256u, 2u}' in meta
    assert f"kMessageCount = {len(db.messages)};" in meta


def test_meta_header_carries_the_dbcs_value_names_ranges_and_bit_rate(db, tmp_path):
    """Every VAL_ name, every [min|max] and the Baudrate, checked at compile time against cantools' reading of
    the DBC; values the DBC does not name give "?"; the firmware's float limits come out exact."""
    assert run_gen_meta(DBC_PATH, tmp_path).returncode == 0
    checks = [f"static_assert(meta::kBitrate_bps == {dbc_mod.bitrate_bps(db)}u);"]
    for msg in db.messages:
        m = camel_to_snake_case(msg.name)
        for sig in msg.signals:
            rng = f"meta::k{''.join(p.capitalize() for p in msg.name.split('_'))}{sig.name}Range"
            checks.append(f"static_assert({rng}.minimum == {sig.minimum!r} && {rng}.maximum == {sig.maximum!r});")
            if sig.choices:
                fn = f"meta::{m}_{camel_to_snake_case(sig.name)}_name"
                checks += [f'static_assert(same({fn}({int(v)}u), "{n}"));' for v, n in sig.choices.items()]
                checks.append(f'static_assert(same({fn}({max(sig.choices) + 1}u), "?"));')
    checks += ["static_assert(static_cast<float>(meta::kHipCmdTorqueCmdRange.minimum) == -3276.8f);",
               "static_assert(static_cast<float>(meta::kHipCmdTorqueCmdRange.maximum) == 3276.7f);",
               "static_assert(static_cast<float>(meta::kWinchCmdTensionCmdRange.maximum) == 6553.5f);"]
    src = tmp_path / "check.cpp"
    src.write_text('#include "meta.hpp"\nusing namespace trunk::can;\n'
                   "constexpr bool same(const char* a, const char* b) {\n"
                   "  return *a == *b && (*a == 0 || same(a + 1, b + 1));\n}\n" + "\n".join(checks) + "\n")
    r = subprocess.run(["c++", "-std=c++17", "-fsyntax-only", "-Wall", "-Werror", "-I", str(tmp_path), str(src)],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert len(checks) > 60


def test_meta_generator_rejects_an_e2e_frame_without_the_e2e_layout(tmp_path):
    text = DBC_PATH.read_text().replace(" SG_ Crc : 0|8@1+ (1,0) [0|255] \"\" HIP\n", " SG_ Crc : 0|7@1+ (1,0) [0|127] \"\" HIP\n")
    assert text != DBC_PATH.read_text()
    broken = tmp_path / "broken.dbc"
    broken.write_text(text)
    r = run_gen_meta(broken, tmp_path)
    assert r.returncode != 0
    assert "HIP_CMD" in r.stderr and "E2E" in r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


def test_meta_generator_reports_a_missing_dbc(tmp_path):
    r = run_gen_meta(tmp_path / "missing.dbc", tmp_path)
    assert r.returncode != 0
    assert r.stderr.strip().splitlines() == [f"gen_can_meta: error: DBC file not found: {tmp_path / 'missing.dbc'}"]
