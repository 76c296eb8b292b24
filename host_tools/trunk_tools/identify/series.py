"""A recorded run as identification sees it: the logged signals cycle by cycle from the START on, decoded
with the project's DBC by one vectorised decoder that reads a CAN log and the twin's replay alike (so the
two are compared on the same quantisation), and the transition's K_low, Ts and K_high from the log's
HOST_CMD Start.

A cycle is a SYNC: cycle 0 is the first SYNC at or after the Start, and a signal's value in cycle k is its
frame's last one between the k-th SYNC and the next (NaN where none came: POSTURE_* come every 10 cycles).
"""
from __future__ import annotations

import functools
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from trunk_can_protocol import dbc as dbc_mod

from ..protocol.can_log_file import LogFileError, read_can_log


class RunLogError(ValueError):
    """A log identification cannot use: one line naming the file."""


# The signals the fit compares, by message: the robot's sensors as the bus carries them.
SENSOR_SIGNALS: dict[str, tuple[str, ...]] = {
    "HIP_FB": ("Angle", "Velocity", "Torque"),
    "WINCH_FB": ("Tension",),
    "POSTURE_1": ("Link1Pitch", "Link2Pitch", "Link3Pitch", "Link4Pitch"),
    "POSTURE_2": ("Link5Pitch", "Link6Pitch", "Link7Pitch", "Link8Pitch"),
}
# The firmware's commands: shown beside the sensors (overlays), not fitted (the firmware computes them
# from the sensors).
COMMAND_SIGNALS: dict[str, tuple[str, ...]] = {"HIP_CMD": ("TorqueCmd",), "WINCH_CMD": ("TensionCmd",)}
START_COMMAND = "Start"


@dataclass(frozen=True)
class SignalDef:
    message: str
    name: str
    frame_id: int
    start: int
    length: int
    signed: bool
    scale: float
    offset: float
    unit: str

    @property
    def key(self) -> str:
        return f"{self.message}.{self.name}"


@functools.cache
def _db():
    return dbc_mod.load_db()


@functools.cache
def signal_defs(link_count: int = 4) -> tuple[SignalDef, ...]:
    """The sensor signals of a trunk of link_count links, then the commands, as the DBC defines them."""
    db = _db()
    out = []
    for table in (SENSOR_SIGNALS, COMMAND_SIGNALS):
        for message, names in table.items():
            msg = db.get_message_by_name(message)
            for n in names:
                if n.startswith("Link") and int(n[4:-5]) > link_count:
                    continue
                s = msg.get_signal_by_name(n)
                if s.byte_order != "little_endian":
                    raise RuntimeError(f"{message}.{n}: the decoder reads little-endian signals only")
                out.append(SignalDef(message, n, msg.frame_id, s.start, s.length, s.is_signed, float(s.scale),
                                     float(s.offset), s.unit or ""))
    return tuple(out)


def difference(key: str, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a - b for the signal `key`: a link pitch (wrapped to (-pi, pi] on the bus) the short way round."""
    d = a - b
    if key.endswith("Pitch"):
        d = np.mod(d + np.pi, 2.0 * np.pi) - np.pi
    return d


def sensor_keys(link_count: int = 4) -> list[str]:
    return [d.key for d in signal_defs(link_count) if d.message in SENSOR_SIGNALS]


def frame_ids(link_count: int = 4) -> list[int]:
    """The identifiers a replay must keep: SYNC, HOST_CMD and the signals' messages."""
    db = _db()
    ids = {db.get_message_by_name("SYNC").frame_id, db.get_message_by_name("HOST_CMD").frame_id}
    ids |= {d.frame_id for d in signal_defs(link_count)}
    return sorted(ids)


def _field(payload: np.ndarray, start: int, length: int, signed: bool) -> np.ndarray:
    raw = (payload >> np.uint64(start)) & np.uint64((1 << length) - 1)
    v = raw.astype(np.int64)
    if signed:
        v = np.where(v >= (1 << (length - 1)), v - (1 << length), v)
    return v


@dataclass
class Frames:
    """Frames as arrays: stamps [s], identifiers, payloads as little-endian 64-bit words."""
    t_s: np.ndarray
    id: np.ndarray
    payload: np.ndarray

    @classmethod
    def from_arrays(cls, t_s, ids, data) -> "Frames":
        data = np.ascontiguousarray(np.asarray(data, dtype=np.uint8).reshape(-1, 8))
        return cls(np.asarray(t_s, dtype=np.float64), np.asarray(ids, dtype=np.int64),
                   data.view("<u8").reshape(-1).astype(np.uint64))


@dataclass
class Series:
    """One run's signals per cycle from cycle 0 (the first SYNC at or after the Start)."""
    period_s: float
    values: dict[str, np.ndarray]                  # key "HIP_FB.Angle" -> per-cycle values (NaN: no frame)
    units: dict[str, str] = field(default_factory=dict)

    @property
    def cycles(self) -> int:
        return len(next(iter(self.values.values()))) if self.values else 0

    def t_s(self) -> np.ndarray:
        return np.arange(self.cycles) * self.period_s


def _start_index(frames: Frames, start_after: float | None = None) -> tuple[int, dict]:
    """Index of the first accepted-looking HOST_CMD Start and its K_low/Ts/K_high, or (-1, {})."""
    db = _db()
    msg = db.get_message_by_name("HOST_CMD")
    cmd_sig = msg.get_signal_by_name("Command")
    start_value = next(int(k) for k, v in cmd_sig.choices.items() if str(v) == START_COMMAND)
    idx = np.flatnonzero(frames.id == msg.frame_id)
    for i in idx:
        if start_after is not None and frames.t_s[i] < start_after:
            continue
        command = int(_field(frames.payload[i:i + 1], cmd_sig.start, cmd_sig.length, False)[0])
        if command == start_value:
            vals = {}
            for name in ("KLow", "Ts", "KHigh"):
                s = msg.get_signal_by_name(name)
                vals[name] = round(float(_field(frames.payload[i:i + 1], s.start, s.length, s.is_signed)[0]) * s.scale
                                   + s.offset, 6)
            return int(i), vals
    return -1, {}


def decode_series(frames: Frames, link_count: int = 4, start_index: int = 0,
                  period_s: float | None = None) -> Series:
    """The signals per cycle, cycles counted from the first SYNC at or after frames[start_index]."""
    db = _db()
    sync_id = db.get_message_by_name("SYNC").frame_id
    sync_at = np.flatnonzero(frames.id == sync_id)
    sync_at = sync_at[sync_at >= start_index]
    if len(sync_at) == 0:
        return Series(period_s or 1e-3, {d.key: np.zeros(0) for d in signal_defs(link_count)})
    if period_s is None:
        st = frames.t_s[sync_at]
        period_s = float(np.median(np.diff(st))) if len(st) > 1 else 1e-3
        period_s = round(period_s * 1e6) / 1e6
    n = len(sync_at)
    values: dict[str, np.ndarray] = {}
    units: dict[str, str] = {}
    positions = np.arange(len(frames.id))
    for d in signal_defs(link_count):
        sel = np.flatnonzero((frames.id == d.frame_id) & (positions > sync_at[0]))
        out = np.full(n, np.nan)
        if len(sel):
            cycle = np.searchsorted(sync_at, sel, side="right") - 1
            v = _field(frames.payload[sel], d.start, d.length, d.signed).astype(np.float64) * d.scale + d.offset
            out[cycle] = v  # later frames of a cycle overwrite earlier ones: the last one counts
        values[d.key] = out
        units[d.key] = d.unit
    return Series(period_s, values, units)


@dataclass
class RecordedRun:
    """A CAN log of one transition: where it came from, its START's parameters and its signals."""
    path: str
    k_low: float
    ts: float
    k_high: float
    series: Series
    pre_start_s: float                                 # logged time before the Start
    noise: dict[str, float] = field(default_factory=dict)  # per signal: noise std seen while at rest (before)


def _noise(frames: Frames, start_index: int, link_count: int, period_s: float, window_s: float = 0.3) -> dict[str, float]:
    """Each sensor signal's noise std over the last window_s before the Start (the robot settled and held):
    from the first differences (a slow drift does not count), robustly (median absolute deviation)."""
    t_start = frames.t_s[start_index]
    before = Frames(frames.t_s[:start_index], frames.id[:start_index], frames.payload[:start_index])
    keep = before.t_s >= t_start - window_s
    if not keep.any():
        return {}
    i0 = int(np.flatnonzero(keep)[0])
    s = decode_series(before, link_count, start_index=i0, period_s=period_s)
    out = {}
    for key, v in s.values.items():
        v = v[np.isfinite(v)]
        if len(v) < 5 or key.split(".")[0] not in SENSOR_SIGNALS:
            continue
        d = np.diff(v)
        mad = float(np.median(np.abs(d - np.median(d))))
        out[key] = 1.4826 * mad / np.sqrt(2.0)
    return out


def read_run(path: str | Path, link_count: int = 4) -> RecordedRun:
    """A CAN log (.log candump -L, .asc, .blf, also .gz) read and decoded; RunLogError (one line) if it
    cannot be used: unreadable, or no HOST_CMD Start, or no SYNC after it."""
    try:
        msgs = read_can_log(path)
    except LogFileError as e:
        raise RunLogError(str(e)) from None
    except OSError as e:
        raise RunLogError(f"{path}: cannot be read ({e.strerror or e})") from None
    t = np.array([m.timestamp for m in msgs], dtype=np.float64)
    ids = np.array([m.arbitration_id for m in msgs], dtype=np.int64)
    data = np.zeros((len(msgs), 8), dtype=np.uint8)
    for i, m in enumerate(msgs):
        b = bytes(m.data)[:8]
        data[i, :len(b)] = np.frombuffer(b, dtype=np.uint8)
    frames = Frames.from_arrays(t, ids, data)
    i, vals = _start_index(frames)
    if i < 0:
        raise RunLogError(f"{path}: no HOST_CMD Start in it (a transition's log holds the Start that began it)")
    series = decode_series(frames, link_count, start_index=i)
    if series.cycles < 10:
        raise RunLogError(f"{path}: only {series.cycles} SYNC cycles after the Start (a run's log holds its cycles)")
    if not np.isfinite(series.values["HIP_FB.Angle"]).any():
        raise RunLogError(f"{path}: no HIP_FB frame after the Start")
    noise = _noise(frames, i, link_count, series.period_s)
    return RecordedRun(str(path), vals["KLow"], vals["Ts"], vals["KHigh"], series, float(t[i] - t[0]), noise)


def replay_series(frames_dict: dict, link_count: int = 4, period_s: float | None = None) -> Series:
    """The binding's replay frames (trunk_sil_native.replay_batch) as a Series, decoded as a log is."""
    frames = Frames.from_arrays(frames_dict["t_s"], frames_dict["id"], frames_dict["data"])
    i, _ = _start_index(frames)
    return decode_series(frames, link_count, start_index=max(i, 0), period_s=period_s)
