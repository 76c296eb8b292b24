"""python-can's usual bus options (-i/--interface, -c/--channel, -b/--bitrate) for the bus scripts, so the
same script works on vcan0, a real adapter, or python-can's `virtual` bus."""
from __future__ import annotations

import argparse

import can

DEFAULT_INTERFACE = "socketcan"
DEFAULT_CHANNEL = "vcan0"


def add_bus_arguments(parser: argparse.ArgumentParser) -> None:
    g = parser.add_argument_group("bus (python-can)")
    g.add_argument("-i", "--interface", default=DEFAULT_INTERFACE,
                   help=f"python-can interface: socketcan, virtual, pcan, kvaser, ... (default {DEFAULT_INTERFACE})")
    g.add_argument("-c", "--channel", default=DEFAULT_CHANNEL, help=f"channel (default {DEFAULT_CHANNEL})")
    g.add_argument("-b", "--bitrate", type=int, default=None,
                   help="bitrate in bit/s, for adapters that set it (the DBC's bus is 1000000)")


class BusOpenError(RuntimeError):
    """python-can could not open the bus (one-line reason)."""


def open_bus(args: argparse.Namespace, **kwargs) -> can.BusABC:
    options = dict(kwargs)
    if getattr(args, "bitrate", None):
        options["bitrate"] = args.bitrate
    try:
        return can.Bus(interface=args.interface, channel=args.channel, **options)
    except (can.CanError, OSError, ValueError, ImportError, NotImplementedError) as e:
        raise BusOpenError(f"cannot open {args.interface} channel {args.channel}: {e}") from None
