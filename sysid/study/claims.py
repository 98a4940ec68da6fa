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

__all__ = ["CLAIM_EXPIRY_S", "Claims"]

#: A claim whose owner has not stored a run (its heartbeat) for this long (s) is taken over, on
#: any host: longer than any one run of a study, so a live owner keeps its claims.
CLAIM_EXPIRY_S = 6 * 3600.0


def _alive(pid: int | None) -> bool:
    """Whether process ``pid`` on this host still runs."""
    import os

    if not pid:
        return False
    try:
        os.kill(int(pid), 0)
    except ProcessLookupError:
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
            for h, pid in self._conn.execute(
                "SELECT config_hash, pid FROM claims WHERE host = ?", (host,)
            ).fetchall():
                if not _alive(pid):
                    self._conn.execute("DELETE FROM claims WHERE config_hash = ?", (h,))
            self._conn.execute(  # without a heartbeat a claim expires (a pid may be reused)
                "DELETE FROM claims WHERE started < ?", (time.time() - CLAIM_EXPIRY_S,)
            )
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
        """The claims in the store: run, owner, pid, host and seconds since their heartbeat."""
        columns = ["config_hash", "owner", "pid", "host", "age s"]
        if "claims" not in self._tables():
            return pd.DataFrame(columns=columns)
        rows = self._conn.execute(
            "SELECT config_hash, owner, pid, host, started FROM claims ORDER BY started"
        ).fetchall()
        now = time.time()
        return pd.DataFrame(
            [(h, o, p, host, round(now - float(t), 1)) for h, o, p, host, t in rows],
            columns=columns,
        )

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
