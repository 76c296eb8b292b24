"""Decoding bus frames with the DBC: message name, signal values with units and value names, and the E2E
status of each protected stream (CRC and alive counter, checked as the receiver on the bus would)."""
from __future__ import annotations

from dataclasses import dataclass, field

import cantools

from trunk_can_protocol import dbc as dbc_mod
from trunk_can_protocol.e2e import E2EStatus, Receiver


@dataclass
class Decoded:
    can_id: int
    data: bytes
    name: str | None = None                # None: the id is not in the DBC
    signals: dict[str, object] = field(default_factory=dict)   # values (value names as strings)
    raw: dict[str, float] = field(default_factory=dict)        # numeric values
    units: dict[str, str] = field(default_factory=dict)
    e2e: E2EStatus | None = None           # None: not a protected frame
    error: str | None = None               # wrong DLC or undecodable

    @property
    def ok(self) -> bool:
        return self.name is not None and self.error is None and (self.e2e is None or self.e2e.accepted)

    def as_dict(self) -> dict:
        return {"id": self.can_id, "name": self.name, "data": self.data.hex(), "signals": self.signals,
                "units": self.units, "e2e": self.e2e.name if self.e2e is not None else None, "error": self.error}


class FrameDecoder:
    """Stateful (E2E counters per stream): feed it the frames of one bus in order."""

    def __init__(self, db: cantools.database.can.Database | None = None):
        self.db = db if db is not None else dbc_mod.load_db()
        self._receivers: dict[int, Receiver] = {}
        for msg in self.db.messages:
            cfg = dbc_mod.e2e_config(self.db, msg)
            if cfg.protected:
                self._receivers[msg.frame_id] = Receiver(cfg.data_id, msg.length, cfg.max_delta)

    def decode(self, can_id: int, data: bytes | bytearray) -> Decoded:
        data = bytes(data)
        out = Decoded(can_id, data)
        try:
            msg = self.db.get_message_by_frame_id(can_id)
        except KeyError:
            return out
        out.name = msg.name
        if len(data) != msg.length:
            out.error = f"DLC {len(data)}, the DBC says {msg.length}"
            return out
        receiver = self._receivers.get(can_id)
        if receiver is not None:
            out.e2e = receiver.check(data)
        try:
            named = msg.decode(data, decode_choices=True, scaling=True)
            raw = msg.decode(data, decode_choices=False, scaling=True)
        except Exception as e:  # cantools raises several types for undecodable data
            out.error = f"undecodable: {e}"
            return out
        for s in msg.signals:
            v = named[s.name]
            out.signals[s.name] = str(v) if not isinstance(v, (int, float)) else v
            out.raw[s.name] = float(raw[s.name])
            if s.unit:
                out.units[s.name] = s.unit
        return out


def format_value(value: object, raw: float, unit: str | None) -> str:
    if isinstance(value, str):
        return f"{value}({raw:g})"
    text = f"{value:g}" if isinstance(value, float) else str(value)
    return f"{text} {unit}" if unit else text


def format_decoded(d: Decoded, t_s: float | None = None) -> str:
    """One line, candump-like with meaning: time, id, name, signals, E2E status."""
    head = f"{t_s:12.6f}  " if t_s is not None else ""
    head += f"{d.can_id:03X}  [{len(d.data)}]  "
    if d.name is None:
        return head + f"{d.data.hex(' ').upper():<24}  (not in the DBC)"
    head += f"{d.name:<12}"
    if d.error:
        return head + f"  {d.data.hex(' ').upper()}  ERROR {d.error}"
    parts = [f"{k}={format_value(v, d.raw[k], d.units.get(k))}" for k, v in d.signals.items()]
    tail = f"  [E2E {d.e2e.name}]" if d.e2e is not None else ""
    return head + "  " + " ".join(parts) + tail
