"""`./trunk report --db out/sweeps.sqlite --out out/report`: PNG figures and one HTML page from a sweep
database.

The page shows the feasibility map of every trunk model (K_low against Ts; success static / dynamic
and each failure kind in its own colour), a zoom on Ts <= 0.75 s with the rigid trunk's feasible Ts
marked, the Kd = 1 / 10 / 50 comparison of model A, hip and trunk-joint torque traces over 0..2*Ts for
chosen runs next to the rigid trunk's hip torque (re-run with `trunk-sim run --trace`: the stored
row's trajectory hash is checked), the quickest successful Ts per model and per K_low against the
rigid trunk's, the peak hip torques, and -- when the database holds them -- the tau_T and hip torque
limit studies. Maps of adaptive sweeps show the inferred points with the run ones dotted.

    --trace MODEL:K_LOW:TS[:KD]   add a chosen run (repeatable); by default the quickest success of
                                  each model at Kd 10
"""
from __future__ import annotations

import argparse
import html
import json
import sqlite3
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from ..outputs import check as check_outputs
from ..outputs import write_text
from ..build_tree import build_dir as default_build_dir
from ..build_tree import trunk_sim as trunk_sim_path
from ..sim import trunk_sim
from ..sim.trace import read_trace
from ..sweep import db as sweep_db
from ..sweep.grid import KEY_NAMES
from ..sweep.labels import LABEL_TEXT, LABELS
from . import figures as figs
from .html_page import page_head
from .data import Map, is_base, load_maps, reference_fixed

PROG = "trunk report"


def trunk_sim_args(p: dict) -> list[str]:
    """`trunk-sim run` options for a stored point (every key parameter, numbers round-tripping)."""
    a = ["--model", p["model"], "--ts", repr(p["ts"]), "--kd", repr(p["kd"]), "--k-high", repr(p["k_high"]),
         "--tension-tau", repr(p["tension_tau"]), "--support", p["support"], "--friction", p["friction"],
         "--settle", repr(p["settle"]), "--hold", repr(p["hold"]), "--upright-fraction", repr(p["upright_fraction"]),
         "--dt", repr(p["dt"]), "--dt-support", repr(p["dt_support"]),
         "--control-hz", repr(1e6 / p["control_period_us"])]
    if p["model"] != "rigid":
        a += ["--kp", repr(p["k_low"])]
    if p["hip_torque_limit"]:
        a += ["--hip-torque-limit", repr(p["hip_torque_limit"])]
    if p["pitch_limit_deg"]:
        a += ["--pitch-limit-deg", repr(p["pitch_limit_deg"])]
    return a


def rerun_with_trace(build_dir: Path, point: dict, csv: Path) -> dict:
    return trunk_sim.run(build_dir, trunk_sim_args(point), trace=csv, timeout_s=600)


def _fmt(v, unit: str = "", digits: int = 3) -> str:
    if v is None:
        return "–"
    return f"{v:.{digits}g}{(' ' + unit) if unit else ''}"


def summary_rows(maps: list[Map], rigid: Map | None) -> list[dict]:
    rq = rigid.quickest() if rigid is not None else None
    out = []
    for m in maps + ([rigid] if rigid is not None and rigid not in maps else []):
        q = m.quickest()
        row_q = m.rows.get((q[1], q[0])) if q else None
        succ = [r for r in m.rows.values() if r["success"]]
        peaks = [r["peak_hip_torque_Nm"] for r in succ if r["peak_hip_torque_Nm"] is not None]
        out.append({
            "map": m.name(), "points": m.labels.size, "runs": len(m.rows), "inferred": int(m.inferred.sum()),
            "success": int(m.success().sum()),
            "static": int((m.labels == "success_static").sum()),
            "quickest_ts": q[0] if q else None, "quickest_k": (q[1] if q and m.model != "rigid" else None),
            "quickest_vs_rigid": (q[0] / rq[0] if q and rq else None),
            "peak_hip_quickest": row_q["peak_hip_torque_Nm"] if row_q else None,
            "peak_hip_min": min(peaks) if peaks else None, "peak_hip_max": max(peaks) if peaks else None,
        })
    return out


ZOOM_TS = 0.75


def zoom_caption(rigid: Map | None, ts_max: float = ZOOM_TS) -> str:
    """What the zoom figure shows of the rigid trunk: only what the database holds."""
    if rigid is None:
        return ("No rigid-trunk runs in the database at these conditions, so no rigid band is drawn "
                "(sweep --model rigid to add them)")
    sampled = [t for t in rigid.ts if t <= ts_max + 1e-9]
    ok = [t for t, s in zip(rigid.ts, rigid.success()[0]) if s and t <= ts_max + 1e-9]
    if not sampled:
        return f"The rigid trunk was not run at any Ts ≤ {ts_max:g} s, so no rigid band is drawn"
    if not ok:
        return (f"The rigid trunk fails at every one of its {len(sampled)} sampled Ts ≤ {ts_max:g} s "
                f"({', '.join(f'{t:g}' for t in sampled[:12])}{', …' if len(sampled) > 12 else ''} s): no band")
    return (f"The blue band marks the sampled Ts at which the rigid trunk succeeds; its quickest success is "
            f"Ts = {min(ok):g} s")


def build(db: Path, out: Path, build_dir: Path, traces: list[str], with_traces: bool = True) -> Path:
    maps = load_maps(db)
    if not maps:
        raise ValueError(f"{db} holds no runs")
    out.mkdir(parents=True, exist_ok=True)
    fixed = reference_fixed(maps)
    base = {m.model: m for m in maps if is_base(m, fixed)}
    rigid = base.get("rigid")
    jointed = [base[k] for k in ("A", "B", "C") if k in base] + \
              [m for k, m in sorted(base.items()) if k not in ("A", "B", "C", "rigid")]
    sections: list[str] = []
    notes: list[str] = []

    def img(path: Path, caption: str) -> str:
        return (f'<figure><img src="{html.escape(path.name)}" alt="{html.escape(caption)}">'
                f"<figcaption>{html.escape(caption)}</figcaption></figure>")

    # feasibility maps, every model at the article's conditions
    parts = []
    for m in jointed + ([rigid] if rigid else []):
        f = figs.save(figs.map_figure(m, f"Feasibility map, {m.name()}", pyplot=False),
                      out / f"map_{m.model}_kd{m.group['kd']:g}.png")
        cap = f"{m.name()}: {int(m.success().sum())} of {m.labels.size} points succeed"
        if m.adaptive:
            cap += f"; {int(m.inferred.sum())} points inferred by adaptive refinement (dots: runs)"
        parts.append(img(f, cap))
    if parts:
        sections.append("<h2>Feasibility maps (Kd = 10, ideal winch, no hip limit)</h2>" + "".join(parts))

    if jointed:
        f = figs.save(figs.zoom_figure(jointed, rigid, ZOOM_TS, pyplot=False), out / "zoom_ts075.png")
        sections.append("<h2>Quick transitions: Ts ≤ 0.75 s</h2>" + img(f, zoom_caption(rigid)))

    kd_maps = [m for m in maps if m.model == "A" and is_base(m, fixed, kd=None) and m.group["kd"] in (1.0, 10.0, 50.0)]
    if len(kd_maps) > 1:
        f = figs.save(figs.kd_figure(sorted(kd_maps, key=lambda m: m.group["kd"]), pyplot=False), out / "kd_A.png")
        sections.append("<h2>Model A: trunk damping Kd = 1 / 10 / 50</h2>" + img(f, "Same grid, three Kd"))

    if jointed or rigid:
        f = figs.save(figs.quickest_figure(jointed, rigid, pyplot=False), out / "quickest_ts.png")
        f2 = figs.save(figs.peak_hip_figure(jointed, rigid, pyplot=False), out / "peak_hip_torque.png")
        sections.append("<h2>Quickest transitions and peak hip torques</h2>" + img(
            f, "Quickest successful Ts per K_low" + (", against the rigid trunk's" if rigid else
                                                      " (no rigid-trunk runs in the database to compare with)")) + img(
            f2, "Peak |hip torque| of the successful runs"))

    # torque traces of chosen runs, re-run with the trace
    if with_traces:
        exe = trunk_sim_path(build_dir)
        chosen: list[tuple[Map, float, float]] = []
        for spec in traces:
            parts_ = spec.split(":")
            try:
                model, k, t = parts_[0], float(parts_[1]), float(parts_[2])
                kd = float(parts_[3]) if len(parts_) > 3 else 10.0
            except (IndexError, ValueError):
                raise ValueError(f"--trace takes MODEL:K_LOW:TS[:KD], got '{spec}'") from None
            cand = [m for m in maps if m.model == model and m.group["kd"] == kd and is_base(m, fixed, kd=None)]
            if model == "rigid":
                k = fixed["k_high"]
            if not cand or (k, t) not in cand[0].rows:
                raise ValueError(f"--trace {spec}: no such run in {db}")
            chosen.append((cand[0], k, t))
        if not traces:
            for m in jointed:
                q = m.quickest()
                if q:
                    chosen.append((m, q[1], q[0]))
        if not exe.exists():
            notes.append(f"torque traces skipped: {exe} is missing")
        elif chosen:
            parts = []
            with tempfile.TemporaryDirectory() as tmp:
                for m, k, t in chosen:
                    row = m.rows[(k, t)]
                    point = {n: row[n] for n in row.keys() if n in KEY_NAMES}
                    csv = Path(tmp) / "run.csv"
                    res = rerun_with_trace(build_dir, point, csv)
                    if res["trajectory_sha256"] != row["trajectory_sha256"]:
                        notes.append(f"{m.name()}, K_low {k:g}, Ts {t:g}: the re-run's trajectory differs from the "
                                     f"stored row's (the code changed since: {row['code_version']})")
                    tr = read_trace(csv)
                    # the rigid trunk at the same Ts and conditions, for its hip torque
                    rp = dict(point, model="rigid", k_low=fixed["k_high"])
                    rcsv = Path(tmp) / "rigid.csv"
                    rres = rerun_with_trace(build_dir, rp, rcsv)
                    rtr = read_trace(rcsv)
                    stored = rigid.rows.get((fixed["k_high"], t)) if rigid is not None else None
                    title = (f"{m.name()}, K_low {k:g} N·m/rad, Ts {t:g} s: {res['outcome']}; rigid trunk at the "
                             f"same Ts: {rres['outcome']}" + ("" if stored is not None else " (re-run; not in the database)"))
                    name = f"trace_{m.model}_kd{m.group['kd']:g}_k{k:g}_ts{t:g}.png"
                    f = figs.save(figs.trace_figure(tr, rtr, t, title, pyplot=False), out / name)
                    parts.append(img(f, title))
            sections.append("<h2>Torques over 0..2·Ts of chosen runs</h2>" + "".join(parts))

    # beyond the article: tau_T and the hip torque limit, each series over the grid its maps share
    for param, label, unit in (("tension_tau", "winch time constant τT", "s"),
                               ("hip_torque_limit", "hip torque limit", "N·m")):
        other = "hip_torque_limit" if param == "tension_tau" else "tension_tau"
        members: dict[str, list[Map]] = {}
        for m in maps:
            g = m.group
            if all(g[n] == v for n, v in fixed.items()) and g[other] == 0.0:
                members.setdefault(f"model {g['model']}, Kd {g['kd']:g}", []).append(m)
        series: dict[str, list] = {}
        for name, ms in members.items():
            if len({m.group[param] for m in ms}) < 2:
                continue
            ks = set.intersection(*(set(m.k) for m in ms))
            tss = set.intersection(*(set(m.ts) for m in ms))
            for m in ms:
                ri = [r for r, k in enumerate(m.k) if k in ks]
                ci = [j for j, t in enumerate(m.ts) if t in tss]
                sub = m.success()[np.ix_(ri, ci)]
                q = [m.ts[j] for j in ci if sub[:, ci.index(j)].any()]
                series.setdefault(name, []).append((m.group[param], int(sub.sum()), sub.size, min(q) if q else None))
        if series:
            f = figs.save(figs.beyond_figure(series, f"{label} [{unit}]",
                                             f"Feasible region against the {label} (over the grid the maps share)",
                                             zero_is_none=param == "hip_torque_limit", pyplot=False),
                          out / f"beyond_{param}.png")
            sections.append(f"<h2>Beyond the article: the {html.escape(label)}</h2>" + img(
                f, f"How the feasible region shrinks with the {label}"))

    sections.append(fault_section(out))

    # the table
    rows = summary_rows(jointed + [m for m in maps if m not in jointed and m is not rigid], rigid)
    head = ("<tr><th>map</th><th>points</th><th>runs</th><th>inferred</th><th>success</th><th>static</th>"
            "<th>quickest Ts</th><th>at K_low</th><th>÷ rigid's</th><th>peak τh there</th>"
            "<th>peak τh of successes</th></tr>")
    body = "".join(
        f"<tr><td>{html.escape(r['map'])}</td><td>{r['points']}</td><td>{r['runs']}</td><td>{r['inferred']}</td>"
        f"<td>{r['success']} ({100 * r['success'] / max(r['points'], 1):.1f} %)</td><td>{r['static']}</td>"
        f"<td>{_fmt(r['quickest_ts'], 's')}</td><td>{_fmt(r['quickest_k'], '', 4)}</td>"
        f"<td>{_fmt(r['quickest_vs_rigid'], '', 3)}</td><td>{_fmt(r['peak_hip_quickest'], 'N·m', 4)}</td>"
        f"<td>{_fmt(r['peak_hip_min'], '', 4)} … {_fmt(r['peak_hip_max'], 'N·m', 4)}</td></tr>" for r in rows)
    legend = ", ".join(f"<span style='background:{figs.COLOURS[l]};padding:0 0.6em'>&nbsp;</span> "
                       f"{html.escape(LABEL_TEXT[l])}" for l in LABELS)
    page = page_head("Trunk transition: feasibility report") + f"""\
<p>From <code>{html.escape(str(db))}</code>, {sum(len(m.rows) for m in maps)} stored runs in {len(maps)} map(s);
made {time.strftime('%Y-%m-%d %H:%M')}. Colours: {legend}. <em>Static</em>: the centre of mass stayed over
the foot whenever the support carried no load.</p>
{''.join(f'<p class="note">{html.escape(n)}</p>' for n in notes)}
<p>Conditions of the main maps: {html.escape(', '.join(f'{k} {v:g}' if isinstance(v, float) else f'{k} {v}' for k, v in fixed.items()))}.</p>
<h2>Summary</h2><table>{head}{body}</table>
<p>Quickest Ts and peak torques come from run points only (never inferred ones).</p>
{''.join(sections)}
</body></html>
"""
    return write_text(out / "index.html", page)


def fault_section(out: Path) -> str:
    """The fault matrix of `./trunk faults` (its default --out is this folder), when it has been run."""
    data = out / "fault_matrix.json"
    if not (out / "fault_matrix.png").exists() or not data.exists():
        return ("<h2>Fault reactions</h2><p>Not run yet: <code>./trunk faults</code> writes its matrix "
                "(fault_matrix.png, fault_matrix.json) into this folder.</p>")
    try:
        summary = json.loads(data.read_text())["summary"]
        counts = ", ".join(f"{n} {p.replace('_', ' ')}" for p, n in summary["end_posture"].items() if n)
        text = (f"{summary['rows']} rows: {counts}; no worse than the zero-torque reaction in "
                f"{summary['not_worse']}/{summary['compared']} compared rows.")
    except (OSError, ValueError, KeyError, TypeError, AttributeError):
        text = "fault_matrix.json is unreadable: run ./trunk faults again."
    return ("<h2>Fault reactions</h2><figure><img src='fault_matrix.png' alt='fault matrix'>"
            f"<figcaption>{html.escape(text)} Colour: the end posture; text: the head's speed at impact (m/s); "
            "each fault's zero-torque run beside it (pale).</figcaption></figure>")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog=PROG, description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--db", type=Path, default=Path("out/sweeps.sqlite"),
                    help="the sweep database to report on (default out/sweeps.sqlite), opened read-only")
    ap.add_argument("--out", type=Path, default=Path("out/report"),
                    help="folder for the PNG figures and index.html (default out/report; created)")
    ap.add_argument("--trace", action="append", default=[], help="MODEL:K_LOW:TS[:KD], a run to trace (repeatable)")
    ap.add_argument("--no-traces", action="store_true", help="no re-runs for the torque traces")
    ap.add_argument("--build", type=Path, default=None,
                    help="CMake build folder whose trunk-sim re-runs the traces (default build/ or $TRUNK_BUILD_DIR)")
    args = ap.parse_args(argv)
    try:
        # Inputs before any work: the database (read only, never changed) and a writable --out folder.
        sweep_db.check_sweep_db(args.db, must_exist=True)
        check_outputs([("--out", args.out, "folder")], inputs=[args.db])
        if (args.out / "index.html").exists():
            check_outputs([("--out", args.out / "index.html", "html")], inputs=[args.db])
        index = build(args.db, args.out, default_build_dir(args.build), args.trace,
                      with_traces=not args.no_traces)
    except (ValueError, FileNotFoundError, RuntimeError, sqlite3.Error) as e:
        print(f"{PROG}: error: {e}", file=sys.stderr)
        return 2
    except OSError as e:
        print(f"{PROG}: error: {e.filename or ''}: {e.strerror or e}", file=sys.stderr)
        return 2
    print(f"{PROG}: {index}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
