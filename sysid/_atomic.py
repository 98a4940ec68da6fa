"""Atomic file output: write to a temporary file beside the target, then rename.

A reader never sees a half-written file, and a failed write leaves the old file
(if any) untouched. Every file the toolkit writes goes through :func:`atomic_open`;
a set of files that belong together (a report's pages, tables and figures) is
written into a staging folder and moved into place together (:func:`staged`).
"""

from __future__ import annotations

import contextlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import IO, Any

__all__ = ["Stage", "atomic_open", "atomic_write_bytes", "atomic_write_text", "staged"]

_UMASK = os.umask(0)
os.umask(_UMASK)


@contextlib.contextmanager
def atomic_open(path: str | os.PathLike[str], mode: str = "w", **kwargs: Any) -> Iterator[IO[Any]]:
    """Open a temporary file next to ``path``; on success rename it onto ``path``.

    ``mode`` is ``"w"`` (text, UTF-8 unless ``encoding`` is given) or ``"wb"``.
    The parent folder is created if needed.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"atomic_open(mode={mode!r}): mode must be 'w' or 'wb'")
    target = Path(path)
    target.parent.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(target)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=target.parent)
    if mode == "w":
        kwargs.setdefault("encoding", "utf-8")
    try:
        os.chmod(tmp, 0o666 & ~_UMASK)  # mkstemp makes 0600; give the usual permissions
        with os.fdopen(fd, mode, **kwargs) as fh:
            yield fh
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, target)
    except BaseException as exc:
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        if isinstance(exc, OSError) and exc.filename is None:  # a full disk: name the file
            raise OSError(exc.errno, exc.strerror or str(exc), str(target)) from exc
        raise


#: A temporary of a write older than this (s) belongs to a writer that was killed.
STALE_AFTER_S = 3600.0


def remove_stale_temporaries(target: Path, older_than: float = STALE_AFTER_S) -> list[Path]:
    """Delete ``.NAME.*.tmp`` files of ``target`` left by a write killed over an hour ago."""
    import time

    removed = []
    now = time.time()
    for tmp in target.parent.glob(f".{glob_escape(target.name)}.*.tmp"):
        try:
            if now - tmp.stat().st_mtime > older_than:
                tmp.unlink()
                removed.append(tmp)
        except OSError:  # another writer's file, gone or not ours: leave it
            continue
    return removed


def glob_escape(name: str) -> str:
    """``name`` with glob metacharacters escaped."""
    import glob

    return glob.escape(name)


def atomic_write_text(path: str | os.PathLike[str], text: str) -> Path:
    """Write ``text`` to ``path`` atomically and return the path."""
    with atomic_open(path, "w") as fh:
        fh.write(text)
    return Path(path)


def atomic_write_bytes(path: str | os.PathLike[str], data: bytes) -> Path:
    """Write ``data`` to ``path`` atomically and return the path."""
    with atomic_open(path, "wb") as fh:
        fh.write(data)
    return Path(path)


class Stage:
    """Where a set of files is written before it is moved into place (:func:`staged`)."""

    def __init__(self, out: Path, folder: Path, protect: tuple[Path, ...] = ()) -> None:
        self.out = out
        self.folder = folder
        self.files: dict[Path, Path] = {}
        self.protect = {p.resolve() for p in protect}

    def __call__(self, final: str | os.PathLike[str]) -> Path:
        """The temporary path to write for the file ``final`` (inside the stage's ``out``); a
        protected file (the results store a report reads) is never overwritten."""
        final = Path(final)
        if final.resolve() in self.protect:
            raise ValueError(f"{final} is the file this command reads; it is not overwritten: "
                             "write into another folder")  # fmt: skip
        relative = final.resolve().relative_to(self.out.resolve())
        here = self.folder / relative
        here.parent.mkdir(parents=True, exist_ok=True)
        self.files[final] = here
        return here


@contextlib.contextmanager
def staged(out: str | os.PathLike[str], protect: tuple[Path, ...] = ()) -> Iterator[Stage]:
    """Write a set of files under ``out`` into a temporary folder there, and move them into
    place together when the block ends without error; on an error (a full disk, Ctrl-C) the
    temporary folder goes and ``out`` is as it was (a folder this made is removed again).

    Making the temporary folder is the first thing done: a folder that cannot be written
    fails before any work starts. ``protect``: files no staged file may replace. A staging
    folder left by a writer killed over an hour ago is removed.
    """
    import shutil
    import time

    out = Path(out)
    made = out
    while not made.parent.exists() and made.parent != made:  # the first folder this makes
        made = made.parent
    made_any = not out.exists()
    try:
        out.mkdir(parents=True, exist_ok=True)
        for old in out.glob(".sysid-staging-*"):
            with contextlib.suppress(OSError):
                if time.time() - old.stat().st_mtime > STALE_AFTER_S:
                    shutil.rmtree(old)
        folder = Path(tempfile.mkdtemp(prefix=".sysid-staging-", dir=out))
    except OSError as exc:
        raise OSError(exc.errno, f"cannot write into {out}: {exc.strerror or exc}",
                      str(out)) from None  # fmt: skip
    stage = Stage(out, folder, protect)
    try:
        yield stage
        for final, here in stage.files.items():
            if here.exists():
                final.parent.mkdir(parents=True, exist_ok=True)
                os.replace(here, final)
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        if made_any:  # the folders this made, and nothing else
            shutil.rmtree(made, ignore_errors=True)
        raise
    shutil.rmtree(folder, ignore_errors=True)
