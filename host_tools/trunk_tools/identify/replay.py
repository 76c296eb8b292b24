"""Replays: the firmware and the twin in SIL for a candidate robot (a robot file's dict) and a recorded run's
K_low, Ts and K_high, the frames on the bus decoded into the run's signals cycle by cycle exactly as its log
is (series.py), batched through the native binding (trunk_sil_native.replay_batch) on the sweep's executors:
a local process pool, or a Dask cluster with a scheduler address.
"""
from __future__ import annotations

import json
import math
from typing import Sequence

import numpy as np

from ..robot_file import SWEEP_OPTIONS
from ..sweep.native import load
from .series import Series, frame_ids, replay_series

# The robot file's keys a point carries as its own fields (the rest goes as its `robot` text).
_POINT_FIELD = {"model": "model", "kd": "kd", "tension-tau": "tension_tau", "support": "support",
                "friction": "friction", "settle": "settle", "hold": "hold", "decide-success": "decide_success",
                "pitch-limit-deg": "pitch_limit_deg", "upright-fraction": "upright_fraction", "dt": "dt",
                "dt-support": "dt_support"}
assert set(_POINT_FIELD) | {"control-hz"} == set(SWEEP_OPTIONS)


class ReplayError(ValueError):
    """A candidate that cannot run (a value the twin refuses): one line."""


def make_point(robot: dict, model: str, k_low: float, ts: float, k_high: float, cycles: int | None = None,
               period_s: float = 1e-3) -> dict:
    """The binding's point of one replay: the robot file's options as `trunk-sim run --robot-file` applies
    them, the run's START, to the end of the recorded run (hold long enough for `cycles` cycles), no early
    success."""
    p: dict = {"model": robot.get("model", model), "k_low": float(k_low), "ts": float(ts), "k_high": float(k_high),
               "decide_success": 0.0}
    rest = {}
    for k, v in robot.items():
        if k in _POINT_FIELD:
            p[_POINT_FIELD[k]] = v if isinstance(v, str) else float(v)
        elif k == "control-hz":
            p["control_period_us"] = int(round(1e6 / float(v)))
        else:
            rest[k] = v
    if p["model"] == "rigid":
        p["k_low"] = None
    if cycles is not None and "hold" not in robot:
        # t_end = the first cycle boundary >= 8 Ts + hold: one cycle beyond the log's last
        p["hold"] = max(0.0, math.ceil(cycles * period_s * 1e6) * 1e-6 - 8.0 * float(ts)) + period_s
    if rest:
        p["robot"] = json.dumps(rest, sort_keys=True, separators=(",", ":"))
    return p


def _series_payload(series: Series) -> dict:
    return {"period_s": series.period_s, "values": series.values}


def replay_chunk(mod_dir: str, points: list[dict], link_count: int, period_s: float) -> list[dict]:
    """Worker entry: each point's result (the run's outcome and metrics) and its decoded signals."""
    mod = load(mod_dir)
    out = []
    for r in mod.replay_batch(points, frame_ids(link_count)):
        frames = r.pop("frames", None)
        if "error" in r:
            out.append({"error": r["error"], "invalid": r.get("invalid", False)})
            continue
        s = replay_series(frames, link_count, period_s)
        out.append({"result": {k: r.get(k) for k in ("outcome", "success", "t_end_s", "cycles", "peak_hip_torque_Nm",
                                                     "t_upright_s", "failure_detail", "trajectory_sha256")},
                    "series": _series_payload(s)})
    return out


class Replayer:
    """Runs replays in batches: in this process (workers 1), on a local process pool, or on Dask."""

    def __init__(self, mod_dir: str, workers: int = 1, scheduler: str | None = None):
        self.mod_dir = mod_dir
        self.workers = max(1, workers)
        self.scheduler = scheduler
        self._pool = None
        self.runs = 0
        if scheduler or self.workers > 1:
            from ..sweep.executors import DaskPool, LocalPool
            self._pool = DaskPool(mod_dir, self.workers, scheduler) if scheduler else LocalPool(mod_dir, self.workers)

    @property
    def name(self) -> str:
        return self._pool.name if self._pool is not None else "this process"

    def run(self, points: Sequence[dict], link_count: int, period_s: float) -> list[dict]:
        """Each point's replay, in order (an error as {"error": ...})."""
        points = list(points)
        self.runs += len(points)
        if self._pool is None or len(points) < 2:
            return replay_chunk(self.mod_dir, points, link_count, period_s)
        n = max(1, min(len(points), 2 * getattr(self._pool, "workers", self.workers)))
        size = math.ceil(len(points) / n)
        chunks = [points[i:i + size] for i in range(0, len(points), size)]
        futures = [self._pool.submit_call(replay_chunk, self.mod_dir, c, link_count, period_s) for c in chunks]
        out: list[dict] = []
        for f in futures:
            out.extend(f.result())
        return out

    def close(self) -> None:
        if self._pool is not None:
            self._pool.close()
            self._pool = None


def as_series(payload: dict) -> Series:
    return Series(payload["period_s"], {k: np.asarray(v) for k, v in payload["values"].items()})
