"""The README's "With the ecosystem's tools" commands on a recorded HIL run: the session scenario that runs
can-utils (candump, canbusload, canplayer) and python-can's can_logger / can_player on the session's vcan0,
and the host-side commands (cantools decode / plot, can_logconvert, lcm-logplayer) on the recording.
Used by test_hil.py, whose session records the run."""
from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import can

ROOT = Path(__file__).resolve().parents[2]
VENV_BIN = ROOT / ".venv" / "bin"
DBC = ROOT / "can_protocol" / "trunk.dbc"
CUT_LINES = 1500  # ~0.2 s of the bus: enough frames of every cyclic message, quick under emulation

# On the session's vcan0 (the VM's or the native one): play a cut of the recording twice, with can-utils'
# canplayer then python-can's can_player, while candump, canbusload and python-can's can_logger listen.
# The listeners are stopped with SIGTERM (a non-interactive shell starts background jobs with SIGINT
# ignored); can_logger gets SIGTERM as Ctrl-C so that it closes its file as on a terminal. python-can's
# scripts run as `python -m` with this interpreter (the console scripts' paths may not resolve in the VM).
VCAN_SCRIPT = r"""
set -u
cd "$OUT"
head -n {cut} "$REC" > cut.log
candump -L vcan0 > candump.log 2> candump.err & CD=$!
stdbuf -oL canbusload vcan0@1000000 > canbusload.txt 2>&1 & BL=$!
PYTHONUNBUFFERED=1 {py} -c '{logger}' -i socketcan -c vcan0 -f can_logger.log > can_logger.out 2>&1 & LG=$!
i=0  # python-can starts slowly under emulation: wait until the logger says it is connected
while ! grep -q "Connected to" can_logger.out 2>/dev/null && [ $i -lt 600 ] && kill -0 $LG 2>/dev/null; do
  sleep 0.1; i=$((i+1))
done
canplayer -I cut.log; echo $? > canplayer.rc
sleep 1.5
{py} -m can.player -i socketcan -c vcan0 cut.log > can_player.out 2>&1; echo $? > can_player.rc
sleep 1.5
kill -TERM $LG $CD $BL
wait
"""
LOGGER = ("import signal, sys; signal.signal(signal.SIGTERM, signal.default_int_handler); "
          "signal.signal(signal.SIGINT, signal.default_int_handler); "
          "sys.argv[0] = \"can_logger\"; from can.logger import main; main()")


def vcan_scenario(recording: Path) -> dict:
    """A `command` scenario of the session (hil/scenarios/command.py) that runs VCAN_SCRIPT on `recording`."""
    script = VCAN_SCRIPT.format(cut=CUT_LINES, py=sys.executable, logger=LOGGER)
    return {"name": "ecosystem", "kind": "command", "timeout_s": 120,
            "cmd": ["env", "OUT={out}", f"REC={recording}", "sh", "-c", script]}


def frames(path: Path) -> list[tuple[int, bytes]]:
    return [(m.arbitration_id, bytes(m.data)) for m in can.LogReader(str(path)) if not m.is_error_frame]


def run(cmd: list, stdin: Path | None = None, **env: str) -> subprocess.CompletedProcess:
    e = dict(os.environ, **env)
    with (stdin.open() if stdin else open(os.devnull)) as f:
        return subprocess.run([str(c) for c in cmd], stdin=f, capture_output=True, text=True, env=e, timeout=300)
