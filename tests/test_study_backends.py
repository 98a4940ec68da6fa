"""Where a study's runs execute: Dask addresses checked at once, workers that end with the study."""

from __future__ import annotations

import time

import pytest

from sysid.cli import main
from sysid.study import backends


def test_a_scheduler_that_does_not_answer_fails_fast_with_one_line(mini_study, capsys):
    start = time.perf_counter()
    with pytest.raises(ConnectionError, match=r"no Dask scheduler answers at tcp://127.0.0.1:9"):
        backends.check_scheduler("tcp://127.0.0.1:9", timeout=2.0)
    assert time.perf_counter() - start < 5
    with pytest.raises(ValueError, match="is not tcp://HOST:PORT"):
        backends.check_scheduler("http://")
    path = mini_study("d")
    code = main(
        ["study", "run", str(path), "--store", str(path.with_suffix(".sqlite")),
         "--scheduler", "tcp://127.0.0.1:9", "--no-progress"]
    )  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "no Dask scheduler answers" in err


@pytest.mark.parametrize("kind", ["silent", "http", "banner"])
def test_a_listener_that_is_no_dask_scheduler_fails_within_the_timeout(kind):
    """Something accepts the connection but is no scheduler: one line, within the timeout."""
    import http.server
    import socket
    import threading

    if kind == "http":
        server = http.server.HTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
        threading.Thread(target=server.serve_forever, daemon=True).start()
        port = server.server_address[1]
    else:
        listener = socket.socket()
        listener.bind(("127.0.0.1", 0))
        listener.listen()
        port = listener.getsockname()[1]

        def accept():
            conn, _ = listener.accept()
            if kind == "banner":
                conn.sendall(b"SSH-2.0-OpenSSH_9.6\r\n")
            time.sleep(5)
            conn.close()

        threading.Thread(target=accept, daemon=True).start()
    start = time.perf_counter()
    with pytest.raises(ConnectionError, match=r"not a Dask scheduler"):
        backends.check_scheduler(f"tcp://127.0.0.1:{port}", timeout=1.5)
    assert time.perf_counter() - start < 3
    if kind == "http":
        server.shutdown()


def test_a_real_scheduler_passes_the_check():
    pytest.importorskip("distributed")
    import asyncio

    from distributed import Scheduler

    async def check() -> tuple[str, int]:
        async with Scheduler(port=0, dashboard_address=None) as scheduler:
            loop = asyncio.get_running_loop()
            return await loop.run_in_executor(None, backends.check_scheduler, scheduler.address)

    host, port = asyncio.run(check())
    assert port > 0 and host


def test_a_tls_address_is_checked_for_its_connection_only():
    """A TLS server speaks after the client's hello: no greeting is waited for."""
    import socket

    listener = socket.socket()
    listener.bind(("127.0.0.1", 0))
    listener.listen()
    port = listener.getsockname()[1]
    start = time.perf_counter()
    assert backends.check_scheduler(f"tls://127.0.0.1:{port}", timeout=3.0)[1] == port
    assert time.perf_counter() - start < 1
    listener.close()
