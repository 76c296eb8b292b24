"""trunk_tools.protocol.bus_load: the worst-case formula by hand, the project's bus within 60 %, the command line."""
from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

HOST_TOOLS = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(HOST_TOOLS))

from trunk_tools.build_tree import child_env  # noqa: E402
from trunk_tools.protocol import bus_load  # noqa: E402
from trunk_can_protocol import dbc as dbc_mod  # noqa: E402


def test_worst_case_frame_bits_by_hand():
    # DLC 8: 47 fixed + 64 data + floor((34 + 64 - 1) / 4) = 24 stuff bits.
    assert bus_load.worst_case_frame_bits(8) == 135
    # DLC 0: 47 + 0 + floor(33 / 4) = 8.
    assert bus_load.worst_case_frame_bits(0) == 55
    assert bus_load.worst_case_frame_bits(1) == 65   # 47 + 8 + 10
    assert bus_load.worst_case_frame_bits(4) == 95   # 47 + 32 + 16
    with pytest.raises(ValueError):
        bus_load.worst_case_frame_bits(9)


def test_project_bus_within_60_percent():
    load = bus_load.compute(dbc_mod.load_db())
    assert load.bitrate_bps == 1_000_000
    assert load.total_percent <= 60.0
    names = {f.name for f in load.frames}
    assert "POSTURE_2" in names  # counted although only trunks of > 4 links send it
    assert len(load.frames) == len(dbc_mod.load_db().messages)


def test_project_bus_load_by_hand():
    # 1 ms: SYNC (65), HIP_FB (135), WINCH_FB (95: 4 bytes with its E2E CRC), HIP_CMD (95), WINCH_CMD (95), HB_FW (65);
    # 10 ms: POSTURE_1, POSTURE_2 (135 each); 100 ms: 4 EMCY + HOST_CMD + HOST_AUTH (events, minimum interval)
    # + FW_STATUS + FW_AUTH (135 each), HB_HIP/WINCH/POSTURE (65 each).
    per_s = (65 + 135 + 95 + 95 + 95 + 65) * 1000 + 2 * 135 * 100 + 8 * 135 * 10 + 3 * 65 * 10
    load = bus_load.compute(dbc_mod.load_db())
    assert load.total_bits_per_s == pytest.approx(per_s)
    assert load.total_percent == pytest.approx(per_s / 1e4)


SMALL_DBC = '''VERSION ""
NS_ :
BS_:
BU_: A
BO_ 256 CYC: 8 A
 SG_ X : 0|8@1+ (1,0) [0|255] "" A
BO_ 257 EVT: 2 A
 SG_ Y : 0|8@1+ (1,0) [0|255] "" A
BA_DEF_ BO_ "GenMsgCycleTime" INT 0 65535;
BA_DEF_ BO_ "GenMsgSendType" ENUM "Cyclic","Event";
BA_DEF_ BO_ "GenMsgDelayTime" INT 0 65535;
BA_DEF_ "Baudrate" INT 10000 1000000;
BA_DEF_DEF_ "GenMsgCycleTime" 0;
BA_DEF_DEF_ "GenMsgSendType" "Cyclic";
BA_DEF_DEF_ "GenMsgDelayTime" 0;
BA_DEF_DEF_ "Baudrate" 1000000;
BA_ "Baudrate" 500000;
BA_ "GenMsgCycleTime" BO_ 256 10;
BA_ "GenMsgSendType" BO_ 257 1;
BA_ "GenMsgDelayTime" BO_ 257 5;
'''


def test_small_dbc_by_hand(tmp_path):
    p = tmp_path / "small.dbc"
    p.write_text(SMALL_DBC)
    load = bus_load.compute(dbc_mod.load_db(p))
    # CYC: 135 bits every 10 ms = 13500 bit/s; EVT: DLC 2 -> 47 + 16 + floor(49/4) = 75 bits every 5 ms.
    assert load.bitrate_bps == 500_000
    assert [f.bits for f in load.frames] == [135, 75]
    assert load.total_bits_per_s == pytest.approx(13500 + 15000)
    assert load.total_percent == pytest.approx(100 * 28500 / 500_000)


def test_cyclic_frame_without_cycle_time_is_an_error(tmp_path):
    p = tmp_path / "nocycle.dbc"
    p.write_text(SMALL_DBC.replace('BA_ "GenMsgCycleTime" BO_ 256 10;\n', ""))
    with pytest.raises(dbc_mod.DbcError, match="CYC"):
        bus_load.compute(dbc_mod.load_db(p))


def cli(*args):
    env = child_env()
    return subprocess.run([sys.executable, "-m", "trunk_tools.protocol.bus_load", *args], capture_output=True,
                          text=True, env=env, timeout=120)


def test_cli_table_and_limit():
    r = cli("--max-percent", "60")
    assert r.returncode == 0, r.stderr
    assert "HIP_FB" in r.stdout and "total:" in r.stdout
    r = cli("--max-percent", "50")
    assert r.returncode == 1
    assert "exceeds" in r.stderr


def test_cli_json():
    r = cli("--json", "--max-percent", "60")
    assert r.returncode == 0
    out = json.loads(r.stdout)
    assert out["within_limit"] is True
    assert out["total_percent"] == pytest.approx(bus_load.compute(dbc_mod.load_db()).total_percent)
    assert {f["name"] for f in out["frames"]} >= {"SYNC", "HIP_CMD"}


def test_cli_missing_file_is_one_clear_error_line(tmp_path):
    r = cli("--dbc", str(tmp_path / "missing.dbc"))
    assert r.returncode != 0
    assert r.stdout == ""
    assert r.stderr.strip().splitlines() == [f"bus-load: error: DBC file not found: {tmp_path / 'missing.dbc'}"]


def test_cli_corrupt_file_is_one_clear_error_line(tmp_path):
    p = tmp_path / "corrupt.dbc"
    p.write_bytes(b"\x00\xffBO_ nonsense {{{")
    r = cli("--dbc", str(p))
    assert r.returncode != 0
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("bus-load: error: cannot parse DBC")


def test_cli_bad_limit_and_help():
    assert cli("--max-percent", "0").returncode == 2
    assert cli("--max-percent", "abc").returncode == 2
    r = cli("--help")
    assert r.returncode == 0 and "--max-percent" in r.stdout and "--json" in r.stdout
