"""Moved to ``plants.report`` (this path works for one more release).

The framework does not import the plants package; this old entry point finds
the report through the ``shaketable_sysid.reports`` entry points, as
``sysid reproduce`` does.
"""

from __future__ import annotations

from pathlib import Path

from sysid._moved import warn_moved
from sysid.registry import REPORTS

__all__ = ["write_plant_report"]


def write_plant_report(out: str | Path = "reports") -> list[Path]:
    """Write ``dual_table.md`` and its figure (now ``plants.report.write_report``)."""
    warn_moved("sysid.plant_report.write_plant_report", "plants.report.write_report")
    paths: list[Path] = REPORTS.get("plant")(out)
    return paths
