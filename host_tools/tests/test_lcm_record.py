"""The HIL session's LCM recorder (trunk-lcm-record), without a VM: it keeps every message although it
was held up (lcm-logger keeps LCM's default queue of 30 messages per subscription and silently dropped the
rest of a backlog: 4 154 of 4 200 twin states in a loaded micro-VM, with every UDP counter at 0), writes
the tail on SIGINT, SIGTERM or SIGHUP, and its log appears only when complete."""
from __future__ import annotations

import os
import signal
import subprocess
import time
from pathlib import Path

import lcm
import pytest

from trunk_tools import build_tree

URL = "udpm://239.255.76.67:7699?ttl=0&recv_buf_size=8388608"  # a port of its own on this host


@pytest.fixture
def publisher():
    try:
        return lcm.LCM(URL)
    except RuntimeError as e:
        pytest.skip(f"LCM cannot start here (no multicast route?): {e}")


def start_recorder(build_dir: Path, log: Path) -> subprocess.Popen:
    exe = build_tree.lcm_record(build_dir)
    if not exe.is_file():
        pytest.fail(f"{exe} is missing: build first (./trunk setup)")
    p = subprocess.Popen([str(exe), "-l", URL, str(log)], stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 10.0
    while not Path(f"{log}.part").exists() and time.monotonic() < deadline:  # open and subscribed
        time.sleep(0.05)
    time.sleep(0.2)
    return p


def stop(p: subprocess.Popen, sig: int = signal.SIGINT) -> tuple[int, str]:
    p.send_signal(sig)
    try:
        _, err = p.communicate(timeout=20)
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    return p.returncode, err


def indices(log: Path, channel: str) -> list[int]:
    return [int.from_bytes(e.data[:4], "big") for e in lcm.EventLog(str(log), "r") if e.channel == channel]


def test_a_held_up_recorder_loses_nothing(build_dir, publisher, tmp_path):
    log = tmp_path / "x.lcm"
    p = start_recorder(build_dir, log)
    n = 500
    try:
        os.kill(p.pid, signal.SIGSTOP)  # a recorder that gets no CPU while 500 messages arrive
        for i in range(n):
            publisher.publish("BACKLOG", i.to_bytes(4, "big") + bytes(200))
        time.sleep(0.3)
    finally:
        os.kill(p.pid, signal.SIGCONT)
    time.sleep(0.3)
    code, err = stop(p)
    assert code == 0, err
    assert indices(log, "BACKLOG") == list(range(n))
    assert f"{n} messages to {log}" in err


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM, signal.SIGHUP], ids=["INT", "TERM", "HUP"])
def test_a_stop_signal_keeps_the_tail_and_the_log_appears_complete(build_dir, publisher, tmp_path, sig):
    log = tmp_path / "x.lcm"
    log.write_bytes(b"the user's old log")
    p = start_recorder(build_dir, log)
    assert log.read_bytes() == b"the user's old log"  # untouched while recording: it goes to x.lcm.part
    n = 40
    for i in range(n):  # ~37 KB at 1 kHz: more than one stdio buffer, less than one flush interval
        publisher.publish("TAIL", i.to_bytes(4, "big") + bytes(900))
        time.sleep(0.001)
    code, err = stop(p, sig)
    assert code == 0, err
    assert indices(log, "TAIL") == list(range(n))
    assert not Path(f"{log}.part").exists()


def test_bad_options_are_one_line_and_exit_2(build_dir, tmp_path):
    exe = build_tree.lcm_record(build_dir)
    for args in ([], ["--flush-ms", "0", str(tmp_path / "x.lcm")], ["--no-such-option", str(tmp_path / "x.lcm")]):
        r = subprocess.run([str(exe), *args], capture_output=True, text=True, timeout=10)
        assert r.returncode == 2 and r.stdout == "", args
        assert len(r.stderr.strip().splitlines()) == 1 and r.stderr.startswith("trunk-lcm-record: error: "), args
    assert not (tmp_path / "x.lcm").exists() and not (tmp_path / "x.lcm.part").exists()


def test_an_unwritable_log_is_one_line_and_exit_1(build_dir, tmp_path):
    r = subprocess.run([str(build_tree.lcm_record(build_dir)), "-l", URL, str(tmp_path / "no" / "x.lcm")],
                       capture_output=True, text=True, timeout=10)
    assert r.returncode == 1 and r.stderr.startswith("trunk-lcm-record: error: cannot write ")
