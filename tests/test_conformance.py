"""The conformance suite: every check over every registered estimator, and each check can fail.

The first test runs each named check of :data:`sysid.testing.CHECKS` that
applies to an estimator (by its tags) on every estimator the registry finds
(the toolkit's own and any installed plugin's), configured by its
``_conformance_params()``. The others prove the checks are not vacuous: for
every check there is an estimator that breaks exactly the rule it guards, and
the check rejects it; a check that does not apply is neither generated nor
passes silently; a declared expected failure must fail.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from estimators import ARX, RLS
from sysid import Estimator, IOData, registry
from sysid.tags import EstimatorTags
from sysid.testing import (
    CHECKS,
    NotApplicable,
    applies,
    check_estimator,
    conformance_data,
    estimator_checks,
    parametrize_with_checks,
)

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


class Overflowing(Mean):
    def _fit(self, experiments):
        super()._fit(experiments)
        np.exp(np.full(2, 1000.0))  # numpy's overflow RuntimeWarning, let through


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


class ArraysMisread(Mean):
    def fit(self, data, y=None):
        if isinstance(data, np.ndarray):  # the inputs taken for the outputs, y ignored
            data = IOData(u=data, y=data, dt=1.0)
        return super().fit(data)


class TableScore(Mean):
    def score(self, data, y=None, horizon=None):
        return self.score_table(data, horizon)  # the table, not one number


class BadScore(Mean):
    def score_table(self, data, horizon=None):
        return super().score_table(data, horizon).drop(columns=["mode"])


class BadArtifacts(Mean):
    def artifacts(self, freqs_hz=None):
        return {"loss": [1.0, 0.5]}


class WrongFrequencyResponse(ARX):
    def frequency_response(self, freqs_hz):
        return 2 * super().frequency_response(freqs_hz)


class ForgetfulRecursion(RLS):
    def partial_fit(self, data, y=None, *, new_experiment=False):
        self.__dict__.pop("n_outputs_", None)  # restarts on every chunk
        return super().partial_fit(data, y, new_experiment=new_experiment)


class OldStyleGetParams(ARX):
    def get_params(self):  # no deep=: scikit-learn's clone cannot call it
        return super().get_params(deep=False)


class Unpicklable(Mean):
    def _fit(self, experiments):
        super()._fit(experiments)
        self.scale_ = lambda v: v  # a fitted estimator that cannot travel to a worker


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
    "check_arrays_as_in_scikit_learn": ArraysMisread(),
    "check_score_is_one_number": TableScore(),
    "check_score_table": BadScore(),
    "check_artifacts": BadArtifacts(),
    "check_frequency_response": WrongFrequencyResponse(na=2, nb=2, nk=1),
    "check_partial_fit": ForgetfulRecursion(na=2, nb=2, nk=1),
    "check_pickle": Unpicklable(),
    "check_no_numpy_warnings": Overflowing(),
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


class TwiceBroken(HugeWindow):
    def _fit(self, experiments):
        super()._fit(experiments)
        self.learned = 1


def test_check_estimator_lists_every_broken_rule():
    with pytest.raises(AssertionError) as info:
        check_estimator(TwiceBroken())
    text = str(info.value)
    assert "check_learned_attributes" in text and "check_initial_window" in text
    assert "breaks 2 of" in text


def test_checks_take_other_data():
    data = conformance_data(n=300, seed=5)
    for _, check in estimator_checks(ARX(na=2, nb=2, nk=1)):
        check(ARX(na=2, nb=2, nk=1), data)


def test_a_check_that_does_not_apply_is_not_generated_and_refuses_to_run():
    names = [n for n, _ in estimator_checks(Mean())]
    assert "check_partial_fit" not in names and "check_frequency_response" not in names
    assert "check_partial_fit" in [n for n, _ in estimator_checks(RLS(na=2, nb=2, nk=1))]
    report = check_estimator(Mean())
    assert set(report.not_applicable) == {"check_partial_fit", "check_frequency_response"}
    assert len(report.passed) == len(CHECKS) - 2
    partial = next(c for c in CHECKS if c.__name__ == "check_partial_fit")
    with pytest.raises(NotApplicable, match="does not apply to Mean"):
        partial(Mean())


def test_every_generated_case_of_the_registered_estimators_applies():
    """No parametrised case passes without testing anything: each one's rule applies."""
    for est in _registered():
        for name, check in estimator_checks(est):
            assert applies(check, est), (est, name)
        tags = est.__sysid_tags__()
        generated = {n for n, _ in estimator_checks(est)}
        assert ("check_partial_fit" in generated) == tags.recursive
        assert ("check_frequency_response" in generated) == tags.lti_model


def test_an_expected_failure_must_fail_and_is_reported():
    reason = {"check_initial_window": "a long window by design"}
    report = check_estimator(HugeWindow(), expected_failed_checks=reason)
    assert report.expected_failures == ("check_initial_window",)
    with pytest.raises(AssertionError, match="check_initial_window: passes, yet it is expected"):
        check_estimator(Mean(), expected_failed_checks=reason)
    with pytest.raises(ValueError, match="names no check"):
        check_estimator(Mean(), expected_failed_checks={"check_nothing": "?"})


@parametrize_with_checks(
    [HugeWindow()], expected_failed_checks=lambda e: {"check_initial_window": "by design"}
)
def test_parametrized_expected_failures_are_strict_xfails(estimator, check):
    check(estimator)


def test_order_params_must_be_hyperparameters():
    class WrongOrders(Mean):
        def __sysid_tags__(self) -> EstimatorTags:
            return dataclasses.replace(super().__sysid_tags__(), order_params=("na",))

    check = next(c for c in CHECKS if c.__name__ == "check_tags")
    with pytest.raises(AssertionError, match=r"order_params \['na'\] are not hyperparameters"):
        check(WrongOrders())
