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
