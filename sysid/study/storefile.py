"""Opening a results store's file: the checks before, and errors in one line naming the file.

A study's store is made only where it can be written (:func:`check_creatable`);
every store is opened with SQLite's ``quick_check`` (:func:`check_pages`), and
a read that meets a damaged page or a database locked too long says so in one
line (:func:`reads`), never with SQLite's traceback. A run's arrays are kept as
compressed ``.npz`` bytes (:func:`pack_arrays`, :func:`unpack_arrays`), its scores
as the tidy rows of the results table (:func:`tidy_rows`).
"""

from __future__ import annotations

import functools
import io
import os
import sqlite3
from collections.abc import Callable, Iterable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

import numpy as np

from sysid.study.integrity import RefusedRun
from sysid.study.results import RunResult

__all__ = [
    "RefusedRunsError", "ResultsStoreError", "check_creatable", "check_pages", "damaged",
    "pack_arrays", "reads", "tidy_rows", "unpack_arrays",
]  # fmt: skip


class ResultsStoreError(RuntimeError):
    """The file is not a usable results store (it is left untouched)."""


class RefusedRunsError(ResultsStoreError):
    """A read met runs the store cannot vouch for (:class:`RefusedRun`); nothing was read."""

    def __init__(self, path: str | Path, refused: Sequence[RefusedRun]) -> None:
        self.refused = tuple(refused)
        first = self.refused[0].text()
        more = f"; and {len(self.refused) - 1} more" if len(self.refused) > 1 else ""
        super().__init__(
            f"{path}: {len(self.refused)} stored run(s) do not match their digest — "
            f"{first}{more}; none of their rows is used: `sysid results list` names them, "
            "--partial reports the rest, `sysid study run` runs them again"
        )


F = TypeVar("F", bound=Callable[..., Any])


def reads(method: F) -> F:
    """A read of the store, in one snapshot (a read transaction: what another process commits
    meanwhile is not half seen); a damaged page or a busy database is one line naming the file."""

    @functools.wraps(method)
    def read(self: Any, *args: Any, **kwargs: Any) -> Any:
        conn: sqlite3.Connection = self._conn
        try:
            if conn.in_transaction:  # inside a write, or an enclosing read: its snapshot
                return method(self, *args, **kwargs)
            conn.execute("BEGIN")
            try:
                return method(self, *args, **kwargs)
            finally:
                if conn.in_transaction:
                    conn.execute("ROLLBACK")  # a read: nothing to keep
        except sqlite3.DatabaseError as exc:
            raise ResultsStoreError(damaged(self.path, exc)) from None
        except UnicodeDecodeError as exc:  # text that is not UTF-8: a damaged page
            raise ResultsStoreError(damaged(self.path, exc)) from None

    return read  # type: ignore[return-value]


def damaged(path: Path, exc: BaseException) -> str:
    """The one line of a store SQLite cannot read (busy, mid-write, or damaged)."""
    text = " ".join(str(exc).split())[:300]
    if "locked" in text or "busy" in text:
        return (f"{path}: the database stayed locked by another process for 30 s ({text}); "
                "try again when the other command has finished")  # fmt: skip
    journal = path.with_name(path.name + "-journal")
    if "readonly" in text.replace("-", "").replace(" ", "") and journal.is_file():
        return (
            f"{path} holds an unfinished write (its journal {journal.name}, left by a process "
            "killed while it wrote): a writing command (`sysid study run CONFIG --store "
            f"{path}`) rolls it back and keeps every stored run; a reading command never writes"
        )
    return (
        f"{path} is damaged ({text}); nothing was read from it: restore it from a copy, or "
        "move it away and run the study again (`sysid study run` stores every run anew)"
    )


def check_pages(conn: sqlite3.Connection, path: Path) -> None:
    """SQLite's ``quick_check``: a store with a damaged page is named, never half read."""
    try:
        problems = [" ".join(str(r[0]).split()) for r in conn.execute("PRAGMA quick_check(3)")]
    except sqlite3.DatabaseError as exc:
        if "not a database" in str(exc) or "encrypted" in str(exc):
            raise  # not a store at all: the caller's message
        problems = [str(exc)]
    if problems != ["ok"]:
        raise ResultsStoreError(
            damaged(path, RuntimeError("SQLite quick_check: " + "; ".join(problems)))
        )


def check_creatable(path: Path, existed: bool) -> None:
    """A store a study writes: its folder made, and the file and folder writable."""
    folder = path.parent
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise ResultsStoreError(
            f"{path}: cannot make its folder {folder} ({exc.strerror or exc})"
        ) from None
    if not os.access(folder, os.W_OK | os.X_OK):
        raise ResultsStoreError(
            f"{path}: its folder {folder} is read-only (a study writes the store and SQLite its "
            "journal there); choose a writable --store"
        )
    if existed and not os.access(path, os.W_OK):
        raise ResultsStoreError(f"{path}: the file is read-only; a study writes to its store")


def pack_arrays(arrays: Mapping[str, np.ndarray]) -> bytes:
    """A run's arrays as the compressed ``.npz`` bytes the store keeps."""
    buf = io.BytesIO()
    named: dict[str, Any] = {k: np.asarray(v) for k, v in arrays.items()}
    np.savez_compressed(buf, **named)
    return buf.getvalue()


def unpack_arrays(blob: bytes, keys: Iterable[str] | None = None) -> dict[str, np.ndarray]:
    """The arrays (``keys`` of them) of a run's stored bytes; never unpickles."""
    with np.load(io.BytesIO(blob), allow_pickle=False) as z:
        wanted = z.files if keys is None else [k for k in keys if k in z.files]
        return {k: z[k] for k in wanted}


def tidy_rows(result: RunResult) -> list[dict[str, Any]]:
    """The tidy rows (:data:`COLUMNS`) of a run's scores; a note joins the score's and the run's."""
    spec, record = result.spec, result.record
    base = {
        "study": spec.study, "config_hash": spec.hash, "plant": spec.plant.name,
        "excitation": spec.excitation, "snr_db": spec.snr_db, "seed": spec.seed,
        "protocol": spec.protocol.name, "estimator": spec.name,
        "fit_seconds": result.fit_seconds, "predict_seconds": result.predict_seconds,
        "versions": record.versions,
    }  # fmt: skip
    rows = []
    for s in result.scores:
        note = "; ".join(n for n in (s.note or "", record.note or "") if n) or None
        rows.append({**base, "test": s.test, "wave": s.wave, "split": s.split, "target": s.target,
                     "table": s.output, "mode": s.mode, "metric": s.metric, "value": s.value,
                     "note": note})  # fmt: skip
    return rows
