"""The fault matrix as a picture: one row per fault, one column per onset, each cell coloured by the end
posture (matrix.POSTURES), the head's impact speed written in where something touched the ground, and the
same fault under the zero-torque reaction beside it for comparison."""
from __future__ import annotations

from pathlib import Path

from ..outputs import write_with
from . import matrix

COLOURS = {"upright": "#2e7d32", "four_legs": "#81c784", "controlled_descent": "#fbc02d", "fall": "#d32f2f",
           "diverged": "#6a1b9a", None: "#bdbdbd"}


def _cell_text(posture: str | None, head_m_s: float | None) -> str:
    if head_m_s is not None:
        return f"{head_m_s:.1f}"
    return {"upright": "up", "four_legs": "4L"}.get(posture or "", "")


def figure(rows: list[matrix.Row], title: str):
    """A matplotlib Figure (the Agg backend: no display needed)."""
    from matplotlib.figure import Figure
    from matplotlib.patches import Patch

    faults = list(dict.fromkeys(r.fault for r in rows))
    onsets = list(dict.fromkeys(r.onset for r in rows))
    by = {(r.fault, r.onset): r for r in rows}
    compare = any(r.zero_torque is not None for r in rows)
    cols = len(onsets) * (2 if compare else 1)
    fig = Figure(figsize=(3.0 + 1.1 * cols, 1.2 + 0.3 * len(faults)), layout="constrained")
    ax = fig.add_subplot()
    for i, fault in enumerate(faults):
        for j, onset in enumerate(onsets):
            r = by.get((fault, onset))
            if r is None:
                continue
            cells = [(r.end_posture, r.impact_head_m_s, False)]
            if compare:
                zt = r.zero_torque or {}
                cells.append((zt.get("end_posture", r.end_posture), zt.get("impact_head_m_s", r.impact_head_m_s), True))
            for k, (posture, head, is_zt) in enumerate(cells):
                x = j * len(cells) + k
                ax.add_patch(_rect(x, i, COLOURS.get(posture, COLOURS[None]), 0.45 if is_zt else 1.0))
                ax.text(x + 0.5, i + 0.5, _cell_text(posture, head), ha="center", va="center", fontsize=7)
            if not r.as_specified:
                ax.add_patch(_rect(j * len(cells), i, "none", 1.0, width=len(cells), edge="black"))
    ax.set_xlim(0, cols)
    ax.set_ylim(len(faults), 0)
    ax.set_yticks([i + 0.5 for i in range(len(faults))], faults, fontsize=7)
    if compare:
        ax.set_xticks([j * 2 + k + 0.5 for j in range(len(onsets)) for k in range(2)],
                      [f"{o}\n{'graded' if k == 0 else 'zero torque'}" for o in onsets for k in range(2)], fontsize=7)
    else:
        ax.set_xticks([j + 0.5 for j in range(len(onsets))], onsets, fontsize=8)
    ax.xaxis.tick_top()
    ax.tick_params(length=0)
    ax.set_title(title, fontsize=9)
    handles = [Patch(color=COLOURS[p], label=p.replace("_", " ")) for p in matrix.POSTURES]
    handles.append(Patch(facecolor="none", edgecolor="black", label="not as specified"))
    fig.legend(handles=handles, loc="outside lower center", ncol=len(handles), fontsize=7, frameon=False)
    fig.text(0.01, 0.002, "cell text: the head's speed at impact, m/s (4L: on four legs, up: upright)", fontsize=6)
    return fig


def _rect(x: float, y: float, colour: str, alpha: float, width: float = 1.0, edge: str = "white"):
    from matplotlib.patches import Rectangle
    return Rectangle((x, y), width, 1, facecolor=colour, alpha=alpha, edgecolor=edge, linewidth=0.8 if edge == "black" else 0.5)


def save(rows: list[matrix.Row], out: Path | str, title: str) -> Path:
    """The picture as PNG at `out`, through the one writer (beside it, renamed when whole)."""
    fig = figure(rows, title)
    return write_with(out, lambda tmp: fig.savefig(tmp, dpi=130, format="png"))
