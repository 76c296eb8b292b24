"""The report's maps from Python: `feasibility_map(db, "A")` is the figure `./trunk report` draws for
model A (a matplotlib Figure through pyplot; nothing is saved). Re-exported as trunk_tools.feasibility_map.
"""
from __future__ import annotations

from pathlib import Path

from . import figures
from .data import Map, load_maps, reference_fixed


def find_map(db: Path | str, model: str, kd: float = 10.0, tension_tau: float = 0.0,
             hip_torque_limit: float = 0.0) -> Map:
    """The map of one settling group in a sweep database (the report's reference conditions for the
    parameters not named). ValueError listing what the database holds when it has no such map."""
    maps = load_maps(db)
    if not maps:
        raise ValueError(f"{db} holds no runs")
    fixed = reference_fixed(maps)
    want = dict(fixed, model=model, kd=float(kd), tension_tau=float(tension_tau),
                hip_torque_limit=float(hip_torque_limit))
    for m in maps:
        if all(m.group[n] == v for n, v in want.items()):
            return m
    held = "; ".join(sorted({m.name() for m in maps}))
    raise ValueError(f"{db} has no map for model {model}, Kd {kd:g}, tension_tau {tension_tau:g}, hip limit "
                     f"{hip_torque_limit:g} at the reference conditions (it holds: {held})")


def feasibility_map(db: Path | str, model: str, kd: float = 10.0, tension_tau: float = 0.0,
                    hip_torque_limit: float = 0.0, title: str | None = None):
    """The feasibility map of `model` (K_low against Ts, each point coloured by its outcome, dots at the
    points that were run, ticks at the sampled values) from the sweep database `db`, as a Figure."""
    m = find_map(db, model, kd, tension_tau, hip_torque_limit)
    return figures.map_figure(m, title or f"Feasibility map, {m.name()}")
