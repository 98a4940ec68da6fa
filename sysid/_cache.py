"""Where the toolkit keeps what it caches: the user's cache folder, never the installed tree.

numba's ``cache=True`` writes its compiled kernels next to the source
(``__pycache__`` inside the package) unless told otherwise; an installed
package's tree is then changed by running it. :func:`use_user_cache` points
numba at ``<user cache>/shaketable-sysid/numba`` — ``$XDG_CACHE_HOME`` or
``~/.cache`` on Linux, ``~/Library/Caches`` on macOS, ``%LOCALAPPDATA%`` on
Windows — unless ``NUMBA_CACHE_DIR`` already names a folder. The package's
``__init__`` calls it before any module compiles a kernel.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

__all__ = ["cache_folder", "use_user_cache"]

APP = "shaketable-sysid"


def cache_folder() -> Path:
    """The user's cache folder for this toolkit (not created here)."""
    if sys.platform == "win32":
        base = Path(os.environ.get("LOCALAPPDATA") or Path.home() / "AppData" / "Local")
        return base / APP / "Cache"
    if sys.platform == "darwin":
        return Path.home() / "Library" / "Caches" / APP
    xdg = os.environ.get("XDG_CACHE_HOME", "")
    base = Path(xdg) if os.path.isabs(xdg) else Path.home() / ".cache"
    return base / APP


def use_user_cache() -> str:
    """Point numba's on-disk cache at the user's cache folder; return the folder used.

    An explicit ``NUMBA_CACHE_DIR`` is kept. When numba is already imported
    its configuration is updated too (the folder is read when a kernel is
    decorated, so this must run before the toolkit's modules are imported).
    """
    folder = os.environ.get("NUMBA_CACHE_DIR") or str(cache_folder() / "numba")
    os.environ["NUMBA_CACHE_DIR"] = folder
    numba = sys.modules.get("numba")
    if numba is not None:
        numba.config.CACHE_DIR = folder
    return folder
