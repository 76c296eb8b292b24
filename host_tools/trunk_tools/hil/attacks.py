"""Attacks on the authenticated commands, played on a HIL bus while the twin settles (issue 20): each is
refused with its CmdResult and the firmware stays Idle; the operator's run that follows is SIL's, bit for bit;
after the run, the operator's own Arm and Start of this boot replayed are stale.

The attacker sends on the host's bus and continues the host's HOST_CMD alive counter (the worst case: E2E
lets its frames through to the authentication). A step's answer is the firmware's first FW_STATUS after the
FW_AUTH that shows the step handled (one more refusal counted, or its counter accepted): FW_STATUS goes out
in the cycle a command is decided, FW_AUTH after it in the same cycle.

ATTACKS, in the order played (the failures never three in a row, which would lock the operator out for 1 s):
  no-arm             a Start signed with the right key and a fresh counter, no Arm       -> NotArmed
  no-auth            a Start with no HOST_AUTH (a script without the key)                 -> AuthMissing
  forged-mac         an Arm with a fresh counter and a made-up MAC                        -> AuthFailed
  wrong-key          an Arm signed with another key (a second host)                       -> AuthFailed
  arm-window         an Arm, then a Start after the arming lapsed (trunk-fw --arm-window-s) -> NotArmed
  replay-other-boot  an Arm signed under another boot's nonce (a recording of an earlier session) -> AuthFailed
After the run (the firmware in Hold): the operator's recorded Arm and Start again    -> AuthStale
"""
from __future__ import annotations

import time

import can
from trunk_can_protocol import secoc

from ..bus.host_command import encode_host_cmd, host_auth_frame

ATTACKS = (("no-arm", "NotArmed"), ("no-auth", "AuthMissing"), ("forged-mac", "AuthFailed"),
           ("wrong-key", "AuthFailed"), ("arm-window", "NotArmed"), ("replay-other-boot", "AuthFailed"))
REPLAY_SAME_BOOT = ("replay-same-boot", "AuthStale")
ANSWER_TIMEOUT_S = 20.0  # the VM's emulated lockstep: a cycle takes milliseconds, and the machine is shared
OTHER_KEY = bytes(b ^ 0x5A for b in secoc.TEST_KEY)


class RecordingBus:
    """The host's bus, every frame sent kept (the recording an attacker would replay)."""

    def __init__(self, bus: can.BusABC):
        self.bus = bus
        self.sent: list[can.Message] = []

    def send(self, msg: can.Message, timeout: float | None = None) -> None:
        self.sent.append(msg)
        self.bus.send(msg, timeout)

    def __getattr__(self, name):
        return getattr(self.bus, name)


class Attacker:
    """Plays ATTACKS one step at a time (step() never blocks for long); `results` has one entry per attack."""

    def __init__(self, host, start: dict):
        self.host = host
        self.c = host.commander
        self.start = start
        self.queue = list(ATTACKS)
        self.results: list[dict] = []
        self._waiting: dict | None = None  # the step sent, its answer to come
        self._arm_window_phase = 0

    @property
    def done(self) -> bool:
        return not self.queue and self._waiting is None

    # ---- frames ---------------------------------------------------------------------------------------------

    def _cmd(self, command: str, **params: float) -> can.Message:
        counter = self.c._counter if self.c._counter is not None else 0
        self.c._counter = (counter + 1) % 16
        return can.Message(arbitration_id=self.c._host_id, is_extended_id=False,
                           data=encode_host_cmd(self.c.db, command, counter, **params))

    def _signed(self, command: str, key: bytes, nonce: int, forge: bool = False, **params: float) -> None:
        msg = self._cmd(command, **params)
        fresh = self.c.auth.freshness + 1
        tag = host_auth_frame(self.c.db, key, bytes(msg.data), nonce, fresh)
        if forge:
            tag = can.Message(arbitration_id=tag.arbitration_id, is_extended_id=False,
                              data=bytes(tag.data[:3]) + bytes(b ^ 0xA5 for b in tag.data[3:]))
        self.c.bus.send(msg)
        self.c.bus.send(tag)

    # ---- the state machine ------------------------------------------------------------------------------------

    def step(self) -> None:
        a, st = self.c.auth, self.c.last_status
        if a is None or st is None:
            return
        if self._waiting is not None:
            self._check_answer()
            return
        if not self.queue or st.state != "Idle":
            return
        name, expected = self.queue[0]
        nonce = a.boot_nonce
        start = dict(k_low=self.start["k_low"], ts=self.start["ts"], k_high=self.start["k_high"])
        if name == "no-arm":
            self._signed("start", secoc.TEST_KEY, nonce, **start)
        elif name == "no-auth":
            self.c.bus.send(self._cmd("start", **start))
        elif name == "forged-mac":
            self._signed("arm", secoc.TEST_KEY, nonce, forge=True)
        elif name == "wrong-key":
            self._signed("arm", OTHER_KEY, nonce)
        elif name == "arm-window":
            if self._arm_window_phase == 0:  # a good Arm: accepted, then let it lapse
                self._signed("arm", secoc.TEST_KEY, nonce)
                self._arm_window_phase = 1
                self._waiting = {"name": name, "expected": "Accepted", "t": time.time(), "a": a, "phase": "arm"}
                return
            self._signed("start", secoc.TEST_KEY, nonce, **start)
        elif name == "replay-other-boot":
            self._signed("arm", secoc.TEST_KEY, nonce ^ 0x9E3779B9)
        self.queue.pop(0)
        self._waiting = {"name": name, "expected": expected, "t": time.time(), "a": a}

    def _check_answer(self) -> None:
        w = self._waiting
        a, st = self.c.auth, self.c.last_status
        if w.get("phase") == "lapse":  # the arm-window attack: wait until FW_AUTH says the arming lapsed
            if a.t_s > w["t"] and not a.armed:
                self._waiting = None
            elif time.time() - w["t"] > ANSWER_TIMEOUT_S:
                self._finish(w, "arming never lapsed", a)
            return
        handled = a.t_s > w["t"] and (a.auth_rejected > w["a"].auth_rejected or a.freshness > w["a"].freshness)
        if handled and st is not None and st.t_s > w["t"]:
            if w.get("phase") == "arm":
                if st.cmd_result != "Accepted":
                    self.queue.pop(0)
                    self._finish(w, f"the arm-window attack's own Arm: {st.cmd_result}", a)
                else:
                    self._waiting = {**w, "phase": "lapse", "t": time.time()}
                return
            self._finish(w, st.cmd_result, a, st.state)
        elif time.time() - w["t"] > ANSWER_TIMEOUT_S:
            self._finish(w, "no answer", a)

    def _finish(self, w: dict, result: str, a, state: str | None = None) -> None:
        self.results.append({"attack": w["name"], "expected": w["expected"], "result": result, "state": state,
                             "armed": a.armed})
        self._waiting = None


def operator_frames(commander, since: int) -> list[can.Message]:
    """The operator's last Arm and the Start after it, each with its HOST_AUTH, from the recording bus."""
    sent = commander.bus.sent[since:]
    commands = [(i, commander.db.decode_message("HOST_CMD", bytes(m.data), decode_choices=True)["Command"])
                for i, m in enumerate(sent) if m.arbitration_id == commander._host_id]
    starts = [i for i, c in commands if str(c) == "Start"]
    if not starts:
        return []
    arms = [i for i, c in commands if str(c) == "Arm" and i < starts[-1]]
    picked = ([arms[-1]] if arms else []) + [starts[-1]]
    return [f for i in picked for f in sent[i:i + 2]]


def replay_same_boot(host, operator_frames: list[can.Message], timeout_s: float = ANSWER_TIMEOUT_S) -> dict:
    """After the run: the operator's Arm, HOST_AUTH, Start, HOST_AUTH of this boot sent again, verbatim."""
    c = host.commander
    host.read_fw_frames()
    before = c.auth
    t = time.time()
    if not operator_frames:
        return {"attack": REPLAY_SAME_BOOT[0], "expected": REPLAY_SAME_BOOT[1], "result": "nothing recorded",
                "state": None, "armed": None}
    for m in operator_frames:
        c.bus.send(m)
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        host.read_fw_frames()
        a, st = c.auth, c.last_status
        if a is not None and a.t_s > t and a.auth_rejected > before.auth_rejected and st is not None and st.t_s > t:
            return {"attack": REPLAY_SAME_BOOT[0], "expected": REPLAY_SAME_BOOT[1], "result": st.cmd_result,
                    "state": st.state, "armed": a.armed}
        time.sleep(0.01)
    return {"attack": REPLAY_SAME_BOOT[0], "expected": REPLAY_SAME_BOOT[1], "result": "no answer", "state": None,
            "armed": None}
