"""How much memory an allocation may take: estimators check before they allocate."""

from __future__ import annotations

import os

from sysid.exceptions import OrderLimitError

__all__ = ["available_bytes", "check_allocation", "human_bytes"]

#: Share of the available memory one estimator may plan to use.
SHARE = 0.5


def available_bytes() -> int:
    """Memory available now (psutil when installed, else the operating system's count)."""
    try:
        import psutil

        return int(psutil.virtual_memory().available)
    except ImportError:  # pragma: no cover - psutil comes with distributed
        try:
            return int(os.sysconf("SC_AVPHYS_PAGES") * os.sysconf("SC_PAGE_SIZE"))
        except (ValueError, OSError, AttributeError):
            return 2**62


def human_bytes(n: float) -> str:
    """``29.1 TiB``, ``512 MiB``."""
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if abs(n) < 1024 or unit == "PiB":
            return f"{n:.1f} {unit}" if unit != "B" else f"{int(n)} B"
        n /= 1024
    return f"{n:.1f} PiB"  # pragma: no cover


def check_allocation(nbytes: float, what: str) -> None:
    """Raise :class:`~sysid.exceptions.OrderLimitError` if ``nbytes`` cannot fit in memory."""
    free = available_bytes()
    if nbytes > SHARE * free:
        raise OrderLimitError(
            f"{what} needs {human_bytes(nbytes)}; this machine has {human_bytes(free)} available. "
            "Lower the orders (or keep less history)"
        )
