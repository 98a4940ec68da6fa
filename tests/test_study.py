"""Comparative studies: configuration errors, the results store, resuming, parallel backends."""

from __future__ import annotations

import functools
import os
import signal
import sqlite3
import subprocess
import sys
import textwrap
import time

import numpy as np
import pandas as pd
import pytest

from sysid.study import (
    COLUMNS,
    ResultsStore,
    ResultsStoreError,
    execution,
    expand,
    load_config,
    run_study,
)

FAST = textwrap.dedent("""
    [study]
    name = "fast"
    seeds = [0]

    [data]
    waves = ["elcentro", "kobe"]
    modes = ["delayed"]
    snr_db = ["none"]

    [plants.linear]
    kind = "linear"

    [protocols.seed]
    train = "elcentro"

    [estimators.arx]
    type = "arx"
    na = 4
    nb = 4
    nk = 1

    [estimators.rls]
    type = "rls"
    na = 2
    nb = 2
    nk = 1
    lam = 0.999
    history = true

    [estimators.lstm]
    type = "lstm"
    epochs = 3
    stride = 20
    hidden_size = 8
""")

VALUE_COLS = ["plant", "protocol", "estimator", "wave", "table", "mode", "split", "metric", "value"]


@pytest.fixture()
def fast_config(tmp_path):
    path = tmp_path / "fast.toml"
    path.write_text(FAST)
    return load_config(path)


@pytest.fixture(scope="module")
def fast_results(tmp_path_factory):
    folder = tmp_path_factory.mktemp("study")
    path = folder / "fast.toml"
    path.write_text(FAST)
    cfg = load_config(path)
    store = folder / "results.sqlite"
    df = run_study(cfg, store, progress=False)
    return cfg, store, df


def _write(tmp_path, text):
    path = tmp_path / "study.toml"
    path.write_text(textwrap.dedent(text))
    return path


def test_study_expands_to_references_and_estimators(fast_config):
    specs = expand(fast_config)
    names = [s.name for s in specs]
    assert names == ["identity", "true model", "arx", "rls", "lstm"]
    assert len({s.hash for s in specs}) == len(specs)


def test_tidy_table_and_rows(fast_results):
    _, _, df = fast_results
    assert list(df.columns) == list(COLUMNS)
    test = df[df["split"] == "test"]
    # every (estimator, test, target, wave, table, mode, metric) once
    keys = ["estimator", "test", "target", "wave", "table", "mode", "metric"]
    counts = test.groupby(keys).size()
    assert (counts == 1).all()
    assert set(test["target"]) == {"measured", "clean"}
    assert set(test["test"]) == {"as-trained"}  # the test condition of a study that names none
    assert set(df[df["split"] == "train"]["test"]) == {"train"}
    assert set(test["estimator"]) == {"identity", "true model", "arx", "rls", "lstm"}
    assert set(test["mode"]) == {"simulation", "one-step"}
    assert set(test["metric"]) == {
        "rmse",
        "rmse_db",
        "rmse_db_abs",
        "correlation",
        "spectral_correlation",
        "fit_percent",
    }
    arx = test[
        (test["estimator"] == "arx")
        & (test["metric"] == "rmse_db")
        & (test["mode"] == "simulation")
    ]
    assert (arx["value"] < -25).all()
    assert (df["versions"].str.contains("shaketable-sysid")).all()


def test_second_run_comes_from_the_store(fast_results):
    cfg, store, first = fast_results
    t0 = time.perf_counter()
    again = run_study(cfg, store, progress=False)
    assert again.attrs["executed"] == 0
    assert time.perf_counter() - t0 < 5
    pd.testing.assert_frame_equal(first, again)


def test_interrupted_study_resumes_without_loss_or_duplicates(
    tmp_path, fast_config, fast_results, monkeypatch
):
    store = tmp_path / "interrupted.sqlite"
    real = execution.execute
    calls = {"n": 0}

    def flaky(spec):
        calls["n"] += 1
        if calls["n"] == 3:
            raise KeyboardInterrupt("killed")
        return real(spec)

    monkeypatch.setattr(execution, "execute", flaky)
    with pytest.raises(KeyboardInterrupt):
        run_study(fast_config, store, n_jobs=1, progress=False)
    with ResultsStore(store) as db:
        assert len(db.finished()) == 2
    monkeypatch.setattr(execution, "execute", real)
    resumed = run_study(fast_config, store, n_jobs=1, progress=False)
    assert resumed.attrs["executed"] == 3
    _, _, reference = fast_results
    pd.testing.assert_frame_equal(
        resumed[VALUE_COLS].reset_index(drop=True), reference[VALUE_COLS].reset_index(drop=True)
    )
    assert not resumed.duplicated(
        subset=["config_hash", "test", "target", "wave", "table", "mode", "split", "metric"]
    ).any()


@pytest.mark.slow
def test_killed_process_resumes(tmp_path):
    cfg = _write(
        tmp_path,
        FAST.replace("epochs = 3", "epochs = 60").replace('name = "fast"', 'name = "kill"'),
    )
    store = tmp_path / "kill.sqlite"
    cmd = [
        sys.executable,
        "-m",
        "sysid.cli",
        "study",
        "run",
        str(cfg),
        "--store",
        str(store),
        "--n-jobs",
        "1",
        "--no-progress",
    ]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 60
    finished = 0
    while time.time() < deadline and proc.poll() is None:
        time.sleep(0.2)
        if store.exists():
            try:
                with sqlite3.connect(store) as con:
                    finished = con.execute("SELECT COUNT(*) FROM runs").fetchone()[0]
            except sqlite3.Error:
                continue
            if finished >= 4:  # the LSTM run is the last and the slowest
                break
    assert proc.poll() is None, "the study finished before it could be killed"
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    with ResultsStore(store) as db:
        before = len(db.finished())
    assert 1 <= before < 5
    done = subprocess.run(cmd, capture_output=True, text=True, check=True)
    assert f"{5 - before} executed now" in done.stdout
    with ResultsStore(store) as db:
        df = db.results()
        assert len(db.finished()) == 5
    assert not df.duplicated(
        subset=["config_hash", "test", "target", "wave", "table", "mode", "split", "metric"]
    ).any()
    assert df.groupby("config_hash").size().nunique() <= 2  # references have no training rows


@pytest.mark.slow
def test_joblib_and_dask_give_the_same_table(tmp_path, fast_config, fast_results):
    _, _, reference = fast_results
    parallel = run_study(fast_config, tmp_path / "joblib.sqlite", n_jobs=2, progress=False)
    pd.testing.assert_frame_equal(parallel[VALUE_COLS], reference[VALUE_COLS])
    distributed = pytest.importorskip("distributed")
    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        dask = run_study(
            fast_config,
            tmp_path / "dask.sqlite",
            scheduler=cluster.scheduler_address,
            progress=False,
        )
    pd.testing.assert_frame_equal(dask[VALUE_COLS], reference[VALUE_COLS])


def test_artifacts_are_stored(fast_results):
    _, store, _ = fast_results
    with ResultsStore(store) as db:
        by_name = {r.spec.name: r.config_hash for r in db.runs()}
        ident = db.artifacts(by_name["identity"])
        assert ident["y/kobe"].shape == (2000, 2) and "t/kobe" in ident
        arx = db.artifacts(by_name["arx"])
        assert arx["G_real"].shape == (200, 2, 2)
        rls = db.artifacts(by_name["rls"])
        assert rls["theta_history"].shape[1:] == (8, 2)
        assert db.artifacts(by_name["lstm"])["train_loss"].shape == (3,)


def test_export_csv_and_parquet(tmp_path, fast_results):
    _, store, df = fast_results
    with ResultsStore(store) as db:
        csv = db.export(tmp_path / "r.csv")
        pq = db.export(tmp_path / "r.parquet")
        with pytest.raises(ValueError, match=r"must end in \.csv or \.parquet"):
            db.export(tmp_path / "r.xlsx")
    back = pd.read_parquet(pq)
    assert len(back) == len(df) and list(back.columns) == list(COLUMNS)
    assert len(pd.read_csv(csv)) == len(df)


def test_corrupt_store_is_never_replaced(tmp_path):
    junk = tmp_path / "junk.sqlite"
    junk.write_bytes(b"this is not a database" * 100)
    before = junk.read_bytes()
    with pytest.raises(
        ResultsStoreError, match=r"not a readable results database .* left untouched"
    ):
        ResultsStore(junk)
    assert junk.read_bytes() == before
    other = tmp_path / "other.sqlite"
    with sqlite3.connect(other) as con:
        con.execute("CREATE TABLE t (x)")
    with pytest.raises(ResultsStoreError, match="not a shaketable-sysid results"):
        ResultsStore(other)


def test_missing_config_file(tmp_path):
    with pytest.raises(FileNotFoundError, match="no such study configuration"):
        load_config(tmp_path / "none.toml")


def test_diverging_models_are_recorded_with_a_note(tmp_path):
    text = FAST.replace(
        '[protocols.seed]\ntrain = "elcentro"',
        '[protocols.ident]\ninput = "noise"\nduration = 20.0\namplitude = 0.5\n'
        "band = [0.1, 15.0]\nlevels = [0.01, 1.0]",
    )
    text = text.replace(
        "[estimators.rls]", '[estimators.skip]\ntype = "arx"\nna = 1\nnb = 1\n\n[estimators.rls]'
    )
    cfg = load_config(_write(tmp_path, text))
    df = run_study(cfg, tmp_path / "d.sqlite", progress=False)
    arx = df[(df["estimator"] == "arx") & (df["mode"] == "simulation") & (df["split"] == "test")]
    rmse = arx[arx["metric"] == "rmse_db"]["value"]
    assert arx["note"].str.contains("diverged").all() and (rmse > 100).all()
    assert np.isfinite(df[(df["estimator"] == "skip") & (df["metric"] == "rmse_db")]["value"]).all()


def test_an_estimator_is_made_and_validated_once_per_run(mini_study, monkeypatch):
    from estimators.arx import ARX
    from estimators.order_search import OrderSearch

    made, checked = [], []

    def counting(method, log):
        @functools.wraps(method)
        def wrapper(self, *args, **kwargs):
            log.append(type(self).__name__)
            return method(self, *args, **kwargs)

        return wrapper

    for cls in (ARX, OrderSearch):
        monkeypatch.setattr(cls, "__init__", counting(cls.__init__, made))
        monkeypatch.setattr(cls, "_validate_params", counting(cls._validate_params, checked))
    extra = (
        '[estimators.search]\ntype = "order-search"\nestimator = "arx"\norders = [2]\n'
        'order_params = ["na", "nb"]\n'
    )
    runs = {s.name: s for s in expand(load_config(mini_study(extra=extra)))}
    for cls in (ARX, OrderSearch):  # compiled kernels are warmed once per process, apart
        execution.warm_up(cls, 2, 2)
    made.clear()
    checked.clear()
    execution.execute(runs["arx"])
    assert (made, checked) == (["ARX"], ["ARX"])
    made.clear()
    checked.clear()
    execution.execute(runs["search"])
    # the search itself once; of ARX: the candidate its parameters are checked on, the one
    # candidate of the grid and the refit of the chosen order — each made and checked once
    assert made.count("OrderSearch") == 1 and checked.count("OrderSearch") == 1
    assert made.count("ARX") == checked.count("ARX") == 3


def test_an_estimator_runs_only_on_its_protocols_and_seeds(mini_study):
    """A study spends an expensive estimator where the evidence is: its own protocols and seeds;
    a deterministic fit without noise runs on the first of its seeds."""
    from sysid.study.config import load_config
    from sysid.study.plan import expand

    extra = """
    [protocols.designed]
    input = "noise"
    duration = 8.0
    [estimators.arx-late]
    type = "arx"
    na = 2
    nb = 2
    seeds = [1, 2]
    [estimators.lstm]
    type = "lstm"
    epochs = 1
    protocols = ["seed"]
    seeds = [0, 2]
    """
    replace = [('name = "mini"', 'name = "mini"\nseeds = [0, 1, 2]'),
               ('duration = 10.0', 'duration = 10.0\nsnr_db = ["none", 30]')]  # fmt: skip
    runs = expand(load_config(mini_study(extra=extra, replace=replace)))

    def where(model: str) -> set[tuple[str, str, int]]:
        snr = lambda s: "none" if s.snr_db is None else "30"  # noqa: E731
        return {(s.protocol.name, snr(s), s.seed) for s in runs if s.name == model}

    both = {"seed", "designed"}
    assert where("arx") == {(p, "none", 0) for p in both} | {(p, "30", s) for p in both
                                                               for s in (0, 1, 2)}  # fmt: skip
    assert where("arx-late") == {(p, "none", 1) for p in both} | {(p, "30", s) for p in both
                                                                    for s in (1, 2)}  # fmt: skip
    assert where("lstm") == {("seed", n, s) for n in ("none", "30") for s in (0, 2)}


def test_an_estimator_naming_an_unknown_protocol_or_seed_is_refused(mini_study):
    from sysid.study.config import ConfigError, load_config

    for key, match in (
        ('protocols = ["nope"]', r"protocols names \['nope'\], not protocols of the study"),
        ("seeds = [7]", r"seeds \[7\] are not seeds of the study"),
        ("seeds = []", "name at least one"),
    ):
        path = mini_study(replace=[("nb = 2", f"nb = 2\n{key}")])
        with pytest.raises(ConfigError, match=match):
            load_config(path).validate()


def test_workers_take_the_longest_fits_first(mini_study):
    """Training by epochs first, the most epochs first; the rest in the plan's order."""
    from sysid.study.config import load_config
    from sysid.study.plan import expand
    from sysid.study.runner import _longest_first

    extra = """
    [estimators.short]
    type = "lstm"
    epochs = 2
    [estimators.long]
    type = "lstm"
    epochs = 50
    """
    runs = expand(load_config(mini_study(extra=extra)))
    order = [s.name for s in _longest_first(runs)]
    assert order[:2] == ["long", "short"]
    assert order[2:] == [s.name for s in runs if s.name not in ("long", "short")]


def test_another_draw_leaves_the_stored_runs_as_they_are(mini_study):
    """An estimator's protocols and seeds say which runs exist, not what a run is: the runs of
    seeds 0 and 1 keep their hashes when seed 2 is added."""
    from sysid.study.config import load_config
    from sysid.study.plan import expand

    base = [('name = "mini"', 'name = "mini"\nseeds = [0, 1, 2]'),
            ('duration = 10.0', 'duration = 10.0\nsnr_db = [30]')]  # fmt: skip

    def hashes(seeds: str) -> dict[int, str]:
        path = mini_study(replace=[*base, ("nb = 2", f"nb = 2\nseeds = {seeds}")])
        return {s.seed: s.hash for s in expand(load_config(path)) if s.name == "arx"}

    two, three = hashes("[0, 1]"), hashes("[0, 1, 2]")
    assert set(two) == {0, 1} and set(three) == {0, 1, 2}
    assert all(three[s] == two[s] for s in two)
