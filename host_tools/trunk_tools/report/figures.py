"""The report's figures (matplotlib, PNG): feasibility maps, the zoom with the rigid trunk's feasible Ts,
the Kd comparison, quickest successful Ts, peak hip torques, torque traces, and the tau_T / hip limit
studies."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.colors import ListedColormap  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from ..sweep.labels import LABEL_TEXT, LABELS, NOT_RUN  # noqa: E402
from .data import Map  # noqa: E402

COLOURS = {
    "success_static": "#1a9850", "success_dynamic": "#a6d96a", "fell_forward": "#d73027",
    "fell_backward": "#fc8d59", "not_upright": "#8c8c8c", "diverged": "#000000", "error": "#c51b7d",
    NOT_RUN: "#ffffff",
}
_CMAP = ListedColormap([COLOURS[l] for l in LABELS])
_INDEX = {l: i for i, l in enumerate(LABELS)}
DPI = 110


def _codes(m: Map, cols: slice | None = None) -> np.ndarray:
    lab = m.labels if cols is None else m.labels[:, cols]
    return np.vectorize(lambda s: _INDEX.get(s, _INDEX["error"]))(lab).astype(float)


def _edges(v: list[float]) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5]) if v[0] else np.array([-0.5, 0.5])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def _draw_map(ax, m: Map, ts_max: float | None = None, mark_inferred: bool = True) -> None:
    ts = np.asarray(m.ts)
    cols = slice(0, int(np.searchsorted(ts, ts_max + 1e-9))) if ts_max is not None else slice(None)
    t = ts[cols]
    codes = _codes(m, cols)
    rigid = m.model == "rigid"
    yv = [0.0] if rigid else m.k
    ax.pcolormesh(_edges(list(t)), _edges(yv), codes, cmap=_CMAP, vmin=-0.5, vmax=len(LABELS) - 0.5,
                  shading="flat")
    if mark_inferred and m.inferred[:, cols].any() and codes.size < 20000:
        rr, cc = np.nonzero(~m.inferred[:, cols] & (m.labels[:, cols] != NOT_RUN))
        ax.plot(t[cc], np.asarray(yv)[rr], ".", color="k", ms=1.0, alpha=0.35)
    ax.set_xlabel("Ts [s]")
    if rigid:
        ax.set_yticks([])
        ax.set_ylabel("rigid")
    else:
        ax.set_ylabel("K_low [N·m/rad]")


def _legend(fig, present: set[str], extra: list | None = None) -> None:
    handles = [Patch(facecolor=COLOURS[l], edgecolor="0.6", label=LABEL_TEXT[l]) for l in LABELS if l in present]
    fig.legend(handles=handles + (extra or []), loc="lower center", ncol=min(len(handles) + len(extra or []), 5),
               frameon=False, fontsize=8)


def map_figure(m: Map, out: Path, title: str) -> Path:
    h = 1.6 if m.model == "rigid" else 4.2
    fig, ax = plt.subplots(figsize=(10, h + 0.9))
    _draw_map(ax, m)
    ax.set_title(title, fontsize=10)
    _legend(fig, set(np.unique(m.labels)))
    fig.tight_layout(rect=(0, 0.12 if m.model == "rigid" else 0.07, 1, 1))
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def zoom_figure(maps: list[Map], rigid: Map | None, out: Path, ts_max: float = 0.75) -> Path:
    fig, axes = plt.subplots(len(maps), 1, figsize=(9, 2.6 * len(maps) + 1.0), squeeze=False)
    present: set[str] = set()
    rigid_ok: list[float] = []
    if rigid is not None:
        s = rigid.success()[0]
        rigid_ok = [t for t, ok in zip(rigid.ts, s) if ok and t <= ts_max + 1e-9]
    for ax, m in zip(axes[:, 0], maps):
        _draw_map(ax, m, ts_max)
        present |= set(np.unique(m.labels[:, : int(np.searchsorted(m.ts, ts_max + 1e-9))]))
        ax.set_title(f"{m.name()}: Ts ≤ {ts_max:g} s", fontsize=10)
        if rigid is not None:
            # the rigid trunk's feasible Ts, as a band over the map's top and a line at its quickest
            ymax = m.k[-1] + (m.k[-1] - m.k[-2]) / 2 if len(m.k) > 1 else 1
            for t in rigid_ok:
                ax.add_patch(plt.Rectangle((t - 0.005, ymax), 0.01, 0.06 * ymax, color="#2166ac", clip_on=False))
            if rigid_ok:
                ax.axvline(min(rigid_ok), color="#2166ac", ls="--", lw=1.2)
        ax.set_xlim(m.ts[0] - 0.005, min(ts_max, m.ts[-1]) + 0.005)
    extra = [Patch(facecolor="#2166ac", label="rigid trunk succeeds (band); dashed: its quickest Ts")] if rigid else []
    _legend(fig, present, extra)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def kd_figure(maps: list[Map], out: Path) -> Path:
    fig, axes = plt.subplots(len(maps), 1, figsize=(10, 3.0 * len(maps) + 0.9), squeeze=False, sharex=True)
    present: set[str] = set()
    for ax, m in zip(axes[:, 0], maps):
        _draw_map(ax, m)
        present |= set(np.unique(m.labels))
        n_ok = int(m.success().sum())
        ax.set_title(f"{m.name()}: {n_ok} of {m.labels.size} points succeed", fontsize=10)
    _legend(fig, present)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def quickest_figure(maps: list[Map], rigid: Map | None, out: Path) -> Path:
    fig, ax = plt.subplots(figsize=(8, 4.5))
    for m in maps:
        q = m.quickest_per_k()
        k = [kk for kk, t in zip(m.k, q) if t is not None]
        t = [t for t in q if t is not None]
        ax.plot(k, t, "o-", ms=4, label=m.name())
    if rigid is not None:
        rq = rigid.quickest_per_k()[0]
        if rq is not None:
            ax.axhline(rq, color="k", ls="--", label=f"rigid trunk: {rq:g} s")
    ax.set_xlabel("K_low [N·m/rad]")
    ax.set_ylabel("quickest successful Ts [s]")
    ax.set_title("Quickest successful transition per K_low", fontsize=10)
    ax.grid(True, lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def peak_hip_figure(maps: list[Map], rigid: Map | None, out: Path) -> Path:
    """For each Ts: the lowest and highest peak |hip torque| among the successful runs (over K_low)."""
    fig, ax = plt.subplots(figsize=(9, 4.5))
    for m in maps + ([rigid] if rigid is not None else []):
        by_t: dict[float, list[float]] = {}
        for (k, t), row in m.rows.items():
            if row["success"] and row["peak_hip_torque_Nm"] is not None:
                by_t.setdefault(t, []).append(row["peak_hip_torque_Nm"])
        if not by_t:
            continue
        ts = sorted(by_t)
        lo = [min(by_t[t]) for t in ts]
        hi = [max(by_t[t]) for t in ts]
        style = dict(color="k", lw=1.5) if m.model == "rigid" else {}
        (line,) = ax.plot(ts, lo, label=("rigid trunk" if m.model == "rigid" else m.name()), **style)
        if m.model != "rigid":
            ax.fill_between(ts, lo, hi, color=line.get_color(), alpha=0.15)
    ax.set_xscale("log")
    ax.set_xlabel("Ts [s]")
    ax.set_ylabel("peak |hip torque| [N·m]")
    ax.set_title("Peak hip torque of successful transitions (line: lowest over K_low; band: to the highest)",
                 fontsize=10)
    ax.grid(True, which="both", lw=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def trace_figure(trace, rigid_trace, ts_s: float, title: str, out: Path) -> Path:
    """Hip and trunk-joint torques over 0..2*Ts (the rigid trunk's hip torque at the same Ts, dashed)."""
    fig, axes = plt.subplots(2, 1, figsize=(9, 6), sharex=True)
    t = trace.t
    sel = (t >= 0) & (t <= 2 * ts_s + 1e-9)
    axes[0].plot(t[sel], trace["hip_torque_Nm"][sel], label="hip τh")
    if rigid_trace is not None:
        rt = rigid_trace.t
        rs = (rt >= 0) & (rt <= 2 * ts_s + 1e-9)
        axes[0].plot(rt[rs], rigid_trace["hip_torque_Nm"][rs], "k--", lw=1, label="hip τh, rigid trunk")
    axes[0].set_ylabel("hip torque [N·m]")
    axes[0].legend(fontsize=8)
    n = trace.joint_count()
    for j in range(1, n + 1):
        axes[1].plot(t[sel], trace[f"joint{j}_torque_Nm"][sel], label=f"trunk joint {j} τ{j}")
    axes[1].set_ylabel("trunk joint torque [N·m]")
    axes[1].set_xlabel("t [s]")
    if n:
        axes[1].legend(fontsize=8)
    for a in axes:
        a.axvline(ts_s, color="k", lw=0.5, ls=":")
        a.grid(True, lw=0.3)
    axes[0].set_xlim(0, 2 * ts_s)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out


def beyond_figure(series: dict[str, list[tuple[float, int, int, float | None]]], xlabel: str, title: str,
                  out: Path, zero_is_none: bool = False) -> Path:
    """series: name -> [(parameter, successes, points, quickest Ts)] -- the feasible region's size.
    zero_is_none: parameter 0 means "no limit", drawn at the right end."""
    fig, axes = plt.subplots(1, 2, figsize=(11, 4), sharex=True)
    top = max((p[0] for pts in series.values() for p in pts), default=1.0) or 1.0
    none_x = 1.25 * top
    for name, pts in series.items():
        if zero_is_none:
            pts = [(none_x if p[0] == 0 else p[0],) + tuple(p[1:]) for p in pts]
        pts = sorted(pts)
        x = [p[0] for p in pts]
        axes[0].plot(x, [100.0 * p[1] / p[2] for p in pts], "o-", ms=4, label=name)
        q = [(p[0], p[3]) for p in pts if p[3] is not None]
        if q:
            axes[1].plot([a for a, _ in q], [b for _, b in q], "o-", ms=4, label=name)
    axes[0].set_ylabel("successful points of the map [%]")
    axes[1].set_ylabel("quickest successful Ts [s]")
    for a in axes:
        a.set_xlabel(xlabel)
        a.grid(True, lw=0.3)
        a.legend(fontsize=8)
        if zero_is_none:
            ticks = [t for t in a.get_xticks() if 0 <= t < none_x * 0.9] + [none_x]
            a.set_xticks(ticks, [f"{t:g}" for t in ticks[:-1]] + ["none"])
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    fig.savefig(out, dpi=DPI)
    plt.close(fig)
    return out
