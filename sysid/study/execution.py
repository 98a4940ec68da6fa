"""Executing one run: fit once on the training data, score on every test condition.

:func:`execute` turns a :class:`~sysid.study.plan.RunSpec` into a
:class:`~sysid.study.results.RunResult`, in whatever process it runs (a
worker, a Dask node). An estimator is made once per run from its
specification and fitted on the run's training data
(:mod:`sysid.study.datasets`); a reference needs no fit. Every model is then
scored on every dataset of every test condition, and an estimator on its
training data too, in both prediction modes — free-run **simulation** and
**one-step** prediction — against the measured and the clean outputs
(:data:`~sysid.study.results.TARGETS`). It hands over the arrays the report
draws (:mod:`sysid.artifacts`): the simulations of the first test
condition's datasets, what the estimator's
:meth:`~sysid.estimator.Estimator.artifacts` give, and for the identity run
(the plant's reference run where a plant has no identity run) the measured
data and the nonparametric frequency response of the training data
(:mod:`sysid.frequency`); a reference run of a plant stores the plant's true
frequency response where it has one.

A run that raises is returned as failed (its error's text, no scores); its
warnings are kept either way. Compiled kernels are compiled before the timed
fit (:meth:`~sysid.estimator.Estimator.warm_up`) and the seconds stored apart.
"""

from __future__ import annotations

import dataclasses
import time
import warnings
from typing import Any

import numpy as np

from sysid import __version__, numerics, registry
from sysid import artifacts as art
from sysid.data import IOData, to_json
from sysid.estimator import Estimator, score_table
from sysid.study import replicating
from sysid.study.codec import Params, dumps
from sysid.study.config import EstimatorSpec
from sysid.study.datasets import Scored, reference_of, test_sets, training_data
from sysid.study.plan import RunSpec
from sysid.study.results import TRAIN, RunRecord, RunResult, Score
from sysid.tags import get_tags

__all__ = ["HORIZONS", "chosen_orders", "execute", "frequency_grid", "make_estimator"]

#: The prediction modes every model is scored in: simulation (None) and one step.
HORIZONS = (None, 1)


def frequency_grid(dt: float) -> np.ndarray:
    """The frequencies (Hz) at which runs store frequency responses: 200 from 0.1 Hz to Nyquist."""
    return np.logspace(-1, np.log10(0.5 / dt), 200)


def versions() -> str:
    """The versions of the package and the numerical libraries, and their code paths (JSON)."""
    import numpy
    import scipy

    v = {"shaketable-sysid": __version__, "numpy": numpy.__version__, "scipy": scipy.__version__}
    v["numerics"] = numerics.describe()
    try:
        import torch

        v["torch"] = torch.__version__
    except ImportError:  # pragma: no cover
        pass
    return to_json(v)


def make_estimator(spec: EstimatorSpec, seed: int) -> Estimator:
    """The run's estimator, made once: a stochastic one gets the run's seed, a verbose one is quiet.

    Its hyperparameters are checked once, by its ``fit``.
    """
    cls = registry.get(spec.type)
    params = spec.params.to_dict()
    names = cls._get_param_names()
    if "random_state" in names:  # the stochastic tag (check_tags holds them equal)
        params.setdefault("random_state", seed)
    if "verbose" in names:
        params.setdefault("verbose", False)
    return cls(**params)


def chosen_orders(est: Any) -> Params | None:
    """The orders a fitted estimator ended with (``orders_`` or ``order_``)."""
    orders = getattr(est, "orders_", None)
    if isinstance(orders, dict):
        return Params({str(k): np.asarray(v).tolist() for k, v in orders.items()})
    order = getattr(est, "order_", None)
    if isinstance(order, (int, np.integer)):
        return Params(order=int(order))
    return None


def _scores(
    test: str, split: str, data: Scored, yhat: np.ndarray, k0: int, h: int | None
) -> list[Score]:
    """One prediction scored against the measured and the noise-free outputs."""
    out = []
    for target, truth in (("measured", data.measured), ("clean", data.clean)):
        table = score_table(truth, yhat, k0, h)
        for output, row in table.iterrows():
            note = row.get("note") or None
            for metric, value in row.items():
                if metric in ("mode", "n_samples", "note"):
                    continue
                out.append(Score(test, data.name, split, target, str(output), str(row["mode"]),
                                 str(metric), float(value), note))  # fmt: skip
    return out


_WARM: dict[tuple[type, int, int], float] = {}


def warm_up(cls: type, n_inputs: int, n_outputs: int) -> float:
    """Seconds :meth:`~sysid.estimator.Estimator.warm_up` took in this process (0 after the first).

    A study reports them apart from the fit times (``compile_seconds`` in each
    stored run), which never include compilation.
    """
    key = (cls, n_inputs, n_outputs)
    if key in _WARM:
        return 0.0
    warm = getattr(cls, "warm_up", None)
    start = time.perf_counter()
    try:
        _WARM[key] = float(warm(n_inputs, n_outputs)) if callable(warm) else 0.0
    except Exception:  # a warm-up only compiles: its failure is not the run's
        _WARM[key] = time.perf_counter() - start
    return _WARM[key]


def _reference_run(spec: RunSpec, train: Scored, tests: dict[str, list[Scored]]) -> RunResult:
    """A reference: ŷ = u, or the plant's reference model's noise-free response."""
    primary = spec.tests[0].name
    ref_plant = None if spec.is_identity else reference_of(spec).plant
    keeps_data = spec.is_identity or not _has_identity(spec)
    scores: list[Score] = []
    artifacts: dict[str, np.ndarray] = {}
    for test, sets in tests.items():
        ref = {} if ref_plant is None else {
            s.name: s.clean for s in test_sets(spec, spec.test(test), ref_plant)
        }  # fmt: skip
        for data in sets:
            yhat = np.array(data.measured.u) if ref_plant is None else np.array(ref[data.name].y)
            for h in HORIZONS:
                scores += _scores(test, "test", data, yhat, 0, h)
            if test == primary:
                artifacts[f"sim/{data.name}"] = yhat
                if keeps_data:  # the measured data, for the figures
                    artifacts.update(_measured(data.name, data.measured))
    if ref_plant is not None:  # the plant's true frequency response, where it has one
        dt = train.measured.dt
        G = ref_plant.true_frequency_response(frequency_grid(dt), dt)
        if G is not None:
            artifacts.update(art.frequency_response(frequency_grid(dt), G))
    if keeps_data:
        artifacts.update(_training_response(train.measured))
    scores += replicating.reference_scores(spec)
    return RunResult(RunRecord(spec), tuple(scores), artifacts, 0.0, 0.0)


def _has_identity(spec: RunSpec) -> bool:
    """Whether the run's training condition has an identity run (as many outputs as inputs)."""
    plant = spec.plant.build()
    return len(plant.input_names) == len(plant.output_names)


def _measured(wave: str, data: IOData) -> dict[str, np.ndarray]:
    return {
        f"y/{wave}": np.array(data.y),
        f"t/{wave}": data.time,
        art.INPUT_NAMES: np.array(data.input_names, dtype=str),
        art.OUTPUT_NAMES: np.array(data.output_names, dtype=str),
        art.OUTPUT_UNITS: np.array([data.units.get(n, "") for n in data.output_names], dtype=str),
    }


def _training_response(train: IOData) -> dict[str, np.ndarray]:
    """The nonparametric frequency response of the training data (:mod:`sysid.frequency`).

    NaN where the training inputs cannot separate the paths (inputs that are
    copies of each other): the estimate then warns, and the run records it.
    """
    from sysid.frequency import frequency_response_estimate

    est = frequency_response_estimate(train)
    return art.measured_frequency_response(est.freqs, est.G, est.radius, est.multiple_coherence)


def _estimator_run(spec: RunSpec, train: Scored, tests: dict[str, list[Scored]]) -> RunResult:
    """Fit the run's estimator once; score it on every test dataset and on its training data."""
    assert isinstance(spec.model, EstimatorSpec)
    est = make_estimator(spec.model, spec.seed)
    data = train.measured
    compile_s = sum(warm_up(cls, data.n_inputs, data.n_outputs) for cls in est.kernel_classes())
    t0 = time.perf_counter()
    est.fit(data)
    fit_s = time.perf_counter() - t0
    k0 = est.n_initial_
    primary = spec.tests[0].name
    scores: list[Score] = []
    artifacts: dict[str, np.ndarray] = {}
    t0 = time.perf_counter()
    for test, sets in tests.items():
        for scored in sets:
            for h in HORIZONS:
                yhat = est.predict(scored.measured, horizon=h)
                scores += _scores(test, "test", scored, yhat, k0, h)
                if h is None and test == primary:
                    sim = np.nan_to_num(yhat, posinf=np.nan, neginf=np.nan)
                    artifacts[f"sim/{scored.name}"] = sim
    for h in HORIZONS:
        yhat = est.predict(data, horizon=h)
        scores += _scores(TRAIN, "train", train._replace(name=TRAIN), yhat, k0, h)
    pred_s = time.perf_counter() - t0
    scores += replicating.model_scores(spec, est, data)
    artifacts.update(est.artifacts(freqs_hz=frequency_grid(data.dt)))
    note = None
    if not est.excitation_.identifiable:
        note = "identifiability: " + "; ".join(est.excitation_.problems())
    record = RunRecord(spec, tags=get_tags(est), orders=chosen_orders(est), note=note,
                       compile_seconds=compile_s)  # fmt: skip
    return RunResult(record, tuple(scores), artifacts, fit_s, pred_s)


def _execute(spec: RunSpec) -> RunResult:
    train = training_data(spec)
    tests = {t.name: test_sets(spec, t) for t in spec.tests}
    if spec.is_reference:
        result = _reference_run(spec, train, tests)
    else:
        result = _estimator_run(spec, train, tests)
    artifacts = {art.DT: np.array(train.measured.dt), **result.artifacts}
    return dataclasses.replace(result, artifacts=artifacts)


def execute(spec: RunSpec) -> RunResult:
    """Fit and score one run: scores, arrays, timings and warnings (module docstring)."""
    from threadpoolctl import threadpool_limits

    with threadpool_limits(limits=1), warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            result = _execute(spec)
            dumps(result.record)  # what the store cannot hold (a NaN order) fails the run, here
        except Exception as exc:  # a failing run is recorded; the study goes on
            result = RunResult(
                RunRecord(spec, status="failed", error=f"{type(exc).__name__}: {exc}")
            )
    record = dataclasses.replace(result.record, versions=versions())
    seen = tuple(sorted({f"{w.category.__name__}: {w.message}" for w in caught}))
    return dataclasses.replace(result, record=record, warnings=seen)
