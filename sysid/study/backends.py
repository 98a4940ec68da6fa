"""Where runs execute: in this process, in joblib worker processes, or on a Dask cluster.

Each backend takes the runs to do and yields their
:class:`~sysid.study.results.RunResult` as they finish (in any order); the
calling process stores them (:mod:`sysid.study.runner`). Workers only
compute. A worker process ends itself when the study that started it is gone
(killed with ``kill -9``, it cannot tell them), so no worker outlives a study.
"""

from __future__ import annotations

import contextlib
import functools
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

from sysid import progress
from sysid._optional import require
from sysid.study import execution
from sysid.study.plan import RunSpec
from sysid.study.results import RunResult

__all__ = ["CONNECT_TIMEOUT_S", "check_scheduler", "dask", "joblib", "serial"]

#: Seconds a Dask scheduler address has to answer before the study gives up.
CONNECT_TIMEOUT_S = 5.0


#: What a backend calls with each progress event of a fit: ``(the run's label, the event)``.
OnProgress = Callable[[str, progress.ProgressEvent], None]


def serial(
    todo: Sequence[RunSpec],
    claim: Callable[[RunSpec], bool] | None = None,
    on_progress: OnProgress | None = None,
) -> Iterator[RunResult]:
    """Run after run in this process; ``claim(run)`` first says whether to do it."""
    for spec in todo:
        if claim is None or claim(spec):
            with _listening(spec, on_progress):
                result = execution.execute(spec)
            yield result


def _listening(
    spec: RunSpec, forward: Callable[..., None] | None
) -> contextlib.AbstractContextManager[None]:
    """Events of ``spec``'s fit go to ``forward(label, event)`` (None: nobody listens)."""
    if forward is None:
        return contextlib.nullcontext()
    return progress.listening(functools.partial(forward, spec.label))


_WATCHDOG: list[int] = []


def _end_with_parent(poll_s: float = 0.5) -> None:
    """In a worker process: exit as soon as the process that started it is gone.

    A re-parented process has another parent pid; the worker checks every
    ``poll_s`` seconds and ends itself. Started once per process.
    """
    import os
    import threading

    if _WATCHDOG:
        return
    parent = os.getppid()
    _WATCHDOG.append(parent)

    def watch() -> None:
        while True:
            time.sleep(poll_s)
            if os.getppid() != parent:
                os._exit(3)

    threading.Thread(target=watch, name="sysid-end-with-parent", daemon=True).start()


def _worker_execute(spec: RunSpec, events: Any = None) -> RunResult:
    """:func:`~sysid.study.execution.execute` in a worker process that ends with its parent.

    ``events``: a queue to which the fit's progress events go, with the run's label.
    """
    _end_with_parent()
    with _listening(spec, None if events is None else lambda *item: events.put(item)):
        return execution.execute(spec)


def _forward(events: Any, on_progress: OnProgress) -> None:
    """In the study's process: hand the workers' events to ``on_progress`` until ``None``."""
    while True:
        item = events.get()
        if item is None:
            return
        on_progress(*item)


@contextlib.contextmanager
def _event_queue(on_progress: OnProgress | None) -> Iterator[Any]:
    """A managed queue whose items a thread of this process hands to ``on_progress``.

    None without ``on_progress``. The queue's server process ends with the
    study, like the workers.
    """
    if on_progress is None:
        yield None
        return
    import threading
    from multiprocessing.managers import SyncManager

    manager = SyncManager()
    manager.start(initializer=_end_with_parent)
    try:
        events = manager.Queue()
        reader = threading.Thread(target=_forward, args=(events, on_progress), daemon=True)
        reader.start()
        try:
            yield events
        finally:
            events.put(None)
            reader.join(timeout=5.0)
    finally:
        manager.shutdown()


def joblib(
    todo: Sequence[RunSpec], n_jobs: int, on_progress: OnProgress | None = None
) -> Iterator[RunResult]:
    """The runs in ``n_jobs`` joblib processes (-1: all cores), as they finish.

    With ``on_progress`` the workers' progress events come back through a
    managed queue, read by a thread of this process.
    """
    from joblib import Parallel, delayed

    with _event_queue(on_progress) as events:
        yield from Parallel(n_jobs=n_jobs, return_as="generator_unordered")(
            delayed(_worker_execute)(s, events) for s in todo
        )


def check_scheduler(address: str, timeout: float = CONNECT_TIMEOUT_S) -> tuple[str, int]:
    """``(host, port)`` of a ``tcp://host:port`` address where a Dask scheduler answers.

    Raises ``ConnectionError`` in at most ``timeout`` seconds, with one line
    naming the address, when nothing answers there, or when what answers is
    no Dask scheduler: a scheduler greets a new connection at once with its
    handshake (a frame whose first 8 bytes are its little-endian length); a
    listener that stays silent (an HTTP server waits for a request) or sends
    anything else is refused (Dask itself retries for 30 s and more, and
    prints a long traceback). A ``tls://`` address is checked for its
    connection only: a TLS server speaks after the client.
    """
    import socket
    import struct
    import time
    from urllib.parse import urlparse

    parsed = urlparse(address if "://" in address else f"tcp://{address}")
    if parsed.scheme not in ("tcp", "tls") or not parsed.hostname:
        raise ValueError(
            f"scheduler address {address!r} is not tcp://HOST:PORT (e.g. tcp://127.0.0.1:8786)"
        )
    try:
        port = parsed.port or 8786
    except ValueError:
        raise ValueError(f"scheduler address {address!r} has an invalid port") from None
    deadline = time.monotonic() + timeout
    greeting, connected = b"", False
    try:
        with socket.create_connection((parsed.hostname, port), timeout=timeout) as conn:
            connected = True
            if parsed.scheme == "tls":  # a TLS server waits for the client's hello: no greeting
                return parsed.hostname, port
            while len(greeting) < 8:
                conn.settimeout(max(deadline - time.monotonic(), 1e-3))
                chunk = conn.recv(8 - len(greeting))
                if not chunk:
                    break
                greeting += chunk
    except TimeoutError:
        if not connected:
            raise ConnectionError(
                f"no Dask scheduler answers at {address} within {timeout:g} s (timed out)"
            ) from None
        raise ConnectionError(
            f"something listens at {address} but sends no Dask handshake within {timeout:g} s: "
            "not a Dask scheduler (an HTTP server, or a stuck process?)"
        ) from None
    except OSError as exc:
        raise ConnectionError(
            f"no Dask scheduler answers at {address} within {timeout:g} s ({exc.strerror or exc})"
        ) from None
    length = struct.unpack("<Q", greeting)[0] if len(greeting) == 8 else 0
    if not 0 < length < 1 << 24:
        raise ConnectionError(
            f"what answers at {address} is not a Dask scheduler (it sent {greeting!r}, not a "
            "Dask handshake)"
        )
    return parsed.hostname, port


def dask(todo: Sequence[RunSpec], scheduler: str) -> Iterator[RunResult]:
    """The runs on the Dask cluster at ``scheduler``, as they finish."""
    require("distributed", "running on a Dask scheduler")
    from distributed import Client, as_completed

    check_scheduler(scheduler)
    with Client(scheduler, timeout=f"{CONNECT_TIMEOUT_S:g}s") as client:
        futures = client.map(execution.execute, list(todo), pure=False)
        for fut in as_completed(futures):
            yield fut.result()
