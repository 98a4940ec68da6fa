"""Which study process is running which run: the claims of a results store.

Several study processes may share one store (two terminals, a cluster's
workers). Before it runs anything a process **claims** the runs it will do,
in one IMMEDIATE transaction, so that no two processes run the same one
(:meth:`Claims.claim`). A claim names its owner, pid and host and carries a
**heartbeat**: its owner renews it at every run it stores
(:meth:`Claims.heartbeat`). A claim is taken over when its owner is a dead
process of this host, or when its heartbeat is older than
:data:`CLAIM_EXPIRY_S` — another host's claim (whose pid this host cannot
ask), and a claim of this host whose pid was since reused by another
process: no claim blocks its runs for good. ``sysid results claims
--release`` drops claims by hand (:meth:`Claims.release_all`).
"""

from __future__ import annotations

import contextlib
import sqlite3
import time
from collections.abc import Iterable, Sequence

import pandas as pd

__all__ = ["CLAIM_CLOCK_SKEW_S", "CLAIM_EXPIRY_S", "Claims", "claim_state"]

#: A claim whose owner has not stored a run (its heartbeat) for this long (s) is taken over, on
#: any host: longer than any one run of a study, so a live owner keeps its claims.
CLAIM_EXPIRY_S = 6 * 3600.0
#: A heartbeat more than this far (s) ahead of this host's clock is invalid: no claim is dated in
#: the future (a clock set wrong, or a hand-edited store); it never blocks a run.
CLAIM_CLOCK_SKEW_S = 300.0


def claim_state(pid: object, host: object, started: object, now: float) -> str:
    """``live``, ``expired`` (its owner dead, or no heartbeat for :data:`CLAIM_EXPIRY_S`) or
    ``future`` (a heartbeat dated ahead of this host's clock: invalid) or ``invalid`` (a row that
    holds no time, never an error) — what a claim is now."""
    import socket

    if not isinstance(started, (int, float)) or isinstance(started, bool) or started != started:
        return "invalid"
    if started > now + CLAIM_CLOCK_SKEW_S:
        return "future"
    if started < now - CLAIM_EXPIRY_S:
        return "expired"
    if host == socket.gethostname() and not _alive(pid):
        return "expired"
    return "live"


def _alive(pid: object) -> bool:
    """Whether process ``pid`` on this host still runs."""
    import os

    if not isinstance(pid, int) or isinstance(pid, bool) or pid <= 0:
        return False
    try:
        os.kill(pid, 0)
    except (ProcessLookupError, OverflowError, ValueError):
        return False
    except PermissionError:  # someone else's process: alive
        return True
    return True


class Claims:
    """The claim methods of :class:`~sysid.study.store.ResultsStore` (module docstring)."""

    _conn: sqlite3.Connection

    def _tables(self) -> set[str]:
        raise NotImplementedError

    def _writing(self, what: str) -> contextlib.AbstractContextManager[None]:
        raise NotImplementedError

    def finished(self, include_failed: bool = True) -> set[str]:
        raise NotImplementedError

    # ----------------------------------------------------------------- claims
    def claim(self, hashes: Sequence[str], owner: str, *, again: Iterable[str] = ()) -> list[str]:
        """Claim the runs ``hashes`` for ``owner``; return those it got (in order).

        A run already stored (unless it is in ``again``: failed runs a study
        retries), or claimed by another study process that is still alive, is
        not given. A claim of a process on this host that has died (killed
        mid-study) is taken over, and so is any claim without a heartbeat for
        :data:`CLAIM_EXPIRY_S` (its owner beats at every run it stores,
        :meth:`heartbeat`): another host's, whose pid this host cannot ask,
        and one whose pid was reused by another process. One IMMEDIATE
        transaction: two processes never claim the same run.
        """
        retry = set(again)
        import os
        import socket

        host = socket.gethostname()
        with self._writing("the claims of its runs"):
            self._conn.execute("BEGIN IMMEDIATE")
            self._conn.execute(
                "CREATE TABLE IF NOT EXISTS claims (config_hash TEXT PRIMARY KEY, "
                "owner TEXT NOT NULL, pid INTEGER, host TEXT, started REAL)"
            )
            now = time.time()  # a dead owner's, an old or a future-dated claim is dropped
            for h, pid, at, started in self._conn.execute(
                "SELECT config_hash, pid, host, started FROM claims"
            ).fetchall():
                if claim_state(pid, at, started, now) != "live":
                    self._conn.execute("DELETE FROM claims WHERE config_hash = ?", (h,))
            done = self.finished()  # a record an earlier version could not write is run again
            taken = {
                r[0]: r[1] for r in self._conn.execute("SELECT config_hash, owner FROM claims")
            }
            got = []
            for h in hashes:
                if taken.get(h, owner) != owner or (h in done and h not in retry):
                    continue
                self._conn.execute(
                    "INSERT OR REPLACE INTO claims VALUES (?, ?, ?, ?, ?)",
                    (h, owner, os.getpid(), host, time.time()),
                )
                got.append(h)
        return got

    def heartbeat(self, owner: str) -> None:
        """``owner`` is alive: its claims' time is now (a claim unrenewed expires)."""
        with self._writing("the heartbeat of its claims"):
            if "claims" in self._tables():
                now = time.time()
                self._conn.execute("UPDATE claims SET started = ? WHERE owner = ?", (now, owner))

    def claims(self) -> pd.DataFrame:
        """The claims in the store: run, owner, pid, host, seconds since their heartbeat (NaN for
        one dated in the future) and their ``state`` (:func:`claim_state`)."""
        columns = ["config_hash", "owner", "pid", "host", "age s", "state"]
        if "claims" not in self._tables():
            return pd.DataFrame(columns=columns)
        rows = self._conn.execute(
            "SELECT config_hash, owner, pid, host, started FROM claims ORDER BY started"
        ).fetchall()
        now = time.time()
        out = []
        for h, o, p, host, t in rows:
            state = claim_state(p, host, t, now)
            age = round(now - float(t), 1) if state in ("live", "expired") else float("nan")
            shown = {"future": "dated in the future: invalid",
                     "invalid": "no valid time: invalid"}.get(state, state)  # fmt: skip
            out.append((h, o, p, host, age, shown))
        return pd.DataFrame(out, columns=columns)

    def claim_states(self) -> dict[str, str]:
        """Each claimed run's :func:`claim_state`, by config hash."""
        if "claims" not in self._tables():
            return {}
        now = time.time()
        return {
            h: claim_state(p, host, t, now)
            for h, p, host, t in self._conn.execute(
                "SELECT config_hash, pid, host, started FROM claims"
            )
        }

    def release_all(self) -> int:
        """Drop every claim (by hand: ``sysid results claims --release``); return how many."""
        with self._writing("the release of every claim"):
            if "claims" not in self._tables():
                return 0
            return int(self._conn.execute("DELETE FROM claims").rowcount)

    def release(self, owner: str) -> None:
        """Drop the claims of ``owner`` (its runs are stored, or it stops)."""
        with self._writing("the release of its claims"):
            if "claims" in self._tables():
                self._conn.execute("DELETE FROM claims WHERE owner = ?", (owner,))
