"""The bus protocol as Python sees it: the DBC loaded with cantools, plus the project's attributes.

The DBC (can_protocol/trunk.dbc) is the single source of truth. This module reads it and interprets the
attributes the rest of the tools need in one place (cycle/send type/minimum interval, E2E parameters,
bitrate), applying the DBC's own attribute defaults (BA_DEF_DEF_) where a message does not set a value.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import cantools
from cantools.database.can import Database, Message

from . import DBC_PATH


class DbcError(Exception):
    """The DBC is missing, unreadable or does not follow the project's conventions."""


def load_db(path: str | Path | None = None) -> Database:
    """Load the DBC (default: the repository's can_protocol/trunk.dbc).

    Raises DbcError with a one-line message naming the file if it is missing or cannot be parsed.
    """
    p = Path(path) if path is not None else DBC_PATH
    if not p.is_file():
        raise DbcError(f"DBC file not found: {p}")
    try:
        db = cantools.database.load_file(str(p), database_format="dbc", strict=True)
    except Exception as exc:  # cantools raises several types (ParseError, UnsupportedDatabaseFormatError, ...)
        first_line = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
        raise DbcError(f"cannot parse DBC {p}: {first_line}") from exc
    if not isinstance(db, Database):
        raise DbcError(f"{p} is not a CAN database")
    return db


def _attribute(db: Database, msg: Message | None, name: str):
    """Value of a message (msg) or database (msg=None) attribute, falling back to the DBC default."""
    owner = msg.dbc if msg is not None else db.dbc
    if owner is not None and name in owner.attributes:
        return owner.attributes[name].value
    definition = db.dbc.attribute_definitions.get(name) if db.dbc is not None else None
    if definition is None:
        return None
    default = definition.default_value
    if definition.type_name == "ENUM" and isinstance(default, str):
        return definition.choices.index(default)
    return default


def bitrate_bps(db: Database) -> int:
    """The bus bitrate from the DBC's Baudrate attribute."""
    value = _attribute(db, None, "Baudrate")
    if value is None:
        raise DbcError("DBC has no Baudrate attribute")
    rate = int(value)
    if rate <= 0:
        raise DbcError(f"DBC Baudrate must be positive, got {rate}")
    return rate


@dataclass(frozen=True)
class Timing:
    send_type: str          # "Cyclic" or "Event"
    cycle_time_ms: int      # GenMsgCycleTime (0 for event frames)
    min_interval_ms: int    # GenMsgDelayTime: minimum distance between two event frames (0 for cyclic)

    @property
    def worst_case_period_ms(self) -> int:
        """The shortest time between two frames: the cycle time, or the minimum interval of event frames."""
        return self.cycle_time_ms if self.send_type == "Cyclic" else self.min_interval_ms


def timing(db: Database, msg: Message) -> Timing:
    """Send type and timing of a message; DbcError if the message has no usable period."""
    raw_type = _attribute(db, msg, "GenMsgSendType")
    choices = db.dbc.attribute_definitions["GenMsgSendType"].choices if db.dbc else ["Cyclic", "Event"]
    send_type = choices[int(raw_type)] if isinstance(raw_type, int) else str(raw_type)
    cycle = int(_attribute(db, msg, "GenMsgCycleTime") or 0)
    delay = int(_attribute(db, msg, "GenMsgDelayTime") or 0)
    if send_type == "Cyclic":
        if cycle <= 0:
            raise DbcError(f"{msg.name}: cyclic frame without a positive GenMsgCycleTime")
        return Timing("Cyclic", cycle, 0)
    if send_type == "Event":
        if delay <= 0:
            raise DbcError(f"{msg.name}: event frame without a positive GenMsgDelayTime (minimum interval)")
        return Timing("Event", 0, delay)
    raise DbcError(f"{msg.name}: unsupported GenMsgSendType {send_type!r}")


@dataclass(frozen=True)
class E2EConfig:
    data_id: int        # 0: frame not protected
    max_delta: int      # E2EMaxDeltaCounter; 0 when not protected

    @property
    def protected(self) -> bool:
        return self.data_id != 0


# The E2E layout every protected frame must have (see can_protocol/e2e/e2e.hpp).
E2E_CRC_SIGNAL = "Crc"
E2E_COUNTER_SIGNAL = "AliveCounter"


def e2e_config(db: Database, msg: Message) -> E2EConfig:
    """E2E parameters of a message; checks that protected frames have the Crc / AliveCounter layout."""
    data_id = int(_attribute(db, msg, "E2EDataId") or 0)
    if data_id == 0:
        return E2EConfig(0, 0)
    max_delta = int(_attribute(db, msg, "E2EMaxDeltaCounter") or 0)
    if not 1 <= max_delta <= 14:
        raise DbcError(f"{msg.name}: E2EMaxDeltaCounter must be 1..14, got {max_delta}")
    if not 0 < data_id <= 0xFFFF:
        raise DbcError(f"{msg.name}: E2EDataId must be 1..65535, got {data_id}")
    names = {s.name: s for s in msg.signals}
    crc = names.get(E2E_CRC_SIGNAL)
    counter = names.get(E2E_COUNTER_SIGNAL)
    layout_ok = (
        crc is not None and crc.start == 0 and crc.length == 8 and crc.byte_order == "little_endian"
        and not crc.is_signed and counter is not None and counter.start == 8 and counter.length == 4
        and counter.byte_order == "little_endian" and not counter.is_signed and msg.length >= 2
    )
    if not layout_ok:
        raise DbcError(
            f"{msg.name}: E2E frame needs signals {E2E_CRC_SIGNAL} at bits 0..7 and "
            f"{E2E_COUNTER_SIGNAL} at bits 8..11 (unsigned, Intel) and a DLC of at least 2")
    return E2EConfig(data_id, max_delta)
