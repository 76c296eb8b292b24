"""Figures of one run from its trace: what happened over time (`run_figure`) and the robot as a stick
figure through the run (`run_animation`).

Both return matplotlib objects and save nothing: a notebook shows them inline, a script shows or saves
them. No backend is selected here. `save_run_plot` / `save_run_animation` are what the command lines use:
they draw on a Figure that pyplot does not manage (no backend, no window, nothing left open) and write
the file (complete, then renamed into place).

The run figure, top to bottom, over t = -0.2 s to the end (t = 0 is the host's START):
  1. hip angle θh and its target θd;
  2. hip torque τh;
  3. the trunk's pitch (hip-to-head line above the horizontal; 90° upright) and the head's height, with
     the point that touched the ground in a fall (its height, and a cross where it touched);
  4. the trunk joint angles;
  5. the trunk joint torques with the stiffness Kp(t) on the right axis (4 and 5 not for the rigid trunk).
Every panel marks t = 0, t = Ts (the support removed), the outcome (the fall's instant and point, or
when the trunk first came within 5° of upright, and the end of the run) and shades t > 2·Ts; each of
these is in the legend.
"""
from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..outputs import write_with
from .trace import Trace

OUTCOME_TEXT = {"success": "success", "fell_forward": "fell forward", "fell_backward": "fell backward",
                "not_upright": "not upright", "diverged": "diverged"}
FALL_COLOUR = "#d62728"
UPRIGHT_COLOUR = "#2ca02c"
FOCUS_GREY = "0.93"


def new_figure(figsize: tuple[float, float], pyplot: bool = True):
    """A Figure: through pyplot (shown by plt.show() and inline in notebooks) or, for files only, one
    pyplot does not know (no backend involved, freed with its last reference)."""
    if pyplot:
        import matplotlib.pyplot as plt
        return plt.figure(figsize=figsize)
    from matplotlib.figure import Figure
    return Figure(figsize=figsize)


def fmt_number(v: float) -> str:
    """A parameter's value as people write it: 200, 0.15, 1e-05 (never 200.000000)."""
    return f"{v:g}"


@dataclass
class Outcome:
    """What the run figure marks, from the run's JSON (`trunk-sim run --json`)."""
    outcome: str | None = None
    failure_detail: str = ""
    t_failure_s: float | None = None
    t_upright_s: float | None = None
    t_end_s: float | None = None
    k_low: float | None = None
    k_high: float | None = None

    @classmethod
    def from_json(cls, result: dict | None) -> "Outcome":
        if not result:
            return cls()
        p = result.get("params") or {}
        return cls(result.get("outcome"), result.get("failure_detail") or "", result.get("t_failure_s"),
                   result.get("t_upright_s"), result.get("t_end_s"), p.get("k_low"), p.get("k_high"))

    def fell(self) -> bool:
        return self.outcome in ("fell_forward", "fell_backward") and self.t_failure_s is not None

    def touching_point(self) -> str | None:
        """The fall-detection point that touched the ground (None for a pitch-limit fall or no fall)."""
        return self.failure_detail if self.fell() and self.failure_detail not in ("", "pitch_limit") else None

    def fall_text(self) -> str:
        what = OUTCOME_TEXT.get(self.outcome or "", self.outcome or "")
        if self.failure_detail == "pitch_limit":
            how = "the lower body passed the pitch limit"
        elif self.failure_detail:
            how = f"the {self.failure_detail.replace('_', ' ')} touched the ground"
        else:
            how = "failure"
        return f"{what} at t = {self.t_failure_s:.3f} s: {how}"


def default_title(result: dict | None) -> str:
    if not result:
        return "trunk transition"
    p = result.get("params") or {}
    parts = [f"model {p.get('model', '?')}"]
    if p.get("model") != "rigid" and p.get("k_low") is not None:
        parts.append(f"K_low {fmt_number(p['k_low'])} N·m/rad")
    if p.get("ts") is not None:
        parts.append(f"Ts {fmt_number(p['ts'])} s")
    if p.get("kd") is not None:
        parts.append(f"Kd {fmt_number(p['kd'])} N·m·s/rad")
    return ", ".join(parts) + f": {OUTCOME_TEXT.get(result.get('outcome', ''), result.get('outcome', '?'))}"


def run_figure(trace: Trace, ts_s: float, title: str = "", result: dict | None = None, pyplot: bool = True):
    """The run's figure (module docstring), as a matplotlib Figure. `result`: the run's JSON, for the
    outcome markers and the title (without it, e.g. from a HIL recording, the trace alone is drawn)."""
    oc = Outcome.from_json(result)
    t = trace.t
    n = trace.joint_count()
    fig = new_figure((10, 13 if n else 8.5), pyplot)
    axes = fig.subplots(5 if n else 3, 1, sharex=True)
    t_focus = max(2.0 * ts_s, 0.5)
    t_last = float(t[-1])

    ax = axes[0]
    ax.plot(t, np.degrees(trace["hip_angle_rad"]), label="hip angle θh")
    ax.plot(t, np.degrees(trace["hip_target_rad"]), "--", label="target θd")
    ax.set_ylabel("hip angle [deg]")

    ax = axes[1]
    ax.plot(t, trace["hip_torque_Nm"], label="hip torque τh")
    ax.set_ylabel("hip torque [N·m]")

    ax = axes[2]
    ax.plot(t, np.degrees(np.unwrap(trace.trunk_pitch_rad())), color="C0", label="trunk pitch (hip → head)")
    ax.axhline(90.0, color="C0", lw=0.6, ls="--", label="trunk upright: 90°")
    ax.set_ylabel("trunk pitch [deg]")
    hx = ax.twinx()
    hx.plot(t, trace["head_y_m"], color="C1", label="head height")
    point = oc.touching_point()
    if point and trace.has(f"{point}_y_m"):
        y = trace[f"{point}_y_m"]
        i = int(np.clip(np.searchsorted(t, oc.t_failure_s), 0, len(t) - 1))
        if point != "head":
            hx.plot(t, y, color=FALL_COLOUR, lw=0.8, label=f"{point} height")
        hx.plot([t[i]], [y[i]], "x", color=FALL_COLOUR, ms=10, mew=2, label=f"{point} touches the ground")
    hx.axhline(0.0, color="saddlebrown", lw=0.8, label="ground")
    hx.set_ylabel("height [m]")
    axes_pitch = (ax, hx)

    axes_torque: tuple = ()
    if n:  # the rigid trunk has no trunk joint (and no use for a stiffness)
        ax = axes[3]
        for j in range(1, n + 1):
            ax.plot(t, np.degrees(trace[f"joint{j}_angle_rad"]), label=f"joint {j} θ{j}")
        ax.set_ylabel("trunk joint angle [deg]")
        ax = axes[4]
        for j in range(1, n + 1):
            ax.plot(t, trace[f"joint{j}_torque_Nm"], label=f"joint {j} τ{j}")
        ax.set_ylabel("trunk joint torque [N·m]")
        kx = ax.twinx()
        k_label = "stiffness Kp(t)"
        if oc.k_low is not None and oc.k_high is not None:
            k_label += f": K_high {fmt_number(oc.k_high)} → K_low {fmt_number(oc.k_low)} → K_high"
        kx.plot(t, trace["stiffness_Nm_rad"], color="grey", lw=0.9, label=k_label)
        kx.set_ylabel("Kp [N·m/rad]", color="grey")
        axes_torque = (ax, kx)
    axes[-1].set_xlabel("t [s] (0: the host's START)")

    for a in axes:
        a.axvline(0.0, color="k", lw=0.8, label="t = 0: START")
        a.axvline(ts_s, color="k", lw=0.8, ls=":", label=f"t = Ts = {fmt_number(ts_s)} s: support removed")
        if t_last > t_focus:
            a.axvspan(t_focus, t_last, color=FOCUS_GREY, zorder=-1,
                      label=f"t > 2·Ts = {fmt_number(t_focus)} s" if t_focus == 2.0 * ts_s else f"t > {fmt_number(t_focus)} s")
        if oc.t_upright_s is not None:
            a.axvline(oc.t_upright_s, color=UPRIGHT_COLOUR, lw=1.2, ls="--",
                      label=f"upright (within 5°) at t = {oc.t_upright_s:.3f} s")
        if oc.fell():
            a.axvline(oc.t_failure_s, color=FALL_COLOUR, lw=1.5, label=oc.fall_text())
        elif oc.outcome is not None:
            if oc.t_end_s is not None:
                a.axvline(oc.t_end_s, color=UPRIGHT_COLOUR if oc.outcome == "success" else FALL_COLOUR, lw=1.2,
                          label=f"end t = {oc.t_end_s:g} s: {OUTCOME_TEXT.get(oc.outcome, oc.outcome)}")
        a.grid(True, lw=0.3)
    for a in axes:
        pair = axes_pitch if a is axes[2] else axes_torque if n and a is axes[4] else (a,)
        handles, labels = [], []
        for p in pair:
            h, lab = p.get_legend_handles_labels()
            handles += h
            labels += lab
        # the time markers once, in the top panel's legend; each panel lists its own curves
        if a is not axes[0]:
            keep = [i for i, lab in enumerate(labels) if not _is_time_marker(lab)]
            handles, labels = [handles[i] for i in keep], [labels[i] for i in keep]
        if handles:
            a.legend(handles, labels, loc="upper left", fontsize=7, framealpha=0.85)
    axes[0].set_xlim(max(float(t[0]), -0.2), t_last + 0.02 * (t_last - max(float(t[0]), -0.2)))
    fig.suptitle(title or default_title(result))
    fig.tight_layout()
    return fig


def _is_time_marker(label: str) -> bool:
    return label.startswith(("t = ", "t > ", "upright (", "end t = ")) or " at t = " in label


def save_run_plot(trace: Trace, out: str | Path, ts_s: float, title: str = "", result: dict | None = None,
                  dpi: int = 110) -> Path:
    """The run figure written to `out` (PNG, or any format matplotlib knows by the suffix)."""
    fig = run_figure(trace, ts_s, title, result, pyplot=False)
    return write_with(out, lambda tmp: fig.savefig(tmp, dpi=dpi, format=Path(out).suffix.lstrip(".") or "png"))


class RunAnimation:
    """The robot as a stick figure through the run: ground, foot, leg, trunk, the support arm while it
    holds, and an arrow for each contact point that carries a force. `figure`, `animation` (a
    matplotlib FuncAnimation), `draw(i)` for the trace's row i, `save(path)` (GIF)."""

    FORCE_SCALE_N_PER_M = 2000.0  # an arrow of 1 m is a force of 2000 N

    def __init__(self, trace: Trace, title: str = "", fps: int = 25, pyplot: bool = True):
        from matplotlib.animation import FuncAnimation
        from matplotlib.lines import Line2D

        self.trace, self.fps = trace, fps
        t = trace.t
        self.points = trace.points()
        self.chain = trace.chain()
        step = max(1, int(round(1.0 / (fps * np.median(np.diff(t)))))) if len(t) > 1 else 1
        self.frames = list(range(0, len(t), step))
        self.figure = fig = new_figure((8, 6), pyplot)
        self.ax = ax = fig.add_subplot()
        ax.set_aspect("equal")
        x0, x1, y0, y1 = self._extent()
        ax.set_xlim(x0, x1)
        ax.set_ylim(y0, y1)
        ax.set_xlabel("x [m] (forward)")
        ax.set_ylabel("y [m] (up)")
        ax.grid(True, lw=0.3)
        ax.axhline(0.0, color="saddlebrown", lw=2, label="ground")
        (self.foot,) = ax.plot([], [], "k-", lw=3, label="foot (heel–toe)")
        (self.leg,) = ax.plot([], [], "b-", lw=3, label="leg")
        (self.trunk,) = ax.plot([], [], "r-o", lw=3, ms=4, label="trunk (joints as dots)")
        (self.arm,) = ax.plot([], [], "g--", lw=1, label="support arm (while it holds)")
        n = len(self.points)
        self.quiver = ax.quiver(np.zeros(n), np.zeros(n), np.zeros(n), np.zeros(n), angles="xy", scale_units="xy",
                                scale=self.FORCE_SCALE_N_PER_M, color="m", minlength=0)
        handles, _ = ax.get_legend_handles_labels()
        handles.append(Line2D([], [], color="m", marker=r"$\rightarrow$", ls="none", ms=12,
                              label=f"contact force (1 m = {self.FORCE_SCALE_N_PER_M:g} N)"))
        ax.legend(handles=handles, loc="upper right", fontsize=7, framealpha=0.85)
        self.label = ax.text(0.02, 0.95, "", transform=ax.transAxes)
        ax.set_title(title or "trunk transition", fontsize=10)
        self.animation = FuncAnimation(fig, self.draw, frames=self.frames, blit=False)

    def _extent(self) -> tuple[float, float, float, float]:
        """Limits that hold every body point over the whole run (a fall included), and the force arrows'
        feet, with a margin."""
        tr = self.trace
        names = set(self.chain) | set(self.points) | {"heel", "toe", "hip"}
        xs = np.concatenate([tr[f"{p}_x_m"] for p in names if tr.has(f"{p}_x_m")])
        ys = np.concatenate([tr[f"{p}_y_m"] for p in names if tr.has(f"{p}_y_m")] + [np.zeros(1)])
        xs, ys = xs[np.isfinite(xs)], ys[np.isfinite(ys)]
        pad = 0.25
        return float(xs.min() - pad), float(xs.max() + pad), float(min(ys.min(), 0.0) - pad), float(ys.max() + pad)

    def draw(self, i: int):
        tr = self.trace
        hx, hy = tr["heel_x_m"][i], tr["heel_y_m"][i]
        tx, ty = tr["toe_x_m"][i], tr["toe_y_m"][i]
        self.foot.set_data([hx, tx], [hy, ty])
        ax_, ay_ = (hx + tx) / 2, (hy + ty) / 2
        self.leg.set_data([ax_, tr["hip_x_m"][i]], [ay_, tr["hip_y_m"][i]])
        self.trunk.set_data([tr[f"{c}_x_m"][i] for c in self.chain], [tr[f"{c}_y_m"][i] for c in self.chain])
        if tr.has("hand_x_m") and tr["support_active"][i] > 0.5:
            self.arm.set_data([tr["hip_x_m"][i], tr["hand_x_m"][i]], [tr["hip_y_m"][i], tr["hand_y_m"][i]])
        else:
            self.arm.set_data([], [])
        fx = np.array([tr[f"{p}_fx_N"][i] for p in self.points])
        fy = np.array([tr[f"{p}_fy_N"][i] for p in self.points])
        idle = (fx == 0.0) & (fy == 0.0)  # no force: no arrow and no dot
        self.quiver.set_offsets(np.column_stack([[tr[f"{p}_x_m"][i] for p in self.points],
                                                 [tr[f"{p}_y_m"][i] for p in self.points]]))
        self.quiver.set_UVC(np.where(idle, np.nan, fx), np.where(idle, np.nan, fy))  # NaN: masked, not drawn
        self.label.set_text(f"t = {tr.t[i]:6.3f} s   {tr.phase[i]}")
        return self.foot, self.leg, self.trunk, self.arm, self.quiver, self.label

    def forced_points(self) -> list[str]:
        """The contact points drawn with an arrow in the frame drawn last."""
        mask = np.broadcast_to(np.asarray(self.quiver.Umask, dtype=bool), (len(self.points),))  # quiver's mask of U, V
        return [p for p, m in zip(self.points, mask) if not m]

    def save(self, out: str | Path) -> Path:
        from matplotlib.animation import PillowWriter
        return write_with(out, lambda tmp: self.animation.save(tmp, writer=PillowWriter(fps=self.fps)))


def run_animation(trace: Trace, title: str = "", fps: int = 25, pyplot: bool = True) -> RunAnimation:
    return RunAnimation(trace, title, fps, pyplot)


def save_run_animation(trace: Trace, out: str | Path, title: str = "", fps: int = 25) -> Path:
    """The animation written to `out` (GIF)."""
    return RunAnimation(trace, title, fps, pyplot=False).save(out)
