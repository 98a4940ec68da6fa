"""Every fit says what its training inputs cannot identify: copies, silence, poor excitation."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from estimators import ARX, RLS, KalmanTracker
from sysid import IOData, clone, registry
from sysid.exceptions import (
    IdentifiabilityWarning,
)
from sysid.excitation import excitation
from sysid.study import load_config, run_study


def _quick_estimators():
    out = []
    for name in registry.available():
        cls = registry.get(name)
        out.append(cls(**cls._conformance_params()[0]))
    return out


def _identifiability(caught):
    return [str(w.message) for w in caught if issubclass(w.category, IdentifiabilityWarning)]


# --------------------------------------------------------------- identifiability
@pytest.mark.parametrize("estimator", _quick_estimators(), ids=repr)
def test_every_estimator_says_when_delayed_inputs_cannot_separate_the_paths(
    estimator, delayed, components, designed
):
    said = (
        r"ref2 is ref1 delayed by 5 samples \(gain 1.00\): the paths from ref1 and from ref2 "
        r"cannot be told apart; the model holds only for inputs with that relation"
    )
    with pytest.warns(IdentifiabilityWarning, match=said):
        fitted = clone(estimator).fit(delayed["elcentro"][0])
    copy = fitted.excitation_.copies[0]
    assert (copy.target, copy.source, copy.delay) == ("ref2", "ref1", 5)
    assert copy.gain == pytest.approx(1.0) and not fitted.excitation_.identifiable
    for data in (components, designed[0]):  # independent references: nothing to say
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            fitted = clone(estimator).fit(data)
        assert not _identifiability(caught) and fitted.excitation_.identifiable


def test_the_finding_is_kept_in_the_summary_and_stored_by_studies(delayed, tmp_path, mini_study):
    with pytest.warns(IdentifiabilityWarning):
        model = ARX(na=5, nb=5, nk=1).fit(delayed["elcentro"][0])
    assert "Excitation: ref2 is ref1 delayed by 5 samples" in model.summary()
    cfg = mini_study(
        "delayed",
        replace=[('waves = ["elcentro"]\nduration = 10.0', 'waves = ["kobe"]'),
                 ("na = 2\nnb = 2", "na = 5\nnb = 5")],
    )  # fmt: skip
    results = run_study(load_config(cfg), tmp_path / "d.sqlite", progress=False)
    notes = results[results["estimator"] == "arx"]["note"]
    assert notes.str.contains("identifiability: ref2 is ref1 delayed by 5 samples").all()
    assert results[results["estimator"] == "identity"]["note"].isna().all()


def test_silent_and_identical_inputs_are_named():
    rng = np.random.default_rng(0)
    u = rng.standard_normal(500)
    same = IOData(u=np.column_stack([u, u]), y=rng.standard_normal((500, 2)), dt=0.01)
    with pytest.warns(IdentifiabilityWarning, match="ref2|u2 is the same signal as u1"):
        RLS(na=2, nb=2, nk=1).fit(same)
    silent = same.replace(u=np.zeros((500, 2)))
    with pytest.warns(IdentifiabilityWarning, match="u1 is zero throughout.*u2 is zero"):
        KalmanTracker(na=2, nb=2, nk=1).fit(silent)


def test_excitation_order_and_condition():
    rng = np.random.default_rng(1)
    white = IOData(u=rng.standard_normal((3000, 2)), y=np.zeros((3000, 2)), dt=0.01)
    report = excitation(white, 12)
    assert report.pe_order == 12 and report.condition < 2 and report.identifiable
    # a sum of two sines is persistently exciting of order 4 only (Ljung, Example 13.1)
    t = np.arange(3000) * 0.01
    sines = np.column_stack([np.sin(2 * np.pi * 3 * t) + np.sin(2 * np.pi * 7 * t)] * 2)
    sines[:, 1] = rng.standard_normal(3000)
    report = excitation(IOData(u=sines, y=np.zeros((3000, 2)), dt=0.01), 8)
    assert report.pe_order == 4 and not report.identifiable
    assert "persistently exciting of order 4 only" in report.summary()
    assert excitation(IOData(u=sines, y=np.zeros((3000, 2)), dt=0.01), 4).identifiable
