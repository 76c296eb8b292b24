"""The tuner's pictures: the probability-of-success map over (K_low, Ts) for the model and its uncertainty (a
Monte Carlo on a coarse subgrid of the search grid, the search's first robots: the same robots as the trials),
with the 0.5 / 0.9 / 0.99 contours, the nominal robot's deterministic boundary, the trials the optimiser ran and
the answer; Optuna's optimisation history; an HTML page with the answer's figures (the sweep report's style).
"""
from __future__ import annotations

import html
import json
import math
import time
from pathlib import Path

import numpy as np

from ..report.figures import _edges, _set_ticks, save
from ..outputs import write_text
from ..report.html_page import page_head
from ..sim.run_plots import new_figure
from .search import Problem, completed, feasible
from .montecarlo import MonteCarlo, Setting


def subsample(n: int, cells: int) -> list[int]:
    if n <= cells:
        return list(range(n))
    return sorted({round(k * (n - 1) / (cells - 1)) for k in range(cells)})


def probability_map(study, problem: Problem, det: dict, mc: MonteCarlo, k_high: float, robots: int, cells: int,
                    log) -> dict:
    """{"kp_i": [...], "ts_i": [...], "p": [[...]]}: the success share of `robots` robots per cell (kept in the
    study: a rerun does not repeat it)."""
    key = f"map:{robots}:{cells}"
    if key in study.user_attrs:
        return study.user_attrs[key]
    # the Ts axis up to half again beyond the slowest cell where any robot succeeded (the rest is failure)
    any_ok = [t.user_attrs["ts_i"] for t in completed(study) if t.user_attrs["successes"] > 0]
    any_ok += [c[1] for c in det["cells"] if c[2]]
    top = min(len(problem.ts), math.ceil(1.5 * (max(any_ok) + 1)) + 1) if any_ok else len(problem.ts)
    ki, ti = subsample(len(problem.kp), cells), subsample(top, cells)
    settings = [Setting(problem.kp[i], problem.ts[j], k_high) for i in ki for j in ti]
    print(f"tune: probability map: {len(settings)} cells x {robots} robots = {len(settings) * robots} runs",
          file=log, flush=True)
    outs = mc.many(settings, range(min(robots, len(mc.robots))))
    p = np.array([o.k / o.n for o in outs]).reshape(len(ki), len(ti))
    m = {"kp_i": ki, "ts_i": ti, "p": p.tolist()}
    study.set_user_attr(key, m)
    return m


def map_figure(problem: Problem, pmap: dict, det: dict, study, doc: dict, pyplot: bool = False):
    kp = [problem.kp[i] for i in pmap["kp_i"]]
    ts = [problem.ts[j] for j in pmap["ts_i"]]
    p = np.asarray(pmap["p"], dtype=float)
    fig = new_figure((10, 5.4), pyplot)
    ax = fig.subplots()
    mesh = ax.pcolormesh(_edges(ts), _edges(kp), p, cmap="RdYlGn", vmin=0.0, vmax=1.0, shading="flat")
    fig.colorbar(mesh, ax=ax, label="success probability (share of the robots)")
    handles = []
    from matplotlib.lines import Line2D
    if len(kp) >= 2 and len(ts) >= 2:
        levels = [lv for lv in (0.5, 0.9, 0.99) if p.min() < lv < p.max() or p.min() < lv <= p.max()]
        if levels:
            style = {0.5: ("#444", 1.0), 0.9: ("#1f3b8c", 1.4), 0.99: ("#000", 2.0)}
            cs = ax.contour(ts, kp, p, levels=levels, colors=[style[lv][0] for lv in levels],
                            linewidths=[style[lv][1] for lv in levels])
            ax.clabel(cs, fmt=lambda v: f"{v:g}", fontsize=8)
            handles += [Line2D([], [], color=style[lv][0], lw=style[lv][1], label=f"contour {lv:g}") for lv in levels]
    quick = {int(i): j for i, j in det["quickest"].items()}
    if quick:
        ks = sorted(quick)
        ax.step([problem.ts[quick[i]] for i in ks], [problem.kp[i] for i in ks], where="mid", color="#7b3294",
                lw=2.0, ls="--")
        handles.append(Line2D([], [], color="#7b3294", lw=2.0, ls="--",
                              label="deterministic boundary (nominal robot's quickest success)"))
    trials = completed(study)
    ok = [t for t in trials if feasible(t.user_attrs, problem)]
    bad = [t for t in trials if not feasible(t.user_attrs, problem)]
    if ok:
        ax.plot([t.user_attrs["ts"] for t in ok], [t.user_attrs["k_low"] for t in ok], "o", mfc="none", mec="k", ms=6)
        handles.append(Line2D([], [], marker="o", mfc="none", mec="k", ls="none", label="trial: feasible"))
    if bad:
        ax.plot([t.user_attrs["ts"] for t in bad], [t.user_attrs["k_low"] for t in bad], "x", color="k", ms=5)
        handles.append(Line2D([], [], marker="x", color="k", ls="none", label="trial: infeasible"))
    d = doc.get("deterministic_optimum")
    if d:
        ax.plot([d["ts"]], [d["k_low"]], "D", color="#7b3294", ms=9, mec="w")
        handles.append(Line2D([], [], marker="D", color="#7b3294", mec="w", ls="none", label="deterministic optimum"))
    r = doc.get("recommended")
    if r:
        ax.plot([r["ts"]], [r["k_low"]], "*", color="#2166ac", ms=16, mec="w")
        handles.append(Line2D([], [], marker="*", color="#2166ac", mec="w", ms=12, ls="none", label="recommended"))
    ax.set_xlabel("Ts [s]")
    ax.set_ylabel("K_low [N·m/rad]")
    _set_ticks(ax, "x", ts)
    _set_ticks(ax, "y", kp)
    ax.set_xlim(_edges(ts)[0], _edges(ts)[-1])
    ax.set_ylim(_edges(kp)[0], _edges(kp)[-1])
    ax.set_title(f"model {doc['model']}: probability of success under the uncertainty", fontsize=10)
    fig.legend(handles=handles, loc="lower center", ncol=3, frameon=False, fontsize=8)
    fig.tight_layout(rect=(0, 0.1, 1, 1))
    return fig


def history_figure(study):
    """Optuna's own optimisation history plot (matplotlib, through pyplot)."""
    import warnings

    import matplotlib
    matplotlib.use("Agg")
    from optuna.visualization.matplotlib import plot_optimization_history
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # Optuna marks its matplotlib plots experimental
        ax = plot_optimization_history(study)
    fig = ax.figure
    fig.set_size_inches(9, 4.5)
    fig.tight_layout()
    return fig


def bounds_figure(study, problem: Problem, pyplot: bool = False):
    """Each trial's Wilson lower bound (the constraint) against --min-success, the feasible ones filled."""
    fig = new_figure((9, 3.6), pyplot)
    ax = fig.subplots()
    trials = completed(study)
    for ok, style in ((True, dict(marker="o", color="#1a9850", ls="none", label="feasible")),
                      (False, dict(marker="x", color="#d73027", ls="none", label="infeasible"))):
        sel = [t for t in trials if feasible(t.user_attrs, problem) == ok]
        if sel:
            ax.plot([t.number for t in sel], [t.user_attrs["lower_bound"] for t in sel], **style)
    ax.axhline(problem.min_success, color="k", ls="--", lw=1, label=f"--min-success {problem.min_success:g}")
    ax.set_xlabel("trial")
    ax.set_ylabel("success probability, Wilson 95 % lower bound")
    ax.set_ylim(-0.02, 1.02)
    ax.legend(fontsize=8, loc="lower right")
    fig.tight_layout()
    return fig


def write_report(out: Path, study, problem: Problem, det: dict, doc: dict, mc: MonteCarlo, robots: int,
                 cells: int, log) -> Path:
    out.mkdir(parents=True, exist_ok=True)
    k_high = doc["grid"]["k_high"]
    before = mc.runs
    pmap = probability_map(study, problem, det, mc, k_high, robots, cells, log)
    doc["sil_runs_by_phase"]["map"] = mc.runs - before
    doc["sil_runs"] = sum(doc["sil_runs_by_phase"].values())
    doc["map_robots"] = min(robots, len(mc.robots))
    save(map_figure(problem, pmap, det, study, doc), out / "tune_map.png")
    save(bounds_figure(study, problem), out / "tune_bounds.png")
    hist = history_figure(study)
    save(hist, out / "tune_history.png")
    import matplotlib.pyplot as plt
    plt.close(hist)

    def img(name: str, caption: str) -> str:
        return (f'<figure><img src="{html.escape(name)}" alt="{html.escape(caption)}">'
                f"<figcaption>{html.escape(caption)}</figcaption></figure>")

    def prob(s: dict | None) -> str:
        if not s:
            return "–"
        return f"{s['successes']}/{s['robots']} = {s['p']:.3f} (95 % {s['wilson95'][0]:.3f}–{s['wilson95'][1]:.3f})"

    rows = []
    r, d = doc.get("recommended"), doc.get("deterministic_optimum")
    if r:
        pk = doc["verification"]["peak_hip_torque_Nm"]
        rows.append(("recommended", r, prob(doc["success"]), prob(doc["verification"]), pk))
    if d:
        rows.append(("deterministic optimum", d, "–", prob(d["verification"]), d["verification"]["peak_hip_torque_Nm"]))
    body = "".join(
        f"<tr><td>{html.escape(n)}</td><td>{s['k_low']:g}</td><td>{s['ts']:g}</td><td>{s['k_high']:g}</td>"
        f"<td>{html.escape(a)}</td><td>{html.escape(b)}</td><td>{pk['median']:.1f}</td><td>{pk['p95']:.1f}</td></tr>"
        for n, s, a, b, pk in rows)
    m = doc.get("margin") or {}
    margin = (f"<p>Margin: Ts {m['ts_margin_s']:+g} s ({m['grid_steps']} grid steps) above the nominal robot's quickest "
              f"success at K_low {r['k_low']:g} ({m['deterministic_quickest_ts']:g} s).</p>"
              if r and m.get("deterministic_quickest_ts") is not None else "")
    unc = html.escape(json.dumps(doc["uncertainty"]))
    page = page_head("Trunk transition: tuning for the robot you have") + f"""\
<p>Model {html.escape(doc['model'])}{', robot file ' + html.escape(doc['robot_file']) if doc.get('robot_file') else ''};
objective <em>{html.escape(doc['objective'])}</em> with the Wilson 95 % lower bound of the success probability
&ge; {doc['min_success']:g}; {doc['robots']} robots per trial, {doc['verify_robots']} fresh robots for the
re-measurement; seed {doc['seed']}. Uncertainty: <code>{unc}</code>. Made {time.strftime('%Y-%m-%d %H:%M')}.</p>
<h2>The answer</h2>
<table><tr><th>setting</th><th>K_low [N·m/rad]</th><th>Ts [s]</th><th>K_high</th><th>search Monte Carlo</th>
<th>re-measured (fresh robots)</th><th>peak hip torque median [N·m]</th><th>95th pct [N·m]</th></tr>{body}</table>
{margin}
<p>{doc['trials']} trials ({html.escape(json.dumps(doc['trials_by_phase']))}), {doc['sil_runs']} SIL runs in this
process ({html.escape(json.dumps(doc['sil_runs_by_phase']))}); a full-grid Monte Carlo of the same robots:
{doc['full_grid_monte_carlo_runs']} runs. Study <code>{html.escape(doc['study']['name'])}</code> in
<code>{html.escape(doc['study']['file'])}</code>.</p>
<h2>Probability of success over (K_low, Ts)</h2>
{img('tune_map.png', f"Share of {doc['map_robots']} robots (the search's first, the same for every cell) that succeed, on a subgrid of the search grid; contours at 0.5, 0.9 and 0.99; the dashed line: the nominal robot's quickest success per K_low; circles and crosses: the optimiser's trials (feasible or not); the star: the recommendation; the diamond: the deterministic map's optimum.")}
<h2>The optimisation</h2>
{img('tune_bounds.png', "Each trial's Wilson 95 % lower bound of the success probability (the constraint), against --min-success; a trial stopped early (it could no longer reach it) shows the bound of the robots it ran.")}
{img('tune_history.png', "Optuna's optimisation history: each trial's objective value and the best so far (infeasible trials included in the values; the constraint decides the answer).")}
</body></html>
"""
    return write_text(out / "index.html", page)
