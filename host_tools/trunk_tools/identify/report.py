"""The identification report: index.html beside its PNGs (the sweep report's style): the parameter table
nominal -> estimate with its 95 % interval, the correlation heat map, measured vs simulated before and after
the fit per run, and the residuals."""
from __future__ import annotations

import html
import time
from pathlib import Path
from typing import Sequence

import numpy as np

from ..outputs import write_text, write_with
from ..report.html_page import page_head
from .replay import as_series
from .series import RecordedRun, difference, sensor_keys


def _fig_correlation(doc: dict, path: Path) -> str:
    import matplotlib.pyplot as plt
    names = doc["correlation"]["names"]
    m = np.array(doc["correlation"]["matrix"]) if names else None
    title = "correlation of the identified parameters"
    if not names:
        names = doc["first_fit"]["names"]
        m = np.array(doc["first_fit"]["correlation"])
        title = "correlation at the first fit (all candidates)"
    if not names:
        names, m, title = ["(none)"], np.ones((1, 1)), "no parameter was fitted"
    fig, ax = plt.subplots(figsize=(1.2 + 0.45 * len(names), 1.0 + 0.45 * len(names)))
    im = ax.imshow(m, vmin=-1, vmax=1, cmap="RdBu_r")
    ax.set_xticks(range(len(names)), names, rotation=60, ha="right", fontsize=8)
    ax.set_yticks(range(len(names)), names, fontsize=8)
    for i in range(len(names)):
        for j in range(len(names)):
            ax.text(j, i, f"{m[i, j]:.2f}", ha="center", va="center", fontsize=6,
                    color="white" if abs(m[i, j]) > 0.6 else "black")
    fig.colorbar(im, ax=ax, shrink=0.8)
    ax.set_title(title, fontsize=9)
    fig.tight_layout()
    write_with(path, lambda p: fig.savefig(p, dpi=110))
    plt.close(fig)
    return title


def _fig_overlay(run: RecordedRun, before: dict, after: dict, keys: Sequence[str], path: Path) -> None:
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(len(keys), 1, figsize=(9, 1.6 * len(keys)), sharex=True)
    t = run.series.t_s()
    sb = as_series(before["series"]) if "series" in before else None
    sa = as_series(after["series"]) if "series" in after else None
    for ax, k in zip(np.atleast_1d(axes), keys):
        meas = run.series.values[k]
        ok = np.isfinite(meas)
        ax.plot(t[ok], meas[ok], ".", ms=1.5, color="k", label="measured")
        for s, colour, label in ((sb, "tab:orange", "nominal twin"), (sa, "tab:blue", "identified twin")):
            if s is None:
                continue
            v = s.values[k]
            tv = np.arange(len(v)) * s.period_s
            okv = np.isfinite(v)
            ax.plot(tv[okv], v[okv], "-", lw=0.9, color=colour, label=label)
        ax.set_ylabel(f"{k.split('.')[1]}\n[{run.series.units.get(k, '')}]", fontsize=7)
        ax.tick_params(labelsize=7)
    np.atleast_1d(axes)[0].legend(fontsize=7, loc="best")
    np.atleast_1d(axes)[-1].set_xlabel("t since the Start [s]")
    fig.suptitle(f"{Path(run.path).name}: K_low {run.k_low:g}, Ts {run.ts:g} s", fontsize=9)
    fig.tight_layout()
    write_with(path, lambda p: fig.savefig(p, dpi=100))
    plt.close(fig)


def _fig_residuals(runs: Sequence[RecordedRun], afters: Sequence[dict], sigma: dict, keys: Sequence[str],
                   path: Path) -> None:
    import matplotlib.pyplot as plt
    fig, axes = plt.subplots(len(runs), 1, figsize=(9, 1.8 * len(runs)), sharex=True, squeeze=False)
    for ax, r, a in zip(axes[:, 0], runs, afters):
        if "series" not in a:
            continue
        s = as_series(a["series"])
        for k in keys:
            meas = r.series.values[k]
            v = s.values[k][:len(meas)]
            n = min(len(v), len(meas))
            ok = np.isfinite(meas[:n]) & np.isfinite(v[:n])
            t = np.arange(n)[ok] * r.series.period_s
            ax.plot(t, difference(k, v[:n][ok], meas[:n][ok]) / sigma[r.path][k], lw=0.6, label=k.split(".")[1])
        ax.set_ylabel(f"{Path(r.path).name}\n(sim - meas) / sigma", fontsize=7)
        ax.tick_params(labelsize=7)
    axes[0, 0].legend(fontsize=6, ncol=4, loc="best")
    axes[-1, 0].set_xlabel("t since the Start [s]")
    fig.tight_layout()
    write_with(path, lambda p: fig.savefig(p, dpi=100))
    plt.close(fig)


def write_report(folder: Path, doc: dict, runs: Sequence[RecordedRun]) -> Path:
    import matplotlib
    matplotlib.use("Agg")
    folder.mkdir(parents=True, exist_ok=True)
    links = sum(1 for k in doc["runs"][0]["rms_before"] if k.startswith("POSTURE")) if doc["runs"] else 4
    keys = sensor_keys(links or 4)
    series = doc.get("_series", {"before": [{}] * len(runs), "after": [{}] * len(runs)})
    corr_title = _fig_correlation(doc, folder / "correlation.png")
    figs = []
    for i, r in enumerate(runs):
        name = f"overlay_{i + 1}.png"
        _fig_overlay(r, series["before"][i], series["after"][i], keys, folder / name)
        figs.append((name, f"{r.path}: measured, the nominal twin and the identified twin"))
    _fig_residuals(runs, series["after"], doc["signals"]["sigma"], keys, folder / "residuals.png")

    def fmt(v) -> str:
        return "—" if v is None else f"{v:.5g}"

    rows = []
    for n, p in doc["parameters"].items():
        ci = p.get("ci95")
        rows.append(f"<tr><td>{html.escape(n)}</td><td>{fmt(p['nominal'])}</td><td>{fmt(p['estimate'])}</td>"
                    f"<td>{'—' if ci is None else f'{ci[0]:.5g} … {ci[1]:.5g}'}</td><td>{html.escape(p['unit'])}</td>"
                    f"<td>{'yes' if p['identifiable'] else 'no'}</td>"
                    f"<td style='text-align:left'>{html.escape(p.get('why', ''))}"
                    f"{'<br><em>' + html.escape(p['experiment']) + '</em>' if p.get('experiment') else ''}</td></tr>")
    run_rows = []
    for r in doc["runs"]:
        def tot(d):
            vals = [v for v in d.values() if v is not None]
            return ", ".join(f"{k.split('.')[1]} {v:.3g}" for k, v in d.items() if v is not None) if vals else "—"
        run_rows.append(f"<tr><td>{html.escape(r['file'])}</td><td>{r['k_low']:g}</td><td>{r['ts']:g}</td>"
                        f"<td>{html.escape(str(r['outcome_before']))} → {html.escape(str(r['outcome_after']))}</td>"
                        f"<td style='text-align:left;font-size:0.8em'>{html.escape(tot(r['rms_before']))}<br>"
                        f"{html.escape(tot(r['rms_after']))}</td></tr>")
    c = doc["cost"]
    page = page_head("Trunk transition: identification report") + f"""\
<p>Model {html.escape(doc['model'])}, {len(doc['runs'])} recorded run(s), {c['samples']} samples; cost
{c['before']:.6g} → {c['after']:.6g} (reduced χ² {c['chi2_reduced'] if c['chi2_reduced'] is None else f"{c['chi2_reduced']:.3g}"}),
{c['replays']} replays in {c['wall_s']:.1f} s on {c['workers']} worker(s); made {time.strftime('%Y-%m-%d %H:%M')}.
Identified robot file: <code>{html.escape(str(doc['robot_file']))}</code>.</p>
<h2>Parameters</h2>
<p>95 % intervals from the Jacobian at the optimum: covariance s²(JᵀJ)⁻¹ (s² ≥ 1) plus its block-robust part,
never narrower than the Jacobian's step; the drive's dead time by profile. A parameter the runs cannot identify
keeps its nominal value; the last column says why and which experiment would identify it. The heat map is the
correlation of (JᵀJ)⁻¹.</p>
<table><tr><th>parameter</th><th>nominal</th><th>estimate</th><th>95 % interval</th><th>unit</th>
<th>identifiable</th><th>note</th></tr>{''.join(rows)}</table>
<h2>Correlation</h2><figure><img src="correlation.png" alt="correlation"><figcaption>{html.escape(corr_title)}</figcaption></figure>
<h2>Runs</h2>
<table><tr><th>log</th><th>K_low</th><th>Ts</th><th>outcome nominal → identified</th><th>RMS error nominal / identified</th></tr>
{''.join(run_rows)}</table>
{''.join(f'<figure><img src="{html.escape(n)}" alt="{html.escape(cap)}"><figcaption>{html.escape(cap)}</figcaption></figure>' for n, cap in figs)}
<h2>Residuals after the fit</h2><figure><img src="residuals.png" alt="residuals"><figcaption>simulated minus
measured, in units of each signal's sigma (quantisation and noise)</figcaption></figure>
</body></html>
"""
    return write_text(folder / "index.html", page)
