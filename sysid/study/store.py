"""The results store: SQLite (standard library), one atomic transaction per finished run.

Tables:

``meta``
    ``key``/``value``: the schema version and the package that created it.
``runs``
    One row per finished run: its config hash (primary key), study, its
    :class:`~sysid.study.results.RunRecord` (the run, status, tags, orders —
    JSON written by :mod:`sysid.study.codec`), fit and predict seconds, when it
    finished, its warnings, the code version that wrote it, and the digests
    of its arrays, of its rows and of the whole run
    (:mod:`sysid.study.integrity`).
``results``
    The tidy rows (:data:`COLUMNS`), keyed by the run's hash.
``artifacts``
    Arrays a report draws (predictions, parameter trajectories, loss
    curves, frequency responses), as compressed ``.npz`` bytes per run.

``plans``
    Each study's latest plan: every run of its configuration (hash and label).
``claims``
    Which study process is running which run (created on the first claim).

A run's rows, its artifacts and its ``runs`` entry are written in one
transaction (:meth:`ResultsStore.add_run` of a
:class:`~sysid.study.results.RunResult`): an interrupted study leaves only
complete runs, and running it again skips exactly those (same config hash)
and loses nothing. A run is read back as the same types
(:meth:`ResultsStore.runs`: :class:`~sysid.study.results.StoredRun`), each
checked against its digests: a run the store cannot vouch for is refused
(:class:`RefusedRunsError`, or left out and listed by
:meth:`~sysid.study.integrity.Integrity.refused` when the store is opened with
``partial=True``). A file that is not a results store is never replaced:
opening it raises :class:`ResultsStoreError`; so does a damaged one (every
store is opened with SQLite's ``quick_check``), and any read that meets a
damaged page.
"""

from __future__ import annotations

import contextlib
import json
import sqlite3
import time
from collections.abc import Iterable, Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from sysid import __version__
from sysid._atomic import atomic_open
from sysid._optional import require
from sysid.study.claims import Claims
from sysid.study.codec import CodecError, dumps, loads
from sysid.study.integrity import Integrity, blob_digest, code_version
from sysid.study.results import RunRecord, RunResult, StoredRun
from sysid.study.storefile import (
    RefusedRunsError,
    ResultsStoreError,
    check_creatable,
    check_pages,
    damaged,
    pack_arrays,
    reads,
    tidy_rows,
    unpack_arrays,
)

__all__ = ["COLUMNS", "RefusedRunsError", "ResultsStore", "ResultsStoreError"]

SCHEMA_VERSION = "5"  # bump when the tables or the JSON of a run record change

#: Columns of the tidy results table.
COLUMNS = (
    "study", "config_hash", "plant", "excitation", "snr_db", "seed", "protocol", "estimator",
    "test", "wave", "table", "mode", "split", "target", "metric", "value", "fit_seconds",
    "predict_seconds", "versions", "note",
)  # fmt: skip

#: The order of :meth:`ResultsStore.results`.
_ORDER = (
    "plant", "excitation", "snr_db", "seed", "protocol", "estimator", "split", "test", "target",
    "wave", "table", "mode", "metric",
)  # fmt: skip

_SCHEMA = f"""
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS runs (
    config_hash TEXT PRIMARY KEY, study TEXT NOT NULL, spec TEXT NOT NULL,
    fit_seconds REAL, predict_seconds REAL, finished REAL NOT NULL, warnings TEXT NOT NULL,
    code TEXT NOT NULL, artifacts TEXT NOT NULL, rows TEXT NOT NULL, digest TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS plans (
    study TEXT PRIMARY KEY, runs TEXT NOT NULL, written REAL, digest TEXT NOT NULL
);
CREATE TABLE IF NOT EXISTS results (
    study TEXT, config_hash TEXT, plant TEXT, excitation TEXT, snr_db REAL, seed INTEGER,
    protocol TEXT, estimator TEXT, test TEXT, wave TEXT, "table" TEXT, mode TEXT, split TEXT,
    target TEXT, metric TEXT, value REAL, fit_seconds REAL, predict_seconds REAL, versions TEXT,
    note TEXT
);
CREATE INDEX IF NOT EXISTS results_hash ON results (config_hash);
CREATE TABLE IF NOT EXISTS artifacts (config_hash TEXT PRIMARY KEY, data BLOB NOT NULL);
INSERT OR IGNORE INTO meta VALUES ('schema_version', '{SCHEMA_VERSION}');
INSERT OR IGNORE INTO meta VALUES ('created_by', 'shaketable-sysid {__version__}');
"""


class ResultsStore(Claims, Integrity):
    """A SQLite results store at ``path`` (created if absent).

    ``create=False`` opens an existing store for reading only (the reading
    commands: ``results list``, ``results export``, ``report``): the file is
    opened read-only, and one that holds no store (an empty file) is refused,
    never turned into one. ``partial=True``: reads leave out the runs the
    store cannot vouch for (:meth:`refused` lists them) instead of raising
    :class:`RefusedRunsError`.
    """

    _columns = COLUMNS
    # the reads of the claims and of the digests, each in one snapshot, damage in one line
    claims = reads(Claims.claims)
    claim_states = reads(Claims.claim_states)
    refused = reads(Integrity.refused)
    completeness = reads(Integrity.completeness)
    plan = reads(Integrity.plan)

    def __init__(self, path: str | Path, *, create: bool = True, partial: bool = False) -> None:
        self.path = Path(path)
        self.read_only = not create
        self.partial = partial
        existed = self.path.exists()
        if existed and not self.path.is_file():
            raise ResultsStoreError(f"{self.path} is not a file")
        if not existed and not create:
            raise FileNotFoundError(f"no such results store: {str(self.path)!r}")
        if create:
            check_creatable(self.path, existed)
        target = f"{self.path.resolve().as_uri()}?mode=ro" if self.read_only else str(self.path)
        try:
            self._conn = sqlite3.connect(
                target, timeout=30.0, isolation_level=None, uri=self.read_only
            )
        except sqlite3.DatabaseError as exc:
            raise ResultsStoreError(f"{self.path}: cannot be opened ({exc})") from None
        try:
            self._conn.execute("PRAGMA busy_timeout = 30000")
            check_pages(self._conn, self.path)
            self._open()
            self._conn.isolation_level = "DEFERRED"  # back to implicit transactions for the writes
        except sqlite3.DatabaseError as exc:
            self._conn.close()
            if "readonly" in str(exc) or "locked" in str(exc):  # mid-write or busy: say which
                raise ResultsStoreError(damaged(self.path, exc)) from None
            raise ResultsStoreError(
                f"{self.path} is not a readable results database ({exc}); it is left untouched — "
                "move it away or choose another path to start a new store"
            ) from None
        except BaseException:
            self._conn.close()
            raise

    def _tables(self) -> set[str]:
        return {
            r[0] for r in self._conn.execute("SELECT name FROM sqlite_master WHERE type='table'")
        }

    def _open(self) -> None:
        """Create the schema in one exclusive transaction, or check the one that is there.

        Several processes opening a new store at once: the first creates the
        tables, the others wait for its lock and then see them. A database with
        no tables at all (an empty file, or a creation killed before it
        committed) is new; one with other tables is refused, untouched.
        """
        if {"meta", "runs", "results", "artifacts"} <= self._tables():
            self._check_version()
            if "plans" not in self._tables():
                raise ResultsStoreError(f"{self.path} is damaged: its table of plans is gone")
            return
        if self.read_only:
            raise ResultsStoreError(
                f"{self.path} holds no results store ({self.path.stat().st_size} bytes, tables "
                f"{sorted(self._tables())}); a reading command does not create one: give the "
                "store a study wrote"
            )
        self._conn.execute("BEGIN EXCLUSIVE")
        try:
            tables = self._tables()
            if not tables:
                for statement in _SCHEMA.split(";"):
                    if statement.strip():
                        self._conn.execute(statement)
                self._conn.execute("COMMIT")
                return
            self._conn.execute("ROLLBACK")
        except BaseException:
            if self._conn.in_transaction:
                self._conn.execute("ROLLBACK")
            raise
        if not {"meta", "runs", "results", "artifacts"} <= tables:
            raise ResultsStoreError(
                f"{self.path} is an SQLite database but not a shaketable-sysid results "
                f"store (tables {sorted(tables)}); it is left untouched — use another path"
            )
        self._check_version()

    def _check_version(self) -> None:
        version = self._conn.execute(
            "SELECT value FROM meta WHERE key = 'schema_version'"
        ).fetchone()
        if version is None or version[0] != SCHEMA_VERSION:
            raise ResultsStoreError(
                f"{self.path} has results-store schema {version and version[0]!r}; this "
                f"version reads schema {SCHEMA_VERSION!r}; it is left untouched — run the study "
                "again into a new store (another --store path)"
            )

    def close(self) -> None:
        """Close the database connection."""
        self._conn.close()

    def __enter__(self) -> ResultsStore:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # ----------------------------------------------------------------- writes
    @contextlib.contextmanager
    def _writing(self, what: str) -> Iterator[None]:
        """One write transaction; a file that cannot be written is a one-line error naming it."""
        try:
            with self._conn:
                yield
        except sqlite3.OperationalError as exc:
            text = str(exc)
            why = (
                "the file or its folder is read-only"
                if "readonly" in text or "unable to open" in text
                else "the disk is full" if "full" in text
                else "the disk could not be written" if "disk" in text
                else "the database refused the write"
            )  # fmt: skip
            raise ResultsStoreError(
                f"{self.path}: cannot write {what}: {why} ({text}); nothing was changed"
            ) from None
        except sqlite3.DatabaseError as exc:
            raise ResultsStoreError(damaged(self.path, exc)) from None

    def add_run(self, result: RunResult) -> None:
        """Record one finished run — rows, artifacts and its entry — in one transaction."""
        spec, record = result.spec, result.record
        key = spec.hash
        blob = pack_arrays(result.artifacts)
        text = dumps(record)  # refuses a value the store could not read back (NaN, inf)
        values = [tuple(row.get(c) for c in COLUMNS) for row in tidy_rows(result)]
        with self._writing(f"the run {spec.label}"):
            self._conn.execute("DELETE FROM results WHERE config_hash = ?", (key,))
            self._conn.executemany(
                f"INSERT INTO results VALUES ({', '.join('?' * len(COLUMNS))})", values
            )
            self._conn.execute("INSERT OR REPLACE INTO artifacts VALUES (?, ?)", (key, blob))
            self._conn.execute(
                "INSERT OR REPLACE INTO runs VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, '', '')",
                (key, spec.study, text, result.fit_seconds, result.predict_seconds, time.time(),
                 json.dumps(list(result.warnings)), code_version(), blob_digest(blob)),
            )  # fmt: skip
            self._seal(key)

    # ------------------------------------------------------------------ reads
    def _vouched(self, study: str | None, hashes: Iterable[str] | None = None) -> set[str]:
        """The config hashes of the runs (of ``study``, among ``hashes``) to leave out: those the
        store cannot vouch for — refused unless the store was opened ``partial``."""
        wanted = None if hashes is None else set(hashes)
        refused = [r for r in self.refused(study) if wanted is None or r.config_hash in wanted]
        if refused and not self.partial:
            raise RefusedRunsError(self.path, refused)
        return {r.config_hash for r in refused}

    @reads
    def finished(self, include_failed: bool = True) -> set[str]:
        """Config hashes of the runs already stored (with those that failed, by default).

        A run whose record is not valid JSON (cut short or edited) is not
        finished: a study runs it again, and the new record replaces it.
        """
        hashes = {
            r[0] for r in self._conn.execute("SELECT config_hash FROM runs WHERE json_valid(spec)")
        }
        return hashes if include_failed else hashes - self.failed()

    @reads
    def failed(self) -> set[str]:
        """Config hashes of the runs stored as failed (their record's ``status``)."""
        return {
            r[0]
            for r in self._conn.execute(
                "SELECT config_hash FROM runs "
                "WHERE json_valid(spec) AND json_extract(spec, '$.status') = 'failed'"
            )
        }

    @reads
    def runs(self, study: str | None = None) -> list[StoredRun]:
        """The finished runs (of one study) the store vouches for, in the order they finished,
        as typed values (:meth:`_vouched`)."""
        skip = self._vouched(study)
        query = ("SELECT config_hash, study, spec, fit_seconds, predict_seconds, finished, "
                 "warnings FROM runs")  # fmt: skip
        params: list[Any] = []
        if study is not None:
            query += " WHERE study = ?"
            params.append(study)
        out = []
        for key, name, text, fit_s, pred_s, finished, warns in self._conn.execute(
            query + " ORDER BY finished", params
        ):
            if key in skip:
                continue
            try:
                record = loads(RunRecord, text)
            except CodecError as exc:
                raise ResultsStoreError(
                    f"{self.path}: run {key} has a record this version cannot read ({exc})"
                ) from None
            out.append(StoredRun(key, name, record, _real(fit_s), _real(pred_s), float(finished),
                                 tuple(json.loads(warns))))  # fmt: skip
        return out

    @reads
    def results(
        self,
        study: str | None = None,
        hashes: Iterable[str] | None = None,
        columns: Sequence[str] | None = None,
    ) -> pd.DataFrame:
        """The tidy results, optionally of one study or of some runs, in a stable order.

        ``columns`` reads only those of :data:`COLUMNS` (the sort keys and
        ``config_hash`` are always read).
        """
        if columns is not None:
            unknown = sorted(set(columns) - set(COLUMNS))
            if unknown:
                raise ValueError(f"unknown result columns {unknown}; valid: {list(COLUMNS)}")
        wanted = (
            [c for c in COLUMNS if c in set(columns) | set(_ORDER) | {"config_hash"}]
            if columns is not None
            else list(COLUMNS)
        )
        hashes = None if hashes is None else set(hashes)
        skip = self._vouched(study, hashes)  # a refused run's rows go with it: runs() agrees
        query = "SELECT " + ", ".join(f'"{c}"' for c in wanted) + " FROM results"
        params: list[Any] = []
        if study is not None:
            query += " WHERE study = ?"
            params.append(study)
        df = pd.DataFrame.from_records(
            self._conn.execute(query, params).fetchall(), columns=wanted, coerce_float=True
        )
        keep = ~df["config_hash"].isin(skip)
        if hashes is not None:
            keep &= df["config_hash"].isin(hashes)
        df = df[keep]
        return df.sort_values(list(_ORDER), kind="mergesort", na_position="first").reset_index(
            drop=True
        )

    @reads
    def versions(self, study: str | None = None) -> list[str]:
        """The distinct package-version records of the results (of one study) it vouches for."""
        skip = self._vouched(study)
        query = "SELECT DISTINCT config_hash, versions FROM results"
        params: list[Any] = []
        if study is not None:
            query += " WHERE study = ?"
            params.append(study)
        return sorted({str(v) for h, v in self._conn.execute(query, params)
                       if v is not None and h not in skip})  # fmt: skip

    @reads
    def artifacts(
        self, config_hash: str, keys: Iterable[str] | None = None
    ) -> dict[str, np.ndarray]:
        """Arrays stored with the run ``config_hash`` (predictions, histories, loss curves).

        ``keys`` reads only those arrays (the ones the run has of them).
        """
        row = self._conn.execute(
            "SELECT a.data, r.artifacts FROM artifacts a JOIN runs r USING (config_hash) "
            "WHERE config_hash = ?",
            (config_hash,),
        ).fetchone()
        if row is None:
            raise KeyError(f"no artifacts for run {config_hash}")
        if blob_digest(row[0]) != row[1]:
            raise ResultsStoreError(
                f"{self.path}: the arrays of run {config_hash[:12]} do not match their digest "
                "(changed or damaged after it was stored); restore the store from a copy, or "
                "move it away and run the study again"
            )
        try:
            return unpack_arrays(row[0], keys)
        except (ValueError, OSError, EOFError, KeyError) as exc:  # zip or npy damage
            raise ResultsStoreError(
                f"{self.path}: the arrays of run {config_hash[:12]} cannot be read ({exc})"
            ) from None

    @reads
    def studies(self) -> list[str]:
        """Names of the studies held in the store."""
        return [r[0] for r in self._conn.execute("SELECT DISTINCT study FROM runs ORDER BY study")]

    # ----------------------------------------------------------------- export
    def export(self, path: str | Path, study: str | None = None) -> Path:
        """Write the results to ``.csv`` or ``.parquet`` (by suffix), atomically."""
        path = Path(path)
        suffix = path.suffix.lower()
        if suffix not in (".csv", ".parquet", ".pq"):
            raise ValueError(f"export: {path} must end in .csv or .parquet")
        if path.resolve() == self.path.resolve():
            raise ValueError(f"export: {path} is the results store itself; choose another file")
        if study is not None and study not in self.studies():
            raise ValueError(f"{self.path} holds no study {study!r}; studies: {self.studies()}")
        df = self.results(study)
        if suffix == ".csv":
            with atomic_open(path, "w", newline="") as fh:
                df.to_csv(fh, index=False)
        else:
            require("pyarrow", "export to Parquet")
            with atomic_open(path, "wb") as fh:
                df.to_parquet(fh, index=False)
        return path


def _real(value: Any) -> float:
    """A REAL column's value (SQLite stores NaN as NULL)."""
    return float("nan") if value is None else float(value)
