"""Command tool: arm, start or abort a transition, reset faults, or ask for the status, on a live bus.

    python -m trunk_tools.bus.command [python-can's bus options] [--key-file FILE | --test-key] start --kp 200 --ts 0.15
    python -m trunk_tools.bus.command [--key-file FILE | --test-key] arm | reset
    python -m trunk_tools.bus.command abort | status

It sends HOST_CMD (E2E protected, see host_command.py for the alive counter) and prints the firmware's
answer from FW_STATUS. Arm, Start and ResetFaults are authenticated (a HOST_AUTH after each, with the
robot's key: --key-file, else $TRUNK_KEY_FILE, else ~/.config/trunk/robot.key; --test-key for a simulated
robot): start is what an operator does, Arm, the firmware's Accepted, the 100 ms minimum interval, Start;
reset is Arm then ResetFaults; arm alone arms the firmware for one command within its 10 s window. Abort
and status need no key: anyone may stop the robot. Exit status: 0 accepted, 1 refused (the CmdResult is
printed, with what an authentication refusal means), 3 no answer within --timeout, 2 bad parameters, a
key that cannot be used, or no bus.
"""
from __future__ import annotations

import argparse
import json
import math
import sys

from trunk_can_protocol import dbc as dbc_mod

from .. import keys
from .args import CONFIG_EPILOG, BusOpenError, add_bus_arguments, open_bus, parse_args
from .host_command import AUTHENTICATED, HostCommandError, HostCommander, encode_host_cmd, explain

COMMAND_NAMES = {"arm": "arm", "start": "start", "abort": "abort", "reset": "reset", "status": "none"}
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
    keys.add_key_arguments(p)
    sub = p.add_subparsers(dest="command", required=True)
    sub.add_parser("arm", help="arm the firmware (authenticated) for one Start or ResetFaults within 10 s")
    st = sub.add_parser("start", help="start a transition with K_low, Ts, K_high: Arm, then Start (authenticated)")
    st.add_argument("--kp", type=float, required=True, help="K_low, trunk stiffness during the transition [N·m/rad]")
    st.add_argument("--ts", type=float, required=True, help="transition time Ts [s]")
    st.add_argument("--k-high", type=float, default=5000.0, help="stiffness before and after [N·m/rad] (default 5000)")
    sub.add_parser("abort", help="abort: the firmware goes to Fault (safe state)")
    sub.add_parser("reset", help="reset faults (Fault or Done -> Idle): Arm, then ResetFaults (authenticated)")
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
    key = None
    try:
        if command in AUTHENTICATED or a.key_file or a.test_key:
            key = keys.key_from_args(a, "can-command")
        bus = open_bus(a)
    except (BusOpenError, keys.KeyFileError) as e:
        print(f"can-command: error: {e}", file=sys.stderr)
        return 2
    try:
        commander = HostCommander(bus, db, counter=a.counter, key=key,
                                  warn=lambda line: print(f"can-command: {line}", file=sys.stderr))
        answer = commander.request(command, timeout_s=a.timeout, **params)
    except HostCommandError as e:  # no FW_AUTH: nothing authenticated could be sent
        print(f"can-command: error: {e}", file=sys.stderr)
        return 3
    finally:
        bus.shutdown()
    if answer is None:
        what = "FW_STATUS" if command not in AUTHENTICATED else "answer (FW_STATUS and FW_AUTH)"
        print(f"can-command: no {what} from the firmware within {a.timeout:g} s", file=sys.stderr)
        return 3
    if a.json:
        print(json.dumps({**answer.__dict__, "answered_command": commander.answered_command}))
    else:
        verdict = "accepted" if answer.cmd_result == "Accepted" else f"refused: {explain(answer.cmd_result)}"
        step = commander.answered_command
        if step not in (None, command):
            verdict += f" (its {step})"
        print(f"{a.command}: {verdict}; firmware state {answer.state}, faults 0x{answer.fault_flags:04x}, "
              f"rx rejected {answer.rx_rejected}")
    return 0 if answer.cmd_result == "Accepted" else 1


if __name__ == "__main__":
    sys.exit(main())
