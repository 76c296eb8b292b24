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
import sys

from trunk_can_protocol import dbc as dbc_mod

from .args import CONFIG_EPILOG, BusOpenError, add_bus_arguments, open_bus, parse_args
from .host_command import HostCommandError, HostCommander, encode_host_cmd

COMMAND_NAMES = {"start": "start", "abort": "abort", "reset": "reset", "status": "none"}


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
    command = COMMAND_NAMES[a.command]
    params = {"k_low": a.kp, "ts": a.ts, "k_high": a.k_high} if command == "start" else {}
    db = dbc_mod.load_db()
    try:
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
