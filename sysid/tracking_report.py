"""Moved to ``estimators.scenarios.damage_tracking`` (this path works for one more release).

The framework does not import the estimators package; this old entry point
finds the report through the ``shaketable_sysid.reports`` entry points, as
``sysid reproduce`` does.
"""

from __future__ import annotations

from pathlib import Path

from sysid._moved import warn_moved
from sysid.registry import REPORTS

__all__ = ["write_tracking_report"]


def write_tracking_report(out: str | Path = "reports") -> list[Path]:
    """Write ``damage_tracking.md`` (now ``estimators.scenarios.damage_tracking.write_report``)."""
    warn_moved(
        "sysid.tracking_report.write_tracking_report",
        "estimators.scenarios.damage_tracking.write_report",
    )
    paths: list[Path] = REPORTS.get("tracking")(out)
    return paths
