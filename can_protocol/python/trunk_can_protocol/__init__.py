"""The bus protocol's Python side: the DBC (trunk.dbc, beside this package) loaded with the project's
attributes (dbc.py) and the E2E protection of the command frames (e2e.py). The bottom layer: it imports
nothing of the project."""
from pathlib import Path

DBC_PATH = Path(__file__).resolve().parents[2] / "trunk.dbc"
