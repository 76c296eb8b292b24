"""Issue 20: `can-log replay` does not send a recording's host frames (HOST_CMD, HOST_AUTH) onto a bus
where the robot's nodes are heard, unless --allow-commands (python-can's virtual bus: a thread plays the
firmware's heartbeat); a recording without host frames, or a bus without the robot, replays as before."""
from __future__ import annotations

import threading
import time
import uuid

import can
import pytest

from trunk_can_protocol import dbc as dbc_mod
from trunk_tools.bus import log as can_log
from trunk_tools.bus.host_command import encode_host_cmd

DB = dbc_mod.load_db()
HOST_CMD = DB.get_message_by_name("HOST_CMD").frame_id
HB_FW = DB.get_message_by_name("HB_FW").frame_id


class Robot(threading.Thread):
    """A node of the robot: HB_FW every 10 ms until closed."""

    def __init__(self, chan: str, frame_id: int = HB_FW):
        super().__init__(daemon=True)
        self.bus = can.Bus(interface="virtual", channel=chan)
        self.frame_id = frame_id
        self.stop = threading.Event()
        self.start()

    def run(self):
        while not self.stop.wait(0.01):
            self.bus.send(can.Message(arbitration_id=self.frame_id, is_extended_id=False, data=b"\x7f"))

    def close(self):
        self.stop.set()
        self.join(2)
        self.bus.shutdown()


def recording(tmp_path, with_commands: bool):
    lines = ["(1.000000) vcan0 080#01", "(1.000500) vcan0 701#05"]
    if with_commands:
        start = encode_host_cmd(DB, "start", 1, k_low=200.0, ts=0.15, k_high=5000.0)
        lines += [f"(1.001000) vcan0 0A0#{start.hex().upper()}", "(1.001100) vcan0 0A1#0100002B7E151628"]
    p = tmp_path / "rec.log"
    p.write_text("\n".join(lines) + "\n")
    return p


def replayed(chan: str, argv: list[str]) -> tuple[int, list[int]]:
    rx = can.Bus(interface="virtual", channel=chan)
    try:
        code = can_log.main(["replay", *argv, "-i", "virtual", "-c", chan, "--fast"])
        got = []
        end = time.monotonic() + 0.3  # the robot's own frames keep coming: a bounded look
        while time.monotonic() < end:
            if (m := rx.recv(timeout=0.05)) is not None and m.data != b"\x7f":  # not the robot's own heartbeat
                got.append(m.arbitration_id)
        return code, got
    finally:
        rx.shutdown()


def test_host_frames_are_not_replayed_where_the_robot_is_heard(tmp_path, capsys):
    chan = f"test-{uuid.uuid4().hex}"
    robot = Robot(chan)
    try:
        code, got = replayed(chan, [str(recording(tmp_path, True))])
        assert code == 2 and HOST_CMD not in got and 0x0A1 not in got and 0x080 not in got  # nothing sent
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("can-log: error: HB_FW heard on virtual channel")
        assert "the firmware's" in err[0] and "2 host command frames (HOST_AUTH, HOST_CMD)" in err[0]
        assert "--allow-commands" in err[0]
        code, got = replayed(chan, [str(recording(tmp_path, True)), "--allow-commands"])
        assert code == 0 and HOST_CMD in got and 0x0A1 in got
        code, got = replayed(chan, [str(recording(tmp_path, False))])  # no host frames: nothing to refuse
        assert code == 0 and 0x080 in got
    finally:
        robot.close()


@pytest.mark.parametrize("frame", ["SYNC", "HIP_FB", "FW_STATUS", "HB_WINCH"])
def test_any_robot_node_counts(tmp_path, frame):
    chan = f"test-{uuid.uuid4().hex}"
    robot = Robot(chan, DB.get_message_by_name(frame).frame_id)
    try:
        assert replayed(chan, [str(recording(tmp_path, True))])[0] == 2
    finally:
        robot.close()


def test_a_bus_without_the_robot_replays_the_commands(tmp_path):
    code, got = replayed(f"test-{uuid.uuid4().hex}", [str(recording(tmp_path, True))])
    assert code == 0 and got == [0x080, HB_FW, HOST_CMD, 0x0A1]


def test_bad_listen_window_is_a_usage_error(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        can_log.main(["replay", str(recording(tmp_path, True)), "--listen-ms", "-1", "-i", "virtual", "-c", "x"])
    assert e.value.code == 2 and "--listen-ms" in capsys.readouterr().err
