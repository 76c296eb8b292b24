"""The fault matrix in HIL: every selected case as one lockstep `./trunk hil --fault` transition (trunk-fw,
the fault gateway, trunk-twin on two SocketCAN buses), all of them in ONE session (one micro-VM boot where
the kernel has no CAN), each row judged against reactions.json exactly as the SIL row is (matrix.judge),
and the SIL verdict of the same case beside it."""
from __future__ import annotations

import dataclasses
import json
import tempfile
import time
from pathlib import Path
import shutil

from .. import build_tree
from ..faults import matrix
from ..sim import trunk_sim
from . import cli as hil


def scenario(doc: dict, case: matrix.Case, out: Path, name: str) -> dict:
    """The HIL session's scenario of one case: `./trunk hil <transition> --fault <case>` as the CLI makes it."""
    a = hil.build_parser().parse_args([*doc["transition"], "--no-compare-sil"])
    a.faults = [case.spec]
    sc = hil.scenario_from_args(a, out)
    sc.update(name=name, timeout_s=300.0)
    return sc


def scenario_name(i: int, case: matrix.Case) -> str:
    return f"f{i:03d}_{case.onset}"


def run(build: Path | str | None, doc: dict, selected: list[matrix.Case], transport: str = "auto",
        timeout_s: float = 7200.0) -> tuple[list[dict], float, dict]:
    """Runs the cases in one HIL session; (rows: the HIL row with 'sil_as_specified' and 'same_verdict',
    wall time in s, facts about the session). hil.NoBus when there is no bus."""
    bdir = build_tree.build_dir(build).resolve()
    plan = hil.plan_bus(transport)
    t0 = time.monotonic()
    root = Path(tempfile.mkdtemp(prefix="trunk-faults-hil-"))
    try:
        scenarios = [scenario(doc, c, root / scenario_name(i, c), scenario_name(i, c)) for i, c in enumerate(selected)]
        spec = {"build": str(bdir), "summary": str(root / "summary.json"), "scenarios": scenarios}
        session = hil.run_session(spec, root / "spec.json", plan, timeout_s, root / "console.log")
        args = list(doc["transition"])
        baseline = trunk_sim.run(bdir, args)
        rows = []
        for c, sc in zip(selected, scenarios):
            sil_row = matrix.judge(c, trunk_sim.run(bdir, [*args, "--fault", c.spec]), baseline)
            try:
                res = hil.compose(json.loads((Path(sc["out"]) / "result.json").read_text()), plan.transport,
                                  plan.why, session, plan)
                row = matrix.rows_json([matrix.judge(c, res, baseline)])[0]
                row["hil_ok"] = bool(res.get("hil_ok"))
                row["hil_failure"] = res.get("hil_failure", "")
                row["faults_injected"] = res.get("faults_injected", [])
            except (OSError, ValueError, KeyError, TypeError) as e:
                row = {**matrix.rows_json([sil_row])[0], "as_specified": False, "hil_ok": False,
                       "hil_failure": f"no HIL result ({e.__class__.__name__})", "why": "the HIL run left no result"}
                for k in ("detected_flag", "detected_ms", "reaction", "final_state", "outcome"):
                    row[k] = None
            row["sil_as_specified"] = sil_row.as_specified
            row["same_verdict"] = (row["as_specified"] == sil_row.as_specified and row["reaction"] == sil_row.reaction
                                   and row["detected_flag"] == sil_row.detected_flag)
            if not row["hil_ok"] and row["as_specified"]:
                row["as_specified"], row["why"] = False, f"HIL session failed: {row['hil_failure']}"
            rows.append(row)
        facts = {"transport": plan.transport, "why": plan.why, "session_wall_s": session["wall_s"],
                 "session_exit": session["exit"]}
        return rows, time.monotonic() - t0, facts
    finally:
        shutil.rmtree(root, ignore_errors=True)


OPTIONAL_FIELDS = {f.name for f in dataclasses.fields(matrix.Row) if f.default is None}


def table(rows: list[dict]) -> str:
    """The SIL table's columns, plus whether SIL gives the same verdict."""
    def cell(r: dict, k: str):
        # None there: not detected / unknown / not compared (the fields that may be None in a Row)
        if r.get(k) is not None or k in ("detected_flag", "detected_ms") or k in OPTIONAL_FIELDS:
            return r.get(k)
        return float("nan") if k in ("onset_s", "peak_hip_torque_Nm") else "-"

    objs = [matrix.Row(**{k: cell(r, k) for k in matrix.Row.__dataclass_fields__}) for r in rows]
    lines = matrix.table(objs).splitlines()
    width = max(len(x) for x in lines)
    out = [lines[0].ljust(width) + "  same as SIL", lines[1].ljust(width) + "  -----------"]
    out += [line.ljust(width) + ("  yes" if r["same_verdict"] else "  NO") for line, r in zip(lines[2:], rows)]
    return "\n".join(out)
