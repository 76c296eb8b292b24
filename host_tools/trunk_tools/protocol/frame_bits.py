"""Exact on-wire length of a classical CAN 2.0A data frame, for the bus load measured on a live bus.

The frame's bits from SOF to the end of the CRC field are built (SOF 0, 11-bit id, RTR 0, IDE 0, r0 0,
4-bit DLC, the data, the CRC-15 over all of that), the stuff bits counted (one after every five equal
consecutive bits, stuff bits included in the runs), and the fixed tail added: CRC delimiter 1, ACK slot
and delimiter 2, EOF 7, intermission 3. bus_load.py gives the worst case of the same frame; this is
what a frame with these bytes actually takes.
"""
from __future__ import annotations

CRC15_POLY = 0x4599
TAIL_BITS = 1 + 2 + 7 + 3  # CRC delimiter, ACK slot + delimiter, EOF, intermission


def _bits(value: int, width: int) -> list[int]:
    return [(value >> (width - 1 - i)) & 1 for i in range(width)]


def crc15(bits: list[int]) -> int:
    """CAN's CRC-15 (x^15 + x^14 + x^10 + x^8 + x^7 + x^4 + x^3 + 1), initial value 0."""
    crc = 0
    for b in bits:
        top = ((crc >> 14) & 1) ^ b
        crc = (crc << 1) & 0x7FFF
        if top:
            crc ^= CRC15_POLY
    return crc


def stuff_bits(bits: list[int]) -> int:
    """Stuff bits a transmitter inserts into `bits` (runs of five equal bits, stuff bits counted)."""
    count = 0
    run = 0
    last = None
    for b in bits:
        if b == last:
            run += 1
        else:
            last, run = b, 1
        if run == 5:
            count += 1
            last, run = 1 - b, 1  # the stuff bit has the opposite value and starts the next run
    return count


def frame_bits(can_id: int, data: bytes | bytearray) -> int:
    """Bits on the wire of one standard data frame with these bytes, intermission included."""
    if not 0 <= can_id <= 0x7FF:
        raise ValueError(f"not an 11-bit identifier: {can_id:#x}")
    if len(data) > 8:
        raise ValueError(f"classical CAN carries 0..8 bytes, got {len(data)}")
    head = [0] + _bits(can_id, 11) + [0, 0, 0] + _bits(len(data), 4)
    for byte in data:
        head += _bits(byte, 8)
    stuffed = head + _bits(crc15(head), 15)
    return len(stuffed) + stuff_bits(stuffed) + TAIL_BITS
