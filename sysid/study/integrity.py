"""What a results store can vouch for: each run's digest, and a study's completeness.

**Digests.** When the store records a run it writes, in the same transaction,
two SHA-256 digests beside it: one of its result rows (:func:`rows_digest`,
computed from the rows as the database gives them back) and one of the whole
run (:func:`run_digest`) — its record (the run's specification, status,
orders and package versions, as JSON), its study, timings, warnings, the
digest of its arrays, the rows' digest and the **code version** that wrote it
(:func:`code_version`: the toolkit's version and a digest of the content of
its source files and its plugins'). Whenever runs are read for a report, an
export or a listing, the store recomputes both (``ResultsStore.verify``): a
run whose rows were changed, deleted or added to, whose study was renamed,
whose record was cut short, or whose rows have no run any more, is
**refused** (:class:`RefusedRun`) — named, and none of its rows used.

**Completeness.** A study records its **plan** (every run of its
configuration, by config hash and label) before it runs anything; the store
compares what it holds with the latest plan of each study
(:class:`Completeness`): how many runs it holds, which it lacks, and which of
those are claimed by a live process, by an expired claim, or by none.
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import io
import json
import pickle
import sqlite3
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

__all__ = [
    "Completeness", "Integrity", "RefusedRun", "code_version", "rows_digest", "run_digest",
]  # fmt: skip


@dataclass(frozen=True)
class RefusedRun:
    """A run whose stored rows or record do not match its digest (none of its rows is used)."""

    config_hash: str
    study: str
    label: str
    reason: str

    def text(self) -> str:
        """One phrase: the run and why it is refused."""
        return f"{self.label or 'run'} ({self.config_hash[:12]}): {self.reason}"


@functools.cache
def code_version() -> str:
    """The toolkit's version and a digest of the content of its and its plugins' source files."""
    from sysid import __version__
    from sysid._sources import code_packages, source_files

    digest = hashlib.sha256()
    for name, path in source_files(code_packages()):
        digest.update(name.encode() + b"\0")
        with open(path, "rb") as fh:
            digest.update(hashlib.sha256(fh.read()).digest())
    return f"shaketable-sysid {__version__} code {digest.hexdigest()[:16]}"


def rows_digest(rows: Sequence[tuple[Any, ...]]) -> str:
    """The digest of a run's result rows, as the database gives them back, in their order.

    The rows (tuples of str, int, float and None) are serialised by pickle's protocol 4 in
    fast mode — no memo, so the bytes depend on the values alone, not on which objects Python
    happens to share — and hashed: the same rows give the same digest on any machine (a float
    is its exact 8 bytes), several times faster than their text.
    """
    buffer = io.BytesIO()
    pickler = pickle.Pickler(buffer, protocol=4)
    pickler.fast = True  # no memo: a value's bytes never depend on object identity
    pickler.dump(list(rows))
    return hashlib.sha256(buffer.getvalue()).hexdigest()


def run_digest(fields: Sequence[Any]) -> str:
    """The digest of a run's stored fields (its ``runs`` entry but the digest, as read back)."""
    return hashlib.sha256(repr(tuple(fields)).encode()).hexdigest()


def blob_digest(blob: bytes) -> str:
    """The digest of a run's arrays (the stored bytes)."""
    return hashlib.sha256(blob).hexdigest()


@dataclass(frozen=True)
class Completeness:
    """What a store holds of a study's latest plan.

    Attributes
    ----------
    study : str
    planned : int or None
        Runs in the study's latest plan (None: no plan is stored, so the store
        cannot tell what the study lacks).
    held : int
        Runs of the plan the store holds and vouches for (failed runs count: they are done).
    lacking : tuple of str
        Labels of the planned runs it does not hold (nor vouch for).
    live, expired : tuple of str
        Labels of the lacking runs claimed by a live process / by a claim past its expiry
        or dated in the future (invalid).
    refused : tuple of RefusedRun
        Runs of the study the store holds but cannot vouch for.
    damaged_plan : str
        Why the study's plan cannot be read ("" when it can or there is none).
    """

    study: str
    planned: int | None
    held: int
    lacking: tuple[str, ...] = ()
    live: tuple[str, ...] = ()
    expired: tuple[str, ...] = ()
    refused: tuple[RefusedRun, ...] = ()
    damaged_plan: str = ""

    @property
    def complete(self) -> bool:
        """Every planned run held and vouched for."""
        return self.planned is not None and not self.lacking and not self.refused

    def text(self) -> str:
        """One sentence: what the store holds of the study, and what it lacks and why."""
        if self.planned is None:
            why = (f"its plan cannot be read ({self.damaged_plan})" if self.damaged_plan
                   else "no plan of the study (its runs were stored one by one)")  # fmt: skip
            head = (
                f"study {self.study!r}: the store holds {self.held} runs but {why}, so what it "
                "lacks is not known"
            )
        else:
            head = f"study {self.study!r}: the store holds {self.held} of the {self.planned} runs"
            if self.lacking:
                others = len(self.lacking) - len(self.live) - len(self.expired)
                parts = [f"{len(self.live)} claimed by a live process" if self.live else "",
                         f"{len(self.expired)} by an expired or invalid claim"
                         if self.expired else "",
                         f"{others} by no process" if others else ""]  # fmt: skip
                head += (
                    f" of its plan; it lacks {len(self.lacking)} ("
                    + ", ".join(p for p in parts if p)
                    + "): "
                    + _names(self.lacking)
                )
            else:
                head += " of its plan"
        if self.refused:
            head += (
                f"; {len(self.refused)} stored run(s) refused: "
                + "; ".join(r.text() for r in self.refused[:3])
                + ("; ..." if len(self.refused) > 3 else "")
            )
        return head


def _names(labels: Sequence[str], shown: int = 3) -> str:
    more = f" and {len(labels) - shown} more" if len(labels) > shown else ""
    return ", ".join(labels[:shown]) + more


def plan_text(runs: Sequence[tuple[str, str]]) -> str:
    """The JSON of a plan: ``[[config_hash, label], ...]``."""
    return json.dumps([list(r) for r in runs])


def plan_digest(study: str, text: str) -> str:
    """The digest of a study's plan (its name and its JSON)."""
    return hashlib.sha256(repr((study, text)).encode()).hexdigest()


def digested(columns: Sequence[str]) -> tuple[str, ...]:
    """The columns of ``columns`` a run's rows digest covers: all but ``versions`` (the same on
    every row of a run, checked against the run's record instead)."""
    return tuple(c for c in columns if c != "versions")


#: The fields of a ``runs`` entry its digest covers, in order.
RUN_FIELDS = (
    "config_hash", "study", "spec", "fit_seconds", "predict_seconds", "finished", "warnings",
    "code", "artifacts", "rows",
)  # fmt: skip


class Integrity:
    """The digest and plan methods of :class:`~sysid.study.store.ResultsStore` (module
    docstring); ``_columns`` are the result table's columns."""

    _conn: sqlite3.Connection
    _columns: tuple[str, ...]
    path: Any

    def _tables(self) -> set[str]:
        raise NotImplementedError

    def _writing(self, what: str) -> contextlib.AbstractContextManager[None]:
        raise NotImplementedError

    def claim_states(self) -> dict[str, str]:
        raise NotImplementedError

    # ------------------------------------------------------------- writing
    def _seal(self, key: str) -> None:
        """Write run ``key``'s digests (inside the transaction that stored it), from the rows
        and fields as the database gives them back."""
        rows = self._conn.execute(
            f"SELECT {_select(digested(self._columns))} FROM results "
            "WHERE config_hash = ? ORDER BY rowid",
            (key,),
        ).fetchall()
        self._conn.execute("UPDATE runs SET rows = ? WHERE config_hash = ?",
                           (rows_digest(rows), key))  # fmt: skip
        fields = self._conn.execute(
            f"SELECT {_select(RUN_FIELDS)} FROM runs WHERE config_hash = ?", (key,)
        ).fetchone()
        self._conn.execute("UPDATE runs SET digest = ? WHERE config_hash = ?",
                           (run_digest(fields), key))  # fmt: skip

    def record_plan(self, study: str, runs: Sequence[tuple[str, str]]) -> None:
        """Keep ``study``'s plan — its runs' ``(config_hash, label)`` — as its latest, sealed
        with its digest."""
        text = plan_text(runs)
        with self._writing(f"the plan of study {study!r}"):
            self._conn.execute(
                "INSERT OR REPLACE INTO plans VALUES (?, ?, ?, ?)",
                (study, text, time.time(), plan_digest(study, text)),
            )

    def drop_orphan_rows(self, study: str) -> int:
        """Delete the result rows of ``study`` that belong to no stored run (refused rows a
        study cannot run again: their run is not in any plan); return how many."""
        with self._writing(f"the removal of rows without a run from study {study!r}"):
            return int(self._conn.execute(
                "DELETE FROM results WHERE study IS ? AND (config_hash IS NULL OR config_hash "
                "NOT IN (SELECT config_hash FROM runs))", (study,)).rowcount)  # fmt: skip

    def plan(self, study: str) -> list[tuple[str, str]] | None:
        """``study``'s latest plan, ``(config_hash, label)`` per run (None: none stored).

        A plan that does not match its digest (edited after it was written) raises.
        """
        row = self._conn.execute(
            "SELECT runs, digest FROM plans WHERE study = ?", (study,)
        ).fetchone()
        if row is None:
            return None
        try:
            if plan_digest(study, row[0]) != row[1]:
                raise ValueError("it does not match its digest: edited after it was written")
            return [(str(h), str(label)) for h, label in json.loads(row[0])]
        except (ValueError, TypeError) as exc:
            raise RuntimeError(
                f"{self.path}: the plan of study {study!r} is damaged ({exc}); run the study "
                "again (`sysid study run`) to write it anew, or report with --partial"
            ) from None

    # ------------------------------------------------------------- reading
    def _memo_key(self, study: str | None) -> tuple[Any, ...]:
        version = self._conn.execute("PRAGMA data_version").fetchone()[0]
        return (study, version, self._conn.total_changes)

    def refused(self, study: str | None = None) -> list[RefusedRun]:
        """The runs (of ``study``) the store cannot vouch for, in the order they were stored;
        rows without a run entry are refused under the study their rows name."""
        key = self._memo_key(study)
        memo: dict[tuple[Any, ...], list[RefusedRun]] = self.__dict__.setdefault("_refused", {})
        whole = self._memo_key(None)
        if key not in memo and whole in memo:  # the whole store scanned: this study's part of it
            memo[key] = [r for r in memo[whole] if r.study == study]
        if key not in memo:
            for old in [k for k in memo if k[1:] != key[1:]]:  # scans of an earlier state
                del memo[old]
            memo[key] = self._scan(study)
        return list(memo[key])

    def _scan(self, study: str | None) -> list[RefusedRun]:
        where, params = ("", []) if study is None else (
            " WHERE study = ? OR config_hash IN (SELECT config_hash FROM runs WHERE study = ?)",
            [study, study],
        )  # fmt: skip
        rows: dict[str, list[tuple[Any, ...]]] = {}
        names = digested(self._columns)
        at = names.index("config_hash")
        for row in self._conn.execute(
            f"SELECT {_select(names)} FROM results{where} ORDER BY rowid", params
        ):
            rows.setdefault(str(row[at]), []).append(row)
        arrays = {  # the digest of each run's stored arrays, as they are now
            str(h): blob_digest(bytes(blob)) if blob is not None else None
            for h, blob in self._conn.execute(
                "SELECT config_hash, data FROM artifacts"
                + ("" if study is None else " WHERE config_hash IN "
                   "(SELECT config_hash FROM runs WHERE study = ?)"),
                [] if study is None else [study],
            )
        }  # fmt: skip
        versions: dict[str, set[str | None]] = {}
        for h, v in self._conn.execute(
            f"SELECT DISTINCT config_hash, versions FROM results{where}", params
        ):
            versions.setdefault(str(h), set()).add(v)
        query = f"SELECT {_select(RUN_FIELDS)}, digest, json_valid(spec) FROM runs"
        entries = self._conn.execute(
            query + ("" if study is None else " WHERE study = ?") + " ORDER BY finished",
            [] if study is None else [study],
        ).fetchall()
        out = []
        for *fields, digest, valid in entries:
            h, name, spec, stored_rows = fields[0], fields[1], fields[2], fields[-1]
            mine = rows.pop(h, [])
            why = _why(spec, bool(valid), mine, stored_rows, fields, digest, versions.get(h))
            if not why and arrays.get(h) != fields[RUN_FIELDS.index("artifacts")]:
                why = ("its arrays are missing" if h not in arrays
                       else "its arrays were changed or damaged after it was stored")  # fmt: skip
            if why:
                out.append(RefusedRun(h, name, _label(spec, bool(valid)), why))
        for h, orphans in rows.items():  # rows whose run entry is gone
            name = str(orphans[0][names.index("study")])
            out.append(RefusedRun(h, name, "", f"{len(orphans)} result rows without a stored "
                                  "run (its entry deleted, or rows added by hand)"))  # fmt: skip
        return out

    def completeness(self, study: str) -> Completeness:
        """What the store holds of ``study``'s latest plan (:class:`Completeness`)."""
        refused = tuple(r for r in self.refused(study) if r.study == study)
        bad = {r.config_hash for r in refused}
        held = {
            r[0]
            for r in self._conn.execute(
                "SELECT config_hash FROM runs WHERE study = ? AND json_valid(spec)", (study,)
            )
        } - bad
        try:
            plan = self.plan(study)
        except RuntimeError as exc:  # edited, or a damaged page: what it lacks is not known
            why = str(exc).split(" is damaged (", 1)[-1].split("); ", 1)[0]
            return Completeness(study, None, len(held), refused=refused, damaged_plan=why)
        if plan is None:
            return Completeness(study, None, len(held), refused=refused)
        states = self.claim_states()
        lacking = [(h, label) for h, label in plan if h not in held]
        return Completeness(
            study,
            len(plan),
            len(plan) - len(lacking),
            tuple(label for _, label in lacking),
            tuple(label for h, label in lacking if states.get(h) == "live"),
            tuple(
                label for h, label in lacking if states.get(h) in ("expired", "future", "invalid")
            ),
            refused,
        )


def _select(columns: Sequence[str]) -> str:
    return ", ".join(f'"{c}"' for c in columns)


def _why(
    spec: str,
    valid: bool,
    rows: list[tuple[Any, ...]],
    stored_rows: str | None,
    fields: Sequence[Any],
    digest: str | None,
    versions: set[str | None] | None,
) -> str:
    """Why a run is refused ("" when its digests match)."""
    if not valid:
        return "its record is damaged (not valid JSON: cut short or edited)"
    if rows_digest(rows) != stored_rows:
        return f"its result rows were changed after it was stored ({len(rows)} rows now)"
    if run_digest(fields) != digest:
        return "its record, study, timings or code version were changed after it was stored"
    if rows:
        wanted = json.loads(spec).get("versions")
        if versions != {wanted}:
            return "the package versions of its rows were changed after it was stored"
    return ""


def _label(spec: str, valid: bool) -> str:
    """The run's label from its record's JSON (empty when the record cannot be read)."""
    if not valid:
        return ""
    try:
        from sysid.study.codec import loads
        from sysid.study.results import RunRecord

        return loads(RunRecord, spec).spec.label
    except Exception:  # a record edited into another shape: the hash names it
        return ""
