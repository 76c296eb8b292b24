"""The grid of a sweep: parameter ranges parsed decimal-safe, and the points they span.

A range is `start:stop:step` (inclusive: every start + k*step <= stop), a comma list `a,b,c`, or one
value. Values are computed in decimal arithmetic and converted to the nearest double once, so
`0.05:5.0:0.01` gives exactly the doubles of the strings "0.05", "0.06", ... (what `trunk-sim --ts 0.06`
parses), never the drift of repeated float additions.

A point is a dict of the sweep parameters (the names of `trunk_sil_native.default_point()` and of the
database's key columns). The rigid trunk has no trunk joint: its K_low axis collapses to K_high, as
`trunk-sim run --model rigid` does without --kp.
"""
from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass, field
from decimal import Decimal, DecimalException, InvalidOperation

from trunk_can_protocol import dbc

MODELS = ("A", "B", "C", "rigid")

# The HOST_CMD signal that carries each parameter to the firmware: a value finer than its scale (the DBC's)
# would make the firmware run another schedule than the twin's.
HOST_CMD_SIGNAL = {"ts": "Ts", "k_low": "KLow", "k_high": "KHigh"}

# Every key parameter of a point (the database's unique key), with its SQL type.
KEY_COLUMNS = (
    ("model", "TEXT"), ("k_low", "REAL"), ("ts", "REAL"), ("kd", "REAL"), ("k_high", "REAL"),
    ("tension_tau", "REAL"), ("hip_torque_limit", "REAL"), ("support", "TEXT"), ("friction", "TEXT"),
    ("settle", "REAL"), ("hold", "REAL"), ("decide_success", "REAL"), ("pitch_limit_deg", "REAL"), ("upright_fraction", "REAL"),
    ("dt", "REAL"), ("dt_support", "REAL"), ("control_period_us", "INTEGER"),
)
KEY_NAMES = tuple(name for name, _ in KEY_COLUMNS)
# Everything but K_low and Ts: the points of one settling group share their state at t = 0.
SETTLE_NAMES = tuple(n for n in KEY_NAMES if n not in ("k_low", "ts"))


# Most points one sweep may span: counted from the axes' lengths before any point is made (a million
# runs of ~22 s simulated time is weeks on 2 cores; a grid above it is a typo, e.g. a step too fine).
MAX_GRID_POINTS = 1_000_000
_DOUBLE_MAX = Decimal(repr(1.7976931348623157e308))


class SweepError(ValueError):
    """A sweep that cannot be run as asked (bad range, unknown model, ...): one line for the user."""


def _decimal(option: str, text: str) -> Decimal:
    try:
        d = Decimal(text.strip())
    except InvalidOperation:
        raise SweepError(f"{option}: '{text}' is not a number") from None
    if not d.is_finite():
        raise SweepError(f"{option}: '{text}' is not a finite number")
    try:
        beyond = d.copy_abs() > _DOUBLE_MAX or (d != 0 and float(d) == 0.0)
    except DecimalException:  # an exponent beyond decimal's own range
        beyond = True
    if beyond:
        raise SweepError(f"{option}: '{text}' is beyond the range of a double")
    return d


def parse_range(option: str, text: str, max_points: int = MAX_GRID_POINTS) -> list[Decimal]:
    """`start:stop:step` (inclusive), `a,b,c` or one value, as exact decimals."""
    text = text.strip()
    if not text:
        raise SweepError(f"{option}: empty value")
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise SweepError(f"{option}: a range is start:stop:step, got '{text}'")
        start, stop, step = (_decimal(option, p) for p in parts)
        if step <= 0:
            raise SweepError(f"{option}: the step must be > 0, got {parts[2]}")
        if stop < start:
            raise SweepError(f"{option}: start {parts[0]} is above stop {parts[1]} (ranges go upwards)")
        try:
            n = int((stop - start) // step) + 1
        except DecimalException:  # the count itself beyond decimal's precision: far more than any bound
            n = max_points + 1
        if n > max_points:
            raise SweepError(f"{option}: {'too many' if n == max_points + 1 else n} values, more than the {max_points} a "
                             "sweep may have (a coarser step?)")
        return [start + k * step for k in range(n)]
    values = [_decimal(option, p) for p in text.split(",")]
    if len(set(values)) != len(values):
        raise SweepError(f"{option}: a value is listed twice in '{text}'")
    return sorted(values)


@functools.cache
def resolution(name: str) -> Decimal:
    """The step HOST_CMD carries the parameter in."""
    msg = dbc.load_db().get_message_by_name("HOST_CMD")
    return Decimal(repr(msg.get_signal_by_name(HOST_CMD_SIGNAL[name]).scale))


def check_resolution(name: str, option: str, values: list[Decimal]) -> None:
    if name not in HOST_CMD_SIGNAL:
        return
    res = resolution(name)
    for v in values:
        if v % res != 0:
            raise SweepError(f"{option}: {v} is not a multiple of {res} (the resolution HOST_CMD carries)")


def to_float(d: Decimal) -> float:
    return float(d)  # correctly rounded: the double strtod gives for the same decimal string


@dataclass
class SweepSpec:
    """What a sweep varies (axes, each a sorted list of values) and what it holds fixed."""

    models: list[str]
    k_low: list[float]            # ignored for the rigid trunk
    ts: list[float]
    kd: list[float]
    tension_tau: list[float]
    hip_torque_limit: list[float]  # 0 = no limit
    fixed: dict = field(default_factory=dict)  # the other key parameters (support, dt, ...)

    def groups(self) -> list[dict]:
        """The settling groups: one dict of fixed values per (model, kd, tension_tau, hip limit)."""
        out = []
        for model, kd, tau, lim in itertools.product(self.models, self.kd, self.tension_tau, self.hip_torque_limit):
            g = dict(self.fixed)
            g.update(model=model, kd=kd, tension_tau=tau, hip_torque_limit=lim)
            out.append(g)
        return out

    def k_axis(self, group: dict) -> list[float]:
        """K_low values for a group: the rigid trunk's one value is K_high (no joint to stiffen)."""
        return [group["k_high"]] if group["model"] == "rigid" else list(self.k_low)

    def points(self) -> list[dict]:
        pts = []
        for g in self.groups():
            for k in self.k_axis(g):
                for ts in self.ts:
                    p = dict(g)
                    p.update(k_low=k, ts=ts)
                    pts.append(p)
        return pts

    def size(self) -> int:
        """The number of points, counted from the axes (nothing materialised)."""
        n_groups = len(self.kd) * len(self.tension_tau) * len(self.hip_torque_limit)
        per_model = sum(1 if m == "rigid" else len(self.k_low) for m in self.models)
        return n_groups * per_model * len(self.ts)

    def check_size(self, limit: int = MAX_GRID_POINTS) -> None:
        n = self.size()
        if n > limit:
            raise SweepError(f"the grid has {n} points, more than the {limit} a sweep may have "
                             "(coarser steps, or several sweeps into the same --db)")

    def to_json(self) -> dict:
        return {"models": self.models, "k_low": self.k_low, "ts": self.ts, "kd": self.kd,
                "tension_tau": self.tension_tau, "hip_torque_limit": self.hip_torque_limit, "fixed": self.fixed}

    @classmethod
    def from_json(cls, d: dict) -> "SweepSpec":
        return cls(d["models"], d["k_low"], d["ts"], d["kd"], d["tension_tau"], d["hip_torque_limit"], d["fixed"])


def point_key(p: dict) -> tuple:
    """The unique key of a point (the database's UNIQUE columns, in order)."""
    return tuple(p[n] for n in KEY_NAMES)


def settle_key(p: dict) -> tuple:
    return tuple(p[n] for n in SETTLE_NAMES)


def native_point(p: dict) -> dict:
    """The point as the binding takes it: the rigid trunk without K_low (trunk-sim without --kp)."""
    q = {n: p[n] for n in KEY_NAMES}
    if p.get("robot"):  # a robot file's other options (the database holds one robot: db.check_robot)
        q["robot"] = p["robot"]
    if q["model"] == "rigid":
        q["k_low"] = None
    return q


def predicted_work(p: dict) -> tuple[float, float]:
    """(physics steps, control cycles) of a run that lasts to t_end: the support phase (settling and
    0..Ts) steps at dt_support, the rest at dt. Failures stop early, so this is an upper bound."""
    fine_s = p["settle"] + p["ts"]
    coarse_s = 7.0 * p["ts"] + p["hold"]
    steps = fine_s / p["dt_support"] + coarse_s / p["dt"]
    cycles = (fine_s + coarse_s) / (p["control_period_us"] * 1e-6)
    return steps, cycles
