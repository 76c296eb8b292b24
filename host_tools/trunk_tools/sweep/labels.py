"""The outcome labels of the maps: a run's outcome, successes split into static and dynamic ones, and the
two labels of points without a run (UNKNOWN while adaptive refinement has not decided one, NOT_RUN in a
map)."""
from __future__ import annotations

UNKNOWN = "?"
NOT_RUN = "not_run"
LABELS = ("success_static", "success_dynamic", "fell_forward", "fell_backward", "not_upright", "diverged", "error",
          NOT_RUN)
LABEL_TEXT = {
    "success_static": "success, static", "success_dynamic": "success, dynamic", "fell_forward": "fell forward",
    "fell_backward": "fell backward", "not_upright": "not upright", "diverged": "diverged", "error": "run error",
    NOT_RUN: "not run",
}


def label_of(outcome: str | None, success, static) -> str:
    if outcome is None:
        return UNKNOWN
    if outcome == "success":
        return "success_static" if static else "success_dynamic"
    return outcome


def row_label(row) -> str:
    return label_of(row["outcome"], row["success"], row["static"])


def is_success(label: str) -> bool:
    return label.startswith("success")
