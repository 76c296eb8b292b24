"""The fault vocabulary `KIND:TARGET[:KEY=VALUE,...]@START[+DURATION]`, parsed once on the Python side
with the rules of the C++ parser (sim/faults/fault_spec.cpp; a test holds the two to the same verdicts):
for `./trunk hil --fault` (checked before the VM boots) and the fault matrix.

START and DURATION are seconds of transition time (t = 0 at the host's START; negative: the robot idles
before it). See sim/faults/fault_spec.hpp for every kind, target and parameter.
"""
from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path

from trunk_can_protocol import dbc as dbc_mod

BUS_KINDS = ("drop", "delay", "duplicate", "reorder", "corrupt", "replay", "dlc", "babble", "busoff", "silent")
PLANT = {  # kind -> the parts it has
    "stuck": ("hip_encoder", "tension", "posture"),
    "offset": ("hip_encoder",),
    "noise": ("hip_encoder",),
    "nan": ("hip_encoder",),
    "saturate": ("hip_drive",),
    "fault": ("hip_drive",),
    "drift": ("tension",),
    "dropout": ("tension",),
    "jam": ("winch",),
    "snap": ("string",),
}
NODES = ("FW", "HIP", "WINCH", "POSTURE", "HOST")
# Attacks on the authenticated commands, played by the SIL host (sim/faults/fault_spec.hpp).
ATTACKS = ("no-auth", "no-arm", "replay-same-boot", "replay-other-boot", "forged-mac", "wrong-key")
# key -> (kinds that take it, check, what it must be)
_KEYS = {
    "seed": (("drop", "duplicate", "corrupt", "noise"), lambda v: _uint(v) is not None, "an unsigned integer"),
    "p": (("drop", "duplicate", "corrupt"), lambda v: _num(v) is not None and 0 < _num(v) <= 1, "a probability in (0, 1]"),
    "burst": (("drop",), lambda v: _uint(v) is not None and 1 <= _uint(v) <= 1_000_000, "a frame count >= 1"),
    "ms": (("delay",), lambda v: _num(v) is not None and 0 < _num(v) <= 10000, "a delay in ms, 0 < ms <= 10000"),
    "bits": (("corrupt",), lambda v: _uint(v) is not None and 1 <= _uint(v) <= 64, "a number of bits 1..64"),
    "age_ms": (("replay",), lambda v: _num(v) is not None and 1 <= _num(v) <= 10000, "an age in ms, 1..10000"),
    "dlc": (("dlc",), lambda v: _uint(v) is not None and _uint(v) <= 8, "a DLC 0..8"),
    "load": (("babble",), lambda v: _num(v) is not None and 0 < _num(v) < 1, "a bus load fraction, 0 < load < 1"),
    "rad": (("offset", "noise"), lambda v: _num(v) is not None, "a finite number"),
    "Nm": (("saturate",), lambda v: _num(v) is not None, "a finite number"),
    "N_per_s": (("drift",), lambda v: _num(v) is not None, "a finite number"),
}
_VALUE_KEY = {"offset": "rad", "noise": "rad", "saturate": "Nm", "drift": "N_per_s"}
FORM = "KIND:TARGET[:KEY=VALUE,...]@START_S[+DURATION_S]"


class FaultSpecError(ValueError):
    """A fault spec that does not parse; the message is one line."""


@dataclass(frozen=True)
class FaultSpec:
    text: str
    kind: str
    target: str
    params: dict = field(default_factory=dict)
    start_s: float = 0.0
    duration_s: float | None = None  # None: to the end of the run

    @property
    def is_bus(self) -> bool:
        return self.kind in BUS_KINDS

    @property
    def is_attack(self) -> bool:
        return self.kind == "attack"


def _num(s: str) -> float | None:
    try:
        v = float(s)
    except ValueError:
        return None
    return v if math.isfinite(v) else None


def _uint(s: str) -> int | None:
    if not s or s[0] in "+-":
        return None
    try:
        return int(s, 0)
    except ValueError:
        return None


def _bad(text: str, why: str) -> FaultSpecError:
    return FaultSpecError(f"fault '{text}': {why} (form: {FORM})")


def _frame_names() -> set[str]:
    return {m.name for m in dbc_mod.load_db().messages}


def parse(raw: str) -> FaultSpec:
    text = "".join(raw.split())
    if not text:
        raise _bad(raw, "empty")
    head, at, when = text.rpartition("@")
    if not at:
        raise _bad(text, "no '@START' (the onset in s of transition time)")
    plus = when.find("+", 1)
    start_text, dur_text = (when, None) if plus < 0 else (when[:plus], when[plus + 1:])
    start = _num(start_text)
    if start is None:
        raise _bad(text, f"START '{start_text}' is not a number of seconds")
    duration = None
    if dur_text is not None:
        duration = _num(dur_text)
        if duration is None or not duration > 0:
            raise _bad(text, f"DURATION '{dur_text}' is not a positive number of seconds")
    parts = head.split(":")
    if len(parts) not in (2, 3) or not parts[0] or not parts[1]:
        raise _bad(text, "expected KIND:TARGET")
    kind, target = parts[0], parts[1]
    if kind not in BUS_KINDS and kind not in PLANT and kind != "attack":
        raise _bad(text, f"unknown kind '{kind}' (bus: {' '.join(BUS_KINDS)}; plant: stuck offset noise nan "
                         "saturate fault drift dropout jam snap; attack)")
    if (kind in PLANT and target not in PLANT[kind]) or (kind == "attack" and target not in ATTACKS):
        raise _bad(text, f"'{kind}' has no target '{target}'")
    if kind in ("busoff", "silent"):
        if target not in NODES:
            raise _bad(text, f"node '{target}' is not one of {' '.join(NODES)}")
    elif kind in BUS_KINDS:
        ident = _uint(target)
        if not (target == "all" or target in _frame_names() or (ident is not None and ident <= 0x7FF)):
            raise _bad(text, f"target '{target}' is not a DBC frame, an id or all")
        if kind == "babble" and target == "all":
            raise _bad(text, "babble needs the babbler's frame id")
    params: dict[str, str] = {}
    if len(parts) == 3:
        for kv in parts[2].split(","):
            key, eq, val = kv.partition("=")
            if not eq or not key:
                raise _bad(text, f"parameter '{kv}' is not KEY=VALUE")
            if key in params:
                raise _bad(text, f"parameter '{key}' is given twice")
            rule = _KEYS.get(key)
            if rule is None or kind not in rule[0]:
                raise _bad(text, f"'{kind}' takes no parameter '{key}'")
            if not rule[1](val):
                raise _bad(text, f"{key}={val}: {rule[2]}")
            if key in ("rad", "Nm") and kind in ("noise", "saturate") and not _num(val) > 0:
                raise _bad(text, f"{key}={val}: must be > 0")
            params[key] = val
    if "p" in params and "burst" in params:
        raise _bad(text, "drop takes p or burst, not both")
    if kind == "attack" and duration is not None:
        raise _bad(text, "an attack is one burst of frames: no +DURATION")
    if kind == "attack" and target == "replay-same-boot" and not start > 0:
        raise _bad(text, "a replay of this boot needs START > 0 (after the operator's Arm and Start)")
    if kind == "delay" and "ms" not in params:
        raise _bad(text, "delay needs ms=M")
    if kind in _VALUE_KEY and not _num(params.get(_VALUE_KEY[kind], "0")):
        raise _bad(text, f"'{kind}' needs {_VALUE_KEY[kind]}=VALUE (non-zero)")
    return FaultSpec(text, kind, target, params, start, duration)


MAX_FAULTS_PER_RUN = 64  # sim/faults/fault_spec.hpp kMaxFaultsPerRun
MAX_SCENARIO_BYTES = 1 << 20


def check_count(specs: list) -> list:
    """At most MAX_FAULTS_PER_RUN faults in one run (--fault and --fault-file together), as trunk-sim."""
    if len(specs) > MAX_FAULTS_PER_RUN:
        raise FaultSpecError(f"{len(specs)} faults in one run (at most {MAX_FAULTS_PER_RUN})")
    return specs


def read_file(path: Path | str) -> list[FaultSpec]:
    """A JSON scenario {"faults": [SPEC, ...]}; FaultSpecError (one line) if it is anything else."""
    try:
        if Path(path).stat().st_size > MAX_SCENARIO_BYTES:
            raise FaultSpecError(f"fault scenario '{path}': larger than {MAX_SCENARIO_BYTES} bytes")
        doc = json.loads(Path(path).read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as e:
        raise FaultSpecError(f"fault scenario '{path}': {e.__class__.__name__}: cannot be read as JSON") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("faults"), list):
        raise FaultSpecError(f"fault scenario '{path}': expected JSON {{\"faults\": [\"KIND:TARGET@START\", ...]}}")
    if not all(isinstance(e, str) for e in doc["faults"]):
        raise FaultSpecError(f"fault scenario '{path}': every entry must be a spec string")
    return check_count([parse(e) for e in doc["faults"]])
