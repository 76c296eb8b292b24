"""trunk_can_protocol.e2e: CRC-8 SAE J1850 and the receiver, mirroring can_protocol/e2e/e2e_test.cpp."""
from __future__ import annotations

import sys
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from trunk_can_protocol.e2e import E2EStatus, Receiver, counter_of, crc8_sae_j1850, e2e_crc, protect  # noqa: E402

S = E2EStatus
DATA_ID = 0x1202
DLC = 4


def test_check_value():
    assert crc8_sae_j1850(b"123456789") == 0x4B


@pytest.mark.parametrize("data,crc", [
    # AUTOSAR SWS CRC Library, 8-bit SAE J1850 example results.
    ("00000000", 0x59), ("F20183", 0x37), ("0FAA0055", 0x79), ("00FF5511", 0xB8),
    ("332255AABBCCDDEEFF", 0xCB), ("926B55", 0x8C), ("FFFFFFFF", 0x74),
])
def test_autosar_examples(data, crc):
    assert crc8_sae_j1850(bytes.fromhex(data)) == crc


def test_crc_covers_data_id_little_endian_then_bytes_from_one():
    payload = bytes([0xAA, 0x11, 0xF6, 0xFF])
    assert e2e_crc(DATA_ID, payload) == crc8_sae_j1850(bytes([0x02, 0x12, 0x11, 0xF6, 0xFF])) == 0xC2
    assert e2e_crc(DATA_ID, bytes([0x00]) + payload[1:]) == 0xC2  # byte 0 not covered
    assert e2e_crc(0x1203, payload) != 0xC2


def test_protect_keeps_the_high_nibble_and_wraps_the_counter():
    p = protect(0x1203, bytes([0, 0x10, 0x88, 0x13]), 5)
    assert p == bytes([0x44, 0x15, 0x88, 0x13])
    assert protect(7, bytes([0, 0xF0, 1, 2]), 17) == protect(7, bytes([0, 0xF0, 1, 2]), 1)
    assert counter_of(protect(7, bytes(4), 31)) == 15


@pytest.mark.parametrize("payload", [b"", b"\x00", bytes(9)])
def test_protect_rejects_bad_lengths(payload):
    with pytest.raises(ValueError):
        protect(1, payload, 0)


def test_bad_arguments_raise():
    with pytest.raises(ValueError):
        e2e_crc(0x10000, bytes(4))
    with pytest.raises(ValueError):
        protect(1, bytes(4), -1)
    for dlc, delta in ((1, 2), (9, 2), (4, 0), (4, 15)):
        with pytest.raises(ValueError):
            Receiver(DATA_ID, dlc, delta)


def frame(counter: int) -> bytes:
    return protect(DATA_ID, bytes([0, 0x10, 0x34, 0x12]), counter)


def run(rx: Receiver, counters) -> list[E2EStatus]:
    return [rx.check(frame(c)) for c in counters]


def test_receiver_transitions():
    assert run(Receiver(DATA_ID, DLC, 2), [9, 10, 12, 12, 13, 0, 1]) == [
        S.Initial, S.Ok, S.OkSomeLost, S.Repeated, S.Ok, S.WrongSequence, S.Ok]


def test_wrong_sequence_resynchronises_and_older_counter_is_wrong_sequence():
    assert run(Receiver(DATA_ID, DLC, 2), [1, 4, 5, 4]) == [S.Initial, S.WrongSequence, S.Ok, S.WrongSequence]


def test_counter_wraps_15_to_0():
    assert run(Receiver(DATA_ID, DLC, 2), [14, 15, 0, 2]) == [S.Initial, S.Ok, S.Ok, S.OkSomeLost]
    rx = Receiver(DATA_ID, DLC, 1)
    assert run(rx, range(0, 40)) == [S.Initial] + [S.Ok] * 39
    assert run(Receiver(DATA_ID, DLC, 14), [0, 14, 13]) == [S.Initial, S.OkSomeLost, S.WrongSequence]


def test_bad_crc_and_wrong_length_keep_the_state():
    rx = Receiver(DATA_ID, DLC, 2)
    assert rx.check(frame(2)) is S.Initial
    bad = bytearray(frame(3))
    bad[2] ^= 1
    assert rx.check(bytes(bad)) is S.BadCrc
    assert rx.check(frame(3)[:3]) is S.WrongLength
    assert rx.check(frame(3) + b"\x00") is S.WrongLength
    assert rx.check(frame(3)) is S.Ok


def test_every_single_bit_error_is_detected():
    rx = Receiver(DATA_ID, DLC, 2)
    rx.check(frame(0))
    good = frame(1)
    for i in range(DLC * 8):
        bad = bytearray(good)
        bad[i // 8] ^= 1 << (i % 8)
        assert rx.check(bytes(bad)) is S.BadCrc, i


def test_other_data_id_fails_and_reset_reinitialises():
    assert Receiver(0x1203, DLC, 2).check(frame(0)) is S.BadCrc
    rx = Receiver(DATA_ID, DLC, 2)
    run(rx, [4, 5])
    rx.reset()
    assert run(rx, [5, 6]) == [S.Initial, S.Ok]


def test_status_values_match_the_cpp_enum():
    # enum class E2EStatus : uint8_t { Ok, OkSomeLost, Repeated, WrongSequence, BadCrc, WrongLength, Initial };
    assert [s.name for s in sorted(E2EStatus)] == [
        "Ok", "OkSomeLost", "Repeated", "WrongSequence", "BadCrc", "WrongLength", "Initial"]
    assert {s for s in E2EStatus if s.accepted} == {S.Ok, S.OkSomeLost, S.Initial}
