"""The results store: failed runs kept, safe creation, reads that never write, shared work."""

from __future__ import annotations

import multiprocessing
import os
import signal
import sqlite3

import numpy as np
import pandas as pd
import pytest

from sysid import registry
from sysid.cli import main
from sysid.estimator import Estimator
from sysid.study import ResultsStore, expand, load_config, run_study
from tests.report_pages import read_report

#: Timings differ from run to run; everything else a study stores is the same.
TIMES = ["fit_seconds", "predict_seconds"]


class Boom(Estimator):
    """Raises in fit: a run that fails."""

    def __init__(self, when: str = "fit") -> None:
        self.when = when

    def _fit(self, experiments):
        raise np.linalg.LinAlgError("singular matrix (on purpose)")


class NaNOrders(Boom):
    """Fits, yet its orders hold what a store cannot (a NaN)."""

    def _fit(self, experiments):
        self.orders_ = {"na": float("nan")}

    def _predict(self, data, horizon):
        return np.zeros((data.n_samples, data.n_outputs))


@pytest.fixture()
def boom():
    registry.register("boom", Boom, overwrite=True)
    registry.register("nan-orders", NaNOrders, overwrite=True)
    yield
    registry.ESTIMATORS.unregister("boom")
    registry.ESTIMATORS.unregister("nan-orders")


@pytest.mark.slow
def test_a_failing_run_is_recorded_and_the_study_goes_on(tmp_path, mini_study, boom, capsys):
    path = mini_study("h", extra='[estimators.bad]\ntype = "boom"\n')
    store = tmp_path / "s.sqlite"
    df = run_study(load_config(path), store, progress=False)
    assert "arx" in set(df["estimator"]) and "bad" not in set(df["estimator"])
    assert len(df.attrs["failed"]) == 1
    with ResultsStore(store) as db:
        failed = db.failed()
        record = next(r.record for r in db.runs() if r.config_hash in failed)
    assert record.status == "failed" and "LinAlgError: singular matrix" in str(record.error)
    # a rerun does not repeat it unless asked
    again = run_study(load_config(path), store, progress=False)
    assert again.attrs["executed"] == 0
    retried = run_study(load_config(path), store, progress=False, retry_failed=True)
    assert retried.attrs["executed"] == 1 and len(retried.attrs["failed"]) == 1
    assert main(["results", "list", "--store", str(store)]) == 0
    out = capsys.readouterr().out
    assert "failed" in out and "LinAlgError" in out
    assert main(["report", str(store), "--out", str(tmp_path / "r")]) == 0
    page = read_report(tmp_path / "r", "h")
    assert "## Failed runs" in page and "bad on linear/seed" in page


def _open_store(path: str) -> None:
    with ResultsStore(path) as db:
        db.finished()


@pytest.mark.slow
def test_many_processes_creating_one_store_all_succeed(tmp_path):
    ctx = multiprocessing.get_context("fork")
    for trial in range(30):
        path = str(tmp_path / f"race{trial}.sqlite")
        procs = [ctx.Process(target=_open_store, args=(path,)) for _ in range(4)]
        for p in procs:
            p.start()
        for p in procs:
            p.join(60)
        assert [p.exitcode for p in procs] == [0, 0, 0, 0], trial
        _open_store(path)


def _killed_during_creation(path: str) -> None:
    con = sqlite3.connect(path, isolation_level=None)
    con.execute("BEGIN EXCLUSIVE")
    con.execute("CREATE TABLE meta (key TEXT PRIMARY KEY, value TEXT NOT NULL)")
    con.execute("CREATE TABLE runs (x)")
    os.kill(os.getpid(), signal.SIGKILL)


def test_a_store_killed_during_creation_or_empty_is_new(tmp_path):
    path = tmp_path / "killed.sqlite"
    p = multiprocessing.get_context("fork").Process(target=_killed_during_creation, args=(path,))
    p.start()
    p.join(30)
    assert p.exitcode == -signal.SIGKILL
    _open_store(str(path))  # usable: the uncommitted creation was rolled back
    empty = tmp_path / "empty.sqlite"
    empty.write_bytes(b"")
    _open_store(str(empty))
    with ResultsStore(empty) as db:
        assert db.finished() == set()


def test_a_mistyped_store_is_not_created_by_reading_commands(tmp_path, capsys):
    missing = tmp_path / "no" / "such.sqlite"
    assert main(["results", "list", "--store", str(missing)]) == 2
    assert main(["report", str(missing), "--out", str(tmp_path / "r")]) == 2
    assert "no such results store" in capsys.readouterr().err
    assert not (tmp_path / "no").exists()


def test_export_of_an_unknown_study_writes_nothing(tmp_path, mini_study, capsys):
    store = tmp_path / "s.sqlite"
    run_study(load_config(mini_study("h")), store, progress=False)
    out = tmp_path / "x.csv"
    assert main(["results", "export", str(out), "--store", str(store), "--study", "nope"]) == 2
    assert "holds no study 'nope'" in capsys.readouterr().err and not out.exists()


def _run_in_child(path: str, store: str, queue) -> None:
    df = run_study(load_config(path), store, progress=False, collect=False)
    queue.put(df.attrs["executed"])


def test_two_studies_on_one_store_do_each_run_once(tmp_path, mini_study):
    path = mini_study("h", extra='[estimators.rls]\ntype = "rls"\nna = 2\nnb = 2\n')
    store = tmp_path / "shared.sqlite"
    ResultsStore(store).close()
    n = len(expand(load_config(path)))
    ctx = multiprocessing.get_context("fork")
    queue = ctx.Queue()
    procs = [
        ctx.Process(target=_run_in_child, args=(str(path), str(store), queue)) for _ in range(2)
    ]
    for p in procs:
        p.start()
    for p in procs:
        p.join(120)
    executed = [queue.get(timeout=5) for _ in procs]
    assert [p.exitcode for p in procs] == [0, 0]
    assert sum(executed) == n  # every run once, none twice
    with ResultsStore(store) as db:
        assert len(db.finished()) == n


def test_a_run_whose_record_the_store_cannot_hold_fails_alone(tmp_path, mini_study, boom):
    path = mini_study("h", extra='[estimators.odd]\ntype = "nan-orders"\n')
    df = run_study(load_config(path), tmp_path / "s.sqlite", progress=False)
    assert "arx" in set(df["estimator"]) and len(df.attrs["failed"]) == 1
    with ResultsStore(tmp_path / "s.sqlite") as db:
        (odd,) = [r for r in db.runs() if r.spec.name == "odd"]
    assert odd.failed and "not a finite number" in str(odd.record.error)


@pytest.mark.parametrize("content", [b"", b"x"])
def test_reading_commands_never_write_a_store_into_a_file_they_are_given(tmp_path, capsys, content):
    """``results list``, ``results export`` and ``report`` on a 0- or 1-byte file: refused."""
    from sysid.cli import main

    path = tmp_path / "empty.sqlite"
    path.write_bytes(content)
    for argv in (
        ["results", "list", "--store", str(path)],
        ["results", "export", "--store", str(path), str(tmp_path / "out.csv")],
        ["report", str(path), "--out", str(tmp_path / "out")],
    ):
        assert main(argv) == 2, argv
        assert path.read_bytes() == content
        assert "holds no results store" in capsys.readouterr().err
    assert not (tmp_path / "out.csv").exists() and not (tmp_path / "out").exists()


def test_a_store_that_cannot_be_written_is_one_line_naming_the_file(tmp_path, mini_study):
    """A read-only file (or a full disk) at a write: ResultsStoreError, the path and why."""
    from sysid.study import execution, expand, load_config
    from sysid.study.store import ResultsStore, ResultsStoreError

    path = tmp_path / "s.sqlite"
    spec = expand(load_config(mini_study("ro")))[0]
    with ResultsStore(path) as db:
        db._conn.close()  # as if the file had become read-only since it was opened
        db._conn = sqlite3.connect(f"{path.resolve().as_uri()}?mode=ro", uri=True,
                                   isolation_level=None)  # fmt: skip
        db._conn.isolation_level = "DEFERRED"
        with pytest.raises(ResultsStoreError, match=rf"{path.name}: cannot write the run .*"
                           r"the file or its folder is read-only"):  # fmt: skip
            db.add_run(execution.execute(spec))
        with pytest.raises(ResultsStoreError, match="cannot write the claims of its runs"):
            db.claim([spec.hash], "me")


def test_a_record_cut_short_is_refused_by_name_and_run_again(tmp_path, mini_study, capsys):
    """A run whose stored record is no longer JSON (cut short): named as damaged — never blamed
    on an earlier version — left out of every read, and run again by the study."""
    from sysid.study import RefusedRunsError, load_config, run_study
    from sysid.study.store import ResultsStore

    cfg = load_config(mini_study("p"))
    path = tmp_path / "s.sqlite"
    before = run_study(cfg, path, n_jobs=1, progress=False)
    with ResultsStore(path) as db:
        key, text = db._conn.execute("SELECT config_hash, spec FROM runs LIMIT 1").fetchone()
        with db._conn:
            db._conn.execute("UPDATE runs SET spec = ? WHERE config_hash = ?",
                             (text[: len(text) // 2], key))  # fmt: skip
        assert key not in db.finished() and key not in db.failed()
        with pytest.raises(RefusedRunsError, match=r"record is damaged .not valid JSON"):
            db.runs()
    with ResultsStore(path, create=False, partial=True) as db:
        assert key not in {r.config_hash for r in db.runs()}
        assert key not in set(db.results()["config_hash"])  # its rows go with it
    assert main(["results", "list", "--store", str(path)]) == 1
    out, err = capsys.readouterr()
    assert f"REFUSED {key}" in out and "earlier version" not in out + err
    with pytest.warns(RuntimeWarning, match="1 stored run.s. do not match their digest"):
        again = run_study(cfg, path, n_jobs=1, progress=False)  # run again, replaced
    pd.testing.assert_frame_equal(again.drop(columns=TIMES), before.drop(columns=TIMES))
    with ResultsStore(path, create=False) as db:
        assert key in db.finished() and len(db.runs()) == len(db.finished())


def test_a_claim_without_a_heartbeat_expires_on_any_host(tmp_path):
    """Claims carry a heartbeat: one older than CLAIM_EXPIRY_S is taken over — another host's,
    and this host's whose pid is alive (reused by another process) — a fresh one not."""
    import socket
    import time

    from sysid.study.claims import CLAIM_EXPIRY_S
    from sysid.study.store import ResultsStore

    with ResultsStore(tmp_path / "s.sqlite") as db:
        assert db.claim(["a", "b"], "other") == ["a", "b"]
        with db._conn:  # as another host would hold them: pid unknown here
            db._conn.execute("UPDATE claims SET host = 'elsewhere', pid = 1")
        assert db.claim(["a", "b"], "me") == []  # alive, for all this process can tell
        with db._conn:
            db._conn.execute("UPDATE claims SET started = ? WHERE config_hash = 'a'",
                             (time.time() - CLAIM_EXPIRY_S - 1,))  # fmt: skip
        assert db.claim(["a", "b"], "me") == ["a"]  # the stale one expires, the other stays
        db.heartbeat("me")
        assert float(db.claims().set_index("config_hash").at["a", "age s"]) < 60  # renewed
        with db._conn:  # this host's claim with a live pid (this process: a pid reused) ...
            db._conn.execute("UPDATE claims SET host = ?, pid = ? WHERE config_hash = 'a'",
                             (socket.gethostname(), os.getpid()))  # fmt: skip
        assert db.claim(["a"], "third") == []  # ... with a fresh heartbeat: kept
        with db._conn:  # ... and without one for longer than the expiry: taken over
            db._conn.execute("UPDATE claims SET started = ? WHERE config_hash = 'a'",
                             (time.time() - CLAIM_EXPIRY_S - 1,))  # fmt: skip
        assert db.claim(["a"], "third") == ["a"]


def test_runs_claimed_by_another_process_are_counted_as_such_with_the_way_out(
    tmp_path, mini_study, capsys
):
    config = mini_study()
    store = tmp_path / "s.sqlite"
    hashes = [spec.hash for spec in expand(load_config(config))]
    with ResultsStore(store) as db:
        db.claim(hashes, "busy")  # this process: alive, with a fresh heartbeat
    assert main(["study", "run", str(config), "--store", str(store), "--no-progress"]) == 0
    out = capsys.readouterr().out
    n = len(hashes)
    assert f"(0 executed now, 0 from the store, {n} claimed by another process)" in out
    assert "--release drops them by hand" in out and "expires 6 h after" in out


def test_claims_are_listed_and_released_by_hand(tmp_path, capsys):
    from sysid.study.store import ResultsStore

    path = tmp_path / "s.sqlite"
    with ResultsStore(path) as db:
        db.claim(["a", "b"], "stuck")
    assert main(["results", "claims", "--store", str(path)]) == 0
    out = capsys.readouterr().out
    assert "stuck" in out and "--release drops them now" in out
    assert main(["results", "claims", "--store", str(path), "--release"]) == 0
    assert "released 2 claims" in capsys.readouterr().out
    with ResultsStore(path) as db:
        assert db.claims().empty and db.claim(["a"], "me") == ["a"]
    assert main(["results", "claims", "--store", str(tmp_path / "none.sqlite")]) == 2


def test_a_run_whose_record_is_not_an_object_is_refused_in_one_line(tmp_path, mini_study, capsys):
    from sysid.study import load_config, run_study
    from sysid.study.store import ResultsStore

    path = tmp_path / "s.sqlite"
    run_study(load_config(mini_study("o")), path, n_jobs=1, progress=False)
    with ResultsStore(path) as db, db._conn:
        db._conn.execute("UPDATE runs SET spec = '[1, 2, 3]'")
    assert main(["results", "list", "--store", str(path)]) == 1
    out, err = capsys.readouterr()
    assert out.count("REFUSED") == 2 * 3 and "do not match their digest" in err  # table + lines
    assert err.count("\n") == 1


def test_results_list_works_when_every_run_failed(tmp_path, mini_study, capsys, monkeypatch):
    """Every fit raises: the runs are stored as failed, and listing the store still works."""
    from estimators.arx import ARX
    from sysid.study import load_config, run_study

    def broken(self, experiments):
        raise RuntimeError("the fit broke")

    monkeypatch.setattr(ARX, "_fit", broken)
    path = tmp_path / "s.sqlite"
    run_study(load_config(mini_study("f")), path, n_jobs=1, progress=False)
    with ResultsStore(path) as db:
        learned = [r for r in db.runs() if not r.spec.is_reference]
        assert learned and all(r.failed for r in learned)
    assert main(["results", "list", "--store", str(path)]) == 0
    out = capsys.readouterr().out
    assert "failed" in out and "the fit broke" in out


def test_releasing_claims_of_an_empty_file_never_makes_it_a_store(tmp_path):
    path = tmp_path / "empty.sqlite"
    path.write_bytes(b"")
    assert main(["results", "claims", "--store", str(path), "--release"]) == 2
    assert path.read_bytes() == b""
