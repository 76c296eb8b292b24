"""The host's HOST_CMD frames (arm, start a transition, abort, reset faults, status request), E2E protected as
the DBC says, Arm/Start/ResetFaults each followed by its HOST_AUTH (SecOC style, can_protocol/README.md),
and the firmware's answers in FW_STATUS and FW_AUTH. The Python twin of sim/sil/host_command.cpp.

Alive counter: the firmware's E2E receiver accepts a counter one (or up to E2EMaxDeltaCounter) past the
last it took. A tool that does not know the last counter (a fresh process on a live bus) first sends a
status request (Command None): whatever the firmware makes of it (accepted, Repeated, WrongSequence), its
receiver then holds that counter, so the command right after it is in sequence. The cost is, at worst,
one status request counted in FW_STATUS.RxRejected.

Authentication: the host's freshness (trunk_can_protocol.secoc.FreshnessState) is resynchronised from every
FW_AUTH it hears (a rebooted firmware, a restarted host, another host of the same robot: next counter =
FW_AUTH.Freshness + 1 under FW_AUTH.BootNonce), so nothing is kept between runs. An operator's start is
Arm (+ HOST_AUTH), the firmware's Accepted, the DBC's minimum interval of HOST_CMD (GenMsgDelayTime), then
Start (+ HOST_AUTH); a reset is Arm then ResetFaults. Abort and None are never authenticated.
"""
from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass
from typing import Callable

import can
import cantools

from trunk_can_protocol import dbc as dbc_mod
from trunk_can_protocol import secoc
from trunk_can_protocol.e2e import COUNTER_MODULO, protect

from ..keys import HostKey

# The tools' command words -> HOST_CMD.Command's value names in the DBC (VAL_), which give the numbers.
COMMANDS = {"none": "None", "start": "Start", "abort": "Abort", "reset": "ResetFaults", "arm": "Arm"}
AUTHENTICATED = ("arm", "start", "reset")  # followed by a HOST_AUTH; Abort and None never are
# FW_STATUS.CmdResult names of the authentication's refusals (the DBC's VAL_ 8..12), and what each means.
AUTH_RESULTS = {
    "NotArmed": "the firmware was not armed for it (an Arm must come first, within its 10 s window)",
    "AuthFailed": "its MAC is wrong: the host's key is not the robot's",
    "AuthStale": "its freshness is not newer than the last the firmware accepted (a replay)",
    "AuthMissing": "its HOST_AUTH did not follow it within the pairing window",
    "AuthLockedOut": "authenticated commands are locked out for 1 s after a burst of failures (Abort still works)",
}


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


@dataclass(frozen=True)
class FirmwareAuth:
    boot_nonce: int
    freshness: int      # the last counter the firmware accepted this boot (0: none)
    armed: bool
    locked_out: bool
    test_key: bool      # the firmware carries the published test key
    auth_rejected: int  # authenticated frames refused so far (saturating at 31)
    t_s: float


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


def explain(result: str) -> str:
    """A CmdResult name with what it means where it is one of the authentication's refusals."""
    return f"{result} ({AUTH_RESULTS[result]})" if result in AUTH_RESULTS else result


def decode_auth(db: cantools.database.can.Database, message: can.Message) -> FirmwareAuth:
    d = db.decode_message("FW_AUTH", message.data, decode_choices=False)
    return FirmwareAuth(int(d["BootNonce"]), int(d["Freshness"]), bool(d["Armed"]), bool(d["LockedOut"]),
                        bool(d["TestKey"]), int(d["AuthRejected"]), float(message.timestamp))


def host_auth_frame(db: cantools.database.can.Database, key: bytes, host_cmd: bytes, nonce: int,
                    freshness: int) -> can.Message:
    """The HOST_AUTH frame that authenticates the HOST_CMD bytes `host_cmd`."""
    return can.Message(arbitration_id=db.get_message_by_name("HOST_AUTH").frame_id, is_extended_id=False,
                       data=secoc.host_auth_payload(key, host_cmd, nonce, freshness))


def min_interval_s(db: cantools.database.can.Database) -> float:
    """The firmware's minimum interval between two commands (HOST_CMD's GenMsgDelayTime), in seconds."""
    return dbc_mod.timing(db, db.get_message_by_name("HOST_CMD")).min_interval_ms / 1000.0


def decode_status(db: cantools.database.can.Database, message: can.Message) -> FirmwareStatus:
    d = db.decode_message("FW_STATUS", message.data, decode_choices=True)
    return FirmwareStatus(str(d["State"]), str(d["CmdResult"]), int(d["FaultFlags"]), int(d["RxRejected"]),
                          int(d["RxUnknown"]), int(d["StatusCounter"]), float(message.timestamp))


class HostCommander:
    """Sends HOST_CMD (+ HOST_AUTH) frames on a python-can bus and reads the firmware's FW_STATUS and FW_AUTH.

    key: the robot's key (keys.key_from_args); without one, only Abort and None can be sent. time_scale:
    how many times slower than the wall clock the firmware's clock runs (a real-time HIL in an emulated
    machine), for the minimum interval between the Arm and its command. warn: where the notes go (stderr)."""

    def __init__(self, bus: can.BusABC, db: cantools.database.can.Database | None = None,
                 counter: int | None = None, key: HostKey | None = None, time_scale: float = 1.0,
                 warn: Callable[[str], None] | None = None):
        self.bus = bus
        self.db = db if db is not None else dbc_mod.load_db()
        self.key = key
        self.time_scale = time_scale
        self._warn = warn or (lambda line: print(line, file=sys.stderr))
        self._host_id = self.db.get_message_by_name("HOST_CMD").frame_id
        self._status_id = self.db.get_message_by_name("FW_STATUS").frame_id
        self._auth_id = self.db.get_message_by_name("FW_AUTH").frame_id
        self._counter = counter  # None: not known to be in sequence with the firmware yet
        self.freshness = secoc.FreshnessState()
        self.auth: FirmwareAuth | None = None     # the latest FW_AUTH heard
        self.last_status: FirmwareStatus | None = None
        self.last_freshness: int | None = None    # the counter of the last authenticated command sent
        self._key_warned = False
        self.min_interval_s = min_interval_s(self.db)
        self.answered_command: str | None = None  # the command request()'s answer belongs to (the Arm's refusal)
        self.sent_monotonic = -1e9                 # when the last authenticated command was sent (monotonic)

    # ---- receiving ----------------------------------------------------------------------------------------

    def observe(self, m: can.Message) -> FirmwareStatus | FirmwareAuth | None:
        """A received frame: FW_AUTH resynchronises the freshness; returns what it decoded (None: another)."""
        if m.is_error_frame or len(m.data) != 8:
            return None
        if m.arbitration_id == self._auth_id:
            a = decode_auth(self.db, m)
            self.auth = a
            self.freshness.observe(a.boot_nonce, a.freshness)
            self._check_key_kind(a)
            return a
        if m.arbitration_id == self._status_id:
            self.last_status = decode_status(self.db, m)
            return self.last_status
        return None

    def _check_key_kind(self, a: FirmwareAuth) -> None:
        if self.key is None or self._key_warned or a.test_key == self.key.is_test:
            return
        self._key_warned = True
        if a.test_key:
            self._warn("note: this firmware carries the published test key (FW_AUTH.TestKey) but the host uses "
                       f"{self.key.source}: its commands will be refused (AuthFailed); a simulated robot takes "
                       "--test-key")
        else:
            self._warn("warning: the host uses the published test key but this firmware carries a robot key "
                       "(FW_AUTH.TestKey = 0): its commands will be refused (AuthFailed); give the robot's "
                       "--key-file")

    def _frames(self, timeout_s: float, after: float | None):
        """Yields each FW_STATUS / FW_AUTH received within timeout_s (after `after`, a python-can timestamp)."""
        deadline = time.monotonic() + timeout_s
        while (left := deadline - time.monotonic()) > 0:
            m = self.bus.recv(timeout=left)
            if m is None:
                continue
            got = self.observe(m)
            if got is None or (after is not None and m.timestamp < after):
                continue
            yield got

    def drain(self) -> None:
        """Hears every frame already received (FW_AUTH, FW_STATUS), without waiting."""
        while (m := self.bus.recv(timeout=0)) is not None:
            self.observe(m)

    def wait_status(self, timeout_s: float, after: float | None = None) -> FirmwareStatus | None:
        """The next FW_STATUS (received after `after`, a python-can timestamp), or None on timeout; the
        FW_AUTH frames on the way are heard."""
        return next((f for f in self._frames(timeout_s, after) if isinstance(f, FirmwareStatus)), None)

    def wait_auth(self, timeout_s: float, after: float | None = None) -> FirmwareAuth | None:
        """The next FW_AUTH (after `after`), or None on timeout."""
        return next((f for f in self._frames(timeout_s, after) if isinstance(f, FirmwareAuth)), None)

    def synchronise(self, timeout_s: float = 1.0) -> FirmwareAuth:
        """Waits for a FW_AUTH (the firmware's boot nonce and last counter) unless one was heard; a status
        request prompts the firmware if it says nothing for 2.5 of its periods. HostCommandError if none."""
        if self.freshness.nonce is not None and self.auth is not None:
            return self.auth
        period_s = dbc_mod.timing(self.db, self.db.get_message_by_name("FW_AUTH")).cycle_time_ms / 1000.0
        first = min(timeout_s, 2.5 * period_s * self.time_scale)
        a = self.wait_auth(first)
        if a is None:
            self.send("none")
            a = self.wait_auth(max(timeout_s - first, 0.0))
        if a is None:
            raise HostCommandError(f"no FW_AUTH from the firmware within {timeout_s:g} s: it announces its boot "
                                   "nonce there, without which no command can be authenticated (is it a firmware "
                                   "with authenticated commands, and on this bus?)")
        return a

    # ---- sending ------------------------------------------------------------------------------------------

    def _send(self, command: str, counter: int, **params: float) -> can.Message:
        msg = can.Message(arbitration_id=self._host_id, is_extended_id=False,
                          data=encode_host_cmd(self.db, command, counter, **params))
        if command in AUTHENTICATED:
            if self.key is None:
                raise HostCommandError(f"{command}: no key (an authenticated command)")
            if self.freshness.nonce is None:
                raise HostCommandError(f"{command}: no FW_AUTH heard yet, the firmware's boot nonce is unknown")
            fresh = self.freshness.next()
            auth = host_auth_frame(self.db, self.key.key, bytes(msg.data), self.freshness.nonce, fresh)
            self.bus.send(msg)
            self.bus.send(auth)  # right after its HOST_CMD: the firmware pairs them within 10 ms
            self.last_freshness = fresh
        else:
            self.bus.send(msg)
        return msg

    def send(self, command: str, k_low: float = 0.0, ts: float = 0.0, k_high: float = 0.0) -> can.Message:
        """Sends one command (after the status-request handshake if the counter is unknown), with its
        HOST_AUTH if it is an authenticated one (the freshness from the FW_AUTH heard so far)."""
        encode_host_cmd(self.db, command, 0, k_low, ts, k_high)  # refuse bad parameters before anything is sent
        if command in AUTHENTICATED and self.key is None:
            raise HostCommandError(f"{command} is an authenticated command: give the robot's --key-file "
                                   "(or --test-key for a simulated robot)")
        if self._counter is None:
            self._send("none", 0)
            self._counter = 1
        msg = self._send(command, self._counter, k_low=k_low, ts=ts, k_high=k_high)
        self._counter = (self._counter + 1) % COUNTER_MODULO
        return msg

    def _answer(self, command: str, t_sent: float, rejected_before: int, timeout_s: float,
                result_before: str | None = None) -> FirmwareStatus | None:
        """The firmware's answer to the command just sent. Abort, None: the first FW_STATUS that shows it (a
        refusal, or the state it leads to), else the last FW_STATUS seen within timeout_s. An authenticated
        command: a FW_STATUS with an authentication refusal, a Start's or ResetFaults' FW_STATUS that shows
        its state, or the FW_STATUS of the cycle whose FW_AUTH shows the command handled (its counter
        accepted, one more refusal counted, a lockout); None if the firmware showed none within timeout_s.
        FW_STATUS is periodic too and its CmdResult stays the last command's: a refusal that was already shown
        before this command was sent (result_before) is not taken for this command's answer."""
        last = None
        for f in self._frames(timeout_s, t_sent):
            if isinstance(f, FirmwareStatus):
                last = f
                if command in AUTHENTICATED and f.cmd_result != result_before and \
                        (f.cmd_result in AUTH_RESULTS or f.cmd_result == "TooFast"):
                    return f
                if command not in AUTHENTICATED and answered(command, f):
                    return f
                if command in ("start", "reset") and f.cmd_result == "Accepted" and answered(command, f):
                    return f
            elif command in AUTHENTICATED and last is not None:
                handled = (self.last_freshness is not None and f.freshness >= self.last_freshness) or \
                    f.auth_rejected > rejected_before or f.locked_out
                shows = f.armed if command == "arm" else answered(command, last)
                if handled and (last.cmd_result != "Accepted" or shows):
                    return last
        return None if command in AUTHENTICATED else last

    def command(self, command: str, timeout_s: float = 1.0, **params: float) -> FirmwareStatus | None:
        """Sends one command as it is (an authenticated one with its HOST_AUTH, after a FW_AUTH was heard)
        and returns the firmware's answer (see _answer)."""
        if command in AUTHENTICATED:
            self.drain()  # the latest FW_AUTH (another host's command may have moved the counter on)
            self.synchronise(timeout_s)
            # The firmware refuses a command sooner than its minimum interval after the last (TooFast).
            wait = self.sent_monotonic + self.min_interval_s * self.time_scale * 1.05 - time.monotonic()
            if wait > 0:
                time.sleep(wait)
        else:
            self.drain()
        rejected_before = self.auth.auth_rejected if self.auth is not None else 0
        result_before = self.last_status.cmd_result if self.last_status is not None else None
        self.answered_command = command
        t_sent = time.time()
        self.send(command, **params)
        if command in AUTHENTICATED:
            self.sent_monotonic = time.monotonic()
        return self._answer(command, t_sent, rejected_before, timeout_s, result_before)

    def request(self, command: str, timeout_s: float = 1.0, **params: float) -> FirmwareStatus | None:
        """As an operator: a start is Arm, its answer, the minimum interval, then Start; a reset is Arm then
        ResetFaults; anything else is sent alone. Returns the firmware's answer to the last command sent (an
        Arm's refusal ends it there), None if the firmware said nothing within timeout_s."""
        if command not in ("start", "reset"):
            return self.command(command, timeout_s, **params)
        encode_host_cmd(self.db, command, 0, **params)  # refuse bad parameters before the Arm
        armed = self.command("arm", timeout_s)
        if armed is None or armed.cmd_result != "Accepted" or not (self.auth and self.auth.armed):
            return armed
        return self.command(command, timeout_s, **params)  # the minimum interval after the Arm waited out


def answered(command: str, st: FirmwareStatus) -> bool:
    """Whether a FW_STATUS is the firmware's answer to `command` (not an earlier periodic one). An Abort is
    always applied: its answer is the Fault state, whatever the CmdResult left by an earlier command."""
    if command == "abort":
        return st.state == "Fault"
    if st.cmd_result != "Accepted":
        return True
    return {"start": st.state in ("Running", "Hold", "Done"), "abort": st.state == "Fault",
            "reset": st.state == "Idle", "none": True, "arm": True}[command]
