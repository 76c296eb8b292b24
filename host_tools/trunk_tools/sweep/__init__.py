"""SIL sweeps over parameter grids into SQLite: grid, database, executors, native binding, adaptive
refinement, outcome labels, throughput bench.

Called, the package is the Python API's sweep function: `trunk_tools.sweep(model="A", kp=..., ts=...)` ->
rows (sweep/api.py).
"""
from __future__ import annotations

import sys
import types


class _CallablePackage(types.ModuleType):
    """`trunk_tools.sweep` is both this sub-package and, called, the API's sweep(): the two names the
    issue asks for cannot be told apart once the sub-package is imported."""

    def __call__(self, *args, **kwargs) -> list[dict]:
        from .api import sweep
        return sweep(*args, **kwargs)


sys.modules[__name__].__class__ = _CallablePackage
