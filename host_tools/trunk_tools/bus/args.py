"""python-can's own bus options and configuration for the bus scripts, through `can.cli` (python-can 4.6):
-c/--channel, -i/--interface, -b/--bitrate, --fd, --data-bitrate, --timing, --filter, --bus-kwargs, exactly
as `can_logger`, `can_player` and `can_viewer` take them, and for what they leave unset python-can's own
configuration sources, in its order: `can.rc`, the environment (CAN_INTERFACE, CAN_CHANNEL, CAN_BITRATE,
CAN_CONFIG as JSON), then the files ~/can.conf, /etc/can.conf, ~/.can, ~/.canrc (section [default]).
Only when none of them names an interface: socketcan on vcan0 (the project's HIL bus), the last fallback.
"""
from __future__ import annotations

import argparse
import contextlib
import sys
from collections.abc import Sequence
from typing import Any

import can
import can.cli
import can.util

FALLBACK_INTERFACE = "socketcan"
FALLBACK_CHANNEL = "vcan0"

CONFIG_EPILOG = (
    "bus configuration: what the options leave unset comes from python-can's configuration, in its order: "
    "the environment (CAN_INTERFACE, CAN_CHANNEL, CAN_BITRATE, CAN_CONFIG='{\"key\": value}'), then "
    "~/can.conf, /etc/can.conf, ~/.can, ~/.canrc ([default] section). With no interface named anywhere: "
    f"{FALLBACK_INTERFACE} on {FALLBACK_CHANNEL}.")


def add_bus_arguments(parser: argparse.ArgumentParser, filter_arg: bool = True) -> None:
    """python-can's options (can.cli.add_bus_arguments), with --filter unless filter_arg is False."""
    can.cli.add_bus_arguments(parser, filter_arg=filter_arg, group_title="bus (python-can's options)")


def parse_args(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> argparse.Namespace:
    """parser.parse_args, with python-can's option actions' notes ("Adding filter(s): ...") on stderr: stdout
    is the command's (its --json output)."""
    with contextlib.redirect_stdout(sys.stderr):
        return parser.parse_args(argv)


class BusOpenError(RuntimeError):
    """python-can could not open the bus (one-line reason)."""


def _configured(key: str) -> bool:
    """Whether python-can's configuration sources (can.rc, environment, files) set `key`."""
    sources: list[dict[str, Any]] = [dict(can.rc), can.util.load_environment_config(), can.util.load_file_config()]
    for src in sources:
        if src.get(key) or (key == "interface" and src.get("bustype")):
            return True
    return False


def resolved(args: argparse.Namespace) -> argparse.Namespace:
    """The namespace with the last fallback applied: socketcan (and vcan0, unless a channel is given or
    configured) when neither the options nor python-can's configuration name an interface."""
    ns = argparse.Namespace(**vars(args))
    if "interface" not in ns and not _configured("interface"):
        ns.interface = FALLBACK_INTERFACE
        if "channel" not in ns and not _configured("channel"):
            ns.channel = FALLBACK_CHANNEL
    return ns


def describe(args: argparse.Namespace) -> str:
    """'<interface> channel <channel>' as python-can will open it (after its configuration is read)."""
    ns = resolved(args)
    given = {k: getattr(ns, k) for k in ("interface", "channel") if k in ns}
    try:
        cfg = can.util.load_config(config=given)
    except (can.CanError, ValueError, TypeError, NotImplementedError) as e:
        return f"(configuration: {e})"
    return f"{cfg.get('interface')} channel {cfg.get('channel')}"


def open_bus(args: argparse.Namespace, **kwargs: Any) -> can.BusABC:
    """can.cli.create_bus_from_namespace on the resolved namespace; BusOpenError with one line if it fails."""
    ns = resolved(args)
    try:
        return can.cli.create_bus_from_namespace(ns, **kwargs)
    except argparse.ArgumentError as e:
        cause = e.__cause__ or e
        raise BusOpenError(f"cannot open {describe(args)}: {cause}") from None
    except (can.CanError, OSError, ValueError, ImportError, NotImplementedError) as e:
        raise BusOpenError(f"cannot open {describe(args)}: {e}") from None
