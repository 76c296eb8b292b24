"""A SocketCAN interface as `ip -details -json link show dev NAME` describes it, in the network namespace of
the process that asks (ip reads it over netlink, unlike /sys/class/net, which shows the namespace of
whoever mounted sysfs): its kind (vcan, can, ...), whether it is up, and for a real controller its bit rate
and error state. Before a HIL node goes on a bus, `refusal` says why it must not: down, not CAN, bus-off,
or a bit rate other than the DBC's (trunk_can_protocol.dbc.bitrate_bps, the value generated into
trunk_can_meta.hpp as kBitrate_bps).

    python -m trunk_tools.hil.link NAME [--json]     the interface's facts, exit 1 when a node must not use it
"""
from __future__ import annotations

import argparse
import json
import subprocess
import sys
from dataclasses import asdict, dataclass

# The states of a CAN controller (linux/can/netlink.h, as ip names them) in which a node may transmit.
CAN_STATES_OK = ("ERROR-ACTIVE", "ERROR-WARNING", "ERROR-PASSIVE")


class LinkError(ValueError):
    """ip's output could not be read as one interface."""


@dataclass(frozen=True)
class Link:
    name: str
    kind: str | None          # linkinfo.info_kind: "vcan", "vxcan", "can" (a controller), None if ip gives none
    link_type: str            # "can" for every SocketCAN device
    up: bool                  # administratively up (IFF_UP)
    operstate: str            # UP, DOWN, UNKNOWN (a vcan that is up says UNKNOWN)
    bitrate_bps: int | None   # a controller's nominal bit rate; None for virtual buses
    can_state: str | None     # ERROR-ACTIVE, ERROR-WARNING, ERROR-PASSIVE, BUS-OFF, STOPPED; None if virtual
    restart_ms: int | None    # the controller's automatic restart after bus-off (0: none)

    @property
    def is_can(self) -> bool:
        return self.link_type == "can"

    @property
    def is_controller(self) -> bool:
        """A real CAN controller (bit timing, error states), not a virtual bus."""
        return self.kind == "can" or self.bitrate_bps is not None


def parse_ip_link_json(text: str) -> Link:
    """One interface from `ip -details -json link show dev NAME`."""
    try:
        doc = json.loads(text)
    except ValueError as e:
        raise LinkError(f"ip's output is not JSON: {e}") from None
    if not isinstance(doc, list) or len(doc) != 1 or not isinstance(doc[0], dict) or "ifname" not in doc[0]:
        raise LinkError("ip's output is not one interface")
    d = doc[0]
    info = d.get("linkinfo") or {}
    data = info.get("info_data") or {}
    timing = data.get("bittiming") or {}
    rate = timing.get("bitrate")
    restart = data.get("restart_ms")
    return Link(name=d["ifname"], kind=info.get("info_kind"), link_type=d.get("link_type", ""),
                up="UP" in d.get("flags", []), operstate=d.get("operstate", "UNKNOWN"),
                bitrate_bps=int(rate) if rate is not None else None, can_state=data.get("state"),
                restart_ms=int(restart) if restart is not None else None)


def read_link(name: str) -> Link | None:
    """The interface in this process's network namespace; None when there is none of that name."""
    try:
        r = subprocess.run(["ip", "-details", "-json", "link", "show", "dev", name], capture_output=True, text=True)
    except FileNotFoundError:
        raise LinkError("the ip command is missing (Debian: iproute2)") from None
    if r.returncode != 0:
        if "does not exist" in r.stderr or "Cannot find device" in r.stderr:
            return None
        raise LinkError(f"ip link show {name}: {r.stderr.strip()}")
    return parse_ip_link_json(r.stdout)


def describe(link: Link) -> str:
    """One line: what the interface is and its state."""
    if link.is_controller:
        rate = f"{link.bitrate_bps / 1000:g} kbit/s" if link.bitrate_bps else "no bit rate set"
        return f"{link.name}: CAN controller ({link.kind}), {rate}, {link.can_state or 'state unknown'}, " \
               f"{'up' if link.up else 'down'}"
    return f"{link.name}: {link.kind or link.link_type or 'interface'}, {'up' if link.up else 'down'}"


def _bitrate_fix(link: Link, bitrate_bps: int) -> str:
    return (f"sudo ip link set {link.name} down && sudo ip link set {link.name} up type can bitrate {bitrate_bps} "
            "restart-ms 100")


def refusal(link: Link, bitrate_bps: int) -> str | None:
    """Why a node must not go on this interface (one line, with the command that fixes it), or None."""
    if not link.is_can:
        return f"{link.name} is not a CAN interface (link type {link.link_type or 'unknown'})"
    if link.is_controller:
        if link.can_state == "BUS-OFF":
            return (f"{link.name} is bus-off (the controller stopped after too many errors: check wiring, "
                    f"termination and every node's bit rate), restart it: sudo ip link set {link.name} type can "
                    "restart")
        if link.bitrate_bps != bitrate_bps:
            have = f"runs at {link.bitrate_bps} bit/s" if link.bitrate_bps else "has no bit rate set"
            return f"{link.name} {have}, the bus of the DBC runs at {bitrate_bps} bit/s: {_bitrate_fix(link, bitrate_bps)}"
    if not link.up:
        fix = _bitrate_fix(link, bitrate_bps) if link.is_controller else f"sudo ip link set {link.name} up"
        return f"{link.name} is down: {fix}"
    if link.is_controller and link.can_state not in CAN_STATES_OK:
        return f"{link.name} is in state {link.can_state}, not ready to transmit: {_bitrate_fix(link, bitrate_bps)}"
    return None


def dbc_bitrate_bps() -> int:
    from trunk_can_protocol import dbc as dbc_mod

    return dbc_mod.bitrate_bps(dbc_mod.load_db())


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="can-link", description=__doc__.split("\n\n")[0])
    p.add_argument("name", help="the interface, e.g. can0 or vcan0")
    p.add_argument("--json", action="store_true", help="print one JSON object (the facts and the refusal)")
    a = p.parse_args(argv)
    try:
        link = read_link(a.name)
    except LinkError as e:
        print(f"link: error: {e}", file=sys.stderr)
        return 2
    if link is None:
        print(f"link: error: no interface {a.name} in this network namespace", file=sys.stderr)
        return 2
    why = refusal(link, dbc_bitrate_bps())
    if a.json:
        print(json.dumps({**asdict(link), "refusal": why}))
    else:
        print(describe(link))
        if why:
            print(f"refused: {why}")
    return 1 if why else 0


if __name__ == "__main__":
    sys.exit(main())
