"""The scenarios a HIL session runs, one module each, looked up by their spec's "kind"."""
from __future__ import annotations

from pathlib import Path
from typing import Callable

from ..processes import SessionError
from .command import run_command_scenario
from .sim_control import run_sim_control_scenario
from .transition import run_transition_scenario

Runner = Callable[[dict, Path, str], dict]  # (scenario spec, build folder, CAN interface) -> result

SCENARIOS: dict[str, Runner] = {
    "transition": run_transition_scenario,
    "sim_control": run_sim_control_scenario,
    "command": run_command_scenario,
}


def runner(sc: dict) -> Runner:
    """The runner of a scenario spec; a spec without a kind is a transition."""
    kind = sc.get("kind") or "transition"
    if kind not in SCENARIOS:
        raise SessionError(f"unknown scenario kind {kind!r} (one of {', '.join(SCENARIOS)})")
    return SCENARIOS[kind]
