"""Read the time-series CSV that `trunk-sim run --trace` writes (one row per control cycle)."""
from __future__ import annotations

import csv
from dataclasses import dataclass
from pathlib import Path

import numpy as np


class TraceError(ValueError):
    """The trace file is missing, empty or malformed."""


@dataclass
class Trace:
    columns: dict[str, np.ndarray]
    phase: list[str]

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    def has(self, name: str) -> bool:
        return name in self.columns

    @property
    def t(self) -> np.ndarray:
        return self.columns["t_s"]

    def joint_count(self) -> int:
        n = 0
        while f"joint{n + 1}_angle_rad" in self.columns:
            n += 1
        return n

    def points(self) -> list[str]:
        """Names of the contact points, in the order the twin lists them."""
        return [c[:-len("_fy_N")] for c in self.columns if c.endswith("_fy_N")]


def read_trace(path: str | Path) -> Trace:
    path = Path(path)
    try:
        with path.open(newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if not header or "t_s" not in header:
                raise TraceError(f"{path}: not a trunk-sim trace (no header with t_s)")
            rows = list(reader)
    except OSError as e:
        raise TraceError(f"{path}: cannot read: {e.strerror}") from None
    if not rows:
        raise TraceError(f"{path}: the trace has no rows")
    phase_idx = header.index("phase") if "phase" in header else None
    cols: dict[str, list[float]] = {h: [] for i, h in enumerate(header) if i != phase_idx}
    phase: list[str] = []
    for line_no, row in enumerate(rows, start=2):
        if len(row) != len(header):
            raise TraceError(f"{path}:{line_no}: {len(row)} fields, the header has {len(header)}")
        for i, (h, v) in enumerate(zip(header, row)):
            if i == phase_idx:
                phase.append(v)
                continue
            try:
                cols[h].append(float(v))
            except ValueError:
                raise TraceError(f"{path}:{line_no}: column {h}: '{v}' is not a number") from None
    return Trace({k: np.asarray(v) for k, v in cols.items()}, phase)
