"""The user's side of a HIL scenario: python-can on the bus (the host's HOST_CMD and HOST_AUTH, the firmware's
FW_STATUS and FW_AUTH) and LCM for the twin's session state.

Arming without moving the START (issue 20): the host arms the firmware as soon as it hears its FW_AUTH and
an Idle FW_STATUS, i.e. while the twin settles (t < 0: the firmware steps on the twin's SYNCs), and sends
the START, with its HOST_AUTH, when the twin reports waiting_start, as before. The twin's t = 0 is set by
the START it sees (lockstep: the SYNC after it and the guard; real time: the SYNC after it), so the Arm
before it shifts nothing; the firmware's rule that the START comes at least HOST_CMD's minimum interval
(100 ms) after the Arm holds since the settling lasts longer (0.5 s and more in the suite; in real time
the host also waits out interval x time scale on the wall clock while the twin holds at t = 0). An arming
that lapses during a settling longer than its 10 s window is renewed. The HIL uses the published test key
(trunk-fw's --test-key) and says so.
"""
from __future__ import annotations

from pathlib import Path

import can
import lcm
from trunk_can_protocol import dbc as dbc_mod

import time

from .. import build_tree
from ..bus.host_command import HostCommander, decode_status
from ..keys import published_test_key
from .lcm_link import STATE_CHANNEL, STATUS_CHANNEL, import_types, twin_state_t_s
from .progress import say

_DB = None


def session_db():
    """The DBC, parsed once per session (parsing is slow under the VM's software emulation)."""
    global _DB
    if _DB is None:
        _DB = dbc_mod.load_db()
    return _DB


class HostScript:
    """Sends the START when the twin reports waiting_start, then follows the run."""

    def __init__(self, iface: str, build: Path, want_t: bool, time_scale: float = 1.0):
        types = import_types(build_tree.lcm_python_dir(build))
        self.db = session_db()
        ids = [self.db.get_message_by_name(n).frame_id for n in ("FW_STATUS", "FW_AUTH", "HB_FW", "EMCY_FW")]
        self._fw_status_id = self.db.get_message_by_name("FW_STATUS").frame_id
        self.bus = can.Bus(interface="socketcan", channel=iface,
                           can_filters=[{"can_id": i, "can_mask": 0x7FF} for i in ids])
        # A fresh firmware: counter 0 is in sequence. The published test key: a simulated robot.
        self.commander = HostCommander(self.bus, self.db, counter=0, key=published_test_key(), time_scale=time_scale,
                                       warn=lambda line: say(f"host: {line}"))
        self.time_scale = time_scale
        self.arm_sent_unix_s: float | None = None  # the last Arm sent (python-can's clock)
        self.arm_sent_mono: float | None = None
        self.lc = lcm.LCM()
        self.status_cls = types.lcmt_hil_status
        self.status_seen: list = []  # every TRUNK_HIL_STATUS, in order
        self.twin_t_s = None
        self._subs = {STATUS_CHANNEL: [self.lc.subscribe(STATUS_CHANNEL, self._on_status)]}
        if want_t:
            self._subs[STATE_CHANNEL] = [self.lc.subscribe(STATE_CHANNEL, self._on_state)]
        self.fw_status_log: list[dict] = []

    @property
    def latest_status(self):
        """The latest TRUNK_HIL_STATUS."""
        return self.status_seen[-1] if self.status_seen else None

    def _on_status(self, channel, data):
        self.status_seen.append(self.status_cls.decode(data))

    def _on_state(self, channel, data):
        self.twin_t_s = twin_state_t_s(data)

    def pump(self, timeout_ms: int = 10) -> None:
        self.lc.handle_timeout(timeout_ms)
        while self.lc.handle_timeout(0) > 0:
            pass

    def read_fw_frames(self) -> None:
        while (m := self.bus.recv(timeout=0)) is not None:
            self.commander.observe(m)  # FW_AUTH: the freshness; FW_STATUS: the firmware's state
            if m.arbitration_id == self._fw_status_id and len(m.data) == 8:
                self.fw_status_log.append(decode_status(self.db, m).__dict__)

    @property
    def armed(self) -> bool:
        """The firmware's FW_AUTH, heard after our last Arm, says armed."""
        a = self.commander.auth
        return a is not None and self.arm_sent_unix_s is not None and a.t_s > self.arm_sent_unix_s and a.armed

    def arm_if_ready(self) -> None:
        """Sends the Arm (with its HOST_AUTH) once the firmware's FW_AUTH and an Idle FW_STATUS are heard, again
        if the arming lapsed (FW_AUTH.Armed back to 0 without a START); never blocks."""
        c = self.commander
        a, st = c.auth, c.last_status
        if a is None or st is None or st.state != "Idle":
            return
        if self.arm_sent_unix_s is not None:
            answered = a.t_s > self.arm_sent_unix_s and st.t_s > self.arm_sent_unix_s
            if not answered or a.armed:
                return  # its answer still to come, or armed
        if time.monotonic() < c.sent_monotonic + c.min_interval_s * self.time_scale * 1.05:
            return
        self.arm_sent_unix_s = time.time()
        c.send("arm")
        self.arm_sent_mono = c.sent_monotonic = time.monotonic()
        say(f"host: ARM sent over CAN (the published test key: a simulated robot), freshness {c.last_freshness}")

    def start_ready(self) -> bool:
        """Armed, and the firmware's minimum interval since the Arm passed (times the real-time scale)."""
        return self.armed and time.monotonic() >= (self.arm_sent_mono or 0.0) + \
            self.commander.min_interval_s * self.time_scale * 1.05

    def send_start(self, start: dict) -> float:
        """The START (+ HOST_AUTH) now; returns when it was sent (unix s)."""
        t = time.time()
        self.commander.send("start", k_low=start["k_low"], ts=start["ts"], k_high=start["k_high"])
        self.commander.sent_monotonic = time.monotonic()
        return t

    def close(self) -> None:
        self.bus.shutdown()
        # The subscriptions hold bound methods of self: without this the LCM socket outlives the scenario,
        # unread, its buffer filling with the next scenario's states.
        for channel in (STATUS_CHANNEL, STATE_CHANNEL):
            for sub in self._subs.pop(channel, []):
                self.lc.unsubscribe(sub)
        self.lc = None
