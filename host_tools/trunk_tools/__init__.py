"""Host tools of the trunk-transition HIL stack."""
from pathlib import Path

REPO_ROOT = Path(__file__).resolve().parents[2]
DBC_PATH = REPO_ROOT / "can_protocol" / "trunk.dbc"
