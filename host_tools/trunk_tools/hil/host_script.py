"""The user's side of a HIL scenario: python-can on the bus (the host's HOST_CMD, the firmware's FW_STATUS)
and LCM for the twin's session state."""
from __future__ import annotations

from pathlib import Path

import can
import lcm
from trunk_can_protocol import dbc as dbc_mod

from .. import build_tree
from ..bus.host_command import HostCommander, decode_status
from .lcm_link import STATE_CHANNEL, STATUS_CHANNEL, import_types, twin_state_t_s

_DB = None


def session_db():
    """The DBC, parsed once per session (parsing is slow under the VM's software emulation)."""
    global _DB
    if _DB is None:
        _DB = dbc_mod.load_db()
    return _DB


class HostScript:
    """Sends the START when the twin reports waiting_start, then follows the run."""

    def __init__(self, iface: str, build: Path, want_t: bool):
        types = import_types(build_tree.lcm_python_dir(build))
        self.db = session_db()
        ids = [self.db.get_message_by_name(n).frame_id for n in ("FW_STATUS", "HB_FW", "EMCY_FW")]
        self._fw_status_id = self.db.get_message_by_name("FW_STATUS").frame_id
        self.bus = can.Bus(interface="socketcan", channel=iface,
                           can_filters=[{"can_id": i, "can_mask": 0x7FF} for i in ids])
        self.commander = HostCommander(self.bus, self.db, counter=0)  # a fresh firmware: counter 0 is in sequence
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
            if m.arbitration_id == self._fw_status_id and len(m.data) == 8:
                self.fw_status_log.append(decode_status(self.db, m).__dict__)

    def close(self) -> None:
        self.bus.shutdown()
        # The subscriptions hold bound methods of self: without this the LCM socket outlives the scenario,
        # unread, its buffer filling with the next scenario's states.
        for channel in (STATUS_CHANNEL, STATE_CHANNEL):
            for sub in self._subs.pop(channel, []):
                self.lc.unsubscribe(sub)
        self.lc = None
