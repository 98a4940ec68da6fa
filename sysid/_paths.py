"""The one checked path builder: every file the toolkit writes from a name lands inside its folder.

Names reach file names from configurations, results stores, record files and
plugins. :func:`inside` joins such names under a folder only when each is a
plain file-name part — no separator, no ``..``, no control character (a
newline included) — and the result, with every symlink resolved, is still
inside the folder: a sub-folder that is a symlink pointing elsewhere is
refused too. Anything else is a ``ValueError`` naming the part and why.
"""

from __future__ import annotations

from pathlib import Path

__all__ = ["check_part", "inside"]


def check_part(part: str, what: str = "file name") -> str:
    """``part`` if it is a plain file-name part (module docstring), else ``ValueError``."""
    if not isinstance(part, str) or not part or part in (".", ".."):
        raise ValueError(f"{what} {part!r} is not a file name")
    bad = [c for c in part if c in "/\\\0" or ord(c) < 32 or ord(c) == 127]
    if bad or ".." in part:
        raise ValueError(
            f"{what} {part!r} is not a plain file name (no path separators, '..' or control "
            "characters): it would leave its folder"
        )
    return part


def inside(folder: str | Path, *parts: str, what: str = "file name") -> Path:
    """``folder/part/...`` when every part is plain and the path stays inside ``folder``."""
    root = Path(folder)
    for part in parts:
        check_part(part, what)
    path = root.joinpath(*parts)
    base = root.resolve()
    target = path.resolve()
    if target != base and base not in target.parents:
        raise ValueError(
            f"{what} {'/'.join(parts)!r} resolves to {target}, outside {base} (a symlinked "
            "folder?); it is not written"
        )
    return path
