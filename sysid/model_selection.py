"""Model selection with scikit-learn: splitters and scorers that respect time and experiments.

scikit-learn's ``GridSearchCV`` and ``cross_validate`` work with every
:class:`~sysid.estimator.Estimator` when ``X`` is a **list of IOData
experiments** (``y=None``: the outputs are in the data), the splitter
keeps experiments whole, and the scorer is one of :func:`make_scorer`'s.
Shuffled K-fold over samples would put a sample's neighbours — its past
and its future — on both sides of a split; here a fold is always whole
experiments, and :class:`ForwardChainingSplit` never tests on data earlier
than the data it was fitted on.

* :func:`time_blocks` cuts one record into contiguous blocks (each an
  experiment: no regressor straddles a block boundary);
* :class:`ForwardChainingSplit` — fit on blocks ``0..k-1``, test on block ``k``
  (time-ordered blocks; no future leaks into a fit);
* :class:`ExperimentSplit` — leave one experiment out (independent experiments);
* :func:`make_scorer` — a scorer ``(estimator, X, y=None) -> float`` (greater
  is better) of a :mod:`sysid.metrics` metric in simulation or k-step
  prediction, the mean over the test experiments and outputs (of a
  ``Pipeline``'s last step, on the data its earlier steps transformed);
* :class:`Detrend` — a scikit-learn transformer of experiments (MATLAB
  ``detrend``), for ``Pipeline([("detrend", Detrend()), ("arx", ARX())])``;
* :func:`simulation_loss_db` — the simulation error of a fitted model on
  validation data, the one loss every order search of the toolkit compares.

scikit-learn's **own scorers** (``scoring="r2"``, ``"neg_mean_squared_error"``)
compare ``predict(X)`` with a ``y``: give the arrays, ``X`` the inputs (N, nu)
and ``y`` the outputs (N, ny) of one record (time in samples), and a
time-ordered splitter (``TimeSeriesSplit``); ``predict(X)`` is the
simulation from rest. A list of experiments holds its own outputs and gives
them no ``y``: scikit-learn then reports "Scoring failed" and scores NaN
(``error_score="raise"`` makes it an error) — use :func:`make_scorer` there.

Example::

    from sklearn.model_selection import GridSearchCV
    from sysid.model_selection import ForwardChainingSplit, make_scorer, time_blocks

    blocks = time_blocks(data, 5)
    search = GridSearchCV(ARX(), {"na": [2, 4, 6], "nb": [2, 4, 6]},
                          cv=ForwardChainingSplit(4), scoring=make_scorer("rmse_db"))
    search.fit(blocks)
    search.best_params_
"""

from __future__ import annotations

import itertools
import warnings
from collections.abc import Iterable, Iterator, Sequence
from typing import Any

import numpy as np

from sysid import metrics
from sysid.data import IOData, as_experiments
from sysid.estimator import _check_horizon

__all__ = [
    "Detrend",
    "ExperimentSplit",
    "ForwardChainingSplit",
    "make_scorer",
    "relative_error_db",
    "simulation_loss_db",
    "time_blocks",
]

#: Metrics where smaller is better: the scorer negates them.
_SMALLER_IS_BETTER = {"rmse", "rmse_db", "rmse_db_abs"}


def time_blocks(data: IOData, n_blocks: int) -> list[IOData]:
    """``data`` cut into ``n_blocks`` contiguous blocks of (nearly) equal length, in time order.

    Parameters
    ----------
    data : IOData
        One record.
    n_blocks : int
        Number of blocks, >= 2; each gets at least 2 samples.

    Returns
    -------
    list of IOData
        The blocks in time order, each with its own ``t0``.

    Raises
    ------
    TypeError
        ``data`` not an IOData.
    ValueError
        ``n_blocks`` below 2, or too few samples for it.
    """
    if not isinstance(data, IOData):
        raise TypeError(f"time_blocks(data): data must be an IOData; got {type(data).__name__}")
    if isinstance(n_blocks, bool) or not isinstance(n_blocks, (int, np.integer)) or n_blocks < 2:
        raise ValueError(f"time_blocks: n_blocks must be an integer >= 2; got {n_blocks!r}")
    if data.n_samples < 2 * n_blocks:
        raise ValueError(
            f"time_blocks: {data.n_samples} samples cannot make {n_blocks} blocks of 2 or more"
        )
    edges = np.linspace(0, data.n_samples, int(n_blocks) + 1).round().astype(int)
    return [data[int(a) : int(b)] for a, b in itertools.pairwise(edges)]


def _n(X: Sequence[Any]) -> int:
    if isinstance(X, IOData):
        raise TypeError(
            "the splitters take a list of IOData experiments; cut one record with time_blocks()"
        )
    return len(X)


class ForwardChainingSplit:
    """Fit on the blocks before block ``k``, test on block ``k`` (time-ordered blocks).

    With ``B`` blocks and ``n_splits`` folds, the test blocks are the last
    ``n_splits``; fold ``i`` fits on every block before its test block (or on
    the ``max_train`` blocks just before it). No fold fits on data later than
    its test data.

    Parameters
    ----------
    n_splits : int, default 3
        Number of folds, >= 1.
    max_train : int, optional
        Most blocks a fold fits on (those just before its test block); default all
        earlier blocks.

    Raises
    ------
    ValueError
        ``n_splits`` or ``max_train`` not an integer >= 1.
    """

    def __init__(self, n_splits: int = 3, *, max_train: int | None = None) -> None:
        if isinstance(n_splits, bool) or not isinstance(n_splits, int) or n_splits < 1:
            raise ValueError(f"n_splits must be an integer >= 1; got {n_splits!r}")
        if max_train is not None and (not isinstance(max_train, int) or max_train < 1):
            raise ValueError(f"max_train must be None or an integer >= 1; got {max_train!r}")
        self.n_splits = n_splits
        self.max_train = max_train

    def get_n_splits(self, X: Any = None, y: Any = None, groups: Any = None) -> int:
        """The number of folds.

        Parameters
        ----------
        X : object
            Not used, present for scikit-learn's API.
        y : None
            Not used, present for scikit-learn's API.
        groups : None
            Not used, present for scikit-learn's API.

        Returns
        -------
        int
            ``n_splits``.
        """
        return self.n_splits

    def split(
        self, X: Sequence[Any], y: Any = None, groups: Any = None
    ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """(train indices, test indices) of the experiments ``X`` for each fold.

        Parameters
        ----------
        X : sequence of IOData
            The time-ordered blocks (:func:`time_blocks`), at least ``n_splits + 1``.
        y : None
            Not used, present for scikit-learn's API.
        groups : None
            Not used, present for scikit-learn's API.

        Yields
        ------
        train, test : ndarray of int
            Indices into ``X`` of the blocks fitted on and of the one tested on.

        Raises
        ------
        TypeError
            ``X`` one IOData rather than a list of experiments.
        ValueError
            Fewer than ``n_splits + 1`` blocks.
        """
        n = _n(X)
        if n < self.n_splits + 1:
            raise ValueError(
                f"ForwardChainingSplit({self.n_splits}) needs at least {self.n_splits + 1} "
                f"blocks; got {n}"
            )
        for test in range(n - self.n_splits, n):
            start = 0 if self.max_train is None else max(0, test - self.max_train)
            yield np.arange(start, test), np.array([test])

    def __repr__(self) -> str:
        return f"ForwardChainingSplit(n_splits={self.n_splits}, max_train={self.max_train})"


class ExperimentSplit:
    """Leave one experiment out: fit on all the others, test on it (independent experiments)."""

    def get_n_splits(self, X: Any = None, y: Any = None, groups: Any = None) -> int:
        """The number of folds (one per experiment).

        Parameters
        ----------
        X : sequence of IOData
            The experiments.
        y : None
            Not used, present for scikit-learn's API.
        groups : None
            Not used, present for scikit-learn's API.

        Returns
        -------
        int
            ``len(X)``.

        Raises
        ------
        ValueError
            ``X`` not given.
        """
        if X is None:
            raise ValueError("ExperimentSplit.get_n_splits needs X (one fold per experiment)")
        return _n(X)

    def split(
        self, X: Sequence[Any], y: Any = None, groups: Any = None
    ) -> Iterator[tuple[np.ndarray, np.ndarray]]:
        """(train indices, test indices): each experiment once as the test.

        Parameters
        ----------
        X : sequence of IOData
            The experiments, at least 2.
        y : None
            Not used, present for scikit-learn's API.
        groups : None
            Not used, present for scikit-learn's API.

        Yields
        ------
        train, test : ndarray of int
            Indices into ``X`` of every other experiment and of the one tested on.

        Raises
        ------
        ValueError
            Fewer than 2 experiments.
        """
        n = _n(X)
        if n < 2:
            raise ValueError(f"ExperimentSplit needs at least 2 experiments; got {n}")
        idx = np.arange(n)
        for k in range(n):
            yield idx[idx != k], np.array([k])

    def __repr__(self) -> str:
        return "ExperimentSplit()"


class _Scorer:
    def __init__(self, metric: str, horizon: int | None) -> None:
        self.metric = metric
        self.horizon = horizon
        self.sign = -1.0 if metric in _SMALLER_IS_BETTER else 1.0

    def __call__(self, estimator: Any, X: Any, y: Any = None) -> float:
        if y is not None:
            raise TypeError("sysid scorers take y=None: the outputs are in the IOData")
        steps = getattr(estimator, "steps", None)
        if steps is not None:  # a Pipeline: its transformers, then the estimator's score
            for _, step in steps[:-1]:
                if step is not None and step != "passthrough":
                    X = step.transform(X)
            estimator = steps[-1][1]
        values = []
        for data in as_experiments(X, "X"):
            table = estimator.score_table(data, horizon=self.horizon)
            values.append(np.asarray(table[self.metric], dtype=np.float64))
        value = float(np.mean(np.concatenate(values)))
        return self.sign * value if np.isfinite(value) else -np.inf

    def __repr__(self) -> str:
        return f"make_scorer({self.metric!r}, horizon={self.horizon!r})"


def make_scorer(metric: str = "rmse_db", horizon: int | None = None) -> Any:
    """A scikit-learn scorer of ``metric`` in simulation (``horizon=None``) or k-step prediction.

    The value is the mean over the test experiments and outputs, negated for
    errors (``rmse``, ``rmse_db``, ``rmse_db_abs``) so that greater is better;
    a diverged prediction scores ``-inf``.

    Parameters
    ----------
    metric : str, default "rmse_db"
        A name in :data:`sysid.metrics.METRICS` (``rmse_db``: relative RMSE, dB, seed
        Eq. 17; ``correlation``: seed Eq. 18).
    horizon : int, optional
        Prediction horizon, samples; None (default) scores the simulation.

    Returns
    -------
    callable
        A scorer ``scorer(estimator, X, y=None) -> float`` for scikit-learn's
        ``scoring=``; ``X`` is a list of IOData experiments.

    Raises
    ------
    ValueError
        An unknown metric or an invalid horizon.
    """
    if metric not in metrics.METRICS:
        raise ValueError(f"unknown metric {metric!r}; valid: {list(metrics.METRICS)}")
    return _Scorer(metric, _check_horizon(horizon))


class Detrend:
    """Remove each experiment's mean (``"constant"``) or line (``"linear"``), as MATLAB ``detrend``.

    A scikit-learn transformer of a list of IOData experiments (stateless:
    ``fit`` learns nothing), for a ``Pipeline`` in front of an estimator.

    Parameters
    ----------
    kind : {"constant", "linear"}, default "constant"
        Remove each channel's mean, or its least-squares straight line (checked by
        :meth:`fit`).
    """

    def __init__(self, kind: str = "constant") -> None:
        self.kind = kind

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The hyperparameters (scikit-learn).

        Parameters
        ----------
        deep : bool, default True
            Not used (Detrend holds no estimators), present for scikit-learn's API.

        Returns
        -------
        dict
            ``{"kind": kind}``.
        """
        return {"kind": self.kind}

    def set_params(self, **params: Any) -> Detrend:
        """Set ``kind`` (scikit-learn); other names raise ``TypeError``.

        Parameters
        ----------
        **params
            ``kind``, the only hyperparameter.

        Returns
        -------
        Detrend
            This transformer.

        Raises
        ------
        TypeError
            A name other than ``kind``.
        """
        unknown = sorted(set(params) - {"kind"})
        if unknown:
            raise TypeError(f"Detrend has no parameters {unknown}; valid parameters: ['kind']")
        self.kind = params.get("kind", self.kind)
        return self

    def fit(self, X: Any, y: Any = None) -> Detrend:
        """Check the data; nothing is learned.

        Parameters
        ----------
        X : IOData or sequence of IOData
            The experiments.
        y : None
            Not used, present for scikit-learn's API.

        Returns
        -------
        Detrend
            This transformer.

        Raises
        ------
        ValueError
            ``kind`` neither ``"constant"`` nor ``"linear"``.
        """
        as_experiments(X, "X")
        if self.kind not in ("constant", "linear"):
            raise ValueError(f"Detrend(kind={self.kind!r}): kind must be 'constant' or 'linear'")
        return self

    def transform(self, X: Any) -> IOData | list[IOData]:
        """Each experiment detrended (:meth:`sysid.data.IOData.detrend`): one IOData for one,
        a list for a list (so that a ``Pipeline``'s ``predict`` gets what its estimator takes).

        Parameters
        ----------
        X : IOData or sequence of IOData
            The experiments.

        Returns
        -------
        IOData or list of IOData
            The detrended experiments, in the form ``X`` was given.
        """
        if isinstance(X, IOData):
            return X.detrend(self.kind)
        return [data.detrend(self.kind) for data in as_experiments(X, "X")]

    def fit_transform(self, X: Any, y: Any = None) -> IOData | list[IOData]:
        """``fit(X).transform(X)``.

        Parameters
        ----------
        X : IOData or sequence of IOData
            The experiments.
        y : None
            Not used, present for scikit-learn's API.

        Returns
        -------
        IOData or list of IOData
            The detrended experiments, in the form ``X`` was given.
        """
        return self.fit(X).transform(X)

    def __repr__(self) -> str:
        return f"Detrend(kind={self.kind!r})"


def simulation_loss_db(model: Any, data: Sequence[IOData]) -> float:
    """Simulation error of a fitted ``model`` on ``data``: 10·log10(Σe²/Σy²) over every output, dB.

    The sums run over every experiment and output after the model's initial
    window (:func:`relative_error_db`). +inf for a simulation that is not
    finite (an unstable model) or data too short for the initial window.

    Parameters
    ----------
    model : Estimator
        A fitted estimator (its ``n_initial_`` and ``predict`` are used).
    data : sequence of IOData
        Validation experiments.

    Returns
    -------
    float
        The relative simulation error, dB.
    """
    k0 = model.n_initial_
    if any(e.n_samples <= k0 + 1 for e in data):
        return np.inf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return relative_error_db((np.asarray(e.y[k0:]), model.predict(e)[k0:]) for e in data)


def relative_error_db(pairs: Iterable[tuple[np.ndarray, np.ndarray]]) -> float:
    """``10·log10(Σ|y - ŷ|² / Σ|y|²)`` over the pairs ``(y, ŷ)``, dB.

    +inf when an error is not finite (a diverged simulation) or Σ|y|² is 0;
    the pairs after a diverged one are not read.

    Parameters
    ----------
    pairs : iterable of (ndarray, ndarray)
        Measured and predicted outputs ``(y, ŷ)`` of equal shape.

    Returns
    -------
    float
        The relative error over all pairs, dB (at least -3000 dB).
    """
    num = den = 0.0
    with np.errstate(all="ignore"):
        for y, yhat in pairs:
            err = np.asarray(y) - np.asarray(yhat)
            if not np.all(np.isfinite(err)):
                return np.inf
            num += float(np.sum(err**2))
            den += float(np.sum(np.asarray(y) ** 2))
    if den <= 0:
        return np.inf
    return float(10 * np.log10(max(num / den, 1e-300)))
