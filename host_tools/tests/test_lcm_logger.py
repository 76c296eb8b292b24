"""The HIL session's LCM recorder, without a VM: the lcm wheel's lcm-logger binary, stopped by SIGINT as the
session stops it, has written every event it received, the last ones too, and has exited.

The wheel's console script (.venv/bin/lcm-logger) runs the binary as a child and returns on SIGINT without
passing it on; stopping that wrapper left the real logger running with its last events unflushed (the
tail of the twin's states missing in CI, and an orphaned logger slowing the next scenario)."""
from __future__ import annotations

import os
import signal
import subprocess
import time

import lcm
import pytest

from trunk_tools.hil.lcm_link import lcm_tool

URL = "udpm://239.255.76.67:7699?ttl=0"  # a port of its own: nothing else on this host publishes there


def test_lcm_tool_is_the_binary_not_the_console_script():
    exe = lcm_tool("lcm-logger")
    assert exe.is_file() and os.access(exe, os.X_OK)
    assert exe.read_bytes()[:4] == b"\x7fELF"


def test_sigint_stopped_lcm_logger_keeps_the_tail(tmp_path):
    try:
        pub = lcm.LCM(URL)
    except RuntimeError as e:
        pytest.skip(f"LCM cannot start here (no multicast route?): {e}")
    log = tmp_path / "x.lcmlog"
    p = subprocess.Popen([str(lcm_tool("lcm-logger")), "-f", "-q", "--lcm-url", URL, str(log)],
                         stderr=subprocess.DEVNULL)
    try:
        deadline = time.monotonic() + 10.0
        while not log.exists() and time.monotonic() < deadline:  # the logger opens its file once subscribed
            time.sleep(0.05)
        time.sleep(0.3)
        n = 40
        for i in range(n):  # ~37 KB at 1 kHz: more than one stdio buffer, less than one flush interval
            pub.publish("TAIL", i.to_bytes(4, "big") + bytes(900))
            time.sleep(0.001)
        time.sleep(0.5)
        p.send_signal(signal.SIGINT)
        assert p.wait(timeout=10) == 0
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()
    got = [int.from_bytes(e.data[:4], "big") for e in lcm.EventLog(str(log), "r") if e.channel == "TAIL"]
    assert got == list(range(n))
