"""The Monte Carlo of settings: robots drawn from the uncertainty, each run through the native batch binding on
a pool (trunk_tools.sweep.executors: the local process pool or Dask), in chunks.

A chunk holds consecutive robots of one setting, or, for several settings at once (the maps, the
verification), every setting of one robot: the runs of one robot share their settling phase, which the
binding then settles once (sim/batch/settled_start.hpp). A chunk is large enough that a Dask worker spends its
time in the binding, not in the scheduler (a few per worker in flight).

The success probability is the share of robots that succeed, with its Wilson score interval (95 %).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Callable, Iterable

import numpy as np

Z95 = 1.959963984540054  # two-sided 95 % normal quantile
MAX_RUNS_PER_CHUNK = 48  # ~2 s of work: long beside Dask's per-task cost, short beside a sweep
EARLY_STOP_CHUNK = 12    # robots per chunk of a trial that may stop early (~0.5 s of work: Dask's cost is ms)


class TuneError(ValueError):
    """A tuning problem that cannot be run as asked: one line for the user."""


def wilson(k: int, n: int, z: float = Z95) -> tuple[float, float]:
    """The Wilson score interval of k successes in n trials."""
    if n <= 0:
        return 0.0, 1.0
    p = k / n
    den = 1.0 + z * z / n
    centre = (p + z * z / (2 * n)) / den
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / den
    return (0.0 if k == 0 else max(0.0, centre - half)), (1.0 if k == n else min(1.0, centre + half))


def robots_needed(min_success: float, z: float = Z95) -> int:
    """The fewest robots whose all succeeding gives a Wilson lower bound >= min_success."""
    if min_success <= 0:
        return 1
    # n / (n + z^2) >= p  <=>  n >= p z^2 / (1 - p)
    return max(1, math.ceil(min_success * z * z / (1.0 - min_success) - 1e-9))


@dataclass(frozen=True)
class Setting:
    k_low: float
    ts: float
    k_high: float

    def as_dict(self) -> dict:
        return {"k_low": self.k_low, "ts": self.ts, "k_high": self.k_high}


@dataclass
class Outcomes:
    """The runs of one setting over robots (in robot order where complete)."""
    success: list[bool]
    peak_hip_torque_Nm: list[float]
    outcome: list[str]
    robots_planned: int
    stopped_early: bool = False

    @property
    def n(self) -> int:
        return len(self.success)

    @property
    def k(self) -> int:
        return int(sum(self.success))

    def summary(self) -> dict:
        lo, hi = wilson(self.k, self.n)
        peaks = np.asarray(self.peak_hip_torque_Nm, dtype=float)
        peaks = peaks[np.isfinite(peaks)]
        outcomes: dict[str, int] = {}
        for o in self.outcome:
            outcomes[o] = outcomes.get(o, 0) + 1
        return {"robots": self.n, "successes": self.k, "p": self.k / self.n if self.n else None,
                "wilson95": [lo, hi], "stopped_early": self.stopped_early,
                "peak_hip_torque_Nm": {"median": float(np.median(peaks)) if len(peaks) else None,
                                       "p95": float(np.percentile(peaks, 95)) if len(peaks) else None},
                "outcomes": dict(sorted(outcomes.items()))}


class MonteCarlo:
    """Runs settings over robots: `points_of(robot index)` gives each robot's fields and robot text."""

    def __init__(self, pool, base_point: dict, robots: list[tuple[dict, str]], workers: int,
                 on_runs: Callable[[int], None] = lambda n: None):
        self.pool = pool
        self.base = dict(base_point)
        self.robots = robots
        self.workers = max(1, workers)
        self.runs = 0
        self.on_runs = on_runs

    def point(self, s: Setting, robot: int) -> dict:
        fields, text = self.robots[robot]
        return dict(self.base, **fields, robot=text, k_low=s.k_low, ts=s.ts, k_high=s.k_high)

    def chunk_size(self, n: int) -> int:
        # ~3 chunks per worker: enough to keep every worker busy while the main process collects, few
        # enough that a chunk is seconds of work (Dask's per-task cost is milliseconds)
        return max(4, math.ceil(n / (3 * self.workers)))

    def _run(self, chunks: Iterable[list[tuple[Any, int]]], settings: dict[Any, Setting],
             on_chunk: Callable[[list[tuple[Any, int]], list[dict]], None],
             keep_going: Callable[[Any], bool] = lambda key: True) -> None:
        """Run chunks of (setting key, robot index), a window of 2 per worker in flight; on_chunk with each
        chunk's results; a chunk whose settings keep_going refuses is not submitted."""
        it = iter(chunks)
        inflight: dict = {}
        window = 2 * self.workers

        def fill() -> None:
            while len(inflight) < window:
                chunk = next(it, None)
                if chunk is None:
                    return
                chunk = [(key, r) for key, r in chunk if keep_going(key)]
                if not chunk:
                    continue
                inflight[self.pool.submit([self.point(settings[key], r) for key, r in chunk])] = chunk

        fill()
        while inflight:
            for f in self.pool.wait_first(set(inflight)):
                chunk = inflight.pop(f)
                results = f.result()["results"]
                for (key, r), res in zip(chunk, results):
                    if "error" in res:
                        s = settings[key]
                        raise TuneError(f"K_low {s.k_low:g}, Ts {s.ts:g}, robot {r}: {res['error']}")
                self.runs += len(results)
                self.on_runs(len(results))
                on_chunk(chunk, results)
            fill()

    def one(self, s: Setting, robots: range | list[int], min_success: float | None = None) -> Outcomes:
        """One setting over the robots. With min_success, no more chunks are started once even all the
        remaining robots succeeding could not lift the Wilson lower bound to it (the setting is infeasible)."""
        robots = list(robots)
        n = len(robots)
        got: dict[int, dict] = {}
        size = self.chunk_size(n)
        if min_success is not None:  # small chunks: an infeasible setting is seen after a few dozen runs
            size = min(size, EARLY_STOP_CHUNK)
        chunks = [[(0, r) for r in robots[i:i + size]] for i in range(0, n, size)]
        state = {"fail": 0}

        def on_chunk(chunk, results) -> None:
            for (_, r), res in zip(chunk, results):
                got[r] = res
                state["fail"] += 0 if res.get("success") else 1

        def keep_going(_key) -> bool:
            return min_success is None or wilson(n - state["fail"], n)[0] >= min_success

        self._run(chunks, {0: s}, on_chunk, keep_going)
        order = [r for r in robots if r in got]
        return Outcomes([bool(got[r].get("success")) for r in order],
                        [float(got[r].get("peak_hip_torque_Nm") or float("nan")) for r in order],
                        [str(got[r].get("outcome")) for r in order], n, stopped_early=len(order) < n)

    def many(self, settings: list[Setting], robots: range | list[int]) -> list[Outcomes]:
        """Every setting over every robot."""
        robots = list(robots)
        # the runs robot by robot (a robot's settings one after the other: the binding settles once for them),
        # cut into ~3 chunks per worker, at most MAX_RUNS_PER_CHUNK runs each
        pairs = [(j, r) for r in robots for j in range(len(settings))]
        size = min(MAX_RUNS_PER_CHUNK, max(1, math.ceil(len(pairs) / (3 * self.workers))))
        chunks = [pairs[i:i + size] for i in range(0, len(pairs), size)]
        got: dict[tuple[int, int], dict] = {}

        def on_chunk(chunk, results) -> None:
            for key, res in zip(chunk, results):
                got[key] = res

        self._run(chunks, dict(enumerate(settings)), on_chunk)
        out = []
        for j in range(len(settings)):
            rs = [got[(j, r)] for r in robots]
            out.append(Outcomes([bool(x.get("success")) for x in rs],
                                [float(x.get("peak_hip_torque_Nm") or float("nan")) for x in rs],
                                [str(x.get("outcome")) for x in rs], len(robots)))
        return out
