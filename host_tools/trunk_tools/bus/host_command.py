"""The host's HOST_CMD frames (start a transition, abort, reset faults, status request), E2E protected as
the DBC says, and the firmware's answer in FW_STATUS. The Python twin of sim/sil/host_command.cpp.

Alive counter: the firmware's E2E receiver accepts a counter one (or up to E2EMaxDeltaCounter) past the
last it took. A tool that does not know the last counter (a fresh process on a live bus) first sends a
status request (Command None): whatever the firmware makes of it (accepted, Repeated, WrongSequence), its
receiver then holds that counter, so the command right after it is in sequence. The cost is, at worst,
one status request counted in FW_STATUS.RxRejected.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

import can
import cantools

from trunk_can_protocol import dbc as dbc_mod
from trunk_can_protocol.e2e import COUNTER_MODULO, protect

# The tools' command words -> HOST_CMD.Command's value names in the DBC (VAL_), which give the numbers.
COMMANDS = {"none": "None", "start": "Start", "abort": "Abort", "reset": "ResetFaults"}


class HostCommandError(ValueError):
    """Parameters HOST_CMD cannot carry (out of the DBC's range, not finite)."""


@dataclass(frozen=True)
class FirmwareStatus:
    state: str          # FW_STATUS.State value name (Idle, Running, ..., Fault)
    cmd_result: str     # FW_STATUS.CmdResult value name
    fault_flags: int
    rx_rejected: int
    rx_unknown: int
    status_counter: int
    t_s: float          # receive time (python-can timestamp)


def encode_host_cmd(db: cantools.database.can.Database, command: str, counter: int,
                    k_low: float = 0.0, ts: float = 0.0, k_high: float = 0.0) -> bytes:
    if command not in COMMANDS:
        raise HostCommandError(f"unknown command {command!r} (one of {', '.join(COMMANDS)})")
    msg = db.get_message_by_name("HOST_CMD")
    code = {str(name): value for value, name in msg.get_signal_by_name("Command").choices.items()}
    values = {"Crc": 0, "AliveCounter": counter % COUNTER_MODULO, "Command": code[COMMANDS[command]],
              "KLow": 0.0, "Ts": 0.0, "KHigh": 0.0}
    if command == "start":
        for name, v in (("KLow", k_low), ("Ts", ts), ("KHigh", k_high)):
            sig = msg.get_signal_by_name(name)
            if not math.isfinite(v) or not sig.minimum <= v <= sig.maximum:
                raise HostCommandError(f"{name} = {v} cannot be sent: HOST_CMD carries {sig.minimum}..{sig.maximum}"
                                       f" {sig.unit or ''}".rstrip())
            values[name] = v
    payload = msg.encode(values, scaling=True, strict=True)
    return protect(dbc_mod.e2e_config(db, msg).data_id, payload, counter)


def decode_status(db: cantools.database.can.Database, message: can.Message) -> FirmwareStatus:
    d = db.decode_message("FW_STATUS", message.data, decode_choices=True)
    return FirmwareStatus(str(d["State"]), str(d["CmdResult"]), int(d["FaultFlags"]), int(d["RxRejected"]),
                          int(d["RxUnknown"]), int(d["StatusCounter"]), float(message.timestamp))


class HostCommander:
    """Sends HOST_CMD frames on a python-can bus and reads the firmware's FW_STATUS answers."""

    def __init__(self, bus: can.BusABC, db: cantools.database.can.Database | None = None,
                 counter: int | None = None):
        self.bus = bus
        self.db = db if db is not None else dbc_mod.load_db()
        self._host_id = self.db.get_message_by_name("HOST_CMD").frame_id
        self._status_id = self.db.get_message_by_name("FW_STATUS").frame_id
        self._counter = counter  # None: not known to be in sequence with the firmware yet

    def _send(self, command: str, counter: int, **params: float) -> can.Message:
        msg = can.Message(arbitration_id=self._host_id, is_extended_id=False,
                          data=encode_host_cmd(self.db, command, counter, **params))
        self.bus.send(msg)
        return msg

    def send(self, command: str, k_low: float = 0.0, ts: float = 0.0, k_high: float = 0.0) -> can.Message:
        """Sends one command (after the status-request handshake if the counter is unknown)."""
        encode_host_cmd(self.db, command, 0, k_low, ts, k_high)  # refuse bad parameters before anything is sent
        if self._counter is None:
            self._send("none", 0)
            self._counter = 1
        msg = self._send(command, self._counter, k_low=k_low, ts=ts, k_high=k_high)
        self._counter = (self._counter + 1) % COUNTER_MODULO
        return msg

    def wait_status(self, timeout_s: float, after: float | None = None) -> FirmwareStatus | None:
        """The next FW_STATUS (received after `after`, a python-can timestamp), or None on timeout."""
        deadline = time.monotonic() + timeout_s
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            m = self.bus.recv(timeout=left)
            if m is None or m.is_error_frame or m.arbitration_id != self._status_id or len(m.data) != 8:
                continue
            if after is not None and m.timestamp < after:
                continue
            return decode_status(self.db, m)

    def request(self, command: str, timeout_s: float = 1.0, **params: float) -> FirmwareStatus | None:
        """Sends the command and returns the firmware's answer: the first FW_STATUS that shows it (a refusal,
        or the state the command leads to), else the last FW_STATUS seen within timeout_s (None: none)."""
        t_sent = time.time()
        self.send(command, **params)
        deadline = time.monotonic() + timeout_s
        last = None
        while (left := deadline - time.monotonic()) > 0:
            st = self.wait_status(left, after=t_sent)
            if st is None:
                break
            last = st
            if answered(command, st):
                return st
        return last


def answered(command: str, st: FirmwareStatus) -> bool:
    """Whether a FW_STATUS is the firmware's answer to `command` (not an earlier periodic one)."""
    if st.cmd_result != "Accepted":
        return True
    return {"start": st.state in ("Running", "Hold", "Done"), "abort": st.state == "Fault",
            "reset": st.state == "Idle", "none": True}[command]
