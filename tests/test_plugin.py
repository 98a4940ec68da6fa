"""The example plugin installs, registers, passes the contract and runs in a study."""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

from sysid import registry
from sysid.report import compute_report, write_report
from sysid.study import load_config, run_study
from sysid.testing import check_estimator, estimator_checks
from tests.report_pages import read_report

# pip-installs the example plugin and runs subprocesses
pytestmark = pytest.mark.slow

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "sysid-example-plugin"
MODULE = "sysid_example_plugin"


@pytest.fixture(scope="module")
def installed(tmp_path_factory):
    """pip-install the example into a fresh folder (a real installation, with its dist-info).

    The example is copied first, so the build leaves nothing in the repository.
    """
    source = tmp_path_factory.mktemp("src") / EXAMPLE.name
    shutil.copytree(EXAMPLE, source, ignore=shutil.ignore_patterns("__pycache__", "*.egg-info"))
    target = tmp_path_factory.mktemp("site")
    subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "install",
            "--quiet",
            "--no-deps",
            "--no-build-isolation",
            "--target",
            str(target),
            str(source),
        ],
        check=True,
        capture_output=True,
    )
    sys.path.insert(0, str(target))
    importlib.invalidate_caches()
    yield target
    sys.path.remove(str(target))
    for name in [m for m in sys.modules if m == MODULE or m.startswith(MODULE + ".")]:
        sys.modules.pop(name)


def _env(installed: Path) -> dict[str, str]:
    path = [str(installed), os.environ.get("PYTHONPATH", "")]
    return {**os.environ, "PYTHONPATH": os.pathsep.join(p for p in path if p)}


def test_the_plugins_are_listed_and_created(installed):
    assert (installed / MODULE).is_dir()
    assert any(p.name.startswith(f"{MODULE}-") for p in installed.glob("*.dist-info"))
    assert {"ridge_arx", "fir"} <= set(registry.available())
    est = registry.create("ridge_arx", alpha=1e-4)
    assert type(est).__name__ == "RidgeARX" and est.alpha == 1e-4
    assert registry.create("fir", nb=12).nb == 12
    with pytest.raises(TypeError, match=r"valid parameters: \['alpha'"):
        registry.create("ridge_arx", lam=0.5)


def test_the_plugins_pass_the_conformance_check(installed):
    check_estimator(registry.create("ridge_arx", na=2, nb=2, nk=1))
    check_estimator(registry.create("fir", nb=8, nk=1))


def test_every_registered_estimator_passes_every_check_plugins_included(installed):
    checked = set()
    for name in registry.available():
        cls = registry.get(name)
        for params in cls._conformance_params():
            estimator = cls(**params)
            for _, check in estimator_checks(estimator):
                check(estimator)
            checked.add(name)
    assert {"arx", "rls", "kalman", "lstm", "ridge_arx", "fir"} <= checked


def test_the_plugins_run_in_a_study_next_to_the_builtins(installed, tmp_path, mini_study):
    plugins = (
        '[estimators.ridge0]\ntype = "ridge_arx"\nna = 4\nnb = 4\nalpha = 0.0\n'
        '[estimators.ridge]\ntype = "ridge_arx"\nna = 4\nnb = 4\nalpha = 1e-6\n'
        '[estimators.fir]\ntype = "fir"\nnb = 5\n'
    )
    cfg = mini_study(
        "plugin",
        extra=plugins,
        replace=[('waves = ["elcentro"]\nduration = 10.0', 'waves = ["elcentro", "kobe"]'),
                 ("na = 2\nnb = 2", "na = 4\nnb = 4")],
    )  # fmt: skip
    store = tmp_path / "p.sqlite"
    results = run_study(load_config(cfg), store, n_jobs=1, progress=False)
    sim = results[
        (results["mode"] == "simulation")
        & (results["metric"] == "rmse_db")
        & (results["split"] == "test")
    ]
    by = sim.groupby("estimator")["value"].median()
    assert {"arx", "ridge0", "ridge", "fir", "identity"} <= set(by.index)
    # alpha = 0 is ordinary least squares: the plugin reproduces the built-in ARX
    assert by["ridge0"] == pytest.approx(by["arx"], abs=0.5)
    # a penalised fit is biased on this ill-conditioned data, yet far better than y = u
    assert by["arx"] < by["ridge"] < by["identity"] - 6
    # 50 ms of impulse response (the most these delayed inputs can identify: table 2's
    # reference is table 1's five samples later) beats y = u but not the ARX model
    assert by["arx"] < by["fir"] < by["identity"] - 4

    # the report shows them as it shows the built-in estimators: no change to sysid needed
    report = compute_report(store)
    assert {"ridge0", "ridge", "fir"} <= set(report.comparison["estimator"])
    # their tags (linear, LTI) put them in the Bode figure against the true plant
    assert report.figures["bode_linear_seed"].series == ("arx", "ridge0", "ridge", "fir")
    freq = report.tables.frequency
    assert freq is not None
    assert {"ridge0", "ridge", "fir"} <= set(freq["estimator"])  # in the 2x2 error table too
    paths = write_report(store, tmp_path / "out")
    page = read_report(tmp_path / "out", "plugin")
    assert "`fir`" in page and "`ridge`" in page
    assert (tmp_path / "out" / "figures" / "plugin_bode_linear_seed.png") in paths


def test_a_fresh_process_finds_the_entry_points(installed):
    out = subprocess.run(
        [sys.executable, "-m", "sysid.cli", "estimators"],
        capture_output=True,
        text=True,
        check=True,
        env=_env(installed),
    )
    listed = {line.split()[0]: line.split()[1] for line in out.stdout.splitlines() if line}
    assert listed["ridge_arx"].startswith(f"{MODULE}.ridge.RidgeARX(")
    assert listed["fir"].startswith(f"{MODULE}.fir.FIR(")


def test_the_plugins_own_tests_pass(installed, tmp_path):
    subprocess.run(
        [sys.executable, "-m", "pytest", "-q", "-p", "no:cacheprovider", str(EXAMPLE / "tests")],
        check=True,
        capture_output=True,
        env=_env(installed),
        cwd=tmp_path,
    )
