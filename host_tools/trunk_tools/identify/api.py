"""identify_runs(): `./trunk identify` from Python, the document `--json` prints returned as a dict."""
from __future__ import annotations

from pathlib import Path
from typing import Sequence

from ..robot_file import parameters as robot_parameters
from ..robot_file import read as read_robot_file
from ..sweep.native import load, module_dir
from .core import LINKS, Options, identify
from .fit import parameter_space, candidate_names
from .replay import Replayer
from .series import read_run


def identify_runs(logs: Sequence[str | Path], model: str = "A", robot_file_path: str | Path | None = None,
                  fit: Sequence[str] | None = None, bounds: dict[str, tuple[float, float]] | None = None,
                  workers: int = 1, scheduler: str | None = None, starts: int = 2, seed: int = 0,
                  max_evaluations: int = 15, build: Path | str | None = None) -> dict:
    """The twin's physical parameters fitted to the recorded runs (CAN logs): the identification document
    (parameters with nominal, estimate, ci95, std, identifiable, unit; covariance; correlation; runs; cost),
    its "identified_robot" the robot file's dict. Raises ValueError (one line) on bad input."""
    base = read_robot_file(robot_file_path) if robot_file_path is not None else {}
    model = base.get("model", model)
    table = robot_parameters(build)
    parameter_space(model, base, table, list(fit) if fit is not None else candidate_names(model, table), bounds or {})
    links = len(base["masses"]) if isinstance(base.get("masses"), list) else LINKS[model]
    runs = [read_run(p, links) for p in logs]
    mod_dir = module_dir(build)
    load(mod_dir)
    replayer = Replayer(str(mod_dir), workers, scheduler)
    try:
        doc = identify(runs, base, table, replayer, Options(model=model, fit=list(fit) if fit is not None else None,
                                                            bounds=bounds, starts=starts, seed=seed,
                                                            max_nfev=max_evaluations))
    finally:
        replayer.close()
    return {k: v for k, v in doc.items() if not k.startswith("_")}
