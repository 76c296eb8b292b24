"""One HIL session on a machine whose kernel has SocketCAN (natively, or inside the micro-VM of vm.py):
set up the bus, then run each scenario of the spec (scenarios/, one module a kind) and write a summary.

    python -m trunk_tools.hil.session SPEC.json

SPEC: {"build": DIR, "iface": "vcan0", "own_bus": true, "summary": FILE, "scenarios": [SCENARIO, ...]}

own_bus true (a private network namespace, or the micro-VM): the vcan interface is created if this
namespace has none and brought up, with LCM's multicast route on lo. false (the user's interface, in the
user's namespace): nothing is changed; the interface must exist here, be up, and (a real controller) run at
the DBC's bit rate and not be bus-off, else the session ends with a one-line error.
"""
from __future__ import annotations

import json
import os
import sys
from pathlib import Path

from .. import outputs
from . import scenarios
from .lcm_link import SESSION_URL, LcmMissing
from .progress import say
from .processes import SessionError
from .link import dbc_bitrate_bps
from .vcan import check_bus, kernel_has_can, setup_bus


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 1:
        print("usage: python -m trunk_tools.hil.session SPEC.json", file=sys.stderr)
        return 2
    spec = json.loads(Path(argv[0]).read_text())
    iface = spec.get("iface", "vcan0")
    build = Path(spec["build"])
    summary = {"kernel": os.uname().release, "scenarios": []}
    # LCM's UDP multicast drops what a slow reader's socket cannot hold: every node of the session (the
    # twin, lcm-logger, the host script) gets a deep receive buffer through LCM's default URL.
    os.environ.setdefault("LCM_DEFAULT_URL", SESSION_URL)
    try:
        if not kernel_has_can():
            raise SessionError("this kernel has no SocketCAN (socket(AF_CAN) fails)")
        if spec.get("own_bus", True):
            summary["bus_setup"] = setup_bus(iface)
            # Runs with faults: the twin's bus on the other side of the fault gateway.
            for twin_iface in sorted({sc.get("twin_iface", "vcan1") for sc in spec["scenarios"] if sc.get("faults")}):
                summary["bus_setup"] += setup_bus(twin_iface)
        else:
            summary["bus_setup"] = check_bus(iface, dbc_bitrate_bps())
        say(f"{iface} up, kernel {os.uname().release}; {len(spec['scenarios'])} scenario(s)")
        for sc in spec["scenarios"]:
            r = scenarios.runner(sc)(sc, build, iface)
            summary["scenarios"].append({"name": r["scenario"], "out": sc["out"]})
    except (SessionError, LcmMissing) as e:
        summary["error"] = str(e)
        print(f"hil-session: error: {e}", file=sys.stderr)
    if spec.get("summary"):
        Path(spec["summary"]).write_text(json.dumps(summary, indent=1))
    return 0 if "error" not in summary else 2


if __name__ == "__main__":
    sys.exit(main())
