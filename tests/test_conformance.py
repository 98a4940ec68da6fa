"""The conformance suite: every check over every registered estimator, and each check can fail.

The first test runs each named check of :data:`sysid.testing.CHECKS` on every
estimator the registry finds (the toolkit's own and any installed plugin's),
configured by its ``_conformance_params()``. The second proves the checks
are not vacuous: for every check there is an estimator that breaks exactly
the rule it guards, and the check rejects it.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from estimators import ARX, RLS
from sysid import Estimator, IOData, registry
from sysid.tags import EstimatorTags
from sysid.testing import CHECKS, check_estimator, conformance_data, parametrize_with_checks

# the broken estimators predict constants, whose spectral correlation is undefined (and says so)
pytestmark = pytest.mark.filterwarnings("ignore::sysid.exceptions.ConstantSignalWarning")


def _registered() -> list[Estimator]:
    out = []
    for name in registry.available():
        cls = registry.get(name)
        out += [cls(**params) for params in cls._conformance_params()]
    return out


@parametrize_with_checks(_registered())
def test_every_registered_estimator_passes_every_check(estimator, check):
    check(estimator)


def test_every_check_is_run_and_named():
    names = [c.__name__ for c in CHECKS]
    assert len(names) == len(set(names)) and all(n.startswith("check_") for n in names)
    import sysid.testing as testing

    assert set(names) <= set(testing.__all__)


# ------------------------------------------------------------- a correct estimator
class Mean(Estimator):
    """Predicts the training mean: a correct output-error model with no feedback."""

    uses_measured_outputs = False

    def __init__(self, shrink: float = 1.0):
        self.shrink = shrink

    def __sysid_tags__(self) -> EstimatorTags:
        return dataclasses.replace(super().__sysid_tags__(), error_criterion="output error")

    def _fit(self, experiments):
        self.mean_ = self.shrink * np.mean(np.vstack([e.y for e in experiments]), axis=0)

    def _predict(self, data, horizon):
        return np.tile(self.mean_, (data.n_samples, 1))


def test_the_correct_references_pass():
    check_estimator(Mean())
    check_estimator(ARX(na=2, nb=2, nk=1))
    check_estimator(RLS(na=2, nb=2, nk=1))


# ---------------------------------------------------- one broken estimator per rule
class NoStore(Mean):
    def __init__(self, shrink: float = 1.0):
        self.factor = shrink


class SetParamsNotSelf(Mean):
    def set_params(self, **params):
        super().set_params(**params)


class StoresComputed(Mean):
    def __init__(self, shrink: float = 1.0):
        self.shrink = shrink * 2


class LyingTags(Mean):
    def __sysid_tags__(self) -> EstimatorTags:
        return dataclasses.replace(super().__sysid_tags__(), uses_measured_outputs=True)


class PredictsUnfitted(Mean):
    mean_ = np.zeros(2)

    def _check_fitted(self):
        pass

    @property
    def n_initial_(self):
        return 0


class NotSelf(Mean):
    def fit(self, data):
        super().fit(data)


class BadAttr(Mean):
    def _fit(self, experiments):
        super()._fit(experiments)
        self.learned = 1


class NoDiagnosis(Mean):
    def _diagnose(self, experiments):
        pass  # forgets what the training inputs can identify


class ChangesParams(Mean):
    def _fit(self, experiments):
        super()._fit(experiments)
        self.shrink = 0.5


class HugeWindow(Mean):
    def _initial_window(self):
        return 150  # of 400 samples


class NaNPredictions(Mean):
    def _predict(self, data, horizon):
        return np.full((data.n_samples, data.n_outputs), np.nan)


class Random(Mean):
    def _fit(self, experiments):
        super()._fit(experiments)
        self.mean_ = self.mean_ + np.random.default_rng().standard_normal(self.mean_.shape)


class Peeking(Mean):
    def _predict(self, data, horizon):
        return np.array(data.y) * 0.5


class OneStepIsSimulation(ARX):
    def _predict(self, data, horizon):
        return super()._predict(data, None)


class Acausal(ARX):
    def _predict(self, data, horizon):
        return super()._predict(data, 1 if horizon is not None else None)


class LongHorizonIsOneStep(ARX):
    def _predict(self, data, horizon):
        if horizon is not None and horizon >= data.n_samples:
            horizon = 1
        return super()._predict(data, horizon)


class SingleExperiment(Mean):
    def _fit(self, experiments):
        if len(experiments) > 1:
            raise TypeError("one experiment only")
        super()._fit(experiments)


class IgnoresDt(Mean):
    def _check_channels(self, data, where):
        if not isinstance(data, IOData):
            raise TypeError(where)
        return data


class AcceptsArrays(Mean):
    def fit(self, data):
        if isinstance(data, np.ndarray):
            data = IOData(u=data, y=data, dt=0.01)
        return super().fit(data)


class BadScore(Mean):
    def score(self, data, horizon=None):
        return super().score(data, horizon).drop(columns=["mode"])


class BadArtifacts(Mean):
    def artifacts(self, freqs_hz=None):
        return {"loss": [1.0, 0.5]}


class WrongFrequencyResponse(ARX):
    def frequency_response(self, freqs_hz):
        return 2 * super().frequency_response(freqs_hz)


class ForgetfulRecursion(RLS):
    def partial_fit(self, data, new_experiment=False):
        self.__dict__.pop("n_outputs_", None)  # restarts on every chunk
        return super().partial_fit(data, new_experiment)


class OldStyleGetParams(ARX):
    def get_params(self):  # no deep=: scikit-learn's clone cannot call it
        return super().get_params(deep=False)


BROKEN = {
    "check_init_stores_params": NoStore(),
    "check_set_params": SetParamsNotSelf(),
    "check_clone": StoresComputed(),
    "check_sklearn_clone": OldStyleGetParams(),
    "check_tags": LyingTags(),
    "check_not_fitted": PredictsUnfitted(),
    "check_fit_returns_self": NotSelf(),
    "check_learned_attributes": BadAttr(),
    "check_excitation_report": NoDiagnosis(),
    "check_fit_keeps_params": ChangesParams(),
    "check_initial_window": HugeWindow(),
    "check_predict_shapes": NaNPredictions(),
    "check_deterministic_fit": Random(),
    "check_simulation_ignores_outputs": Peeking(),
    "check_one_step_uses_outputs": OneStepIsSimulation(na=2, nb=2, nk=1),
    "check_k_step_causal": Acausal(na=2, nb=2, nk=1),
    "check_long_horizon_is_simulation": LongHorizonIsOneStep(na=2, nb=2, nk=1),
    "check_several_experiments": SingleExperiment(),
    "check_bad_input_raises": IgnoresDt(),
    "check_fit_rejects_arrays": AcceptsArrays(),
    "check_score_table": BadScore(),
    "check_artifacts": BadArtifacts(),
    "check_frequency_response": WrongFrequencyResponse(na=2, nb=2, nk=1),
    "check_partial_fit": ForgetfulRecursion(na=2, nb=2, nk=1),
}


def test_there_is_a_broken_estimator_for_every_check():
    assert set(BROKEN) == {c.__name__ for c in CHECKS}


@pytest.mark.parametrize("check", CHECKS, ids=[c.__name__ for c in CHECKS])
def test_each_check_rejects_the_estimator_that_breaks_its_rule(check):
    bad = BROKEN[check.__name__]
    with pytest.raises(AssertionError, match=f"^{check.__name__}: "):
        check(bad)
    with pytest.raises(AssertionError, match=rf"{check.__name__}: .*"):
        check_estimator(bad)


def test_check_estimator_lists_every_broken_rule():
    class TwiceBroken(HugeWindow):
        def _fit(self, experiments):
            super()._fit(experiments)
            self.learned = 1

    with pytest.raises(AssertionError) as info:
        check_estimator(TwiceBroken())
    text = str(info.value)
    assert "check_learned_attributes" in text and "check_initial_window" in text
    assert "breaks 2 of" in text


def test_checks_take_other_data():
    data = conformance_data(n=300, seed=5)
    for check in CHECKS:
        check(ARX(na=2, nb=2, nk=1), data)
