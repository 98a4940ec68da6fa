"""How fast the command line answers: what its commands import, what the listing reads.

Speeds are measured by bench/ scripts, not here; these tests check the
properties that make the command line fast.
"""

from __future__ import annotations

import inspect
import json
import subprocess
import sys
import textwrap

import pytest

from sysid import registry
from sysid._optional import require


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
    assert "lstm" in result["out"] and "epochs=720" in result["out"]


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


def test_arx_and_the_plant_listing_import_no_plotting_or_statistics_stack():
    """``from estimators import ARX`` and ``sysid plants`` stay clear of python-control (and its
    matplotlib.pyplot), scipy.signal, scipy.stats, pandas and statsmodels: start-up in well
    under a second (bench/bench_cli.py times it)."""
    import subprocess
    import sys

    heavy = ("control", "matplotlib.pyplot", "scipy.signal", "scipy.stats", "pandas", "statsmodels")
    probe = (
        "import sys; {stmt}; print('HEAVY:' + ','.join(m for m in {heavy!r} if m in sys.modules))"
    )
    for stmt in ("from estimators import ARX",
                 "from sysid.cli import main; main(['plants'])"):  # fmt: skip
        out = subprocess.run(
            [sys.executable, "-c", probe.format(stmt=stmt, heavy=heavy)],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        assert out.stdout.split("HEAVY:")[-1].strip() == "", stmt
