"""Parallel workers end with the study that started them."""

from __future__ import annotations

import signal

import pytest


@pytest.mark.slow
@pytest.mark.parametrize("bar", [[], ["--no-progress"]], ids=["progress", "no-progress"])
def test_no_worker_outlives_a_killed_parallel_study(tmp_path, mini_study, bar):
    """With the progress bar on, the workers' events travel through a queue server: it ends
    with the study too."""
    import subprocess
    import sys
    import time

    psutil = pytest.importorskip("psutil")
    extra = '[estimators.lstm]\ntype = "lstm"\nepochs = 400\nstride = 4\n'
    path = mini_study("h", extra=extra + '[estimators.lstm2]\ntype = "lstm"\nepochs = 400\n')
    proc = subprocess.Popen(
        [sys.executable, "-m", "sysid.cli", "study", "run", str(path), "--store",
         str(tmp_path / "p.sqlite"), "--n-jobs", "2", *bar],
        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
    )  # fmt: skip
    parent = psutil.Process(proc.pid)
    workers: list = []
    deadline = time.time() + 120
    while time.time() < deadline and len(workers) < 2 + (not bar):
        time.sleep(0.5)
        workers = [c for c in parent.children(recursive=True) if "python" in c.name().lower()]
    assert len(workers) >= 2, "the study started no workers"
    time.sleep(3)  # the workers are fitting
    proc.send_signal(signal.SIGKILL)
    proc.wait(10)
    time.sleep(10)
    alive = [w.pid for w in workers if w.is_running() and w.status() != psutil.STATUS_ZOMBIE]
    assert alive == []
