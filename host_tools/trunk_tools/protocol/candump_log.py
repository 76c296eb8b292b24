"""candump's log format (`candump -L`: `(seconds.micros) iface id#data`) and what it says about the bus.

python-can reads the same format (can.LogReader on *.log); this module only adds the measured load.
"""
from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path

from .frame_bits import frame_bits

_LINE = re.compile(r"^\((\d+\.\d+)\)\s+(\S+)\s+([0-9A-Fa-f]{3,8})#([0-9A-Fa-f]*)(?:\s+[RT])?\s*$")  # python-can adds R/T


class CandumpError(ValueError):
    """A line that is not candump's log format."""


@dataclass(frozen=True)
class LoggedFrame:
    t_s: float
    channel: str
    can_id: int
    data: bytes


def read_candump(path: str | Path) -> list[LoggedFrame]:
    """The data frames of a candump -L log (error and remote frames are not data: refused)."""
    frames = []
    for n, line in enumerate(Path(path).read_text().splitlines(), start=1):
        if not line.strip():
            continue
        m = _LINE.match(line)
        if m is None or len(m.group(4)) % 2:
            raise CandumpError(f"{path}:{n}: not a candump -L data frame: {line!r}")
        frames.append(LoggedFrame(float(m.group(1)), m.group(2), int(m.group(3), 16), bytes.fromhex(m.group(4))))
    return frames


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
