"""Robot files (`--robot-file FILE.json`): a robot that is not model.md's, as a JSON object whose keys are
trunk-sim's long options without their dashes ({"kd": 12.5, "contact-stiffness": 2e4, "masses": [...]}).

The file is read and checked by trunk-sim itself (sim/twin_cli_options.cpp: unknown keys, types, ranges),
so every command refuses the same files with the same line; this module reads it for the tools that must
split it (the sweep: its own options vs the rest) and gives the physical parameters' table, whose one
source is sim/robot_parameters.hpp (`trunk-sim parameters --json`).
"""
from __future__ import annotations

import functools
import json
import subprocess
from dataclasses import dataclass
from pathlib import Path

from .build_tree import BuildMissing, require
from .build_tree import trunk_sim as trunk_sim_path


class RobotFileError(ValueError):
    """A robot file that cannot be used: one line naming the file."""


@dataclass(frozen=True)
class RobotParameter:
    name: str       # the robot file's key, the option without "--"
    default: float  # model.md's value
    unit: str
    min: float      # physical range, both ends included
    max: float
    help: str


@functools.cache
def _table(build: str | None) -> dict:
    exe = require(trunk_sim_path(build))
    proc = subprocess.run([str(exe), "parameters", "--json"], capture_output=True, text=True, timeout=60, check=True)
    return json.loads(proc.stdout)


def parameters(build: Path | str | None = None) -> dict[str, RobotParameter]:
    """The physical parameters a robot file may set, by name (kd, contact-stiffness, hip-drive-tau, ...)."""
    try:
        table = _table(str(build) if build is not None else None)
    except BuildMissing as e:
        raise RobotFileError(str(e)) from None
    return {p["name"]: RobotParameter(p["name"], float(p["default"]), p["unit"], float(p["min"]), float(p["max"]),
                                      p["help"]) for p in table["parameters"]}


def read(path: Path | str) -> dict:
    """The robot file's object (keys and values as written); RobotFileError if it is not one."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except OSError as e:
        raise RobotFileError(f"robot file {path}: cannot be read ({e.strerror})") from None
    except (json.JSONDecodeError, UnicodeDecodeError) as e:
        raise RobotFileError(f"robot file {path}: not valid JSON ({e})") from None
    if not isinstance(data, dict):
        raise RobotFileError(f"robot file {path}: needs a JSON object of option names without dashes")
    return data


# The robot file's keys a sweep has an option (and a database column) for; the rest travel as the point's
# `robot` text (sim/batch/sweep_point.hpp).
SWEEP_OPTIONS = ("model", "kd", "tension-tau", "support", "friction", "settle", "hold", "decide-success",
                 "pitch-limit-deg", "upright-fraction", "dt", "dt-support", "control-hz")


def split_for_sweep(robot: dict) -> tuple[dict, str]:
    """(the sweep options' values by argparse dest, the rest as canonical JSON text, "" if none)."""
    own = {k.replace("-", "_"): (v if isinstance(v, str) else repr(v) if isinstance(v, float) else str(v))
           for k, v in robot.items() if k in SWEEP_OPTIONS}
    rest = {k: v for k, v in robot.items() if k not in SWEEP_OPTIONS}
    return own, (json.dumps(rest, sort_keys=True, separators=(",", ":")) if rest else "")
