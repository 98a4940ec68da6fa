"""How the toolkit feels: a fast command line, fit times without compilation, quick errors.

Speeds are measured by bench/ scripts, not here; these tests check the
properties that make them fast (what a command imports, what a fit time
contains) and that slow failures are gone (issue 14).
"""

from __future__ import annotations

import inspect
import json
import subprocess
import sys
import textwrap
import time

import pytest

from sysid import registry
from sysid._optional import require
from sysid.cli import main
from sysid.study import load_config, runner


def test_the_estimator_listing_reads_the_true_signatures():
    for name in registry.available():
        where, params = registry.signature_of(name)
        cls = registry.get(name)
        assert where == f"{cls.__module__}.{cls.__name__}"
        sig = inspect.signature(cls.__init__).parameters
        assert [p for p, _ in params] == cls._get_param_names()
        for p, default in params:
            real = sig[p].default
            assert (default is None) == (real is inspect.Parameter.empty), (name, p)
            if default is not None:
                assert eval(default) == real, (name, p, default)


def test_help_and_the_estimator_listing_import_nothing_heavy():
    code = textwrap.dedent("""
        import sys, io, contextlib, json
        from sysid.cli import main
        with contextlib.redirect_stdout(io.StringIO()) as out:
            main(["estimators"])
        heavy = {"torch", "control", "pandas", "matplotlib", "numba", "statsmodels", "sklearn"}
        loaded = sorted(m for m in sys.modules if m.split(".")[0] in heavy or m == "scipy.signal")
        print(json.dumps({"loaded": loaded, "out": out.getvalue()}))
    """)
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    result = json.loads(done.stdout)
    assert result["loaded"] == []
    assert "arx           estimators.arx.ARX(" in result["out"] and "na=4" in result["out"]
    assert "lstm" in result["out"] and "epochs=400" in result["out"]


def test_compilation_is_not_in_the_fit_time(tmp_path, monkeypatch):
    from estimators.rls import RLS

    calls = []
    real_warm_up = RLS.warm_up

    def slow_warm_up(n_inputs=2, n_outputs=2):
        calls.append((n_inputs, n_outputs))
        time.sleep(0.6)  # stands for numba compiling on a fresh install
        return 0.6 + real_warm_up(n_inputs, n_outputs)

    monkeypatch.setattr(RLS, "warm_up", staticmethod(slow_warm_up))
    monkeypatch.setattr(runner, "_WARM", {})
    path = tmp_path / "s.toml"
    path.write_text(
        textwrap.dedent("""
        [study]
        name = "warm"
        [data]
        waves = ["elcentro"]
        duration = 10.0
        [plants.linear]
        kind = "linear"
        [protocols.seed]
        train = "elcentro"
        [estimators.rls]
        type = "rls"
        na = 2
        nb = 2
    """)
    )
    spec = next(s for s in runner.expand(load_config(path)) if s.estimator["name"] == "rls")
    first = runner.execute(spec)
    second = runner.execute(spec)
    assert calls == [(2, 2)]  # once per process
    assert first["compile_seconds"] >= 0.6 and second["compile_seconds"] == 0.0
    assert first["fit_seconds"] < 0.5


def test_a_scheduler_that_does_not_answer_fails_fast_with_one_line(tmp_path, capsys):
    start = time.perf_counter()
    with pytest.raises(ConnectionError, match=r"no Dask scheduler answers at tcp://127.0.0.1:9"):
        runner.check_scheduler("tcp://127.0.0.1:9", timeout=2.0)
    assert time.perf_counter() - start < 5
    with pytest.raises(ValueError, match="is not tcp://HOST:PORT"):
        runner.check_scheduler("http://")
    path = tmp_path / "s.toml"
    path.write_text(
        '[study]\nname = "d"\n[plants.linear]\nkind = "linear"\n'
        '[protocols.seed]\ntrain = "elcentro"\n[estimators.arx]\ntype = "arx"\n'
    )
    code = main(
        ["study", "run", str(path), "--store", str(tmp_path / "d.sqlite"),
         "--scheduler", "tcp://127.0.0.1:9", "--no-progress"]
    )  # fmt: skip
    err = capsys.readouterr().err
    assert code == 2 and err.count("\n") == 1 and "no Dask scheduler answers" in err


def test_a_missing_optional_package_names_the_extra():
    with pytest.raises(
        ImportError, match=r"needs no_such_mod, which is not installed: pip install"
    ):
        require("no_such_mod", "this feature")
    from sysid import _optional

    _optional.EXTRAS["no_such_mod"] = "parallel"
    try:
        with pytest.raises(ImportError, match=r"shaketable-sysid\[parallel\]"):
            require("no_such_mod", "this feature")
    finally:
        del _optional.EXTRAS["no_such_mod"]


def test_the_study_bar_names_the_run_being_fitted(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text(
        '[study]\nname = "bar"\n[data]\nwaves = ["elcentro"]\nduration = 10.0\n'
        '[plants.linear]\nkind = "linear"\n'
        '[protocols.seed]\ntrain = "elcentro"\n[estimators.arx]\ntype = "arx"\n'
    )
    runner.run_study(load_config(path), tmp_path / "bar.sqlite", progress=True, collect=False)
    err = capsys.readouterr().err
    assert "fitting arx on linear/seed, delayed, clean, seed 0" in err


def test_the_lstm_bar_shows_no_val_without_a_validation_split(capsys):
    pytest.importorskip("torch")
    import numpy as np

    from estimators.lstm import LSTM
    from sysid.data import IOData

    rng = np.random.default_rng(0)
    data = IOData(u=rng.standard_normal((300, 2)), y=rng.standard_normal((300, 2)), dt=0.01)
    LSTM(epochs=2, window=50, stride=25, hidden_size=4, verbose=True).fit(data)
    err = capsys.readouterr().err
    assert "train=" in err and "val=" not in err


def test_an_order_search_warms_the_estimator_it_searches():
    from estimators.order_search import OrderSearch
    from estimators.rls import RLS

    assert OrderSearch("rls").kernel_classes() == [OrderSearch, RLS]
    assert RLS().kernel_classes() == [RLS]
