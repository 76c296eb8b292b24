"""The report's figures (matplotlib Figures; `save` writes one as PNG): feasibility maps, the zoom with the rigid trunk's feasible Ts,
the Kd comparison, quickest successful Ts, peak hip torques, torque traces, and the tau_T / hip limit
studies."""
from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.colors import ListedColormap
from matplotlib.patches import Patch, Rectangle
from matplotlib.ticker import FuncFormatter, LogLocator, MaxNLocator, NullFormatter

from ..outputs import write_with
from ..sim.run_plots import new_figure
from ..sweep.labels import LABEL_TEXT, LABELS, NOT_RUN
from .data import Map

COLOURS = {
    "success_static": "#1a9850", "success_dynamic": "#a6d96a", "fell_forward": "#d73027",
    "fell_backward": "#fc8d59", "not_upright": "#8c8c8c", "diverged": "#000000", "error": "#c51b7d",
    NOT_RUN: "#ffffff",
}
_CMAP = ListedColormap([COLOURS[l] for l in LABELS])
_INDEX = {l: i for i, l in enumerate(LABELS)}
DPI = 110
RIGID_COLOUR = "#2166ac"


def _codes(m: Map, cols: slice | None = None) -> np.ndarray:
    lab = m.labels if cols is None else m.labels[:, cols]
    return np.vectorize(lambda s: _INDEX.get(s, _INDEX["error"]))(lab).astype(float)


def _edges(v: list[float]) -> np.ndarray:
    v = np.asarray(v, dtype=float)
    if len(v) == 1:
        return np.array([v[0] - 0.5, v[0] + 0.5]) if v[0] else np.array([-0.5, 0.5])
    mid = (v[1:] + v[:-1]) / 2
    return np.concatenate([[v[0] - (mid[0] - v[0])], mid, [v[-1] + (v[-1] - mid[-1])]])


def sampled_ticks(values, max_ticks: int = 12) -> list[float]:
    """Tick positions at sampled values: all of them, or every k-th (first and last kept) when there are
    more than max_ticks."""
    v = sorted(float(x) for x in values)
    if len(v) <= max_ticks:
        return v
    k = -(-(len(v) - 1) // (max_ticks - 1))
    picked = v[::k]
    if picked[-1] != v[-1]:
        if v[-1] - picked[-1] < k * 0.5 * (v[-1] - v[0]) / (len(v) - 1):
            picked[-1] = v[-1]
        else:
            picked.append(v[-1])
    return picked


def _set_ticks(ax, axis: str, values) -> None:
    ticks = sampled_ticks(values)
    labels = [f"{t:g}" for t in ticks]
    (ax.set_xticks if axis == "x" else ax.set_yticks)(ticks, labels)


RUN_MARK = dict(marker=".", ls="none", color="k", ms=2.0, alpha=0.5)


def run_marker_handle():
    from matplotlib.lines import Line2D
    return Line2D([], [], label="run (a sampled point)", **dict(RUN_MARK, ms=5.0))


def _draw_map(ax, m: Map, ts_max: float | None = None) -> None:
    """The map's cells coloured by label, a dot at every point that was run (the others: inferred by
    adaptive refinement, or not run), ticks at sampled values."""
    ts = np.asarray(m.ts)
    cols = slice(0, int(np.searchsorted(ts, ts_max + 1e-9))) if ts_max is not None else slice(None)
    t = ts[cols]
    codes = _codes(m, cols)
    rigid = m.model == "rigid"
    yv = [0.0] if rigid else m.k
    ax.pcolormesh(_edges(list(t)), _edges(yv), codes, cmap=_CMAP, vmin=-0.5, vmax=len(LABELS) - 0.5,
                  shading="flat")
    rr, cc = np.nonzero(~m.inferred[:, cols] & (m.labels[:, cols] != NOT_RUN))
    ax.plot(t[cc], np.asarray(yv)[rr], **RUN_MARK)
    ax.set_xlabel("Ts [s]")
    _set_ticks(ax, "x", t)
    if rigid:
        ax.set_yticks([])
        ax.set_ylabel("rigid")
    else:
        ax.set_ylabel("K_low [N·m/rad]")
        _set_ticks(ax, "y", m.k)


def _legend(fig, present: set[str], extra: list | None = None) -> None:
    handles = [Patch(facecolor=COLOURS[l], edgecolor="0.6", label=LABEL_TEXT[l]) for l in LABELS if l in present]
    handles += [run_marker_handle()] + (extra or [])
    fig.legend(handles=handles, loc="lower center", ncol=min(len(handles), 5), frameon=False, fontsize=8)


def map_figure(m: Map, title: str, pyplot: bool = True):
    h = 1.6 if m.model == "rigid" else 4.2
    fig = new_figure((10, h + 0.9), pyplot)
    ax = fig.subplots()
    _draw_map(ax, m)
    ax.set_title(title, fontsize=10)
    _legend(fig, set(np.unique(m.labels)))
    fig.tight_layout(rect=(0, 0.12 if m.model == "rigid" else 0.07, 1, 1))
    return fig


def zoom_figure(maps: list[Map], rigid: Map | None, ts_max: float = 0.75, pyplot: bool = True):
    fig = new_figure((9, 2.6 * len(maps) + 1.0), pyplot)
    axes = fig.subplots(len(maps), 1, squeeze=False)
    present: set[str] = set()
    rigid_ok: list[float] = []
    if rigid is not None:
        s = rigid.success()[0]
        rigid_ok = [t for t, ok in zip(rigid.ts, s) if ok and t <= ts_max + 1e-9]
    for ax, m in zip(axes[:, 0], maps):
        _draw_map(ax, m, ts_max)
        present |= set(np.unique(m.labels[:, : int(np.searchsorted(m.ts, ts_max + 1e-9))]))
        ax.set_title(f"{m.name()}: Ts ≤ {ts_max:g} s", fontsize=10)
        if rigid_ok:
            # the rigid trunk's feasible Ts, as a band over the map's top and a line at its quickest
            ymax = m.k[-1] + (m.k[-1] - m.k[-2]) / 2 if len(m.k) > 1 else 1
            for t in rigid_ok:
                ax.add_patch(Rectangle((t - 0.005, ymax), 0.01, 0.06 * ymax, color=RIGID_COLOUR, clip_on=False))
            ax.axvline(min(rigid_ok), color=RIGID_COLOUR, ls="--", lw=1.2)
        ax.set_xlim(m.ts[0] - 0.005, min(ts_max, m.ts[-1]) + 0.005)
    extra = []
    if rigid_ok:  # legend entries only for what is drawn
        from matplotlib.lines import Line2D
        extra = [Patch(facecolor=RIGID_COLOUR, label="Ts at which the rigid trunk succeeds"),
                 Line2D([], [], color=RIGID_COLOUR, ls="--", label=f"rigid trunk's quickest: {min(rigid_ok):g} s")]
    _legend(fig, present, extra)
    fig.tight_layout(rect=(0, 0.06, 1, 1))
    return fig


def kd_figure(maps: list[Map], pyplot: bool = True):
    fig = new_figure((10, 3.0 * len(maps) + 0.9), pyplot)
    axes = fig.subplots(len(maps), 1, squeeze=False, sharex=True)
    present: set[str] = set()
    for ax, m in zip(axes[:, 0], maps):
        _draw_map(ax, m)
        present |= set(np.unique(m.labels))
        n_ok = int(m.success().sum())
        ax.set_title(f"{m.name()}: {n_ok} of {m.labels.size} points succeed", fontsize=10)
    _legend(fig, present)
    fig.tight_layout(rect=(0, 0.05, 1, 1))
    return fig


def quickest_figure(maps: list[Map], rigid: Map | None, pyplot: bool = True):
    fig = new_figure((8, 4.5), pyplot)
    ax = fig.subplots()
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
    if maps:
        _set_ticks(ax, "x", sorted({k for m in maps for k in m.k}))
    ax.set_ylabel("quickest successful Ts [s]")
    ax.set_title("Quickest successful transition per K_low", fontsize=10)
    ax.grid(True, lw=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    fig.tight_layout()
    return fig


def peak_hip_figure(maps: list[Map], rigid: Map | None, pyplot: bool = True):
    """For each Ts: the lowest and highest peak |hip torque| among the successful runs (over K_low)."""
    fig = new_figure((9, 4.5), pyplot)
    ax = fig.subplots()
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
        (line,) = ax.plot(ts, lo, "o-", ms=3, label=("rigid trunk" if m.model == "rigid" else f"{m.name()}: lowest"),
                          **style)
        if m.model != "rigid" and any(h > l for h, l in zip(hi, lo)):
            ax.fill_between(ts, lo, hi, color=line.get_color(), alpha=0.15, label=f"{m.name()}: lowest to highest")
    ax.set_xscale("log")
    ax.xaxis.set_major_locator(LogLocator(subs=(1.0, 2.0, 5.0)))
    ax.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.xaxis.set_minor_formatter(NullFormatter())
    ax.yaxis.set_major_locator(MaxNLocator(8))
    ax.yaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    ax.set_ylim(bottom=0)
    ax.set_xlabel("Ts [s] (log scale; dots: the sampled Ts)")
    ax.set_ylabel("peak |hip torque| [N·m]")
    ax.set_title("Peak hip torque of successful transitions (over K_low at each Ts)", fontsize=10)
    ax.grid(True, which="both", lw=0.3)
    if ax.get_legend_handles_labels()[0]:
        ax.legend(fontsize=8)
    else:
        ax.text(0.5, 0.5, "no successful run", transform=ax.transAxes, ha="center")
    fig.tight_layout()
    return fig


def trace_figure(trace, rigid_trace, ts_s: float, title: str, pyplot: bool = True):
    """Hip and trunk-joint torques over 0..2*Ts (the rigid trunk's hip torque at the same Ts, dashed)."""
    fig = new_figure((9, 6), pyplot)
    axes = fig.subplots(2, 1, sharex=True)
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
        a.axvline(ts_s, color="k", lw=0.5, ls=":", label=f"t = Ts = {ts_s:g} s: support removed")
        a.grid(True, lw=0.3)
    axes[0].legend(fontsize=8)
    axes[0].set_xlim(0, 2 * ts_s)
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    return fig


def beyond_figure(series: dict[str, list[tuple[float, int, int, float | None]]], xlabel: str, title: str,
                  zero_is_none: bool = False, pyplot: bool = True):
    """series: name -> [(parameter, successes, points, quickest Ts)] -- the feasible region's size.
    zero_is_none: parameter 0 means "no limit", drawn at the right end."""
    fig = new_figure((11, 4), pyplot)
    axes = fig.subplots(1, 2, sharex=True)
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
    return fig


def save(fig, out: Path) -> Path:
    """The figure as PNG at `out` (complete, then renamed into place)."""
    return write_with(out, lambda tmp: fig.savefig(tmp, dpi=DPI, format="png"))
