"""End-to-end protection of the command frames, the Python mirror of can_protocol/e2e/e2e.hpp.

Layout (AUTOSAR E2E profile 1 style): byte 0 is a CRC-8 (SAE J1850: poly 0x1D, init 0xFF, xorout 0xFF,
no reflection) over [data id low byte, data id high byte, bytes 1..dlc-1]; the alive counter is the low
nibble of byte 1 (0..15, wraps). The receiver accepts a counter step of 1 (Ok) or 2..max_delta
(OkSomeLost), rejects a repeated counter and a step beyond max_delta (WrongSequence, on which it
resynchronises), and rejects a bad CRC or length without touching its state.

The CRC here is computed bit by bit (the C++ one uses a table), so the two are independent implementations.
"""
from __future__ import annotations

import enum
from collections.abc import Sequence

COUNTER_MODULO = 16
MAX_DLC = 8
MIN_DLC = 2  # CRC byte + counter byte


def crc8_sae_j1850(data: bytes | bytearray | Sequence[int]) -> int:
    crc = 0xFF
    for byte in data:
        if not 0 <= byte <= 0xFF:
            raise ValueError(f"not a byte: {byte}")
        crc ^= byte
        for _ in range(8):
            crc = ((crc << 1) ^ 0x1D) & 0xFF if crc & 0x80 else (crc << 1) & 0xFF
    return crc ^ 0xFF


def _check_data_id(data_id: int) -> None:
    if not 0 <= data_id <= 0xFFFF:
        raise ValueError(f"E2E data id must be 0..65535, got {data_id}")


def e2e_crc(data_id: int, payload: bytes | bytearray) -> int:
    """CRC over the data id (little endian) and payload[1:] (byte 0 is the CRC itself)."""
    _check_data_id(data_id)
    return crc8_sae_j1850(bytes([data_id & 0xFF, data_id >> 8]) + bytes(payload[1:]))


def protect(data_id: int, payload: bytes | bytearray, counter: int) -> bytes:
    """Return payload with the counter in the low nibble of byte 1 (counter taken mod 16) and the CRC in byte 0."""
    if not MIN_DLC <= len(payload) <= MAX_DLC:
        raise ValueError(f"E2E payload must be {MIN_DLC}..{MAX_DLC} bytes, got {len(payload)}")
    if counter < 0:
        raise ValueError(f"alive counter must be non-negative, got {counter}")
    out = bytearray(payload)
    out[1] = (out[1] & 0xF0) | (counter % COUNTER_MODULO)
    out[0] = e2e_crc(data_id, out)
    return bytes(out)


def counter_of(payload: bytes | bytearray) -> int:
    return payload[1] & 0x0F


class E2EStatus(enum.IntEnum):
    """Same names and values as trunk::can::E2EStatus."""
    Ok = 0
    OkSomeLost = 1
    Repeated = 2
    WrongSequence = 3
    BadCrc = 4
    WrongLength = 5
    Initial = 6

    @property
    def accepted(self) -> bool:
        return self in (E2EStatus.Ok, E2EStatus.OkSomeLost, E2EStatus.Initial)


class Receiver:
    """Checks one E2E-protected frame stream (one data id)."""

    def __init__(self, data_id: int, dlc: int, max_delta: int):
        _check_data_id(data_id)
        if not MIN_DLC <= dlc <= MAX_DLC:
            raise ValueError(f"E2E frame length must be {MIN_DLC}..{MAX_DLC}, got {dlc}")
        if not 1 <= max_delta <= COUNTER_MODULO - 2:
            raise ValueError(f"max delta must be 1..{COUNTER_MODULO - 2}, got {max_delta}")
        self.data_id = data_id
        self.dlc = dlc
        self.max_delta = max_delta
        self._last: int | None = None

    def reset(self) -> None:
        self._last = None

    def check(self, payload: bytes | bytearray) -> E2EStatus:
        if len(payload) != self.dlc:
            return E2EStatus.WrongLength
        if e2e_crc(self.data_id, payload) != payload[0]:
            return E2EStatus.BadCrc
        counter = counter_of(payload)
        if self._last is None:
            self._last = counter
            return E2EStatus.Initial
        delta = (counter - self._last) % COUNTER_MODULO
        if delta == 0:
            return E2EStatus.Repeated
        self._last = counter  # Ok, OkSomeLost and WrongSequence (resynchronise) all take the new counter
        if delta == 1:
            return E2EStatus.Ok
        if delta <= self.max_delta:
            return E2EStatus.OkSomeLost
        return E2EStatus.WrongSequence
