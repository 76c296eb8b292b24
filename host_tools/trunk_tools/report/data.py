"""The sweep database as maps: one map per settling group (model, Kd, tau_T, hip limit, and the fixed
parameters), K_low rows x Ts columns, each cell a label (outcome, successes split static/dynamic).

The axes of a map are those of the sweeps that covered it (table `sweeps`), or the values its rows
hold. Where an adaptive sweep covered a map, the points it did not run get the label their run
neighbours along Ts share (sweep/adaptive.py's infer) and count as *inferred*; elsewhere a point without a
row is `not_run`.
"""
from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np

from ..sweep import db as sweep_db
from ..sweep.adaptive import infer
from ..sweep.labels import NOT_RUN, UNKNOWN, row_label
from ..sweep.grid import SETTLE_NAMES, SweepSpec
from ..sweep.native import load, module_dir

@dataclass
class Map:
    group: dict                # the settling group's parameters (SETTLE_NAMES)
    k: list[float]             # rows (the rigid trunk: one, K_high)
    ts: list[float]            # columns
    labels: np.ndarray         # (rows, cols) of str
    inferred: np.ndarray       # (rows, cols) bool: label from adaptive inference, not a run
    rows: dict = field(default_factory=dict)  # (k, ts) -> sqlite3.Row of the runs stored
    adaptive: bool = False

    @property
    def model(self) -> str:
        return self.group["model"]

    def success(self) -> np.ndarray:
        return np.char.startswith(self.labels.astype(str), "success")

    def quickest_per_k(self) -> list[float | None]:
        s = self.success()
        return [self.ts[int(np.argmax(s[r]))] if s[r].any() else None for r in range(len(self.k))]

    def quickest(self) -> tuple[float, float] | None:
        """(Ts, K_low) of the quickest success (lowest K_low among ties), from run points only."""
        best = None
        for (k, t), row in self.rows.items():
            if row["success"] and (best is None or (t, k) < best):
                best = (t, k)
        return None if best is None else (best[0], best[1])

    def name(self) -> str:
        g = self.group
        s = f"model {g['model']}, Kd {g['kd']:g}"
        if g["tension_tau"]:
            s += f", τT {g['tension_tau']:g} s"
        if g["hip_torque_limit"]:
            s += f", hip limit {g['hip_torque_limit']:g} N·m"
        return s


def _default_fixed() -> dict:
    try:
        d = load(module_dir()).default_point()
    except Exception:  # the report also reads a database without a build
        d = {"k_high": 5000.0, "support": "arm+ground", "friction": "two-branch", "settle": 1.0, "hold": 2.0,
             "pitch_limit_deg": 0.0, "upright_fraction": 0.8, "dt": 0.001, "dt_support": 0.001,
             "control_period_us": 1000}
    return {n: d[n] for n in SETTLE_NAMES if n not in ("model", "kd", "tension_tau", "hip_torque_limit")}


def load_maps(db) -> list[Map]:
    con = sweep_db.connect(db, readonly=True)
    try:
        groups: dict[tuple, dict] = {}
        for row in con.execute("SELECT * FROM runs"):
            key = tuple(row[n] for n in SETTLE_NAMES)
            groups.setdefault(key, {})[(row["k_low"], row["ts"])] = row
        covered: dict[tuple, dict] = {}
        for sw in sweep_db.sweeps(con):
            if not sw["spec"]:
                continue
            spec = SweepSpec.from_json(sw["spec"])
            for g in spec.groups():
                key = tuple(g[n] for n in SETTLE_NAMES)
                c = covered.setdefault(key, {"k": set(), "ts": set(), "adaptive": False})
                c["k"].update(spec.k_axis(g))
                c["ts"].update(spec.ts)
                c["adaptive"] |= bool(sw["adaptive"])
    finally:
        con.close()
    maps = []
    for key, pts in groups.items():
        c = covered.get(key)
        ks = sorted(c["k"] | {k for k, _ in pts}) if c else sorted({k for k, _ in pts})
        tss = sorted(c["ts"] | {t for _, t in pts}) if c else sorted({t for _, t in pts})
        adaptive = bool(c and c["adaptive"])
        lab = np.full((len(ks), len(tss)), NOT_RUN, dtype=object)
        inf = np.zeros((len(ks), len(tss)), dtype=bool)
        ti = {t: j for j, t in enumerate(tss)}
        for r, k in enumerate(ks):
            known = {ti[t]: row_label(row) for (kk, t), row in pts.items() if kk == k}
            filled = infer(known, len(tss)) if adaptive else [known.get(j, NOT_RUN) for j in range(len(tss))]
            for j, l in enumerate(filled):
                lab[r, j] = NOT_RUN if l == UNKNOWN else l
                inf[r, j] = j not in known and l not in (UNKNOWN, NOT_RUN)
        maps.append(Map(dict(zip(SETTLE_NAMES, key)), ks, tss, lab, inf, pts, adaptive))
    maps.sort(key=lambda m: (m.group["model"], m.group["kd"], m.group["tension_tau"], m.group["hip_torque_limit"],
                             json.dumps({k: m.group[k] for k in SETTLE_NAMES}, sort_keys=True)))
    return maps


def reference_fixed(maps: list[Map]) -> dict:
    """The fixed parameters the report's main sections compare under: trunk-sim's defaults when some
    map has them, else those of the maps holding the most runs."""
    default = _default_fixed()
    names = list(default)
    if any(all(m.group[n] == default[n] for n in names) for m in maps):
        return default
    count: dict[tuple, int] = {}
    for m in maps:
        key = tuple(m.group[n] for n in names)
        count[key] = count.get(key, 0) + len(m.rows)
    best = max(count, key=count.get)
    return dict(zip(names, best))


def is_base(m: Map, fixed: dict, kd: float | None = 10.0) -> bool:
    """The article's conditions: default fixed parameters, ideal winch, no hip limit (and Kd if given)."""
    g = m.group
    return (all(g[n] == v for n, v in fixed.items()) and g["tension_tau"] == 0.0 and g["hip_torque_limit"] == 0.0
            and (kd is None or g["kd"] == kd))
