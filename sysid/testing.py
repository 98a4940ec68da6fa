"""Conformance check for estimators: ``check_estimator(MyEstimator(...))``.

Every estimator in this repository passes it, and a third party calls it from
its own tests. It fits the estimator (several times) on a small seeded
2-input 2-output dataset and raises ``AssertionError`` naming the first
broken rule:

* ``__init__`` stores its hyperparameters under their own names;
  ``get_params``/``set_params``/``clone`` round-trip; unknown parameters raise
  ``TypeError``;
* ``predict`` before ``fit`` raises :class:`~sysid.exceptions.NotFittedError`;
* ``fit`` returns ``self``, leaves the hyperparameters unchanged, and every
  public attribute it adds ends in ``_``; fitting is deterministic;
* ``fit`` accepts a sequence of experiments;
* ``predict`` returns finite ``(N, ny)`` arrays for every horizon;
* ``horizon=None`` (simulation) does not read measured outputs after the
  initial window: changing them does not change the simulation at all;
* ``horizon=1`` uses measured past outputs: changing y(s) changes the
  prediction of y(s+1) (for estimators with ``uses_measured_outputs = False``,
  one-step prediction must instead equal simulation);
* ``horizon=k`` is causal in the measurements: ŷ(t | t-k) does not change
  when y is changed at samples after t - k; ``k=1`` is the one-step
  prediction; ``k >= N`` is the simulation;
* wrong shapes, wrong types, a wrong dt and a bad horizon raise clear errors;
* ``score`` returns one row per output with the standard metrics.

Pass a configured, quick-to-fit instance (e.g. few epochs for a neural network).
"""

from __future__ import annotations

import inspect
from typing import Any

import numpy as np

from sysid import lti, metrics
from sysid.data import IOData
from sysid.estimator import Estimator, clone
from sysid.exceptions import NotFittedError

__all__ = ["check_estimator", "conformance_data"]


def conformance_data(n: int = 400, seed: int = 0, dt: float = 0.01) -> IOData:
    """A small, well-excited, noisy 2-input 2-output dataset from a stable ARX(2,2,1) system."""
    A = np.zeros((3, 2, 2))
    A[0] = np.eye(2)
    A[1] = [[-1.5, 0.1], [-0.05, -1.2]]
    A[2] = [[0.7, -0.02], [0.01, 0.5]]
    B = np.zeros((3, 2, 2))
    B[1] = [[0.4, 0.1], [-0.1, 0.5]]
    B[2] = [[0.2, 0.0], [0.05, 0.25]]
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, 2))
    y = lti.simulate(A, B, u, noise=0.02 * rng.standard_normal((n, 2)))
    return IOData(u=u, y=y, dt=dt, meta={"source": "sysid.testing.conformance_data", "seed": seed})


def _fail(name: str, msg: str) -> AssertionError:
    return AssertionError(f"check_estimator: {name}: {msg}")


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


def _raises(exc: type[BaseException] | tuple, fn, *args, **kwargs) -> bool:
    try:
        fn(*args, **kwargs)
    except exc:
        return True
    except Exception:
        return False
    return False


def check_estimator(estimator: Estimator, data: IOData | None = None) -> None:
    """Run every conformance check on ``estimator``; raise ``AssertionError`` on the first failure.

    Parameters
    ----------
    estimator : Estimator
        An unfitted instance, configured to fit quickly.
    data : IOData, optional
        2-input 2-output data to use instead of :func:`conformance_data`.
    """
    if not isinstance(estimator, Estimator):
        raise TypeError(
            f"check_estimator takes an Estimator instance; got {type(estimator).__name__}"
        )
    data = conformance_data() if data is None else data
    name = type(estimator).__name__

    # -- hyperparameters -----------------------------------------------------
    sig = inspect.signature(type(estimator).__init__)
    if any(p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) for p in sig.parameters.values()):
        raise _fail("init", f"{name}.__init__ must not take *args or **kwargs")
    params = estimator.get_params()
    for key, value in params.items():
        if key not in vars(estimator):
            raise _fail("init", f"{name}.__init__ does not store parameter {key!r} as an attribute")
        if not _equal(getattr(estimator, key), value):
            raise _fail("init", f"get_params()[{key!r}] differs from the attribute")
    public = {k for k in vars(estimator) if not k.startswith("_")}
    if public - set(params):
        raise _fail(
            "init",
            f"__init__ sets attributes that are not parameters: {sorted(public - set(params))}",
        )
    if not _raises(TypeError, estimator.set_params, __no_such_parameter__=1):
        raise _fail("set_params", "an unknown parameter must raise TypeError")
    if estimator.set_params(**params) is not estimator:
        raise _fail("set_params", "set_params must return self")
    fresh = clone(estimator)
    if not _params_equal(fresh.get_params(), params):
        raise _fail("clone", "clone(estimator).get_params() differs from estimator.get_params()")
    repr(fresh)

    # -- not fitted ----------------------------------------------------------
    if not _raises(NotFittedError, fresh.predict, data):
        raise _fail("not fitted", "predict before fit must raise sysid.NotFittedError")

    # -- fit -----------------------------------------------------------------
    before = set(vars(fresh))
    returned = fresh.fit(data)
    if returned is not fresh:
        raise _fail("fit", "fit must return self")
    added = [k for k in set(vars(fresh)) - before if not k.startswith("_")]
    bad = sorted(k for k in added if not k.endswith("_"))
    if bad:
        raise _fail("fit", f"learned attributes must end in '_': {bad}")
    if not _params_equal(fresh.get_params(), params):
        raise _fail("fit", "fit must not change the hyperparameters")
    k0 = fresh.n_initial_
    n = data.n_samples
    if not (isinstance(k0, (int, np.integer)) and 0 <= k0 < n // 4):
        raise _fail("fit", f"n_initial_ = {k0!r} must be a small non-negative integer")

    # -- predictions -----------------------------------------------------------
    sim = fresh.predict(data)
    one = fresh.predict(data, horizon=1)
    for label, arr in (("simulation", sim), ("one-step", one)):
        if arr.shape != (n, data.n_outputs):
            raise _fail("predict", f"{label} has shape {arr.shape}; expected {(n, data.n_outputs)}")
        if not np.all(np.isfinite(arr)):
            raise _fail("predict", f"{label} prediction is not finite")

    again = clone(estimator).fit(data)
    if not np.array_equal(again.predict(data), sim):
        raise _fail("determinism", "two fits on the same data give different simulations")

    rng = np.random.default_rng(12345)
    y_other = np.array(data.y)
    y_other[k0:] += rng.standard_normal(y_other[k0:].shape) * (np.std(data.y) + 1.0)
    changed = data.replace(y=y_other)
    if not np.array_equal(fresh.predict(changed), sim):
        raise _fail(
            "simulation",
            "horizon=None read measured outputs after the initial window: "
            "changing them changed the simulation",
        )

    s = k0 + (n - k0) // 2
    y_spike = np.array(data.y)
    y_spike[s] += 10.0 * (np.std(data.y) + 1.0)
    spiked = data.replace(y=y_spike)
    one_spiked = fresh.predict(spiked, horizon=1)
    if fresh.uses_measured_outputs:
        if np.array_equal(one_spiked[s + 1], one[s + 1]):
            raise _fail("one-step", "horizon=1 did not use the measured output y(t-1)")
    elif not np.allclose(one, sim, rtol=1e-12, atol=1e-12):
        raise _fail(
            "one-step", "uses_measured_outputs is False, so horizon=1 must equal the simulation"
        )
    for k in (1, 3):
        pk = fresh.predict(data, horizon=k)
        pk_spiked = fresh.predict(spiked, horizon=k)
        if not np.array_equal(pk[: s + k], pk_spiked[: s + k]):
            raise _fail("k-step", f"horizon={k}: ŷ(t | t-{k}) changed when y after t-{k} changed")
        if k == 1 and not np.array_equal(pk, one):
            raise _fail("k-step", "horizon=1 differs from the one-step prediction")
    if not np.allclose(fresh.predict(data, horizon=n), sim, rtol=1e-10, atol=1e-12):
        raise _fail("k-step", "horizon >= N must equal the simulation")

    # -- several experiments -----------------------------------------------------
    first, second = data.split(0.5)
    multi = clone(estimator)
    if multi.fit([first, second]) is not multi:
        raise _fail("experiments", "fit([data1, data2]) must return self")
    if multi.predict(second).shape != (len(second), data.n_outputs):
        raise _fail("experiments", "prediction after a multi-experiment fit has the wrong shape")

    # -- bad input -------------------------------------------------------------
    wrong_u = IOData(u=np.hstack([data.u, data.u[:, :1]]), y=data.y, dt=data.dt)
    wrong_y = IOData(u=data.u, y=data.y[:, :1], dt=data.dt)
    wrong_dt = data.replace(dt=data.dt * 2)
    cases = [
        ("an extra input channel", ValueError, (wrong_u,), {}),
        ("a missing output channel", ValueError, (wrong_y,), {}),
        ("data at another dt", ValueError, (wrong_dt,), {}),
        ("a bare array instead of IOData", TypeError, (np.asarray(data.u),), {}),
        ("horizon=0", ValueError, (data,), {"horizon": 0}),
        ("horizon='1'", TypeError, (data,), {"horizon": "1"}),
        ("an unknown keyword", TypeError, (data,), {"no_such_keyword": 1}),
    ]
    for what, exc, args, kwargs in cases:
        if not _raises(exc, fresh.predict, *args, **kwargs):
            raise _fail("bad input", f"predict with {what} must raise {exc.__name__}")
    if not _raises(TypeError, clone(estimator).fit, np.asarray(data.u)):
        raise _fail("bad input", "fit with a bare array must raise TypeError")

    # -- score -------------------------------------------------------------------
    for horizon in (None, 1):
        table = fresh.score(data, horizon=horizon)
        if list(table.index) != list(data.output_names):
            raise _fail("score", "score must have one row per output, indexed by output name")
        missing = set(metrics.METRICS) - set(table.columns)
        if missing or "mode" not in table:
            raise _fail("score", f"score lacks columns {sorted(missing | ({'mode'} - set(table)))}")
