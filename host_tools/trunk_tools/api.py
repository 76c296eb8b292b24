"""The host tools' Python API, with the command line's names (`import trunk_tools`):

    run(model="A", kp=200, ts=0.15, ...) -> RunResult     one SIL run (`./trunk sim run`)
    sweep(model="A", kp="200:1000:200", ts=[...]) -> rows  SIL runs over a grid (`./trunk sweep`, no database)
    plot_run(result) -> Figure                             the run's figure (`sim run --plot`)
    animate_run(result) -> RunAnimation                    the stick figure (`sim run --animate`)
    feasibility_map(db, model) -> Figure                   a map of a sweep database (`./trunk report`)
    read_trace(path) -> Trace                              a `--trace` CSV read back
    identify_runs(logs, fit=None, ...) -> dict             the twin fitted to recorded runs' CAN logs
                                                           (`./trunk identify --json`'s document)
    robot_parameters() -> {name: RobotParameter}           a robot file's physical parameters: default,
                                                           unit, range (sim/robot_parameters.hpp)

Figures come through pyplot with whatever backend is active (inline in a notebook, a window from a
script with plt.show()); nothing selects a backend or saves a file. Bad parameters raise ValueError with
the command line's message.
"""
from __future__ import annotations

from .identify.api import identify_runs
from .report.api import feasibility_map
from .robot_file import RobotFileError, RobotParameter
from .robot_file import parameters as robot_parameters
from .sim.api import RunResult, animate_run, plot_run, run
from .sim.run_plots import RunAnimation
from .sim.trace import Trace, read_trace
from .sweep.api import sweep

__all__ = ["run", "RunResult", "sweep", "plot_run", "animate_run", "RunAnimation", "feasibility_map", "Trace",
           "read_trace", "robot_parameters", "RobotParameter", "RobotFileError"]
__all__ += ["identify_runs"]
