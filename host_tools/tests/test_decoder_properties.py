"""Property tests (hypothesis) of the decoders that read what users hand the tools: candump -L .log, .asc
and .blf logs (protocol/can_log_file.py), LCM logs (hil/trace.py) and DBC frame decoding. On every input
the reader either returns what was written or raises its own one-line error type: never another
exception, never a shorter recording read as complete."""
from __future__ import annotations

import struct
from pathlib import Path

import can
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from trunk_tools.hil.trace import LCM_SYNC, check_lcm_log
from trunk_tools.protocol.can_log_file import LogFileError, read_can_log
from trunk_tools.protocol.decode import FrameDecoder
from trunk_tools.sim.trace import TraceError

SUFFIXES = (".log", ".asc", ".blf")
FAST = settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])

frames = st.lists(st.tuples(st.integers(0, 0x7FF), st.binary(max_size=8)), min_size=1, max_size=30)


def write(path: Path, items) -> Path:
    with can.Logger(str(path)) as w:
        for i, (cid, data) in enumerate(items):
            w(can.Message(timestamp=1.0 + i * 1e-3, arbitration_id=cid, is_extended_id=False, data=data,
                          channel="vcan0"))
    return path


@FAST
@given(blob=st.binary(max_size=2000), suffix=st.sampled_from(SUFFIXES))
def test_any_bytes_read_as_frames_or_one_log_error(tmp_path, blob, suffix):
    p = tmp_path / f"x{suffix}"
    p.write_bytes(blob)
    try:
        out = read_can_log(p)
    except LogFileError as e:
        assert "\n" not in str(e) and p.name in str(e)
    else:
        assert all(isinstance(m, can.Message) for m in out)


@FAST
@given(items=frames, suffix=st.sampled_from(SUFFIXES))
def test_a_written_log_reads_back_whole(tmp_path, items, suffix):
    back = read_can_log(write(tmp_path / f"w{suffix}", items))
    assert [(m.arbitration_id, bytes(m.data)) for m in back] == items


@FAST
@given(items=frames, suffix=st.sampled_from((".asc", ".blf")), cut=st.floats(0.0, 0.999))
def test_a_cut_asc_or_blf_is_never_read_as_complete(tmp_path, items, suffix, cut):
    data = write(tmp_path / f"c{suffix}", items).read_bytes()
    p = tmp_path / f"cut{suffix}"
    kept = data[: int(len(data) * cut)]
    p.write_bytes(kept)
    if suffix == ".asc" and kept.rstrip().endswith(b"End TriggerBlock"):
        assert len(read_can_log(p)) == len(items)  # only the final line break was cut: nothing lost
        return
    with pytest.raises(LogFileError):
        read_can_log(p)


@FAST
@given(items=frames, cut=st.floats(0.0, 0.999))
def test_a_candump_log_cut_inside_a_line_is_refused(tmp_path, items, cut):
    data = write(tmp_path / "c.log", items).read_bytes()
    n = int(len(data) * cut)
    p = tmp_path / "cut.log"
    p.write_bytes(data[:n])
    if n > 0 and data[n - 1:n] == b"\n":
        assert len(read_can_log(p)) == data[:n].count(b"\n")  # a cut at a line end is a shorter, whole log
    else:
        with pytest.raises(LogFileError):
            read_can_log(p)


def lcm_event(n: int, channel: bytes, payload: bytes) -> bytes:
    return struct.pack(">IqqII", LCM_SYNC, n, 1000 * n, len(channel), len(payload)) + channel + payload


@FAST
@given(blob=st.binary(max_size=3000))
def test_any_bytes_are_an_lcm_log_or_one_trace_error(tmp_path, blob):
    p = tmp_path / "x.lcmlog"
    p.write_bytes(blob)
    try:
        assert check_lcm_log(p) >= 0
    except TraceError as e:
        assert "\n" not in str(e)


@FAST
@given(payloads=st.lists(st.binary(max_size=200), min_size=1, max_size=20), cut=st.integers(1, 10_000))
def test_an_lcm_log_cut_inside_an_event_is_refused(tmp_path, payloads, cut):
    data = b"".join(lcm_event(i, b"TRUNK_TWIN_STATE", pl) for i, pl in enumerate(payloads))
    ends, pos = set(), 0
    for pl in payloads:
        pos += 28 + len(b"TRUNK_TWIN_STATE") + len(pl)  # sync, event number, time, 2 lengths
        ends.add(pos)
    p = tmp_path / "c.lcmlog"
    p.write_bytes(data)
    assert check_lcm_log(p) == len(payloads)
    n = cut % len(data)
    p.write_bytes(data[:n])
    if n == 0 or n in ends:
        assert check_lcm_log(p) == sum(1 for e in ends if e <= n)
    else:
        with pytest.raises(TraceError, match="truncated"):
            check_lcm_log(p)


@FAST
@given(cid=st.integers(0, 0x1FFFFFFF), data=st.binary(max_size=64))
def test_the_dbc_decoder_takes_any_frame(cid, data):
    d = FrameDecoder().decode(cid, data)
    assert d.can_id == cid and d.data == data
    assert d.name is None or d.ok or d.error or (d.e2e is not None and not d.e2e.accepted)
