"""The fault matrix: every fault of reactions.json at each onset (idle, swing before Ts, ramp, hold) of
one transition, run in SIL (`trunk-sim run --fault`), each row judged against its specified reaction."""
from __future__ import annotations

import json
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

from ..sim import trunk_sim
from . import spec as spec_mod

REACTIONS = Path(__file__).with_name("reactions.json")
REACTION_NAMES = ("ride_through", "degrade", "safe_state")


class MatrixError(ValueError):
    """reactions.json is malformed (one line)."""


@dataclass(frozen=True)
class Case:
    fault: str          # the spec without its onset
    onset: str          # idle | swing | ramp | hold
    onset_s: float
    spec: str           # what trunk-sim gets
    reaction: str       # specified
    flags: tuple[str, ...]
    max_detect_ms: float | None
    from_start: bool    # detection time counted from t = 0 (the fault only shows once the robot moves)


@dataclass
class Row:
    fault: str
    onset: str
    onset_s: float
    detected_flag: str | None
    detected_ms: float | None
    reaction: str
    final_state: str
    outcome: str
    peak_hip_torque_Nm: float
    as_specified: bool
    specified: str
    why: str


def load(path: Path = REACTIONS) -> dict:
    try:
        doc = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise MatrixError(f"{path}: cannot be read as JSON ({e.__class__.__name__})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("faults"), list) or not isinstance(doc.get("onsets"), dict) \
            or not isinstance(doc.get("transition"), list):
        raise MatrixError(f"{path}: expected an object with 'transition', 'onsets' and 'faults'")
    for entry in doc["faults"]:
        if not isinstance(entry, dict) or not isinstance(entry.get("fault"), str) or "reaction" not in entry:
            raise MatrixError(f"{path}: every fault needs 'fault' and 'reaction'")
        for r in [entry.get("reaction")] + [o.get("reaction") for o in entry.get("onsets", {}).values()]:
            if r is not None and r not in REACTION_NAMES:
                raise MatrixError(f"{path}: {entry.get('fault')}: reaction '{r}' is not one of {REACTION_NAMES}")
        spec_mod.parse(f"{entry['fault']}@0")  # the vocabulary's own check
    return doc


def cases(doc: dict, only: str | None = None, onsets: list[str] | None = None) -> list[Case]:
    out = []
    for entry in doc["faults"]:
        if only and only not in entry["fault"]:
            continue
        for name, t in doc["onsets"].items():
            if onsets and name not in onsets:
                continue
            e = {**entry, **entry.get("onsets", {}).get(name, {})}
            text = f"{entry['fault']}@{t:g}" + (f"+{entry['duration_s']:g}" if "duration_s" in entry else "")
            out.append(Case(entry["fault"], name, float(t), text, e["reaction"], tuple(e.get("flags", ())),
                            e.get("max_detect_ms"), e.get("from") == "start"))
    return out


def judge(case: Case, result: dict, baseline: dict) -> Row:
    events = result.get("firmware_fault_events", [])
    faults = [e for e in events if any(f != "host_cmd_rate" for f in e["flags"])]
    first = faults[0] if faults else None
    ref_s = max(case.onset_s, 0.0) if case.from_start else case.onset_s
    detected_ms = round((first["t_s"] - ref_s) * 1000.0, 3) if first else None
    evidence = (result.get("firmware_rx_rejected_e2e", 0) + result.get("firmware_rx_rejected_dlc", 0) +
                result.get("firmware_hip_held_cycles", 0) + result.get("firmware_monitor", {}).get("hip_rejected", 0))
    if result["firmware_state"] == "Fault" or first:
        observed = "safe_state"
    elif evidence > 0:
        observed = "degrade"
    else:
        observed = "ride_through"
    why = ""
    if case.reaction == "safe_state":
        ok = observed == "safe_state" and result["firmware_state"] == "Fault" and first is not None
        if not ok:
            why = "no fault latched" if first is None else f"ends in {result['firmware_state']}"
        elif not set(first["flags"]) & set(case.flags):
            ok, why = False, f"flag {'+'.join(first['flags'])} not in {'/'.join(case.flags)}"
        elif case.max_detect_ms is not None and detected_ms > case.max_detect_ms:
            ok, why = False, f"detected after {detected_ms:g} ms > {case.max_detect_ms:g} ms"
    else:
        ok = observed != "safe_state" and result["outcome"] == baseline["outcome"]
        if observed == "safe_state":
            why = f"a fault latched: {'+'.join(first['flags']) if first else result['firmware_state']}"
        elif result["outcome"] != baseline["outcome"]:
            why = f"outcome {result['outcome']} instead of {baseline['outcome']}"
        elif case.reaction == "degrade" and observed != "degrade":
            ok, why = False, "nothing was rejected or held"
    return Row(case.fault, case.onset, case.onset_s, "+".join(first["flags"]) if first else None, detected_ms,
               observed, result["firmware_state"], result["outcome"], float(result["peak_hip_torque_Nm"]), ok,
               case.reaction, why)


def run(build: Path | str | None, doc: dict, selected: list[Case], workers: int = 2) -> tuple[list[Row], float]:
    """Runs the fault-free transition and every case; (rows in the cases' order, wall time in s)."""
    t0 = time.monotonic()
    args = list(doc["transition"])
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        baseline_f = pool.submit(trunk_sim.run, build, args)
        futures = [pool.submit(trunk_sim.run, build, [*args, "--fault", c.spec]) for c in selected]
        baseline = baseline_f.result()
        rows = [judge(c, f.result(), baseline) for c, f in zip(selected, futures)]
    return rows, time.monotonic() - t0


def rows_json(rows: list[Row]) -> list[dict]:
    return [asdict(r) for r in rows]


def table(rows: list[Row]) -> str:
    head = ("fault", "onset", "detected (flag, ms)", "reaction", "final state", "outcome", "peak hip N.m", "as_specified")
    body = []
    for r in rows:
        if not r.detected_flag:
            det = "-"
        elif isinstance(r.detected_ms, (int, float)):
            det = f"{r.detected_flag}, {r.detected_ms:g}"
        else:  # detected, but when is not known (a HIL event without its cycle time)
            det = f"{r.detected_flag}, ?"
        spec = "yes" if r.as_specified else f"NO ({r.specified}: {r.why})"
        body.append((r.fault, f"{r.onset} ({r.onset_s:g} s)", det, r.reaction, r.final_state, r.outcome,
                     f"{r.peak_hip_torque_Nm:.1f}", spec))
    widths = [max(len(str(x[i])) for x in [head, *body]) for i in range(len(head))]
    lines = ["  ".join(str(c).ljust(w) for c, w in zip(line, widths)).rstrip() for line in [head, *body]]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def readme_table(doc: dict) -> str:
    """The README's table of specified reactions, from reactions.json (a test holds the README to it)."""
    lines = ["| fault (`./trunk sim run --fault`) | what | specified reaction | detected by | within | note |",
             "|---|---|---|---|---|---|"]
    for e in doc["faults"]:
        fault = e["fault"] + (f" (+{e['duration_s']:g} s)" if "duration_s" in e else "")
        within = f"{e['max_detect_ms']:g} ms" if e.get("max_detect_ms") is not None else ""
        notes = [e["note"]] if e.get("note") else []
        for name, o in e.get("onsets", {}).items():
            parts = [f"{k} {v:g} ms" if k == "max_detect_ms" else (f"{v}" if k == "reaction" else "from t = 0" if k == "from" else "")
                     for k, v in o.items() if k != "note"]
            parts = [p for p in parts if p]
            notes.append(f"{name}: {', '.join(parts)}" + (f" ({o['note']})" if o.get("note") else ""))
        lines.append(f"| `{fault}` | {e['what']} | {e['reaction'].replace('_', ' ')} | "
                     f"{', '.join(e.get('flags', [])) or '-'} | {within} | {'; '.join(notes)} |")
    return "\n".join(lines)
