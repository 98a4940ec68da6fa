"""The one checked path builder: every file the toolkit writes from a name lands inside its folder.

Names reach file names from configurations, results stores, record files and
plugins. :func:`inside` joins such names under a folder only when each is a
plain file-name part — no separator, no ``..``, no control character (a
newline included) — and the result, with every symlink resolved, is still
inside the folder: a sub-folder that is a symlink pointing elsewhere is
refused too. Anything else is a ``ValueError`` naming the part and why.

:func:`check_writable` asks, before a command does any work, whether the folder
it will write into takes files (a read-only folder, one without write
permission or on a full disk fails then, not at the end); :func:`check_output`
does the same for the file a command will write.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

__all__ = ["check_output", "check_part", "check_writable", "inside"]

#: Bytes the write check writes and syncs to the disk (one block: a full disk refuses it).
PROBE_BYTES = 4096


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


def _refused(folder: Path, why: str) -> OSError:
    """The one-line error of a folder that cannot be written."""
    return OSError(f"cannot write into the output folder {folder}: {why}")


def check_writable(folder: str | os.PathLike[str]) -> Path:
    """``folder`` if files can be written into it, else an ``OSError`` naming it, in one line.

    A folder that does not exist yet passes when it can be made: its nearest
    existing ancestor is a folder that takes files (nothing is created). The
    check writes :data:`PROBE_BYTES` to a temporary file there, syncs them to
    the disk and removes the file: a read-only folder, one without write
    permission and a full disk fail here, before any work starts.
    """
    path = Path(folder)
    probe = path
    while not (probe.exists() or probe.is_symlink()) and probe.parent != probe:
        probe = probe.parent
    if not probe.is_dir():
        where = "it is" if probe == path else f"{probe} is"
        raise _refused(path, f"{where} not a folder")
    try:
        fd, tmp = tempfile.mkstemp(prefix=".sysid-write-check-", suffix=".tmp", dir=probe)
        try:
            os.write(fd, bytes(PROBE_BYTES))
            os.fsync(fd)
        finally:
            os.close(fd)
            os.unlink(tmp)
    except OSError as exc:
        raise _refused(path, exc.strerror or str(exc)) from None
    return path


def check_output(path: str | os.PathLike[str], what: str = "output file") -> Path:
    """``path`` if a file can be written there (not a folder; its folder takes files), else
    an ``OSError`` in one line naming ``what`` and the path (:func:`check_writable`)."""
    target = Path(path)
    if target.is_dir():
        raise OSError(f"{what} {target} is a folder; give a file name")
    check_writable(target.parent)
    return target
