"""A program that needs the session's kernel bus (the C++ SocketCAN tests, skipped where there is no
vcan0), run as a scenario of the session.

SCENARIO: {"kind": "command", "name": str, "out": DIR, "cmd": [...], "timeout_s": s}
"""
from __future__ import annotations

import json
import subprocess
import time
from pathlib import Path

from ... import outputs


def run_command_scenario(sc: dict, build: Path, iface: str) -> dict:
    """A program that needs the session's kernel bus (the C++ SocketCAN tests, skipped where there is no
    vcan0): run on the bus set up here, its exit status and output kept. "{out}" in sc["cmd"] is the
    scenario's directory."""
    out = Path(sc["out"])
    out.mkdir(parents=True, exist_ok=True)
    cmd = [str(a).replace("{out}", str(out)) for a in sc["cmd"]]
    t0 = time.monotonic()
    result: dict = {"scenario": sc.get("name", out.name), "kind": "command", "cmd": cmd}
    try:
        r = subprocess.run(cmd, capture_output=True, text=True, timeout=float(sc.get("timeout_s", 120.0)))
        result.update(exit=r.returncode, stdout=r.stdout[-8000:], stderr=r.stderr[-4000:])
    except (OSError, subprocess.TimeoutExpired) as e:
        result.update(exit=None, error=str(e))
    result["session_wall_s"] = time.monotonic() - t0
    outputs.write_text(out / "result.json", json.dumps(result, indent=1))
    return result
