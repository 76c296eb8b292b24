"""Command tool: start or abort a transition, reset faults, or ask for the status, on a live bus.

    python -m trunk_tools.bus.command [python-can's bus options] start --kp 200 --ts 0.15 [--k-high 5000]
    python -m trunk_tools.bus.command abort | reset | status

It sends HOST_CMD (E2E protected, see host_command.py for the alive counter) and prints the firmware's
answer from FW_STATUS. Exit status: 0 accepted, 1 refused (the CmdResult is printed), 3 no answer within
--timeout, 2 bad parameters or no bus.
"""
from __future__ import annotations

import argparse
import json
import math
import sys

from trunk_can_protocol import dbc as dbc_mod

from .args import CONFIG_EPILOG, BusOpenError, add_bus_arguments, open_bus, parse_args
from .host_command import HostCommandError, HostCommander, encode_host_cmd

COMMAND_NAMES = {"start": "start", "abort": "abort", "reset": "reset", "status": "none"}
# HOST_CMD's signal for each start parameter (their scale is the resolution the firmware gets).
START_SIGNALS = {"k_low": ("KLow", "--kp"), "ts": ("Ts", "--ts"), "k_high": ("KHigh", "--k-high")}


def check_representable(db, params: dict[str, float]) -> None:
    """Refuses a start parameter HOST_CMD would round (e.g. Ts 0.1505 s at its 1 ms resolution): the firmware
    would run another transition than the one asked for, as `sim run` refuses it too."""
    msg = db.get_message_by_name("HOST_CMD")
    for key, value in params.items():
        name, option = START_SIGNALS[key]
        sig = msg.get_signal_by_name(name)
        if not math.isfinite(value):
            raise HostCommandError(f"{option} must be a finite number, got {value}")
        raw = (value - sig.offset) / sig.scale
        if abs(raw - round(raw)) > 1e-6 * max(1.0, abs(raw)):
            unit = f" {sig.unit}" if sig.unit else ""
            raise HostCommandError(f"{option} {value:g}{unit} is not a multiple of HOST_CMD's resolution "
                                   f"{sig.scale:g}{unit}: the firmware would get {round(raw) * sig.scale + sig.offset:g}")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="can-command", description=__doc__, epilog=CONFIG_EPILOG,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    add_bus_arguments(p, filter_arg=False)
    p.add_argument("--timeout", type=float, default=1.0, help="wait this long for FW_STATUS (default 1 s)")
    p.add_argument("--counter", type=int, help="alive counter of the command (default: status-request handshake)")
    p.add_argument("--json", action="store_true", help="print the answer as one JSON object")
    sub = p.add_subparsers(dest="command", required=True)
    st = sub.add_parser("start", help="start a transition with K_low, Ts, K_high")
    st.add_argument("--kp", type=float, required=True, help="K_low, trunk stiffness during the transition [N·m/rad]")
    st.add_argument("--ts", type=float, required=True, help="transition time Ts [s]")
    st.add_argument("--k-high", type=float, default=5000.0, help="stiffness before and after [N·m/rad] (default 5000)")
    sub.add_parser("abort", help="abort: the firmware goes to Fault (safe state)")
    sub.add_parser("reset", help="reset faults (Fault or Done -> Idle)")
    sub.add_parser("status", help="ask for a FW_STATUS")
    a = parse_args(p, argv)
    if a.counter is not None and not 0 <= a.counter <= 15:
        p.error(f"--counter is HOST_CMD's 4-bit alive counter, 0..15, got {a.counter}")
    if not 0 < a.timeout < float("inf"):
        p.error(f"--timeout must be a positive number of seconds, got {a.timeout}")
    command = COMMAND_NAMES[a.command]
    params = {"k_low": a.kp, "ts": a.ts, "k_high": a.k_high} if command == "start" else {}
    db = dbc_mod.load_db()
    try:
        check_representable(db, params)
        encode_host_cmd(db, command, 0, **params)
    except HostCommandError as e:
        print(f"can-command: error: {e}", file=sys.stderr)
        return 2
    try:
        bus = open_bus(a)
    except BusOpenError as e:
        print(f"can-command: error: {e}", file=sys.stderr)
        return 2
    try:
        answer = HostCommander(bus, db, counter=a.counter).request(command, timeout_s=a.timeout, **params)
    finally:
        bus.shutdown()
    if answer is None:
        print(f"can-command: no FW_STATUS from the firmware within {a.timeout:g} s", file=sys.stderr)
        return 3
    if a.json:
        print(json.dumps(answer.__dict__))
    else:
        verdict = "accepted" if answer.cmd_result == "Accepted" else f"refused: {answer.cmd_result}"
        print(f"{a.command}: {verdict}; firmware state {answer.state}, faults 0x{answer.fault_flags:04x}, "
              f"rx rejected {answer.rx_rejected}")
    return 0 if answer.cmd_result == "Accepted" else 1


if __name__ == "__main__":
    sys.exit(main())
