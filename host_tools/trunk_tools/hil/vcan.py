"""The session's bus on a kernel with SocketCAN: whether it has it, vcan0 up, the loopback multicast route
LCM needs (architecture.md), a socket buffer deep enough for candump."""
from __future__ import annotations

import socket
import subprocess
from pathlib import Path

from .processes import SessionError

CANDUMP_RCVBUF_BYTES = 64 * 1024 * 1024  # a CAN frame's socket buffer takes ~1 KB


def _run(cmd: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True)


def kernel_has_can() -> bool:
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
        return True
    except (OSError, AttributeError):
        return False


def interface_exists(iface: str) -> bool:
    return Path("/sys/class/net", iface).exists()


def setup_bus(iface: str) -> list[str]:
    """vcan interface up, loopback up with the multicast route LCM needs. Returns what was done."""
    done = []
    if not interface_exists(iface):
        _run(["modprobe", "vcan"])
        r = _run(["ip", "link", "add", "dev", iface, "type", "vcan"])
        if r.returncode != 0:
            raise SessionError(f"cannot create {iface}: {r.stderr.strip()}")
        done.append(f"created {iface}")
    r = _run(["ip", "link", "set", iface, "up"])
    if r.returncode != 0:
        raise SessionError(f"cannot bring {iface} up: {r.stderr.strip()}")
    # candump must not drop frames when the emulated CPU starves it for a while: a deep socket buffer.
    try:
        Path("/proc/sys/net/core/rmem_max").write_text(str(CANDUMP_RCVBUF_BYTES))
    except OSError:
        pass
    _run(["ip", "link", "set", "lo", "up"])
    routes = _run(["ip", "route", "show", "table", "all"]).stdout
    if "224.0.0.0/4" not in routes:
        r = _run(["ip", "route", "add", "224.0.0.0/4", "dev", "lo"])
        if r.returncode == 0:
            done.append("multicast route on lo")
    return done

