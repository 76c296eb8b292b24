"""A scripted stand-in for trunk-fw on python-can's `virtual` bus, for the host tools' tests where the real
firmware cannot run (it needs SocketCAN: only the HIL suite's micro-VM has it on this kernel). It follows
the rules of can_protocol/README.md ("Authenticated commands and arming"): the E2E receiver, the minimum
interval (Arm shares it), HOST_AUTH after Arm/Start/ResetFaults (freshness above the last accepted under
its boot nonce, the MAC with its key), arming for one command within a window, a lockout after three
failures, FW_STATUS then FW_AUTH after each command and every 100 ms. The real firmware's behaviour is the
HIL suite's (test_hil.py)."""
from __future__ import annotations

import os
import threading
import time

import can

from trunk_can_protocol import dbc as dbc_mod, secoc
from trunk_can_protocol.e2e import E2EStatus, Receiver
from trunk_tools.bus.host_command import encode_host_cmd

DB = dbc_mod.load_db()
HOST_CMD = DB.get_message_by_name("HOST_CMD")
HOST_AUTH = DB.get_message_by_name("HOST_AUTH")
FW_STATUS = DB.get_message_by_name("FW_STATUS")
FW_AUTH = DB.get_message_by_name("FW_AUTH")
NAMES = {1: "start", 2: "abort", 3: "reset", 4: "arm", 0: "none"}


class FakeFirmware(threading.Thread):
    """`last_counter` presets the E2E receiver as if another tool had sent before; `key` is the firmware's
    (default the test key); `min_interval_s` the DBC's 100 ms unless told; `arm_window_s` 10 s."""

    def __init__(self, chan: str, last_counter: int | None = None, key: bytes = secoc.TEST_KEY,
                 min_interval_s: float = 0.1, arm_window_s: float = 10.0, auth_period_s: float = 0.1,
                 nonce: int | None = None):
        super().__init__(daemon=True)
        self.bus = can.Bus(interface="virtual", channel=chan)
        cfg = dbc_mod.e2e_config(DB, HOST_CMD)
        self.rx = Receiver(cfg.data_id, HOST_CMD.length, cfg.max_delta)
        if last_counter is not None:
            self.rx.check(encode_host_cmd(DB, "none", last_counter))
        self.key, self.min_interval_s, self.arm_window_s, self.auth_period_s = key, min_interval_s, arm_window_s, auth_period_s
        self.nonce = int.from_bytes(os.urandom(4), "big") if nonce is None else nonce
        self.fresh = 0
        self.state, self.result, self.rejected = "Idle", "Accepted", 0
        self.armed_for: str | None = None  # "start" or "reset"
        self.armed_at = 0.0
        self.auth_rejected, self.failures_in_row, self.locked_until = 0, 0, 0.0
        self.pending: tuple[str, bytes, dict] | None = None
        self.last_cmd_t: float | None = None
        self.verdicts: list[E2EStatus] = []
        self.applied: list[str] = []  # the commands applied (after every check)
        self.stop = threading.Event()

    # ---- frames out ----
    def status(self) -> None:
        data = FW_STATUS.encode({"State": self.state, "CmdResult": self.result, "FaultFlags": 0,
                                 "RxRejected": self.rejected, "RxUnknown": 0, "StatusCounter": 0})
        self.bus.send(can.Message(arbitration_id=FW_STATUS.frame_id, is_extended_id=False, data=data))

    def auth(self) -> None:
        data = FW_AUTH.encode({"BootNonce": self.nonce, "Freshness": self.fresh, "Armed": int(self.armed_for is not None),
                               "LockedOut": int(time.monotonic() < self.locked_until),
                               "TestKey": int(self.key == secoc.TEST_KEY), "AuthRejected": min(self.auth_rejected, 31)})
        self.bus.send(can.Message(arbitration_id=FW_AUTH.frame_id, is_extended_id=False, data=data))

    def answer(self) -> None:
        self.status()
        self.auth()

    # ---- frames in ----
    def refuse(self, result: str, failure: bool = False) -> None:
        self.result = result
        if result.startswith("Auth"):
            self.auth_rejected += 1
        if failure:
            self.failures_in_row += 1
            if self.failures_in_row >= 3:
                self.locked_until, self.failures_in_row = time.monotonic() + 1.0, 0

    def on_host_cmd(self, m: can.Message) -> None:
        if self.pending is not None:  # another command before the HOST_AUTH
            self.pending = None
            self.refuse("AuthMissing")
        verdict = self.rx.check(m.data)
        self.verdicts.append(verdict)
        if not verdict.accepted:
            self.rejected += 1
            return
        d = HOST_CMD.decode(m.data, decode_choices=False)
        cmd = NAMES.get(d["Command"], "unknown")
        now = m.timestamp  # when it was sent: a thread that runs late under load must not call a command too fast
        if cmd in ("start", "reset", "arm"):
            if self.last_cmd_t is not None and now - self.last_cmd_t < self.min_interval_s:
                self.result = "TooFast"
                self.answer()
                return
            self.last_cmd_t = now
            self.pending = (cmd, bytes(m.data), d)
            return  # its HOST_AUTH decides
        if cmd == "abort":
            self.state, self.result, self.armed_for = "Fault", "Accepted", None
            self.applied.append("abort")
        self.answer()

    def on_host_auth(self, m: can.Message) -> None:
        pending, self.pending = self.pending, None
        if pending is None:
            self.refuse("AuthMissing")
            return self.answer()
        cmd, raw, d = pending
        fresh = int.from_bytes(bytes(m.data[:3]), "little")
        if time.monotonic() < self.locked_until:
            self.refuse("AuthLockedOut")
            return self.answer()
        if fresh <= self.fresh:
            self.refuse("AuthStale", failure=True)
            return self.answer()
        if bytes(m.data) != secoc.host_auth_payload(self.key, raw, self.nonce, fresh):
            self.refuse("AuthFailed", failure=True)
            return self.answer()
        self.fresh, self.failures_in_row = fresh, 0
        if self.armed_for is not None and time.monotonic() - self.armed_at > self.arm_window_s:
            self.armed_for = None
        if cmd == "arm":
            target = "start" if self.state == "Idle" else "reset" if self.state in ("Fault", "Done") else None
            self.result = "Accepted" if target else "WrongState"
            if target:
                self.armed_for, self.armed_at = target, time.monotonic()
                self.applied.append("arm")
        elif self.armed_for != cmd:
            self.result = "NotArmed"
        else:
            self.armed_for = None
            if cmd == "start":
                ok = 0.01 <= d["Ts"] <= 60.0
                self.result = "Accepted" if ok else "TsOutOfRange"
                if ok:
                    self.state = "Running"
                    self.applied.append("start")
            else:
                self.state, self.result = "Idle", "Accepted"
                self.applied.append("reset")
        self.answer()

    def run(self) -> None:
        next_auth = 0.0
        while not self.stop.is_set():
            if time.monotonic() >= next_auth and self.auth_period_s > 0:
                self.answer()
                next_auth = time.monotonic() + self.auth_period_s
            m = self.bus.recv(timeout=0.01)
            if m is None:
                continue
            if m.arbitration_id == HOST_CMD.frame_id:
                self.on_host_cmd(m)
            elif m.arbitration_id == HOST_AUTH.frame_id:
                self.on_host_auth(m)

    def close(self) -> None:
        self.stop.set()
        self.join(2)
        self.bus.shutdown()
