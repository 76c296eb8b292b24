"""`./trunk tune`: settings for the robot you have, chosen under its uncertainty (an Optuna search over a Monte
Carlo of SIL runs) with a measured margin. uncertainty (spreads, the fit document), montecarlo (runs over
robots, Wilson intervals), search (the study), report (maps), cli, api.

Called, the package is the Python API's tune function: `trunk_tools.tune(model="A", spread="kd=20%", ...)` ->
the answer's document (tune/api.py).
"""
from __future__ import annotations

import sys
import types


class _CallablePackage(types.ModuleType):
    """`trunk_tools.tune` is both this sub-package and, called, the API's tune() (as trunk_tools.sweep)."""

    def __call__(self, *args, **kwargs) -> dict:
        from .api import tune
        return tune(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage
