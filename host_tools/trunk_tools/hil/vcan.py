"""The session's bus on a kernel with SocketCAN: whether it has it, the interface checked (or, in a private
network namespace, created and brought up), the loopback multicast route LCM needs (architecture.md), a
socket buffer deep enough for candump.

Every check runs in the network namespace of the process that makes it (if_nametoindex, ip): not through
/sys/class/net, which shows the namespace of whoever mounted sysfs — in `unshare -n` it still lists the
host's vcan0, which the private namespace does not have."""
from __future__ import annotations

import os
import socket
import subprocess
from pathlib import Path

from .link import LinkError, describe, read_link, refusal
from .processes import SessionError

CANDUMP_RCVBUF_BYTES = 64 * 1024 * 1024  # a CAN frame's socket buffer takes ~1 KB
SO_RCVBUFFORCE = getattr(socket, "SO_RCVBUFFORCE", 33)  # linux/asm-generic/socket.h


def _run(cmd: list[str]) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True)


def kernel_has_can() -> bool:
    try:
        socket.socket(socket.AF_CAN, socket.SOCK_RAW, socket.CAN_RAW).close()
        return True
    except (OSError, AttributeError):
        return False


def interface_exists(iface: str) -> bool:
    """In this process's network namespace."""
    try:
        socket.if_nametoindex(iface)
        return True
    except OSError:
        return False


def vcan_available() -> bool:
    """The vcan driver is loaded or built in (loading it needs root)."""
    return Path("/sys/module/vcan").exists()


def can_force_rcvbuf() -> bool:
    """Whether this process may set a socket buffer above rmem_max (CAP_NET_ADMIN in the initial namespace)."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        s.setsockopt(socket.SOL_SOCKET, SO_RCVBUFFORCE, 1 << 20)
        return True
    except OSError:
        return False
    finally:
        s.close()


def candump_buffer_args() -> list[str]:
    """candump's deep receive buffer where it can have one (elsewhere candump would print its fallback
    notice into the log it writes on stdout)."""
    return ["-r", str(CANDUMP_RCVBUF_BYTES)] if can_force_rcvbuf() else []


def _create_vcan(iface: str) -> None:
    m = _run(["modprobe", "vcan"]) if not vcan_available() else None
    r = _run(["ip", "link", "add", "dev", iface, "type", "vcan"])
    if r.returncode == 0:
        return
    err = r.stderr.strip()
    if not vcan_available():
        why = (m.stderr.strip() if m is not None else "") or "not loaded"
        raise SessionError(f"cannot create {iface}: the kernel's vcan module is missing (modprobe vcan: {why}; "
                           f"Debian: linux-image-amd64, Ubuntu: linux-modules-extra-{os.uname().release})")
    if "Operation not permitted" in err:
        raise SessionError(f"cannot create {iface}: creating a network interface needs CAP_NET_ADMIN ({err})")
    raise SessionError(f"cannot create {iface}: {err}")


def _lcm_route() -> list[str]:
    _run(["ip", "link", "set", "lo", "up"])
    routes = _run(["ip", "route", "show", "table", "all"]).stdout
    if "224.0.0.0/4" not in routes:
        r = _run(["ip", "route", "add", "224.0.0.0/4", "dev", "lo"])
        if r.returncode == 0:
            return ["multicast route on lo"]
    return []


def setup_bus(iface: str) -> list[str]:
    """In a namespace of the session's own (a private one, or the micro-VM): the vcan interface created if
    this namespace has none, brought up; loopback up with the multicast route LCM needs. Returns what was
    done."""
    done = []
    if not interface_exists(iface):
        _create_vcan(iface)
        done.append(f"created {iface}")
    r = _run(["ip", "link", "set", iface, "up"])
    if r.returncode != 0:
        raise SessionError(f"cannot bring {iface} up: {r.stderr.strip()}")
    # candump must not drop frames when the emulated CPU starves it for a while: a deep socket buffer.
    try:
        Path("/proc/sys/net/core/rmem_max").write_text(str(CANDUMP_RCVBUF_BYTES))
    except OSError:
        pass
    return done + _lcm_route()


def check_bus(iface: str, bitrate_bps: int) -> list[str]:
    """On an interface the session does not own (the user's, in the user's namespace): nothing changed,
    only checked — it exists here, is CAN, is up, and a controller runs at the DBC's bit rate and is not
    bus-off. Returns its description."""
    try:
        link = read_link(iface)
    except LinkError as e:
        raise SessionError(str(e)) from None
    if link is None:
        raise SessionError(f"no interface {iface} in this network namespace (ip link show {iface})")
    why = refusal(link, bitrate_bps)
    if why:
        raise SessionError(why)
    return [f"using {describe(link)} as it is"]
