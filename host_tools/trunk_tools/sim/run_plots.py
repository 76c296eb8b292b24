"""Figures of one run from its trace: torques and angles over time, and the stick-figure animation."""
from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from .trace import Trace  # noqa: E402


def plot_run(trace: Trace, out: str | Path, ts_s: float, title: str = "") -> Path:
    """Hip and trunk-joint torques and angles from t = -0.2 s to past 2*Ts (with the rest greyed)."""
    t = trace.t
    n = trace.joint_count()
    fig, axes = plt.subplots(4, 1, figsize=(9, 10), sharex=True)
    t_focus = max(2.0 * ts_s, 0.5)
    ax = axes[0]
    ax.plot(t, np.degrees(trace["hip_angle_rad"]), label="hip angle θh")
    ax.plot(t, np.degrees(trace["hip_target_rad"]), "--", label="target θd")
    ax.set_ylabel("hip angle [deg]")
    ax.legend(loc="best")
    ax = axes[1]
    ax.plot(t, trace["hip_torque_Nm"], label="hip torque τh")
    ax.set_ylabel("hip torque [N·m]")
    ax.legend(loc="best")
    ax = axes[2]
    for j in range(1, n + 1):
        ax.plot(t, np.degrees(trace[f"joint{j}_angle_rad"]), label=f"joint {j} θ{j}")
    ax.set_ylabel("trunk joint angle [deg]")
    if n:
        ax.legend(loc="best")
    ax = axes[3]
    for j in range(1, n + 1):
        ax.plot(t, trace[f"joint{j}_torque_Nm"], label=f"joint {j} τ{j}")
    ax2 = ax.twinx()
    ax2.plot(t, trace["stiffness_Nm_rad"], color="grey", lw=0.8, label="stiffness Kp")
    ax2.set_ylabel("Kp [N·m/rad]", color="grey")
    ax.set_ylabel("trunk joint torque [N·m]")
    ax.set_xlabel("t [s]")
    if n:
        ax.legend(loc="best")
    for a in axes:
        a.axvline(0.0, color="k", lw=0.5)
        a.axvline(ts_s, color="k", lw=0.5, ls=":")
        a.axvspan(t_focus, max(t[-1], t_focus), color="0.93", zorder=-1)
        a.grid(True, lw=0.3)
    axes[0].set_xlim(max(t[0], -0.2), t[-1])
    fig.suptitle(title or "trunk transition")
    fig.tight_layout()
    out = Path(out)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def animate_run(trace: Trace, out: str | Path, title: str = "", fps: int = 25) -> Path:
    """The robot as a stick figure through the run: ground, support, contact forces (GIF)."""
    from matplotlib.animation import FuncAnimation, PillowWriter

    t = trace.t
    n = trace.joint_count()
    chain = ["hip"] + [f"joint{j}" for j in range(1, n + 1)] + ["head"]
    chain = [c for c in chain if trace.has(f"{c}_x_m")]
    points = trace.points()
    step = max(1, int(round(1.0 / (fps * np.median(np.diff(t))))))
    frames = list(range(0, len(t), step))
    fig, ax = plt.subplots(figsize=(7, 5))
    ax.set_aspect("equal")
    ax.set_xlim(-1.0, 2.0)
    ax.set_ylim(-0.2, 2.4)
    ax.axhline(0.0, color="saddlebrown", lw=2)
    (foot,) = ax.plot([], [], "k-", lw=3)
    (leg,) = ax.plot([], [], "b-", lw=3)
    (trunk,) = ax.plot([], [], "r-o", lw=3, ms=4)
    (arm,) = ax.plot([], [], "g--", lw=1)
    quivers = ax.quiver(np.zeros(len(points)), np.zeros(len(points)), np.zeros(len(points)),
                        np.zeros(len(points)), angles="xy", scale_units="xy", scale=2000.0, color="m")
    label = ax.text(0.02, 0.95, "", transform=ax.transAxes)
    ax.set_title(title or "trunk transition")

    def draw(i: int):
        hx, hy = trace["heel_x_m"][i], trace["heel_y_m"][i]
        tx, ty = trace["toe_x_m"][i], trace["toe_y_m"][i]
        foot.set_data([hx, tx], [hy, ty])
        ax_, ay_ = (hx + tx) / 2, (hy + ty) / 2
        leg.set_data([ax_, trace["hip_x_m"][i]], [ay_, trace["hip_y_m"][i]])
        trunk.set_data([trace[f"{c}_x_m"][i] for c in chain], [trace[f"{c}_y_m"][i] for c in chain])
        if trace.has("hand_x_m") and trace["support_active"][i] > 0.5:
            arm.set_data([trace["hip_x_m"][i], trace["hand_x_m"][i]], [trace["hip_y_m"][i], trace["hand_y_m"][i]])
        else:
            arm.set_data([], [])
        xs = [trace[f"{p}_x_m"][i] for p in points]
        ys = [trace[f"{p}_y_m"][i] for p in points]
        quivers.set_offsets(np.column_stack([xs, ys]))
        quivers.set_UVC([trace[f"{p}_fx_N"][i] for p in points], [trace[f"{p}_fy_N"][i] for p in points])
        label.set_text(f"t = {t[i]:6.3f} s   {trace.phase[i]}")
        return foot, leg, trunk, arm, quivers, label

    anim = FuncAnimation(fig, draw, frames=frames, blit=False)
    out = Path(out)
    anim.save(out, writer=PillowWriter(fps=fps))
    plt.close(fig)
    return out
