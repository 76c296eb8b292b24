"""The fault matrix: every fault of reactions.json at each onset (idle, swing before Ts, ramp, hold) of
one transition, run in SIL (`trunk-sim run --fault`), each row judged against its specified reaction and
compared with the same fault under the reaction before the graded one (zero hip torque, the drive without
its damping: `trunk-sim run --fault-reaction zero-torque`).

Each row's end posture, from the run's own report:
  upright             nothing touched the ground, the trunk ends above 45 degrees
  four_legs           nothing touched the ground, the trunk ends below 45 degrees (on its hand or the stand)
  controlled_descent  a fall-detection point touched the ground, the head and that point both slower than
                      IMPACT_LIMIT_M_S
  fall                touched faster than that (or fell by the lower body's pitch limit)
  diverged            the numbers blew up
"""
from __future__ import annotations

import json
import time
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass
from pathlib import Path

from ..sim import trunk_sim
from . import spec as spec_mod

REACTIONS = Path(__file__).with_name("reactions.json")
REACTION_NAMES = ("ride_through", "degrade", "safe_state", "refused")
# What a safe_state fault leaves (fault_flags.hpp's kFaultsHipLoopLost decides it in the firmware).
CLASS_NAMES = ("hip_intact", "hip_lost", "firmware_lost")
POSTURES = ("upright", "four_legs", "controlled_descent", "fall", "diverged")
# [choice] A landing at most this fast (the head and the point that touched) is a controlled descent: about
# the speed of a 5 cm drop, what a person lowering the trunk by hand would give.
IMPACT_LIMIT_M_S = 1.0
UPRIGHT_PITCH_DEG = 45.0
# The firmware's graded reactions by class (fault_reaction.hpp); the hip-lost ones end in the drive's quick stop.
HIP_INTACT_REACTIONS = ("hold_four_legs", "return_to_four_legs", "finish", "hold_upright")
DRIVE_FALLBACK_STATES = ("QuickStop", "Braked")
# The flags that take the hip's loop (fault_flags.hpp's kFaultsHipLoopLost; a test holds the two equal).
HIP_LOST_FLAGS = ("sync_timeout", "hip_fb_timeout", "hip_drive", "config_invalid", "hip_implausible", "hip_stuck",
                  "hip_torque_tracking", "sensor_non_finite", "command_link")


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
    fault_class: str | None = None  # safe_state: hip_intact | hip_lost | firmware_lost
    result: str | None = None       # refused: the firmware's CmdResult for the attack's commands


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
    fault_class: str | None = None
    fault_reaction: str | None = None     # the firmware's, at the end (none without a fault)
    drive_state: str | None = None        # the hip drive's, at the end
    end_posture: str | None = None
    impact_head_m_s: float | None = None  # where something touched the ground
    impact_joint_m_s: float | None = None  # the fastest of the hip and the trunk joints then
    zero_torque: dict | None = None       # the same fault under the zero-torque reaction
    not_worse: bool | None = None         # than zero_torque (None: not compared)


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
        spec_mod.parse(f"{entry['fault']}@1")  # the vocabulary's own check (an onset any fault may have)
        reactions = {entry["reaction"]} | {o.get("reaction", entry["reaction"]) for o in entry.get("onsets", {}).values()}
        if "safe_state" in reactions and entry.get("class") not in CLASS_NAMES:
            raise MatrixError(f"{path}: {entry['fault']}: a safe_state fault needs 'class', one of {CLASS_NAMES}")
        if "refused" in reactions and not isinstance(entry.get("result"), str):
            raise MatrixError(f"{path}: {entry['fault']}: a refused attack needs 'result' (the firmware's CmdResult)")
    classes = doc.get("classes")
    if not isinstance(classes, dict) or set(classes) != set(CLASS_NAMES) or \
            not all(isinstance(c, dict) and {"reaction", "protects", "why"} <= set(c) for c in classes.values()):
        raise MatrixError(f"{path}: expected 'classes' {CLASS_NAMES}, each with 'reaction', 'protects' and 'why'")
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
            if e.get("skip"):  # an onset where the fault cannot be (a replay of frames not yet sent)
                continue
            text = f"{entry['fault']}@{t:g}" + (f"+{entry['duration_s']:g}" if "duration_s" in entry else "")
            out.append(Case(entry["fault"], name, float(t), text, e["reaction"], tuple(e.get("flags", ())),
                            e.get("max_detect_ms"), e.get("from") == "start", e.get("class"), e.get("result")))
    return out


def end_posture(result: dict) -> str:
    """How the run left the robot (the module's docstring), from trunk-sim's JSON."""
    outcome = result["outcome"]
    if outcome == "diverged":
        return "diverged"
    if outcome.startswith("fell_"):
        impact = result.get("impact")
        if impact and max(impact["head_speed_m_s"], impact["point_speed_m_s"]) <= IMPACT_LIMIT_M_S:
            return "controlled_descent"
        return "fall"
    pitch = result.get("end_trunk_pitch_deg")
    if pitch is None:  # a fault-free run's report (no faults block): its outcome says it
        return "upright" if outcome == "success" else "four_legs"
    return "upright" if pitch >= UPRIGHT_PITCH_DEG else "four_legs"


def impact_speeds(result: dict) -> tuple[float | None, float | None]:
    impact = result.get("impact")
    if not impact:
        return None, None
    joints = impact.get("joint_speed_m_s") or []
    return float(impact["head_speed_m_s"]), (float(max(joints)) if joints else None)


def _severity(posture: str | None, head_m_s: float | None) -> tuple[int, float]:
    rank = {"upright": 0, "four_legs": 0, "controlled_descent": 1, "fall": 2, "diverged": 3}.get(posture or "", 3)
    return rank, head_m_s or 0.0


# A landing counts as no harder than another within this (the speeds are sampled at the touching step).
SPEED_TOLERANCE_M_S = 0.05


def no_worse(posture: str, head_m_s: float | None, other_posture: str, other_head_m_s: float | None) -> bool:
    """Whether a run ends no worse than another: on its feet (upright or four legs) beats touching the ground,
    a controlled descent beats a fall; between two landings of the same kind, the head's speed decides."""
    a, b = _severity(posture, head_m_s), _severity(other_posture, other_head_m_s)
    if a[0] != b[0]:
        return a[0] < b[0]
    return a[0] == 0 or a[1] <= b[1] + SPEED_TOLERANCE_M_S


def _check_class(case: Case, result: dict, faults: list[dict]) -> str:
    """Why the reaction is not the one of the fault's class ('' when it is). A hip-intact fault's first flags
    must leave the hip's loop; its reaction may end in the quick stop by the firmware's escalation (a hip-lost
    flag latched later, or a hip that no longer follows its set-point: fault_reaction.hpp)."""
    taken, drive = result.get("fault_reaction"), result.get("drive_state")
    if case.fault_class == "hip_intact":
        first = set(faults[0]["flags"]) if faults else set()
        if first & set(HIP_LOST_FLAGS):  # the firmware's classification, not the data's
            return f"first flag {'+'.join(sorted(first))} takes the hip's loop: not a hip-intact fault"
        if taken not in HIP_INTACT_REACTIONS and taken != "drive_quick_stop":  # the quick stop: by escalation
            return f"reaction {taken}, not one that keeps the hip ({'/'.join(HIP_INTACT_REACTIONS)})"
    elif case.fault_class in ("hip_lost", "firmware_lost"):
        if taken != "drive_quick_stop" and drive not in DRIVE_FALLBACK_STATES:
            return f"reaction {taken} with the drive {drive}, not the drive's quick stop"
    return ""


def judge(case: Case, result: dict, baseline: dict, zero_torque: dict | None = None) -> Row:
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
    posture = end_posture(result)
    head, joint = impact_speeds(result)
    why = ""
    if case.reaction == "safe_state":
        ok = observed == "safe_state" and result["firmware_state"] == "Fault" and first is not None
        if not ok:
            why = "no fault latched" if first is None else f"ends in {result['firmware_state']}"
        elif not set(first["flags"]) & set(case.flags):
            ok, why = False, f"flag {'+'.join(first['flags'])} not in {'/'.join(case.flags)}"
        elif case.max_detect_ms is not None and detected_ms > case.max_detect_ms:
            ok, why = False, f"detected after {detected_ms:g} ms > {case.max_detect_ms:g} ms"
        elif (why := _check_class(case, result, faults)):
            ok = False
    elif case.reaction == "refused":
        # Refused with its CmdResult, and nothing applied: the run is the fault-free one, bit for bit.
        results = [a["result"] for a in result.get("attacks", [])]
        ok = observed != "safe_state" and results == [case.result] and \
            result["trajectory_sha256"] == baseline["trajectory_sha256"]
        if observed == "safe_state":
            why = f"a fault latched: {'+'.join(first['flags']) if first else result['firmware_state']}"
        elif results != [case.result]:
            why = f"answered {'/'.join(results) or 'nothing'}, not {case.result}"
        elif not ok:
            why = "the trajectory differs from the fault-free run's: something was applied"
        else:
            observed = "refused"
    else:
        ok = observed != "safe_state" and result["outcome"] == baseline["outcome"]
        if observed == "safe_state":
            why = f"a fault latched: {'+'.join(first['flags']) if first else result['firmware_state']}"
        elif result["outcome"] != baseline["outcome"]:
            why = f"outcome {result['outcome']} instead of {baseline['outcome']}"
        elif case.reaction == "degrade" and observed != "degrade":
            ok, why = False, "nothing was rejected or held"
    zt, better = None, None
    if zero_torque is not None:
        zt_posture = end_posture(zero_torque)
        zt_head, _ = impact_speeds(zero_torque)
        zt = {"end_posture": zt_posture, "impact_head_m_s": zt_head, "outcome": zero_torque["outcome"],
              "peak_hip_torque_Nm": float(zero_torque["peak_hip_torque_Nm"])}
        better = no_worse(posture, head, zt_posture, zt_head)
        if ok and not better:
            ok, why = False, f"worse than zero torque ({posture} vs {zt_posture})"
    return Row(case.fault, case.onset, case.onset_s, "+".join(first["flags"]) if first else None, detected_ms,
               observed, result["firmware_state"], result["outcome"], float(result["peak_hip_torque_Nm"]), ok,
               case.reaction, why, case.fault_class, result.get("fault_reaction"), result.get("drive_state"),
               posture, head, joint, zt, better)


ZERO_TORQUE_ARGS = ["--fault-reaction", "zero-torque"]


def run(build: Path | str | None, doc: dict, selected: list[Case], workers: int = 2,
        compare: bool = True) -> tuple[list[Row], float]:
    """Runs the fault-free transition and every case (and, with compare, every case again under the zero-torque
    reaction); (rows in the cases' order, wall time in s)."""
    t0 = time.monotonic()
    args = list(doc["transition"])
    with ThreadPoolExecutor(max_workers=max(1, workers)) as pool:
        baseline_f = pool.submit(trunk_sim.run, build, args)
        futures = [pool.submit(trunk_sim.run, build, [*args, "--fault", c.spec]) for c in selected]
        zt_futures = [pool.submit(trunk_sim.run, build, [*args, *ZERO_TORQUE_ARGS, "--fault", c.spec])
                      if compare and c.reaction == "safe_state" else None for c in selected]
        baseline = baseline_f.result()
        rows = [judge(c, f.result(), baseline, z.result() if z is not None else None)
                for c, f, z in zip(selected, futures, zt_futures)]
    return rows, time.monotonic() - t0


def summary(rows: list[Row]) -> dict:
    """Rows per end posture (graded and zero torque), and the issue's two aims as figures."""
    def count(postures: list[str | None]) -> dict:
        return {p: sum(1 for x in postures if x == p) for p in POSTURES}
    compared = [r for r in rows if r.zero_torque is not None]
    intact = [r for r in rows if r.fault_class == "hip_intact" and r.specified == "safe_state"]
    lost = [r for r in compared if r.fault_class in ("hip_lost", "firmware_lost")]
    ratios = [r.impact_head_m_s / r.zero_torque["impact_head_m_s"] for r in lost
              if r.impact_head_m_s is not None and r.zero_torque["impact_head_m_s"]]
    return {
        "rows": len(rows),
        "end_posture": count([r.end_posture for r in rows]),
        "end_posture_zero_torque": count([r.zero_torque["end_posture"] for r in compared]),
        "compared": len(compared),
        "not_worse": sum(1 for r in compared if r.not_worse),
        "hip_intact_rows": len(intact),
        "hip_intact_falls": sum(1 for r in intact if r.end_posture in ("fall", "diverged")),
        "hip_lost_rows": len(lost),
        "hip_lost_landings": len(ratios),
        "hip_lost_head_impact_ratio_max": max(ratios) if ratios else None,
        "hip_lost_head_impact_ratio_median": sorted(ratios)[len(ratios) // 2] if ratios else None,
        "impact_limit_m_s": IMPACT_LIMIT_M_S,
    }


def summary_text(s: dict) -> str:
    def line(counts: dict) -> str:
        return ", ".join(f"{counts[p]} {p.replace('_', ' ')}" for p in POSTURES if counts[p])
    out = [f"end posture: {line(s['end_posture'])}"]
    if s["compared"]:
        out.append(f"zero torque, the same {s['compared']} faults: {line(s['end_posture_zero_torque'])}; "
                   f"graded no worse in {s['not_worse']}/{s['compared']}")
    out.append(f"hip loop intact: {s['hip_intact_falls']} falls in {s['hip_intact_rows']} rows")
    if s["hip_lost_landings"]:
        out.append(f"hip loop lost: head impact speed vs zero torque, median x{s['hip_lost_head_impact_ratio_median']:.2f}, "
                   f"worst x{s['hip_lost_head_impact_ratio_max']:.2f} over {s['hip_lost_landings']} landings")
    return "\n".join(out)


def rows_json(rows: list[Row]) -> list[dict]:
    return [asdict(r) for r in rows]


def _landing(posture: str | None, head_m_s: float | None) -> str:
    if posture is None:
        return "-"
    return posture.replace("_", " ") + (f" {head_m_s:.2f} m/s" if head_m_s is not None else "")


def table(rows: list[Row]) -> str:
    head = ("fault", "onset", "detected (flag, ms)", "reaction", "final state", "outcome", "peak hip N.m",
            "end posture (head impact)", "zero torque", "as_specified")
    body = []
    for r in rows:
        if not r.detected_flag:
            det = "-"
        elif isinstance(r.detected_ms, (int, float)):
            det = f"{r.detected_flag}, {r.detected_ms:g}"
        else:  # detected, but when is not known (a HIL event without its cycle time)
            det = f"{r.detected_flag}, ?"
        spec = "yes" if r.as_specified else f"NO ({r.specified}: {r.why})"
        reaction = r.reaction if r.fault_reaction in (None, "none") else f"{r.reaction}: {r.fault_reaction}"
        zt = _landing(r.zero_torque["end_posture"], r.zero_torque["impact_head_m_s"]) if r.zero_torque else "-"
        body.append((r.fault, f"{r.onset} ({r.onset_s:g} s)", det, reaction, r.final_state, r.outcome,
                     f"{r.peak_hip_torque_Nm:.1f}", _landing(r.end_posture, r.impact_head_m_s), zt, spec))
    widths = [max(len(str(x[i])) for x in [head, *body]) for i in range(len(head))]
    lines = ["  ".join(str(c).ljust(w) for c, w in zip(line, widths)).rstrip() for line in [head, *body]]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)


def readme_table(doc: dict) -> str:
    """The README's table of specified reactions, from reactions.json (a test holds the README to it)."""
    lines = ["| a fault that leaves | reaction | protects | why |", "|---|---|---|---|"]
    for name, c in doc["classes"].items():
        lines.append(f"| **{name.replace('_', ' ')}** | {c['reaction']} | {c['protects']} | {c['why']} |")
    lines += ["", "| fault (`./trunk sim run --fault`) | what | specified reaction | detected by | within | note |",
              "|---|---|---|---|---|---|"]
    for e in doc["faults"]:
        fault = e["fault"] + (f" (+{e['duration_s']:g} s)" if "duration_s" in e else "")
        within = f"{e['max_detect_ms']:g} ms" if e.get("max_detect_ms") is not None else ""
        notes = [e["note"]] if e.get("note") else []
        for name, o in e.get("onsets", {}).items():
            parts = [f"{k} {v:g} ms" if k == "max_detect_ms" else (f"{v}" if k in ("reaction", "result") else
                     "from t = 0" if k == "from" else "not run" if k == "skip" else "")
                     for k, v in o.items() if k != "note"]
            parts = [p for p in parts if p]
            notes.append(f"{name}: {', '.join(parts)}" + (f" ({o['note']})" if o.get("note") else ""))
        reaction = e["reaction"].replace("_", " ") + (f": {e['class'].replace('_', ' ')}" if e.get("class") else "") + \
            (f" ({e['result']})" if e.get("result") else "")
        lines.append(f"| `{fault}` | {e['what']} | {reaction} | "
                     f"{', '.join(e.get('flags', [])) or '-'} | {within} | {'; '.join(notes)} |")
    return "\n".join(lines)
