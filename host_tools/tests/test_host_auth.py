"""Issue 20, the host's side of the authenticated commands (trunk_tools/bus/host_command.py, can-command) on
python-can's virtual bus against the scripted stand-in firmware (fake_firmware.py; the real trunk-fw needs
SocketCAN and is the HIL suite's): the frame sequence of a start (Arm + HOST_AUTH, the minimum interval,
Start + HOST_AUTH, each MAC the firmware's key verifies), Abort and status without HOST_AUTH and without a
key, resynchronisation after a firmware reboot, the refusals with their CmdResult names, the key options."""
from __future__ import annotations

import json
import threading
import time
import uuid

import can
import pytest

from trunk_can_protocol import dbc as dbc_mod, secoc
from trunk_tools.bus import command as can_command
from trunk_tools.bus.host_command import HostCommandError, HostCommander
from trunk_tools.keys import HostKey, published_test_key

from fake_firmware import FakeFirmware

DB = dbc_mod.load_db()
HOST_CMD = DB.get_message_by_name("HOST_CMD")
HOST_AUTH = DB.get_message_by_name("HOST_AUTH")
ROBOT_KEY = HostKey(bytes(range(16)), False, "robot.key")
START = {"k_low": 200.0, "ts": 0.15, "k_high": 5000.0}


class Recorder(threading.Thread):
    """Every frame on the channel, in order."""

    def __init__(self, chan: str):
        super().__init__(daemon=True)
        self.bus = can.Bus(interface="virtual", channel=chan)
        self.channel = chan
        self.frames: list[can.Message] = []
        self.stop = threading.Event()
        self.start()

    def run(self):
        while not self.stop.is_set():
            if (m := self.bus.recv(timeout=0.02)) is not None:
                self.frames.append(m)

    def sync(self, timeout_s: float = 10.0) -> None:
        """Wait until every frame sent before this call is recorded: a marker sent after them (the virtual bus
        queues each sender's frames in order) has arrived."""
        marker = can.Message(arbitration_id=0x7FF, is_extended_id=False, data=uuid.uuid4().bytes[:8])
        with can.Bus(interface="virtual", channel=self.channel) as b:
            b.send(marker)
        deadline = time.monotonic() + timeout_s
        while not any(m.arbitration_id == 0x7FF and m.data == marker.data for m in self.frames):
            assert time.monotonic() < deadline, "the recorder did not hear its marker"
            time.sleep(0.005)

    def host_frames(self) -> list[tuple[str, can.Message]]:
        self.sync()
        names = {HOST_CMD.frame_id: "HOST_CMD", HOST_AUTH.frame_id: "HOST_AUTH"}
        return [(names[m.arbitration_id], m) for m in self.frames if m.arbitration_id in names]

    def close(self):
        self.stop.set()
        self.join(2)
        self.bus.shutdown()


@pytest.fixture
def bench():
    chan = f"test-{uuid.uuid4().hex}"
    fws: list[FakeFirmware] = []

    def firmware(**kw) -> FakeFirmware:
        fw = FakeFirmware(chan, **kw)
        fw.start()
        fws.append(fw)
        return fw

    rec = Recorder(chan)
    bus = can.Bus(interface="virtual", channel=chan)
    yield chan, firmware, rec, bus
    bus.shutdown()
    rec.close()
    for fw in fws:
        fw.close()


def command_name(m: can.Message) -> str:
    return str(HOST_CMD.decode(m.data, decode_choices=True)["Command"])


def test_start_is_arm_auth_interval_start_auth_and_each_mac_verifies(bench):
    chan, firmware, rec, bus = bench
    fw = firmware()
    answer = HostCommander(bus, DB, key=published_test_key()).request("start", timeout_s=2.0, **START)
    assert answer is not None and (answer.state, answer.cmd_result) == ("Running", "Accepted")
    assert fw.applied == ["arm", "start"]
    seq = rec.host_frames()
    # The alive counter's handshake (None, unauthenticated), then each authenticated command with its HOST_AUTH.
    assert [(n, command_name(m) if n == "HOST_CMD" else "") for n, m in seq] == [
        ("HOST_CMD", "None"), ("HOST_CMD", "Arm"), ("HOST_AUTH", ""), ("HOST_CMD", "Start"), ("HOST_AUTH", "")]
    arm, arm_auth, start, start_auth = (m for _, m in seq[1:])
    assert start.timestamp - arm.timestamp >= 0.1  # the DBC's GenMsgDelayTime of HOST_CMD
    for cmd, auth, fresh in ((arm, arm_auth, 1), (start, start_auth, 2)):
        assert bytes(auth.data) == secoc.host_auth_payload(secoc.TEST_KEY, bytes(cmd.data), fw.nonce, fresh)
        assert auth.timestamp - cmd.timestamp < 0.01  # within the firmware's pairing window
    assert secoc.TEST_KEY.hex() not in repr(seq)


def test_abort_and_status_carry_no_auth_and_need_no_key(bench):
    chan, firmware, rec, bus = bench
    fw = firmware()
    host = HostCommander(bus, DB)  # no key at all: anyone may stop the robot
    assert host.request("abort", timeout_s=2.0).state == "Fault"
    assert host.request("none", timeout_s=2.0) is not None
    assert [n for n, _ in rec.host_frames()] == ["HOST_CMD"] * 3 and fw.applied == ["abort"]
    with pytest.raises(HostCommandError, match="--key-file"):
        host.send("arm")


def test_reset_is_arm_then_reset_faults(bench):
    chan, firmware, rec, bus = bench
    fw = firmware()
    fw.state = "Fault"
    answer = HostCommander(bus, DB, key=published_test_key()).request("reset", timeout_s=2.0)
    assert (answer.state, answer.cmd_result) == ("Idle", "Accepted") and fw.applied == ["arm", "reset"]
    assert [command_name(m) for n, m in rec.host_frames() if n == "HOST_CMD"][-2:] == ["Arm", "ResetFaults"]


def test_a_start_without_its_arm_is_refused_not_armed_and_nothing_applied(bench):
    chan, firmware, rec, bus = bench
    fw = firmware()
    host = HostCommander(bus, DB, key=published_test_key())
    answer = host.command("start", timeout_s=2.0, **START)  # one frame pair, no Arm before it
    assert answer.cmd_result == "NotArmed" and answer.state == "Idle" and fw.applied == []


def test_the_wrong_key_is_refused_auth_failed_and_the_test_key_mismatch_said_once(bench):
    chan, firmware, rec, bus = bench
    fw = firmware(key=bytes(range(16)))  # the robot's key, not the test key
    notes: list[str] = []
    host = HostCommander(bus, DB, key=published_test_key(), warn=notes.append)
    answer = host.request("start", timeout_s=2.0, **START)
    assert answer.cmd_result == "AuthFailed" and host.answered_command == "arm"
    assert fw.state == "Idle" and fw.applied == [] and fw.auth_rejected == 1
    assert len(notes) == 1 and "TestKey = 0" in notes[0]
    # A host with the robot's key on a firmware that carries the test key: said too, once.
    fw2_notes: list[str] = []
    host2 = HostCommander(bus, DB, key=ROBOT_KEY, warn=fw2_notes.append)
    fw.key = secoc.TEST_KEY
    host2.synchronise(2.0)
    host2.wait_auth(1.0)
    assert len(fw2_notes) == 1 and "test key" in fw2_notes[0]


def test_the_host_resynchronises_after_a_firmware_reboot_and_another_hosts_commands(bench):
    chan, firmware, rec, bus = bench
    fw = firmware()
    host = HostCommander(bus, DB, key=published_test_key())
    assert host.request("start", timeout_s=2.0, **START).state == "Running"
    # Another host of the same robot moved the counter on: ours follows FW_AUTH, not its own memory.
    fw.fresh = 41
    fw.state = "Fault"
    fw.answer()  # its FW_AUTH after the other host's command
    assert host.request("reset", timeout_s=2.0).state == "Idle"
    assert host.last_freshness == 43
    # The firmware reboots: a new nonce, counter 0; the next FW_AUTH puts the host in step.
    fw.nonce, fw.fresh, fw.state = fw.nonce ^ 0x5A5A5A5A, 0, "Idle"
    host.wait_auth(1.0)
    host.wait_auth(1.0)
    assert host.request("start", timeout_s=2.0, **START).state == "Running"
    assert host.freshness.nonce == fw.nonce and host.last_freshness == 2


def test_no_fw_auth_no_authenticated_command(bench):
    chan, firmware, rec, bus = bench
    fw = firmware(auth_period_s=0)  # a firmware that never announces its nonce (answers only commands)
    fw.answer = fw.status  # and never sends FW_AUTH
    with pytest.raises(HostCommandError, match="no FW_AUTH"):
        HostCommander(bus, DB, key=published_test_key()).request("start", timeout_s=0.5, **START)
    assert fw.applied == [] and [command_name(m) for n, m in rec.host_frames()] == ["None", "None"]


def test_can_command_arm_key_options_and_refusals(bench, tmp_path, capsys, monkeypatch):
    chan, firmware, rec, bus = bench
    fw = firmware()
    base = ["-i", "virtual", "-c", chan, "--timeout", "1"]
    assert can_command.main([*base, "--test-key", "arm"]) == 0
    captured = capsys.readouterr()
    assert "arm: accepted" in captured.out and "test key" in captured.err
    assert fw.armed_for == "start"
    # The json answer: one document, the key nowhere.
    fw.armed_for = None
    assert can_command.main([*base, "--json", "--test-key", "start", "--kp", "200", "--ts", "0.15"]) == 0
    out = capsys.readouterr().out
    assert json.loads(out)["state"] == "Running" and secoc.TEST_KEY.hex() not in out
    # Refused by the firmware: the CmdResult name and what it means; exit 1.
    fw.state = "Idle"
    key = tmp_path / "robot.key"
    key.write_text(bytes(range(16)).hex() + "\n")
    key.chmod(0o600)
    time.sleep(0.15)  # another process: the firmware's minimum interval since the last start is its to keep
    assert can_command.main([*base, "--key-file", str(key), "start", "--kp", "200", "--ts", "0.15"]) == 1
    out = capsys.readouterr()
    assert "refused: AuthFailed (its MAC is wrong" in out.out and "(its arm)" in out.out
    assert fw.applied == ["arm", "arm", "start"]  # the arm alone, then the start's pair: nothing since
    # A key file others may read: one line with the fix, exit 2, nothing sent.
    key.chmod(0o644)
    sent = len(rec.host_frames())
    assert can_command.main([*base, "--key-file", str(key), "arm"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and f"chmod 600 {key}" in err[0]
    # No key anywhere: the authenticated commands are refused, Abort is not.
    monkeypatch.setenv("TRUNK_KEY_FILE", str(tmp_path / "missing.key"))
    assert can_command.main([*base, "reset"]) == 2
    assert "./trunk keygen" in capsys.readouterr().err
    assert len(rec.host_frames()) == sent
    assert can_command.main([*base, "abort"]) == 0 and fw.state == "Fault"
