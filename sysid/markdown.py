"""Moved to :mod:`sysid.report.markdown` (this path works for one more release)."""

from sysid._moved import warn_moved
from sysid.report.markdown import *  # noqa: F403
from sysid.report.markdown import __all__ as __all__

warn_moved("sysid.markdown", "sysid.report.markdown")
