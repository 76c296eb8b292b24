"""The python-can scripts on python-can's `virtual` bus (no VM, no kernel CAN): decoding with E2E status,
the HOST_CMD tool and its counter handshake against a stand-in firmware, the logger and replayer, the exact
frame lengths behind the measured bus load."""
from __future__ import annotations

import os
import random
import time
import uuid

import can
import pytest

from trunk_can_protocol import dbc as dbc_mod
from trunk_tools.protocol.bus_load import worst_case_frame_bits
from trunk_tools.protocol.decode import FrameDecoder, format_decoded
from trunk_tools.protocol.candump_log import CandumpError, measured_load, read_candump
from trunk_can_protocol.e2e import E2EStatus, Receiver, protect
from trunk_tools.protocol.frame_bits import crc15, frame_bits, stuff_bits
from trunk_tools.bus.host_command import HostCommandError, HostCommander, encode_host_cmd
from trunk_tools.bus import command as can_command, log as can_log, monitor as can_monitor
from trunk_tools.keys import published_test_key

from fake_firmware import FakeFirmware

DB = dbc_mod.load_db()
HOST_CMD = DB.get_message_by_name("HOST_CMD")
HIP_CMD = DB.get_message_by_name("HIP_CMD")
FW_STATUS = DB.get_message_by_name("FW_STATUS")


def channel() -> str:
    return f"test-{uuid.uuid4().hex}"


def hip_cmd(counter: int, torque: float) -> bytes:
    payload = HIP_CMD.encode({"Crc": 0, "AliveCounter": counter, "Enable": 1, "QuickStop": 0, "TorqueCmd": torque})
    return protect(dbc_mod.e2e_config(DB, HIP_CMD).data_id, payload, counter)


# ---- decoding ---------------------------------------------------------------------------------------------

def test_decoder_names_values_units_and_e2e_status():
    dec = FrameDecoder(DB)
    d = dec.decode(HIP_CMD.frame_id, hip_cmd(0, 12.3))
    assert d.name == "HIP_CMD" and d.e2e == E2EStatus.Initial and d.ok
    assert d.signals["TorqueCmd"] == pytest.approx(12.3) and d.units["TorqueCmd"] == "N.m"
    assert dec.decode(HIP_CMD.frame_id, hip_cmd(1, 0.0)).e2e == E2EStatus.Ok
    assert dec.decode(HIP_CMD.frame_id, hip_cmd(1, 0.0)).e2e == E2EStatus.Repeated
    corrupted = bytearray(hip_cmd(2, 5.0))
    corrupted[3] ^= 0x10
    bad = dec.decode(HIP_CMD.frame_id, corrupted)
    assert bad.e2e == E2EStatus.BadCrc and not bad.ok
    assert "E2E BadCrc" in format_decoded(bad)


def test_decoder_value_names_wrong_dlc_and_unknown_ids():
    dec = FrameDecoder(DB)
    data = FW_STATUS.encode({"State": "Fault", "CmdResult": "TsOutOfRange", "FaultFlags": 1, "RxRejected": 0,
                             "RxUnknown": 0, "StatusCounter": 7})
    d = dec.decode(FW_STATUS.frame_id, data)
    assert d.signals["State"] == "Fault" and d.raw["State"] == 5 and d.e2e is None
    assert "State=Fault(5)" in format_decoded(d)
    short = dec.decode(FW_STATUS.frame_id, data[:5])
    assert short.error and "DLC 5" in short.error and not short.ok
    unknown = dec.decode(0x7FF, b"\x01")
    assert unknown.name is None and "not in the DBC" in format_decoded(unknown)


# ---- HOST_CMD ---------------------------------------------------------------------------------------------

def test_host_cmd_encoding_round_trips_and_refuses_what_it_cannot_carry():
    data = encode_host_cmd(DB, "start", 5, k_low=200.0, ts=0.15, k_high=5000.0)
    d = HOST_CMD.decode(data, decode_choices=False)
    assert (d["Command"], d["AliveCounter"]) == (1, 5)
    assert d["KLow"] == pytest.approx(200.0) and d["Ts"] == pytest.approx(0.15) and d["KHigh"] == pytest.approx(5000)
    cfg = dbc_mod.e2e_config(DB, HOST_CMD)
    assert Receiver(cfg.data_id, 8, cfg.max_delta).check(data).accepted
    for bad in ({"ts": 70.0}, {"ts": float("nan")}, {"k_low": -1.0}, {"k_high": 1e5}):
        kw = {"k_low": 200.0, "ts": 0.15, "k_high": 5000.0, **bad}
        with pytest.raises(HostCommandError):
            encode_host_cmd(DB, "start", 0, **kw)
    with pytest.raises(HostCommandError):
        encode_host_cmd(DB, "launch", 0)


@pytest.mark.parametrize("last_counter", [None, 0, 1, 9])
def test_handshake_puts_the_command_in_sequence_whatever_the_firmware_heard_last(last_counter):
    chan = channel()
    fw = FakeFirmware(chan, last_counter)
    fw.start()
    bus = can.Bus(interface="virtual", channel=chan)
    try:
        answer = HostCommander(bus, DB, key=published_test_key()).request("start", timeout_s=2.0, k_low=200.0,
                                                                          ts=0.15, k_high=5000.0)
        assert answer is not None and answer.state == "Running" and answer.cmd_result == "Accepted"
        assert fw.verdicts[-1].accepted  # the START itself passed E2E
        again = HostCommander(bus, DB, counter=None)  # a second tool process: handshake again
        assert again.request("abort", timeout_s=2.0).state == "Fault"
    finally:
        bus.shutdown()
        fw.close()


def test_can_command_cli_prints_the_answer_and_sets_its_exit_status(capsys):
    chan = channel()
    fw = FakeFirmware(chan)
    fw.start()
    try:
        assert can_command.main(["-i", "virtual", "-c", chan, "--test-key", "start", "--kp", "200", "--ts", "0.15"]) == 0
        assert "start: accepted; firmware state Running" in capsys.readouterr().out
        fw.state = "Idle"
        time.sleep(0.15)  # another process: the firmware's minimum interval since the last start is its to keep
        assert can_command.main(["-i", "virtual", "-c", chan, "--timeout", "0.5", "--test-key", "start", "--kp", "200",
                                 "--ts", "0.005"]) == 1  # the (stand-in) firmware refuses Ts < 0.01 s
        assert "refused: TsOutOfRange" in capsys.readouterr().out
    finally:
        fw.close()
    # Out of what HOST_CMD can carry: refused before anything is sent.
    assert can_command.main(["-i", "virtual", "-c", channel(), "start", "--kp", "200", "--ts", "99"]) == 2
    assert "Ts = 99.0 cannot be sent" in capsys.readouterr().err
    # Nobody answers: its own exit status.
    assert can_command.main(["-i", "virtual", "-c", channel(), "--timeout", "0.2", "status"]) == 3


# ---- monitor, logger, replayer ----------------------------------------------------------------------------

def test_monitor_decodes_a_candump_log(tmp_path, capsys):
    log = tmp_path / "candump.log"
    start = encode_host_cmd(DB, "start", 0, k_low=200.0, ts=0.15, k_high=5000.0)
    log.write_text(f"(1700000000.000100) vcan0 0A0#{start.hex().upper()}\n"
                   f"(1700000000.001000) vcan0 080#00\n"
                   f"(1700000000.001200) vcan0 202#{hip_cmd(0, -3.5).hex().upper()}\n"
                   f"(1700000000.001300) vcan0 123#FF\n")
    assert can_monitor.main(["--log", str(log), "--strict"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) == 4
    assert "HOST_CMD" in lines[0] and "Command=Start(1)" in lines[0] and "Ts=0.15 s" in lines[0] and "[E2E Initial]" in lines[0]
    assert "SYNC" in lines[1] and "SyncCounter=0" in lines[1]
    assert "HIP_CMD" in lines[2] and "TorqueCmd=-3.5 N.m" in lines[2]
    assert "not in the DBC" in lines[3]


def test_logger_writes_asc_and_blf_that_read_back_and_replay_in_order(tmp_path):
    chan = channel()
    tx = can.Bus(interface="virtual", channel=chan)
    rx = can.Bus(interface="virtual", channel=chan)
    frames = [(0x080, bytes([i])) for i in range(5)] + [(HIP_CMD.frame_id, hip_cmd(i, i * 1.5)) for i in range(5)]
    try:
        for suffix in (".asc", ".blf"):
            for cid, data in frames:
                tx.send(can.Message(arbitration_id=cid, is_extended_id=False, data=data))
            path = tmp_path / f"bus{suffix}"
            assert can_log.record(rx, path, duration_s=2.0, count=len(frames)) == len(frames)
            back = can_log.read_log(path)
            assert [(m.arbitration_id, bytes(m.data)) for m in back] == frames
        # Replay the .blf onto the bus: the same frames, in order.
        listener = can.Bus(interface="virtual", channel=chan)
        assert can_log.replay(tx, tmp_path / "bus.blf", speed=None) == len(frames)
        got = [listener.recv(timeout=1.0) for _ in frames]
        assert [(m.arbitration_id, bytes(m.data)) for m in got] == frames
        listener.shutdown()
        assert can_log.convert(tmp_path / "bus.blf", tmp_path / "bus.log") == len(frames)
        assert [(f.can_id, f.data) for f in read_candump(tmp_path / "bus.log")] == frames
    finally:
        tx.shutdown()
        rx.shutdown()


# ---- frame lengths and the measured load ------------------------------------------------------------------

def test_frame_bits_hand_computed():
    # Id 0, DLC 0: SOF..DLC is 19 zeros, the CRC of zeros is 0: 34 zeros get a stuff bit after each 5
    # (6 of them); plus CRC delimiter, ACK, EOF and intermission (13): 53 bits.
    assert stuff_bits([0] * 34) == 6
    assert frame_bits(0x000, b"") == 34 + 6 + 13
    assert stuff_bits([1, 0] * 20) == 0
    # CRC-15/CAN check value of ASCII "123456789".
    bits = [(b >> (7 - i)) & 1 for b in b"123456789" for i in range(8)]
    assert crc15(bits) == 0x059E
    with pytest.raises(ValueError):
        frame_bits(0x800, b"")
    with pytest.raises(ValueError):
        frame_bits(0x100, bytes(9))


def test_frame_bits_within_the_worst_case_of_bus_load():
    rng = random.Random(1)
    for _ in range(3000):
        dlc = rng.randrange(9)
        n = frame_bits(rng.randrange(0x800), os.urandom(dlc))
        assert 47 + 8 * dlc <= n <= worst_case_frame_bits(dlc)


def test_candump_reader_and_measured_load(tmp_path):
    log = tmp_path / "c.log"
    log.write_text("(10.000000) vcan0 000#\n(10.500000) vcan0 000#\n")
    frames = read_candump(log)
    load = measured_load(frames)
    assert (load.frames, load.bits, load.duration_s) == (2, 106, 0.5)
    assert load.percent(1000) == pytest.approx(100.0 * 106 / 500)
    log.write_text("(10.0) vcan0 R2D2\n")
    with pytest.raises(CandumpError):
        read_candump(log)
