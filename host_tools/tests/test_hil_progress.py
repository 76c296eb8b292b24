"""`./trunk hil`'s progress: the session's "hil: " lines (state changes, cycles) reach the user's stderr as the
session's console grows, whatever else the console holds."""
from __future__ import annotations

import time
from types import SimpleNamespace

from trunk_tools.hil import progress


def test_status_reporter_reports_each_state_and_the_cycles_within_one(capsys, monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(progress.time, "monotonic", lambda: clock[0])
    r = progress.StatusReporter("lockstep")
    st = lambda state, cycle, msg="": SimpleNamespace(state=state, cycle=cycle, t_s=cycle * 1e-3 - 1.0, message=msg)
    r.update(None)
    r.update(st("settling", 0))
    r.update(st("settling", 10))                 # same state, 0 s later: nothing
    clock[0] += progress.EVERY_S
    r.update(st("settling", 500))                # same state, EVERY_S later: the cycle
    r.update(st("running", 1001, "t = 0"))       # a new state at once, with its message
    lines = capsys.readouterr().err.splitlines()
    assert lines == ["hil: lockstep: twin settling, cycle 0, t = -1.000 s",
                     "hil: lockstep: twin settling, cycle 500, t = -0.500 s",
                     "hil: lockstep: twin running, cycle 1001, t = 0.001 s: t = 0"]


def test_console_follower_forwards_progress_lines_as_they_come(tmp_path, capsys):
    console = tmp_path / "console.log"
    console.write_text("[    1.2] virtme-init: booting\r\n")
    with progress.ConsoleFollower(console):
        with console.open("a") as f:
            f.write("hil: vcan0 up\r\nnoise\nsome prefix hil: lockstep: twin run")
            f.flush()
            time.sleep(1.2)
            f.write("ning, cycle 7\n")
    assert capsys.readouterr().err.splitlines() == ["trunk hil: vcan0 up", "trunk hil: lockstep: twin running, cycle 7"]
