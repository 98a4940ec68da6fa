"""Moved to :mod:`sysid.report.plotting` (this path works for one more release)."""

from sysid._moved import warn_moved
from sysid.report.plotting import *  # noqa: F403
from sysid.report.plotting import __all__ as __all__

warn_moved("sysid.plotting", "sysid.report.plotting")
