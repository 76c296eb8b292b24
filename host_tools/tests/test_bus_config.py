"""The bus scripts take python-can's own options and configuration (can.cli): the environment, ~/.canrc,
--filter, --bus-kwargs, with socketcan/vcan0 only as the last fallback; can-monitor filters before it
counts; can-log replay's --skip means can_player's. On python-can's virtual bus (one process)."""
from __future__ import annotations

import itertools
import json
import threading
import time
import uuid

import can
import pytest

from trunk_tools.bus import args as bus_args
from trunk_tools.bus import log as can_log
from trunk_tools.bus import monitor as can_monitor


def channel() -> str:
    return f"cfg-{uuid.uuid4().hex[:8]}"


@pytest.fixture(autouse=True)
def no_user_can_config(monkeypatch, tmp_path):
    """No CAN configuration from the machine: an empty HOME, no CAN_* variables."""
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    for k in ("CAN_INTERFACE", "CAN_CHANNEL", "CAN_BITRATE", "CAN_CONFIG"):
        monkeypatch.delenv(k, raising=False)
    monkeypatch.setattr(can.util, "CONFIG_FILES", ["~/can.conf", "~/.can", "~/.canrc"])
    return home


class Sender:
    """Puts the frames on a virtual channel again and again (from a thread) until stopped."""

    def __init__(self, chan: str, ids: list[int], period_s: float = 0.002):
        self.bus = can.Bus(interface="virtual", channel=chan)
        self.ids, self.period_s = ids, period_s
        self._stop = threading.Event()
        self._t = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        for i in itertools.cycle(self.ids):
            if self._stop.is_set():
                return
            self.bus.send(can.Message(arbitration_id=i, is_extended_id=False, data=bytes(8)))
            time.sleep(self.period_s)

    def __enter__(self) -> Sender:
        self._t.start()
        return self

    def __exit__(self, *exc) -> None:
        self._stop.set()
        self._t.join()
        self.bus.shutdown()


def monitor_json(argv: list[str], capsys) -> dict:
    assert can_monitor.main(argv + ["--json"]) == 0
    return json.loads(capsys.readouterr().out)  # the whole of stdout is one JSON document


def test_monitor_takes_the_bus_from_the_environment(monkeypatch, capsys):
    chan = channel()
    monkeypatch.setenv("CAN_INTERFACE", "virtual")
    monkeypatch.setenv("CAN_CHANNEL", chan)
    with Sender(chan, [0x080]):
        doc = monitor_json(["--count", "3", "--duration", "5"], capsys)
    assert [f["name"] for f in doc["frames"]] == ["SYNC"] * 3


def test_monitor_takes_the_bus_from_canrc(no_user_can_config, capsys):
    chan = channel()
    (no_user_can_config / ".canrc").write_text(f"[default]\ninterface = virtual\nchannel = {chan}\n")
    with Sender(chan, [0x080]):
        doc = monitor_json(["--count", "2", "--duration", "5"], capsys)
    assert len(doc["frames"]) == 2


def test_options_come_before_the_environment(monkeypatch, capsys):
    chan = channel()
    monkeypatch.setenv("CAN_INTERFACE", "socketcan")  # would fail here (no CAN in the kernel) or elsewhere
    monkeypatch.setenv("CAN_CHANNEL", "nonexistent0")
    with Sender(chan, [0x080]):
        doc = monitor_json(["-i", "virtual", "-c", chan, "--count", "1", "--duration", "5"], capsys)
    assert len(doc["frames"]) == 1


def test_can_config_json_and_bus_kwargs_reach_the_bus(monkeypatch):
    chan = channel()
    monkeypatch.setenv("CAN_CONFIG", json.dumps({"interface": "virtual", "channel": chan}))
    p = can_monitor.argparse.ArgumentParser()
    bus_args.add_bus_arguments(p)
    bus = bus_args.open_bus(bus_args.parse_args(p, ["--bus-kwargs", "receive_own_messages=True"]))
    try:
        assert bus.channel_info.endswith(chan) or getattr(bus, "channel_id", None) == chan
        assert bus.receive_own_messages is True
        bus.send(can.Message(arbitration_id=0x123, is_extended_id=False, data=b"\x01"))
        assert bus.recv(timeout=1.0).arbitration_id == 0x123  # its own frame, as the kwarg asks
    finally:
        bus.shutdown()


def test_filter_selects_frames_and_its_note_stays_off_stdout(capsys):
    chan = channel()
    with Sender(chan, [0x080, 0x181, 0x701]):
        doc = monitor_json(["-i", "virtual", "-c", chan, "--filter", "181:7FF", "--count", "4", "--duration", "5"],
                           capsys)
    assert {f["id"] for f in doc["frames"]} == {0x181} and len(doc["frames"]) == 4


def test_socketcan_vcan0_only_when_nothing_names_an_interface(monkeypatch):
    p = can_monitor.argparse.ArgumentParser()
    bus_args.add_bus_arguments(p)
    ns = bus_args.resolved(p.parse_args([]))
    assert (ns.interface, ns.channel) == ("socketcan", "vcan0")
    ns = bus_args.resolved(p.parse_args(["-c", "can1"]))
    assert (ns.interface, ns.channel) == ("socketcan", "can1")
    monkeypatch.setenv("CAN_INTERFACE", "virtual")
    ns = bus_args.resolved(p.parse_args([]))
    assert "interface" not in ns and "channel" not in ns  # python-can reads its configuration itself


def test_a_bus_that_cannot_be_opened_is_one_line_and_exit_2(capsys):
    # python-can's own error for an interface whose channel does not exist (socketcan: no such device, or
    # no CAN in this kernel); the message names what was tried.
    assert can_monitor.main(["-i", "socketcan", "-c", "nonexistent9", "--count", "1"]) == 2
    err = capsys.readouterr().err.strip()
    assert err.startswith("can-monitor: error: cannot open socketcan channel nonexistent9") and "\n" not in err


def test_monitor_applies_ids_before_count(tmp_path, capsys):
    log = tmp_path / "bus.log"
    lines = []
    for k in range(20):  # SYNC every ms, FW_STATUS every 5th: 0x181 is frame 5, 10, 15, 20
        lines.append(f"({1700000000 + k * 0.001:.6f}) vcan0 080#{k % 256:02X}")
        if k % 5 == 4:
            lines.append(f"({1700000000 + k * 0.001 + 0.0002:.6f}) vcan0 181#0000000000000000")
    log.write_text("\n".join(lines) + "\n")
    doc = monitor_json(["--log", str(log), "--ids", "0x181", "--count", "3"], capsys)
    assert [f["id"] for f in doc["frames"]] == [0x181] * 3
    doc = monitor_json(["--log", str(log), "--filter", "80:7FF", "--count", "2"], capsys)
    assert [f["id"] for f in doc["frames"]] == [0x080] * 2


def test_monitor_json_lines_is_one_object_a_line(tmp_path, capsys):
    log = tmp_path / "bus.log"
    log.write_text("(1700000000.000000) vcan0 080#01\n(1700000000.001000) vcan0 080#02\n")
    assert can_monitor.main(["--log", str(log), "--json-lines"]) == 0
    rows = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    assert [r["signals"]["SyncCounter"] for r in rows] == [1, 2]


def replay_times(path, *options: str) -> list[float]:
    """The receive times of the frames can-log replay sends (a listener on the same virtual channel)."""
    chan = channel()
    rx = can.Bus(interface="virtual", channel=chan)
    try:
        assert can_log.main(["replay", str(path), "-i", "virtual", "-c", chan, *options]) == 0
        out = []
        while (m := rx.recv(timeout=0.1)) is not None:
            out.append(m.timestamp)
        return out
    finally:
        rx.shutdown()


def test_replay_skip_shortens_silences_as_can_player_does(tmp_path):
    log = tmp_path / "gap.log"
    log.write_text("(1700000000.000000) vcan0 080#01\n(1700000000.010000) vcan0 080#02\n"
                   "(1700000003.010000) vcan0 080#03\n")  # a 3 s silence
    t = replay_times(log, "--skip", "0.05")
    assert len(t) == 3
    # The 3 s silence is played as 0.05 s, the 10 ms gap (< skip) as recorded: the third frame 60 ms after
    # the first on the replay's clock (a frame sent late does not push the later ones back).
    assert 0.06 - 0.005 <= t[2] - t[0] < 1.0


def test_replay_start_begins_into_the_file_and_error_frames_stay_off(tmp_path):
    log = tmp_path / "start.log"
    log.write_text("(1700000000.000000) vcan0 080#01\n(1700000000.500000) vcan0 20000080#0000000000000000\n"
                   "(1700000001.000000) vcan0 080#02\n(1700000001.001000) vcan0 080#03\n")
    assert len(replay_times(log, "--start", "0.9", "--ignore-timestamps")) == 2
    assert len(replay_times(log, "--fast")) == 3  # the error frame is not sent as a data frame


def test_convert_writes_the_file_only_when_complete(tmp_path):
    src = tmp_path / "in.log"
    src.write_text("(1700000000.000000) vcan0 080#01\n")
    dst = tmp_path / "out.asc"
    dst.write_text("the user's file\n")
    assert can_log.main(["convert", str(src), str(tmp_path / "out.unknownformat")]) == 2
    assert can_log.main(["convert", str(src), str(dst)]) == 0
    assert [m.arbitration_id for m in can.LogReader(str(dst))] == [0x080]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["home", "in.log", "out.asc"]  # no partial file left
