"""The README's "With the ecosystem's tools" commands on a recorded HIL run (cantools decode / plot,
can_logconvert, lcm-logplayer): helpers for test_hil.py, whose session records the run."""
from __future__ import annotations

import os
import subprocess
from pathlib import Path

import can

HERE = Path(__file__).resolve().parent
ROOT = HERE.parents[1]
VENV_BIN = ROOT / ".venv" / "bin"
DBC = ROOT / "can_protocol" / "trunk.dbc"

def frames(path: Path) -> list[tuple[int, bytes]]:
    return [(m.arbitration_id, bytes(m.data)) for m in can.LogReader(str(path)) if not m.is_error_frame]


def run(cmd: list, stdin: Path | None = None, **env: str) -> subprocess.CompletedProcess:
    e = dict(os.environ, **env)
    with (stdin.open() if stdin else open(os.devnull)) as f:
        return subprocess.run([str(c) for c in cmd], stdin=f, capture_output=True, text=True, env=e, timeout=300)
