"""The time series of a run: the CSV that `trunk-sim run --trace` writes (one row per control cycle), as
numpy arrays by column name (`trace["hip_torque_Nm"]`, `trace.hip_torque_Nm`, `trace.t`), and as a pandas
DataFrame (`trace.to_dataframe()`; pandas is pinned in requirements.txt and imported only there, so the
rest works without it)."""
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

    def __getattr__(self, name: str) -> np.ndarray:
        # a column as an attribute (trace.hip_torque_Nm); only called when no real attribute matches
        columns = self.__dict__.get("columns")
        if columns is not None and name in columns:
            return columns[name]
        raise AttributeError(f"the trace has no column or attribute '{name}'")

    def __dir__(self) -> list[str]:
        return sorted(set(super().__dir__()) | set(self.columns))

    def __len__(self) -> int:
        return len(self.t)

    @property
    def names(self) -> list[str]:
        """Every column, in the file's order ('phase' is the firmware's state per row, as text)."""
        return ["phase", *self.columns]

    def to_dataframe(self):
        """The trace as a pandas DataFrame (one column per CSV column, 'phase' as text), if pandas is
        installed; ImportError saying so otherwise."""
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Trace.to_dataframe() needs pandas (./trunk setup installs the pinned version of "
                              "host_tools/requirements.txt); the columns are numpy arrays in trace.columns") from None
        data = {"t_s": self.t, "phase": list(self.phase)}
        data.update({k: v for k, v in self.columns.items() if k != "t_s"})
        return pd.DataFrame(data)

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

    def chain(self) -> list[str]:
        """The trunk's points from the hip to the head (those with positions in the trace)."""
        names = ["hip"] + [f"joint{j}" for j in range(1, self.joint_count() + 1)] + ["head"]
        return [c for c in names if f"{c}_x_m" in self.columns]

    def trunk_length_m(self) -> float:
        """The trunk's length, hip to head along the links (rigid links: the first row's is every row's)."""
        c = self.chain()
        return float(sum(np.hypot(self[f"{b}_x_m"][0] - self[f"{a}_x_m"][0], self[f"{b}_y_m"][0] - self[f"{a}_y_m"][0])
                         for a, b in zip(c, c[1:])))

    def trunk_pitch_rad(self) -> np.ndarray:
        """The trunk's pitch: the hip-to-head line's angle above the horizontal (0 in the four-legged
        posture with the trunk pointing forward, pi/2 upright, beyond pi/2 leaning backward)."""
        return np.arctan2(self["head_y_m"] - self["hip_y_m"], self["head_x_m"] - self["hip_x_m"])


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
