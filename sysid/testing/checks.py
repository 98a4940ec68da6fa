"""The conformance suite: one named check per rule of the Estimator contract.

Every check is a function ``check_<rule>(estimator, data=None)`` that raises
``AssertionError`` naming the rule and what broke it, and returns None when
the estimator keeps the rule. ``estimator`` is an unfitted, quick-to-fit
instance; a check never changes it (it fits clones). ``data`` defaults to
:func:`~sysid.testing.conformance_data` (2 inputs, 2 outputs, 400 samples).

* :func:`check_estimator` runs them all and reports every failure at once;
* :func:`estimator_checks` yields ``(name, check)`` pairs to run one by one;
* :func:`parametrize_with_checks` makes a pytest parametrisation of
  estimators × checks, as scikit-learn's does, for a third party's tests::

      from sysid.testing import parametrize_with_checks

      @parametrize_with_checks([MyEstimator(order=2)])
      def test_conformance(estimator, check):
          check(estimator)

A check applies to an estimator by its tags (:func:`applies`): the
``partial_fit`` check only to a ``recursive`` one, the frequency-response
check only to an ``lti_model``, the scikit-learn check only where
scikit-learn is installed. A check that does not apply is not generated;
called directly it raises :class:`NotApplicable`. A rule an estimator is
known to break can be declared, with the reason, in
``expected_failed_checks`` (as scikit-learn's): the check is then expected to
fail (a pytest ``xfail``, strict: it must fail), and
:func:`check_estimator` reports it instead of raising.

:data:`CHECKS` lists the checks in the order they run.
"""

from __future__ import annotations

import functools
import importlib.util
import inspect
import pickle
import warnings
from collections.abc import Callable, Iterable, Iterator, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from sysid import artifacts as art
from sysid import exceptions, metrics
from sysid.data import IOData
from sysid.estimator import Estimator, clone
from sysid.excitation import ExcitationReport
from sysid.tags import ERROR_CRITERIA, EstimatorTags
from sysid.testing.data import conformance_data

__all__ = [
    "CHECKS",
    "ConformanceReport",
    "NotApplicable",
    "applies",
    "check_arrays_as_in_scikit_learn",
    "check_artifacts",
    "check_bad_input_raises",
    "check_clone",
    "check_deterministic_fit",
    "check_estimator",
    "check_excitation_report",
    "check_fit_keeps_params",
    "check_fit_returns_self",
    "check_frequency_response",
    "check_init_stores_params",
    "check_initial_window",
    "check_k_step_causal",
    "check_learned_attributes",
    "check_long_horizon_is_simulation",
    "check_no_numpy_warnings",
    "check_not_fitted",
    "check_one_step_uses_outputs",
    "check_partial_fit",
    "check_pickle",
    "check_predict_shapes",
    "check_score_is_one_number",
    "check_score_table",
    "check_set_params",
    "check_several_experiments",
    "check_simulation_ignores_outputs",
    "check_sklearn_clone",
    "check_tags",
    "estimator_checks",
    "parametrize_with_checks",
]

Check = Callable[..., None]


class _Failure(AssertionError):
    """A broken rule (an AssertionError, so pytest shows it as a test failure)."""


class NotApplicable(Exception):
    """A check was called on an estimator its rule does not apply to (:func:`applies`)."""


def _always(estimator: Estimator) -> bool:
    return True


def _recursive(estimator: Estimator) -> bool:
    return estimator.__sysid_tags__().recursive


def _lti(estimator: Estimator) -> bool:
    return estimator.__sysid_tags__().lti_model


def _with_sklearn(estimator: Estimator) -> bool:
    return importlib.util.find_spec("sklearn") is not None


def _require(condition: bool, check: str, message: str) -> None:
    if not condition:
        raise _Failure(f"{check}: {message}")


#: What decides whether each check applies (by name; the others apply to every estimator).
_APPLIES: dict[str, Callable[[Estimator], bool]] = {}


def _named(check: Check | None = None, *, when: Callable[[Estimator], bool] = _always) -> Any:
    """Report any error a check meets as a failure of that check (named, with its cause).

    ``when(estimator)`` says whether the check applies (:func:`applies`).
    """

    def wrap(check: Check) -> Check:
        _APPLIES[check.__name__] = when

        @functools.wraps(check)
        def run(estimator: Estimator, data: IOData | None = None) -> None:
            if not when(estimator):
                raise NotApplicable(
                    f"{check.__name__} does not apply to {type(estimator).__name__} (its tags)"
                )
            try:
                check(estimator, data)
            except AssertionError:
                raise
            except Exception as exc:
                raise _Failure(f"{check.__name__}: raised {type(exc).__name__}: {exc}") from exc

        return run

    return wrap if check is None else wrap(check)


def applies(check: Check, estimator: Estimator) -> bool:
    """Whether ``check`` applies to ``estimator``: by its tags, or an optional peer installed."""
    return _APPLIES.get(check.__name__, _always)(estimator)


def _data(data: IOData | None) -> IOData:
    return conformance_data() if data is None else data


def _fitted(estimator: Estimator, data: IOData) -> Estimator:
    return clone(estimator).fit(data)


def _equal(a: Any, b: Any) -> bool:
    try:
        if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
            return np.array_equal(np.asarray(a), np.asarray(b))
        res = a == b
        return bool(res) if not isinstance(res, np.ndarray) else bool(res.all())
    except Exception:
        return a is b


def _params_equal(p: dict[str, Any], q: dict[str, Any]) -> bool:
    return p.keys() == q.keys() and all(_equal(p[k], q[k]) for k in p)


def _raises(exc: type[BaseException], fn: Callable[..., Any], *args: Any, **kwargs: Any) -> bool:
    try:
        fn(*args, **kwargs)
    except exc:
        return True
    except Exception:
        return False
    return False


# ------------------------------------------------------------------ hyperparameters
@_named
def check_init_stores_params(estimator: Estimator, data: IOData | None = None) -> None:
    """``__init__`` names every hyperparameter and stores each, unchanged, under its own name."""
    name = "check_init_stores_params"
    cls = type(estimator)
    sig = inspect.signature(cls.__init__)
    varargs = [
        p.name for p in sig.parameters.values() if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD)
    ]
    _require(not varargs, name, f"{cls.__name__}.__init__ must not take *args or **kwargs")
    for key in cls._get_param_names():
        _require(key in vars(estimator), name, f"__init__ does not store {key!r} as an attribute")
    params = estimator.get_params()
    public = {k for k in vars(estimator) if not k.startswith("_")}
    _require(
        not public - set(params),
        name,
        f"__init__ sets attributes that are not parameters: {sorted(public - set(params))}",
    )
    fresh = cls(**params)
    _require(
        _params_equal(fresh.get_params(), params),
        name,
        "__init__ changes the values it is given (validate in _validate_params, not __init__)",
    )


@_named
def check_set_params(estimator: Estimator, data: IOData | None = None) -> None:
    """``set_params`` returns self, round-trips, and rejects unknown names with ``TypeError``."""
    name = "check_set_params"
    est = clone(estimator)
    params = est.get_params()
    _require(est.set_params(**params) is est, name, "set_params must return self")
    _require(_params_equal(est.get_params(), params), name, "set_params(**get_params()) changed")
    _require(
        _raises(TypeError, est.set_params, __no_such_parameter__=1),
        name,
        "an unknown parameter must raise TypeError",
    )


@_named
def check_clone(estimator: Estimator, data: IOData | None = None) -> None:
    """``clone`` gives an unfitted copy with equal hyperparameters; ``repr`` works."""
    name = "check_clone"
    fresh = clone(estimator)
    _require(fresh is not estimator, name, "clone must return a new object")
    _require(
        _params_equal(fresh.get_params(), estimator.get_params()),
        name,
        "clone(estimator).get_params() differs from estimator.get_params()",
    )
    _require(isinstance(repr(fresh), str), name, "repr must return a string")


@_named(when=_with_sklearn)
def check_sklearn_clone(estimator: Estimator, data: IOData | None = None) -> None:
    """``sklearn.base.clone`` works (``get_params(deep=...)``), where scikit-learn is installed."""
    name = "check_sklearn_clone"
    from sklearn.base import clone as sk_clone

    try:
        fresh = sk_clone(estimator)
    except Exception as exc:  # any failure is this check's finding
        raise AssertionError(f"{name}: sklearn.base.clone failed: {exc}") from exc
    _require(
        _params_equal(fresh.get_params(deep=False), estimator.get_params(deep=False)),
        name,
        "sklearn.base.clone(estimator) changed the hyperparameters",
    )


@_named
def check_tags(estimator: Estimator, data: IOData | None = None) -> None:
    """The tags are an :class:`~sysid.tags.EstimatorTags` and agree with the estimator."""
    name = "check_tags"
    tags = estimator.__sysid_tags__()
    _require(isinstance(tags, EstimatorTags), name, "__sysid_tags__ must return EstimatorTags")
    _require(
        tags.error_criterion in ERROR_CRITERIA,
        name,
        f"error_criterion {tags.error_criterion!r} is not one of {list(ERROR_CRITERIA)}",
    )
    _require(
        tags.uses_measured_outputs == bool(estimator.uses_measured_outputs),
        name,
        "the uses_measured_outputs tag differs from the estimator's uses_measured_outputs",
    )
    params = estimator._get_param_names()
    _require(
        tags.stochastic == ("random_state" in params),
        name,
        "an estimator is tagged stochastic exactly when it takes a random_state",
    )
    unknown = sorted(set(tags.order_params) - set(params))
    _require(not unknown, name, f"order_params {unknown} are not hyperparameters of the estimator")
    if tags.lti_model:
        _require(
            callable(getattr(estimator, "frequency_response", None)),
            name,
            "tagged lti_model but has no frequency_response(freqs_hz)",
        )
    if tags.recursive:
        _require(
            callable(getattr(estimator, "partial_fit", None)),
            name,
            "tagged recursive but has no partial_fit(data)",
        )


# --------------------------------------------------------------------------- fitting
@_named
def check_not_fitted(estimator: Estimator, data: IOData | None = None) -> None:
    """``predict`` and ``artifacts`` before ``fit`` raise :class:`~sysid.NotFittedError`."""
    name = "check_not_fitted"
    data = _data(data)
    fresh = clone(estimator)
    _require(
        _raises(exceptions.NotFittedError, fresh.predict, data),
        name,
        "predict before fit must raise sysid.NotFittedError",
    )
    _require(
        _raises(exceptions.NotFittedError, fresh.artifacts),
        name,
        "artifacts before fit must raise sysid.NotFittedError",
    )


@_named
def check_fit_returns_self(estimator: Estimator, data: IOData | None = None) -> None:
    """``fit`` returns the estimator itself."""
    est = clone(estimator)
    _require(est.fit(_data(data)) is est, "check_fit_returns_self", "fit must return self")


@_named
def check_learned_attributes(estimator: Estimator, data: IOData | None = None) -> None:
    """Every public attribute ``fit`` adds ends in ``_``."""
    est = clone(estimator)
    before = set(vars(est))
    est.fit(_data(data))
    added = [k for k in set(vars(est)) - before if not k.startswith("_")]
    bad = sorted(k for k in added if not k.endswith("_"))
    _require(not bad, "check_learned_attributes", f"learned attributes must end in '_': {bad}")


@_named
def check_excitation_report(estimator: Estimator, data: IOData | None = None) -> None:
    """``fit`` keeps what the training inputs can identify as ``excitation_``."""
    est = _fitted(estimator, _data(data))
    report = vars(est).get("excitation_")
    _require(
        isinstance(report, ExcitationReport),
        "check_excitation_report",
        "fit must keep an ExcitationReport as excitation_ (Estimator.fit does; call it)",
    )
    assert isinstance(report, ExcitationReport)
    _require(
        report.identifiable,
        "check_excitation_report",
        f"the conformance data are identifiable, yet excitation_ says: {report.summary()}",
    )


@_named
def check_fit_keeps_params(estimator: Estimator, data: IOData | None = None) -> None:
    """``fit`` leaves the hyperparameters as they were."""
    est = clone(estimator)
    params = est.get_params()
    est.fit(_data(data))
    _require(
        _params_equal(est.get_params(), params),
        "check_fit_keeps_params",
        "fit must not change the hyperparameters",
    )


@_named
def check_initial_window(estimator: Estimator, data: IOData | None = None) -> None:
    """``n_initial_`` is a small non-negative integer (under a quarter of the data)."""
    data = _data(data)
    k0 = _fitted(estimator, data).n_initial_
    _require(
        isinstance(k0, (int, np.integer)) and 0 <= k0 < data.n_samples // 4,
        "check_initial_window",
        f"n_initial_ = {k0!r} must be a small non-negative integer",
    )


@_named
def check_deterministic_fit(estimator: Estimator, data: IOData | None = None) -> None:
    """Two fits on the same data give the same simulation, to the bit."""
    data = _data(data)
    a = _fitted(estimator, data).predict(data)
    b = _fitted(estimator, data).predict(data)
    _require(
        np.array_equal(a, b),
        "check_deterministic_fit",
        "two fits on the same data give different simulations",
    )


@_named
def check_several_experiments(estimator: Estimator, data: IOData | None = None) -> None:
    """``fit`` takes a list of experiments and returns self."""
    name = "check_several_experiments"
    data = _data(data)
    first, second = data.split(0.5)
    est = clone(estimator)
    _require(est.fit([first, second]) is est, name, "fit([data1, data2]) must return self")
    _require(
        est.predict(second).shape == (len(second), data.n_outputs),
        name,
        "prediction after a multi-experiment fit has the wrong shape",
    )


@_named(when=_recursive)
def check_partial_fit(estimator: Estimator, data: IOData | None = None) -> None:
    """A recursive estimator's ``partial_fit`` in two chunks ends where ``fit`` ends."""
    name = "check_partial_fit"
    data = _data(data)
    whole = _fitted(estimator, data)
    chunked = clone(estimator)
    half = data.n_samples // 2
    partial_fit = chunked.partial_fit  # type: ignore[attr-defined]
    _require(partial_fit(data[:half]) is chunked, name, "partial_fit must return self")
    partial_fit(data[half:])
    _require(
        np.allclose(chunked.predict(data), whole.predict(data), rtol=1e-9, atol=1e-12),
        name,
        "partial_fit over two chunks of a record must end where fit on the record ends",
    )


# ------------------------------------------------------------------------ prediction
@_named
def check_predict_shapes(estimator: Estimator, data: IOData | None = None) -> None:
    """Simulation and one-step prediction are finite ``(N, ny)`` arrays."""
    data = _data(data)
    est = _fitted(estimator, data)
    for label, horizon in (("simulation", None), ("one-step", 1)):
        arr = est.predict(data, horizon=horizon)
        _require(
            arr.shape == (data.n_samples, data.n_outputs),
            "check_predict_shapes",
            f"{label} has shape {arr.shape}; expected {(data.n_samples, data.n_outputs)}",
        )
        _require(bool(np.all(np.isfinite(arr))), "check_predict_shapes", f"{label} is not finite")


def _disturbed(data: IOData, k0: int) -> IOData:
    y = np.array(data.y)
    rng = np.random.default_rng(12345)
    y[k0:] += rng.standard_normal(y[k0:].shape) * (np.std(data.y) + 1.0)
    return data.replace(y=y)


def _spiked(data: IOData, s: int) -> IOData:
    y = np.array(data.y)
    y[s] += 10.0 * (np.std(data.y) + 1.0)
    return data.replace(y=y)


@_named
def check_simulation_ignores_outputs(estimator: Estimator, data: IOData | None = None) -> None:
    """``horizon=None`` reads no measured output after the initial window."""
    data = _data(data)
    est = _fitted(estimator, data)
    _require(
        np.array_equal(est.predict(_disturbed(data, est.n_initial_)), est.predict(data)),
        "check_simulation_ignores_outputs",
        "horizon=None read measured outputs after the initial window: changing them changed "
        "the simulation",
    )


@_named
def check_one_step_uses_outputs(estimator: Estimator, data: IOData | None = None) -> None:
    """``horizon=1`` uses y(t-1), or equals the simulation for an output-error model."""
    name = "check_one_step_uses_outputs"
    data = _data(data)
    est = _fitted(estimator, data)
    k0, n = est.n_initial_, data.n_samples
    s = k0 + (n - k0) // 2
    one = est.predict(data, horizon=1)
    if est.uses_measured_outputs:
        spiked = est.predict(_spiked(data, s), horizon=1)
        _require(
            not np.array_equal(spiked[s + 1], one[s + 1]),
            name,
            "horizon=1 did not use the measured output y(t-1)",
        )
    else:
        _require(
            np.allclose(one, est.predict(data), rtol=1e-12, atol=1e-12),
            name,
            "uses_measured_outputs is False, so horizon=1 must equal the simulation",
        )


@_named
def check_k_step_causal(estimator: Estimator, data: IOData | None = None) -> None:
    """ŷ(t | t-k) ignores measurements after t - k; ``horizon=1`` is the one-step prediction."""
    name = "check_k_step_causal"
    data = _data(data)
    est = _fitted(estimator, data)
    k0, n = est.n_initial_, data.n_samples
    s = k0 + (n - k0) // 2
    spiked = _spiked(data, s)
    one = est.predict(data, horizon=1)
    for k in (1, 3):
        pk = est.predict(data, horizon=k)
        _require(
            np.array_equal(pk[: s + k], est.predict(spiked, horizon=k)[: s + k]),
            name,
            f"horizon={k}: ŷ(t | t-{k}) changed when y after t-{k} changed",
        )
        if k == 1:
            _require(np.array_equal(pk, one), name, "horizon=1 differs from predict(horizon=1)")


@_named
def check_long_horizon_is_simulation(estimator: Estimator, data: IOData | None = None) -> None:
    """``horizon >= N`` is the simulation."""
    data = _data(data)
    est = _fitted(estimator, data)
    _require(
        np.allclose(
            est.predict(data, horizon=data.n_samples), est.predict(data), rtol=1e-10, atol=1e-12
        ),
        "check_long_horizon_is_simulation",
        "horizon >= N must equal the simulation",
    )


@_named
def check_bad_input_raises(estimator: Estimator, data: IOData | None = None) -> None:
    """Wrong channels, a wrong dt, a sequence, a horizon from inputs alone, a bad horizon or
    keyword raise clear errors."""
    data = _data(data)
    est = _fitted(estimator, data)
    wrong_u = IOData(u=np.hstack([data.u, data.u[:, :1]]), y=data.y, dt=data.dt)
    wrong_y = IOData(u=data.u, y=data.y[:, :1], dt=data.dt)
    cases: list[tuple[str, type[BaseException], tuple[Any, ...], dict[str, Any]]] = [
        ("an extra input channel", ValueError, (wrong_u,), {}),
        ("a missing output channel", ValueError, (wrong_y,), {}),
        ("data at another dt", ValueError, (data.replace(dt=data.dt * 2),), {}),
        ("an array of inputs with an extra channel", ValueError, (wrong_u.u,), {}),
        ("an array of inputs and a horizon", TypeError, (np.asarray(data.u),), {"horizon": 1}),
        ("a sequence of IOData", TypeError, ([data, data],), {}),
        ("horizon=0", ValueError, (data,), {"horizon": 0}),
        ("horizon='1'", TypeError, (data,), {"horizon": "1"}),
        ("an unknown keyword", TypeError, (data,), {"no_such_keyword": 1}),
    ]
    for what, exc, args, kwargs in cases:
        _require(
            _raises(exc, est.predict, *args, **kwargs),
            "check_bad_input_raises",
            f"predict with {what} must raise {exc.__name__}",
        )


@_named
def check_arrays_as_in_scikit_learn(estimator: Estimator, data: IOData | None = None) -> None:
    """scikit-learn's ``fit(X, y)``, ``predict(X)``, ``score(X, y)`` on arrays are the IOData
    methods on one experiment at dt = 1: X the record ``[u, y]`` (or the inputs alone, which
    predict from rest and say so), y the outputs, time in samples."""
    name = "check_arrays_as_in_scikit_learn"
    data = _data(data)
    one = data.replace(dt=1.0)
    record = np.column_stack([one.u, one.y])
    by_data = clone(estimator).fit(one)
    by_arrays = clone(estimator).fit(np.asarray(one.u), np.asarray(one.y))
    by_record = clone(estimator).fit(record, np.asarray(one.y))
    expected = by_data.predict(one)
    _require(np.array_equal(by_arrays.predict(one), expected, equal_nan=True), name,
             "fit(u, y) must identify the model fit(IOData(u, y, dt=1)) does")  # fmt: skip
    _require(np.array_equal(by_record.predict(one), expected, equal_nan=True), name,
             "fit(np.column_stack([u, y]), y) must identify the model fit(IOData(u, y))"
             " does")  # fmt: skip
    _require(np.array_equal(by_arrays.predict(record), expected, equal_nan=True), name,
             "predict(np.column_stack([u, y])) must be predict(IOData(u, y))")  # fmt: skip
    from_rest = by_data.predict(one.replace(y=np.zeros_like(one.y)))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = by_arrays.predict(np.asarray(one.u))
    _require(np.array_equal(got, from_rest, equal_nan=True), name,
             "predict(u) must simulate from rest, as predict(IOData(u, zeros))")  # fmt: skip
    _require(any(issubclass(w.category, exceptions.InitialConditionWarning) for w in caught),
             name, "predict(u) from rest must say so (InitialConditionWarning)")  # fmt: skip
    a, b = by_arrays.score(np.asarray(one.u), np.asarray(one.y)), by_data.score(one)
    _require(a == b or (np.isnan(a) and np.isnan(b)), name,
             f"score(u, y) must be score(IOData(u, y)) ({b!r}); got {a!r}")  # fmt: skip
    for args in ((np.asarray(one.u),), (one, one.y)):
        _require(
            _raises(TypeError, clone(estimator).fit, *args),
            name,
            "fit of inputs without y, or of an IOData with a y, must raise TypeError",
        )


@_named
def check_score_is_one_number(estimator: Estimator, data: IOData | None = None) -> None:
    """``score`` returns one float, higher is better: the mean fit % of ``score_table``."""
    name = "check_score_is_one_number"
    data = _data(data)
    est = _fitted(estimator, data)
    value = est.score(data)
    _require(isinstance(value, float), name, f"score must return a float; got {type(value)!r}")
    expected = float(np.mean(est.score_table(data)["fit_percent"].to_numpy(dtype=float)))
    _require(
        value == expected or (np.isnan(value) and np.isnan(expected)),
        name,
        f"score must be the mean fit % of the free-run simulation ({expected!r}); got {value!r}",
    )


@_named
def check_score_table(estimator: Estimator, data: IOData | None = None) -> None:
    """``score_table`` has one row per output and every standard metric, for both modes."""
    name = "check_score_table"
    data = _data(data)
    est = _fitted(estimator, data)
    for horizon in (None, 1):
        table = est.score_table(data, horizon=horizon)
        _require(
            list(table.index) == list(data.output_names),
            name,
            "score_table must have one row per output, indexed by output name",
        )
        missing = (set(metrics.METRICS) | {"mode"}) - set(table.columns)
        _require(not missing, name, f"score_table lacks columns {sorted(missing)}")


# ------------------------------------------------------------------------- artifacts
@_named
def check_artifacts(estimator: Estimator, data: IOData | None = None) -> None:
    """``artifacts`` hands over named arrays, those its tags promise among them."""
    name = "check_artifacts"
    data = _data(data)
    est = _fitted(estimator, data)
    freqs = np.array([0.5, 5.0, 20.0])
    out = est.artifacts(freqs_hz=freqs)
    _require(isinstance(out, dict), name, "artifacts must return a dict")
    for key, value in out.items():
        _require(isinstance(key, str), name, f"artifact keys must be strings; got {key!r}")
        _require(
            isinstance(value, np.ndarray) and value.dtype != object,
            name,
            f"artifact {key!r} must be a numeric or string ndarray (no objects)",
        )
    tags = est.__sysid_tags__()
    if tags.lti_model:
        response = art.read_frequency_response(out)
        _require(response is not None, name, "tagged lti_model but no frequency response stored")
        assert response is not None
        _require(
            response[1].shape == (freqs.size, data.n_outputs, data.n_inputs),
            name,
            f"the stored frequency response has shape {response[1].shape}",
        )
    if tags.training_curve:
        _require(art.TRAIN_LOSS in out, name, "tagged training_curve but no train_loss stored")


@_named(when=_lti)
def check_frequency_response(estimator: Estimator, data: IOData | None = None) -> None:
    """An LTI model's ``frequency_response`` is what its simulation does to a sinusoid."""
    name = "check_frequency_response"
    data = _data(data)
    est = _fitted(estimator, data)
    n, f = 4000, 0.1 / data.dt  # 0.1 of the sample rate: 10 samples per period
    t = np.arange(n) * data.dt
    G = np.asarray(est.frequency_response(np.array([f])))
    _require(
        G.shape == (1, data.n_outputs, data.n_inputs),
        name,
        f"frequency_response of one frequency has shape {G.shape}",
    )
    for j in range(data.n_inputs):
        u = np.zeros((n, data.n_inputs))
        u[:, j] = np.cos(2 * np.pi * f * t)
        probe = IOData(u=u, y=np.zeros((n, data.n_outputs)), dt=data.dt)
        sim = est.predict(probe)
        expected = np.real(G[0, :, j][None, :] * np.exp(2j * np.pi * f * t)[:, None])
        tail = slice(n // 2, None)
        scale = np.max(np.abs(expected[tail])) + 1e-12
        err = np.max(np.abs(sim[tail] - expected[tail])) / scale
        _require(
            bool(np.isfinite(err)) and err < 1e-6,
            name,
            f"the simulated steady-state response to input {j} differs from "
            f"frequency_response by {err:.3g} (relative)",
        )


@_named
def check_pickle(estimator: Estimator, data: IOData | None = None) -> None:
    """A fitted estimator survives ``pickle`` (studies ship them to workers): same predictions."""
    name = "check_pickle"
    data = _data(data)
    est = _fitted(estimator, data)
    try:
        back = pickle.loads(pickle.dumps(est))
    except Exception as exc:  # the finding is that it cannot travel
        raise _Failure(f"{name}: a fitted estimator cannot be pickled: {exc}") from exc
    _require(type(back) is type(est), name, "unpickling gave another type")
    for label, horizon in (("simulation", None), ("one-step", 1)):
        _require(
            np.array_equal(back.predict(data, horizon=horizon), est.predict(data, horizon=horizon)),
            name,
            f"the unpickled estimator's {label} differs from the original's",
        )
    _require(
        _params_equal(back.get_params(), est.get_params()), name, "pickling changed the parameters"
    )


@_named
def check_no_numpy_warnings(estimator: Estimator, data: IOData | None = None) -> None:
    """No floating-point warning of numpy's (overflow, invalid value, ...) leaks from a fit.

    numpy warns with a plain ``RuntimeWarning``; the toolkit's own warnings are
    subclasses that say what went wrong (an unstable model, a rank-deficient
    regressor) and are allowed. A fit, a simulation and a one-step prediction
    on the check's data must not let numpy's through.
    """
    name = "check_no_numpy_warnings"
    data = _data(data)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        est = clone(estimator).fit(data)
        est.predict(data)
        est.predict(data, horizon=1)
    leaked = sorted({str(w.message) for w in caught if w.category is RuntimeWarning})
    _require(not leaked, name, f"numpy warnings leaked from the fit or prediction: {leaked}")


#: Every check, in the order :func:`check_estimator` runs them.
CHECKS: tuple[Check, ...] = (
    check_init_stores_params,
    check_set_params,
    check_clone,
    check_sklearn_clone,
    check_tags,
    check_not_fitted,
    check_fit_returns_self,
    check_learned_attributes,
    check_excitation_report,
    check_fit_keeps_params,
    check_initial_window,
    check_predict_shapes,
    check_deterministic_fit,
    check_simulation_ignores_outputs,
    check_one_step_uses_outputs,
    check_k_step_causal,
    check_long_horizon_is_simulation,
    check_several_experiments,
    check_bad_input_raises,
    check_arrays_as_in_scikit_learn,
    check_score_is_one_number,
    check_score_table,
    check_artifacts,
    check_frequency_response,
    check_partial_fit,
    check_pickle,
    check_no_numpy_warnings,
)


def _expected(expected_failed_checks: Mapping[str, str] | None) -> dict[str, str]:
    expected = dict(expected_failed_checks or {})
    unknown = sorted(set(expected) - {c.__name__ for c in CHECKS})
    if unknown:
        raise ValueError(f"expected_failed_checks names no check: {unknown}")
    return expected


def estimator_checks(estimator: Estimator) -> Iterator[tuple[str, Check]]:
    """``(name, check)`` for every check of :data:`CHECKS` that applies to ``estimator``."""
    if not isinstance(estimator, Estimator):
        raise TypeError(f"estimator_checks takes an Estimator; got {type(estimator).__name__}")
    for check in CHECKS:
        if applies(check, estimator):
            yield check.__name__, check


@dataclass(frozen=True)
class ConformanceReport:
    """What :func:`check_estimator` found: the checks passed, failed as expected, not applying."""

    passed: tuple[str, ...]
    expected_failures: tuple[str, ...]
    not_applicable: tuple[str, ...]


def check_estimator(
    estimator: Estimator,
    data: IOData | None = None,
    *,
    expected_failed_checks: Mapping[str, str] | None = None,
) -> ConformanceReport:
    """Run every check that applies to ``estimator``; raise ``AssertionError`` naming each failure.

    Parameters
    ----------
    estimator : Estimator
        An unfitted instance, configured to fit quickly.
    data : IOData, optional
        2-input 2-output data to use instead of :func:`conformance_data`.
    expected_failed_checks : mapping, optional
        ``{check name: reason}`` of rules the estimator is known to break:
        they must fail (one that passes is a failure: drop it from the mapping).

    Returns
    -------
    ConformanceReport
        The checks passed, those that failed as expected and those that do not
        apply (:func:`applies`).
    """
    if not isinstance(estimator, Estimator):
        raise TypeError(
            f"check_estimator takes an Estimator instance; got {type(estimator).__name__}"
        )
    expected = _expected(expected_failed_checks)
    data = _data(data)
    failures, passed, xfailed = [], [], []
    run = dict(estimator_checks(estimator))
    for name, check in run.items():
        try:
            check(estimator, data)
        except AssertionError as exc:
            if name in expected:
                xfailed.append(name)
            else:
                failures.append(str(exc))
            continue
        if name in expected:
            failures.append(f"{name}: passes, yet it is expected to fail ({expected[name]})")
        else:
            passed.append(name)
    if failures:
        raise AssertionError(
            f"check_estimator: {type(estimator).__name__} breaks {len(failures)} of "
            f"{len(run)} rules:\n" + "\n".join(f"  - {f}" for f in failures)
        )
    skipped = tuple(c.__name__ for c in CHECKS if c.__name__ not in run)
    return ConformanceReport(tuple(passed), tuple(xfailed), skipped)


def _id(obj: object) -> str:
    if isinstance(obj, Estimator):
        return repr(obj)
    return str(getattr(obj, "__name__", obj))


def parametrize_with_checks(
    estimators: Iterable[Estimator],
    *,
    expected_failed_checks: Callable[[Estimator], Mapping[str, str]] | None = None,
) -> Any:
    """A ``pytest.mark.parametrize("estimator, check", ...)`` over estimators × checks.

    Each test gets one estimator and one check that applies to it; its id names
    both, so a failure says which rule which estimator broke.
    ``expected_failed_checks(estimator)`` gives ``{check name: reason}`` of the
    rules that estimator is known to break: those cases are strict ``xfail``.
    """
    import pytest

    cases = []
    for est in estimators:
        expected = _expected(expected_failed_checks(est) if expected_failed_checks else None)
        for name, check in estimator_checks(est):
            marks = (
                [pytest.mark.xfail(strict=True, reason=expected[name])] if name in expected else []
            )
            cases.append(pytest.param(est, check, marks=marks, id=f"{_id(est)}-{name}"))
    return pytest.mark.parametrize("estimator, check", cases)
