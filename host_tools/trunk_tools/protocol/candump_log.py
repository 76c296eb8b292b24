"""candump's log format (`candump -L`: `(seconds.micros) iface id#data`) and what it says about the bus.

python-can reads the same format (can.LogReader on *.log); this module only adds the measured load.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from .frame_bits import frame_bits

# A candump -L line, as can-utils' parse_canframe (lib.c) reads it, bounded as the issue of 21 asks:
#   (SECONDS.FRACTION) IFACE ID#DATA [R|T]      (python-can's writer adds the direction)
# FRACTION: 6 decimal places (microseconds, as candump writes them) or 9 (nanoseconds), as can-utils'
# log2asc and canplayer require since 2025 (a float-like "(1.5)" is a hand-made log's, not candump's);
# ID: 3 hex digits for a standard id (at most 0x7FF: 11 bits), 8 for an extended one (at most 0x1FFFFFFF)
# or an error frame (CAN_ERR_FLAG 0x20000000 set); DATA: whole bytes (an even number of hex digits, an
# optional '.' between bytes), at most 8 on classical CAN; `R` or `R<dlc 0..8>` a remote frame;
# `#<flags nibble><data>` (ID##...) a CAN FD frame of one of FD's lengths (at most 64 bytes), never an
# error frame.
MAX_LINE_CHARS = 256  # the longest valid line (an FD frame of 64 bytes on a long name) is under 200
_LINE = re.compile(r"\((\d{1,12})\.(\d{1,9})\)[ \t]+(\S{1,32})[ \t]+([0-9A-Fa-f]+)#(\S*?)(?:[ \t]+([RT]))?[ \t]*")
_FD_LENGTHS = frozenset((0, 1, 2, 3, 4, 5, 6, 7, 8, 12, 16, 20, 24, 32, 48, 64))
CAN_ERR_FLAG = 0x20000000
CAN_EFF_MASK = 0x1FFFFFFF


class CandumpError(ValueError):
    """A line that is not candump's log format (the message says why), or a log with such a line (strict)."""


@dataclass(frozen=True)
class LoggedFrame:
    t_s: float
    channel: str
    can_id: int
    data: bytes
    extended: bool = False
    remote: bool = False
    error: bool = False
    fd: bool = False
    fd_flags: int = 0
    dlc: int = 0              # a remote frame's requested length; len(data) otherwise
    direction: str | None = None  # python-can's "R" / "T"


def _hex_bytes(text: str) -> bytes:
    parts = text.split(".") if "." in text else None
    if parts is not None:
        if any(len(x) != 2 for x in parts):
            raise CandumpError("a '.' must stand between whole bytes")
        text = "".join(parts)
    if len(text) % 2:
        raise CandumpError(f"an odd number of hex digits ({len(text)}): not whole bytes")
    try:
        return bytes.fromhex(text)
    except ValueError:
        raise CandumpError("data that is not hex digits") from None


def parse_line(line: str) -> LoggedFrame:
    """One candump -L line (without its newline) as a frame, or CandumpError saying what is wrong."""
    if len(line) > MAX_LINE_CHARS:
        raise CandumpError(f"a line of {len(line)} characters (at most {MAX_LINE_CHARS})")
    m = _LINE.fullmatch(line)
    if m is None:
        raise CandumpError("not '(seconds) interface id#data'")
    sec, frac, channel, id_text, body, direction = m.groups()
    if len(frac) not in (6, 9):
        raise CandumpError(f"a timestamp with {len(frac)} decimal places (candump writes 6, or 9)")
    t_s = float(f"{sec}.{frac}")
    can_id = int(id_text, 16)
    extended = error = False
    if len(id_text) == 3:
        if can_id > 0x7FF:
            raise CandumpError(f"standard id {id_text} is beyond 11 bits (at most 7FF)")
    elif len(id_text) == 8:
        if can_id & CAN_ERR_FLAG and not can_id & ~(CAN_ERR_FLAG | CAN_EFF_MASK):
            error, can_id = True, can_id & CAN_EFF_MASK
        elif can_id > CAN_EFF_MASK:
            raise CandumpError(f"extended id {id_text} is beyond 29 bits")
        else:
            extended = True
    else:
        raise CandumpError(f"an id of {len(id_text)} hex digits (3 standard, 8 extended)")
    if body[:1] in ("R", "r"):
        dlc_text = body[1:]
        if dlc_text and not (len(dlc_text) == 1 and dlc_text in "012345678"):
            raise CandumpError(f"remote frame length {dlc_text!r} (R or R0..R8)")
        if error:
            raise CandumpError("an error frame cannot be a remote frame")
        return LoggedFrame(t_s, channel, can_id, b"", extended, True, False, dlc=int(dlc_text or 0),
                           direction=direction)
    if body.startswith("#"):
        if error:
            raise CandumpError("an error frame on CAN FD (there is none: can-utils skips the line)")
        if len(body) < 2 or body[1] not in "0123456789abcdefABCDEF":
            raise CandumpError("a CAN FD frame needs its flags digit after '##'")
        data = _hex_bytes(body[2:])
        if len(data) not in _FD_LENGTHS:
            raise CandumpError(f"{len(data)} data bytes is not a CAN FD length")
        return LoggedFrame(t_s, channel, can_id, data, extended, False, error, True, int(body[1], 16), len(data),
                           direction)
    data = _hex_bytes(body)
    if len(data) > 8:
        raise CandumpError(f"{len(data)} data bytes on classical CAN (at most 8)")
    return LoggedFrame(t_s, channel, can_id, data, extended, False, error, dlc=len(data), direction=direction)


@dataclass
class CandumpLog:
    frames: list[LoggedFrame]
    skipped: list[tuple[int, str]]  # (line number, why) of each bad line left out (not strict)


def parse_candump(text: str, source: str | Path = "<log>", strict: bool = True) -> CandumpLog:
    """Every line of a candump -L log: strict, the first bad line is a CandumpError naming the file and the
    line; else each bad line is skipped and counted, never decoded into other bytes. Blank lines are
    nothing; a log whose last line has no end was cut (an error either way)."""
    frames: list[LoggedFrame] = []
    skipped: list[tuple[int, str]] = []
    for n, line in enumerate(text.split("\n"), start=1):
        line = line.rstrip("\r")
        if not line.strip():
            continue
        try:
            frames.append(parse_line(line))
        except CandumpError as e:
            if strict:
                raise CandumpError(f"{source}:{n}: {e}: {line[:60]!r}") from None
            skipped.append((n, str(e)))
    if text and not text.endswith("\n"):
        raise CandumpError(f"{source}: truncated (the last line has no end)")
    return CandumpLog(frames, skipped)


def read_candump(path: str | Path, strict: bool = True) -> list[LoggedFrame]:
    """The data frames of a candump -L log (error and remote frames are not data: refused)."""
    try:
        text = Path(path).read_bytes().decode("utf-8")
    except UnicodeDecodeError:
        raise CandumpError(f"{path}: not a candump -L log (binary content)") from None
    log = parse_candump(text, path, strict)
    for f in log.frames:
        if f.remote or f.error:
            raise CandumpError(f"{path}: a {'remote' if f.remote else 'error'} frame where data frames are expected")
    return log.frames


@dataclass(frozen=True)
class MeasuredLoad:
    frames: int
    bits: int
    duration_s: float

    def percent(self, bitrate_bps: int) -> float:
        return 100.0 * self.bits / (self.duration_s * bitrate_bps) if self.duration_s > 0 else 0.0


def measured_load(frames: list[LoggedFrame], duration_s: float | None = None) -> MeasuredLoad:
    """Bits the frames took on the wire; over duration_s, or the log's own span (first to last frame)."""
    bits = sum(frame_bits(f.can_id, f.data) for f in frames)
    if duration_s is None:
        duration_s = frames[-1].t_s - frames[0].t_s if len(frames) > 1 else 0.0
    return MeasuredLoad(len(frames), bits, duration_s)
