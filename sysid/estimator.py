"""The Estimator contract every identification method in the toolkit follows.

Modelled on scikit-learn's ``BaseEstimator``:

* ``__init__`` only stores hyperparameters, under their own names; it does no
  validation and touches no data. :meth:`Estimator.get_params`,
  :meth:`Estimator.set_params` and :func:`clone` work from the signature.
* ``fit(data)`` takes one :class:`~sysid.data.IOData` or a sequence of them
  (several experiments) and returns ``self``. Everything learned is stored in
  attributes whose names end in ``_``.
* ``predict(data, horizon=None)`` returns an ``(N, ny)`` array:

  - ``horizon=None``: free-run **simulation** from the inputs. Measured outputs
    are read only in the initial window (the first ``n_initial_`` samples), as
    MATLAB ``compare`` does by default; the returned rows there are those
    measured values.
  - ``horizon=1``: **one-step-ahead** prediction, using measured past outputs.
  - ``horizon=k``: **k-step-ahead** prediction ``ŷ(t | t-k)``.

* ``score_table(data, horizon=None)`` tabulates :mod:`sysid.metrics` per output
  over the samples after the initial window, and says which mode it scored;
  ``score(data)`` is one number, the mean fit % of its free-run simulation
  (scikit-learn's convention: higher is better).
* ``__sysid_tags__()`` says what the estimator is (:mod:`sysid.tags`) and
  ``artifacts()`` hands a study the arrays its report draws
  (:mod:`sysid.artifacts`).

Subclasses implement ``_fit(experiments)`` and ``_predict(data, horizon)`` and,
where hyperparameters can be checked without data, ``_validate_params()``.
:func:`sysid.testing.check_estimator` verifies an implementation.
"""

from __future__ import annotations

import copy
import inspect
import itertools
import sys
import warnings
from collections.abc import Sequence
from typing import TYPE_CHECKING, Any, ClassVar, TypeVar

import numpy as np
from numpy.typing import ArrayLike

from sysid import artifacts as art
from sysid import exceptions, metrics
from sysid.data import IOData, _as_channels, as_experiments
from sysid.exceptions import IdentifiabilityWarning, UnstableModelWarning
from sysid.excitation import ExcitationReport, excitation
from sysid.tags import EstimatorTags
from sysid.trend import level_warnings

if TYPE_CHECKING:
    import pandas as pd

    from sysid.models.base import ControlSystems, LinearModel

if sys.version_info >= (3, 11):
    from typing import Self
else:  # pragma: no cover - Python 3.10
    from typing_extensions import Self

__all__ = ["Estimator", "clone", "horizon_label", "score_table"]


def _two_d(name: str, X: object) -> np.ndarray:
    """An array argument of the scikit-learn interface: 2-D (N, columns), as scikit-learn asks."""
    if not type(X).__module__.startswith("scipy.sparse") and np.asarray(X).ndim == 1:
        raise ValueError(
            f"{name}: Expected 2D array, got 1D array instead. Reshape your data either using "
            "array.reshape(-1, 1) if it holds a single channel or array.reshape(1, -1) if it "
            "holds a single sample"
        )
    return _as_channels(name, X)  # type: ignore[arg-type]  # checked there


#: How close (relative to the outputs' peak) X's last columns must be to y to be the record's
#: outputs: a record converted to float32 still is one.
RECORD_TOLERANCE = 1e-6
#: Closer than this (of the peak), but not to :data:`RECORD_TOLERANCE`: the outputs rounded.
ROUNDED_RECORD = 1e-2
#: Rows from which columns that are y changed are told apart from inputs (fewer always fit).
MIN_RECORD_CHECK = 10


def _same_outputs(tail: np.ndarray, y: np.ndarray) -> bool:
    """Whether ``tail`` holds the outputs ``y`` (to :data:`RECORD_TOLERANCE` of their peak)."""
    scale = max(float(np.max(np.abs(y))), np.finfo(float).tiny)
    return bool(np.allclose(tail, y, rtol=RECORD_TOLERANCE, atol=RECORD_TOLERANCE * scale))


def _inputs_of_record(X: np.ndarray, y: np.ndarray, where: str) -> np.ndarray:
    """The inputs of ``X``: all of it, or its first columns when its last ones are ``y``.

    ``fit(np.column_stack([u, y]), y)`` passes the record (inputs then
    outputs), as :meth:`Estimator.predict` on arrays takes it; the outputs'
    columns are recognised by being equal to ``y`` (to :data:`RECORD_TOLERANCE`).
    Columns that are ``y`` transformed — scaled, shifted: a transformer in a
    pipeline changed the record — are refused rather than read as inputs.
    """
    ny = y.shape[1]
    if X.shape[1] <= ny or X.shape[0] != y.shape[0]:
        return X
    tail = X[:, -ny:]
    if _same_outputs(tail, y):
        return X[:, :-ny]
    if X.shape[0] >= MIN_RECORD_CHECK:  # two or three points are always affine images
        why = _outputs_changed(tail, y)
        if why:
            raise ValueError(
                f"{where}: X's last {ny} columns are the outputs y {why}: a record whose "
                "outputs were changed would be read as inputs. Pass the record's outputs as "
                "measured, in float32 or better, in y's order (transform the inputs only, e.g. "
                "with a ColumnTransformer), or an IOData, which names inputs and outputs"
            )
    return X


def _outputs_changed(tail: np.ndarray, y: np.ndarray) -> str:
    """How ``tail`` is ``y`` changed — rounded, reordered, scaled — or '' when it is not y."""
    ny = y.shape[1]
    scale = max(float(np.max(np.abs(y))), np.finfo(float).tiny)
    if np.allclose(tail, y, rtol=0.0, atol=ROUNDED_RECORD * scale):
        return f"rounded (equal to {ROUNDED_RECORD:g} of their peak, not {RECORD_TOLERANCE:g})"
    if ny > 1 and any(_same_outputs(tail, y[:, list(order)])
                      for order in itertools.permutations(range(ny))):  # fmt: skip
        return "in another order"
    for j in range(ny):
        a, b = tail[:, j] - tail[:, j].mean(), y[:, j] - y[:, j].mean()
        norm = float(np.linalg.norm(a) * np.linalg.norm(b))
        if norm > 0 and abs(float(a @ b)) / norm > 1 - 1e-9:
            return (f"transformed (column {tail.shape[1] - ny + j} of them is an affine image of "
                    f"output {j}: scaled, a transformer in a pipeline?)")  # fmt: skip
    return ""


def horizon_label(horizon: int | None) -> str:
    """The prediction mode a horizon means: ``simulation``, ``one-step`` or ``k-step``."""
    if horizon is None:
        return "simulation"
    if horizon == 1:
        return "one-step"
    return f"{horizon}-step"


def _check_horizon(horizon: object) -> int | None:
    if horizon is None:
        return None
    if isinstance(horizon, bool) or not isinstance(horizon, (int, np.integer)):
        raise TypeError(f"horizon must be None (simulation) or an integer >= 1; got {horizon!r}")
    if horizon < 1:
        raise ValueError(f"horizon must be None (simulation) or an integer >= 1; got {horizon}")
    return int(horizon)


class Estimator:
    """Base class of all estimators (see the module docstring for the contract).

    Attributes
    ----------
    uses_measured_outputs : bool (class attribute)
        True when one-step prediction feeds back measured past outputs (ARX,
        RLS, Kalman). An output-error model (an LSTM without autoregressive
        inputs, an FIR model) sets it False: its one-step prediction *is* its
        simulation, and :func:`~sysid.testing.check_estimator` checks exactly that.
        The default tags (:meth:`__sysid_tags__`) read it.
    """

    uses_measured_outputs: ClassVar[bool] = True
    #: True when fitting or predicting runs compiled (numba) kernels: :meth:`warm_up` compiles
    #: them ahead of a timed fit, so that no reported fit time includes compilation.
    compiled_kernels: ClassVar[bool] = False

    # learned by every fit (declared here for type checkers; set by :meth:`fit`)
    n_inputs_: int
    n_outputs_: int
    input_names_: tuple[str, ...]
    output_names_: tuple[str, ...]
    dt_: float
    excitation_: ExcitationReport

    # ------------------------------------------------------------------ tags
    def __sysid_tags__(self) -> EstimatorTags:
        """What this estimator is (:class:`~sysid.tags.EstimatorTags`); extend in subclasses."""
        return EstimatorTags(uses_measured_outputs=bool(self.uses_measured_outputs))

    @classmethod
    def _conformance_params(cls) -> list[dict[str, Any]]:
        """Hyperparameters for quick fits in the conformance suite (one instance per dict).

        Override when the defaults are slow to fit (a neural network's epochs)
        or when another configuration takes a different code path.
        """
        return [{}]

    #: scikit-learn's checks that do not apply to this estimator (reasons:
    #: :data:`sysid.testing.sklearn.REASONS`); every other check passes.
    sklearn_not_applicable: ClassVar[tuple[str, ...]] = (
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
    )

    @classmethod
    def _sklearn_check_params(cls) -> dict[str, Any]:
        """Hyperparameters for scikit-learn's checks, whose records are 1 to 40 samples long.

        Override with the smallest structure of the estimator (as scikit-learn sets
        its own estimators' parameters for these checks); :mod:`sysid.testing.sklearn`.
        """
        return {}

    @classmethod
    def warm_up(cls, n_inputs: int = 2, n_outputs: int = 2) -> float:
        """Compile the kernels a fit and a prediction run; return the seconds it took.

            For a class with ``compiled_kernels`` it fits an instance with the
            default hyperparameters to 400 samples of seeded noise and predicts
            (simulation and one step): numba compiles on first call (or loads its
            on-disk cache), so a study calls this once per process before it times
            the first fit, and reports the compilation apart. Other classes: 0.0.

        Parameters
        ----------
        n_inputs, n_outputs : int
            The channels of the seeded noise the kernels are compiled on.

        Returns
        -------
        float
            The seconds the compilation (or the cache's load) took; 0.0 without kernels.
        """
        if not cls.compiled_kernels:
            return 0.0
        import time

        start = time.perf_counter()
        rng = np.random.default_rng(0)
        u = rng.standard_normal((400, n_inputs))
        y = np.cumsum(u, axis=0)[:, :1] * 0.01 + 0.1 * rng.standard_normal((400, n_outputs))
        data = IOData(u=u, y=y, dt=0.01)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            est = cls().fit(data)
            est.predict(data, horizon=None)
            est.predict(data, horizon=1)
        return time.perf_counter() - start

    def kernel_classes(self) -> list[type[Estimator]]:
        """The estimator classes whose kernels a fit of this instance runs (for :meth:`warm_up`).

            Itself by default; a wrapper (an order search) adds the estimator it fits.

        Returns
        -------
        list of type
            The classes to :meth:`warm_up`.
        """
        return [type(self)]

    # ------------------------------------------------------------ parameters
    @classmethod
    def _get_param_names(cls) -> list[str]:
        init = cls.__init__
        if init is object.__init__:
            return []
        sig = inspect.signature(init)
        names = []
        for p in sig.parameters.values():
            if p.name == "self":
                continue
            if p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD):
                raise TypeError(
                    f"{cls.__name__}.__init__ must name every hyperparameter; "
                    "*args/**kwargs are not allowed"
                )
            names.append(p.name)
        return sorted(names)

    def get_params(self, deep: bool = True) -> dict[str, Any]:
        """The hyperparameters, as passed to ``__init__``.

            With ``deep=True`` (scikit-learn's default) a hyperparameter that is an
            estimator itself also contributes its own as ``name__param``.

        Parameters
        ----------
        deep : bool, default True
            Also the hyperparameters of hyperparameters that are estimators.

        Returns
        -------
        dict
            Name to value.
        """
        out = {name: getattr(self, name) for name in self._get_param_names()}
        if deep:
            for name, value in list(out.items()):
                if hasattr(value, "get_params") and not isinstance(value, type):
                    out.update({f"{name}__{k}": v for k, v in value.get_params(deep=True).items()})
        return out

    def set_params(self, **params: Any) -> Self:
        """Change hyperparameters (``name__param`` reaches a nested estimator's).

            Unknown names raise ``TypeError`` listing the valid ones.

        Parameters
        ----------
        **params
            New values by name (``name__param`` for a nested estimator's).

        Returns
        -------
        Estimator
            self.

        Raises
        ------
        TypeError
            A name that is not a hyperparameter.
        """
        valid = self._get_param_names()
        nested: dict[str, dict[str, Any]] = {}
        own: dict[str, Any] = {}
        for key, value in params.items():
            head, sep, rest = key.partition("__")
            if sep:
                nested.setdefault(head, {})[rest] = value
            else:
                own[key] = value
        unknown = sorted(set(own) - set(valid)) + sorted(
            f"{h}__..."
            for h in nested
            if h not in valid or not hasattr(getattr(self, h), "set_params")
        )
        if unknown:
            raise TypeError(
                f"{type(self).__name__} has no parameters {unknown}; valid parameters: {valid}"
            )
        for key, value in own.items():
            setattr(self, key, value)
        for head, sub in nested.items():
            getattr(self, head).set_params(**sub)
        return self

    def __sklearn_tags__(self) -> Any:
        """scikit-learn's tags (for ``GridSearchCV``, ``clone``): a regressor of IOData."""
        from sklearn.utils import RegressorTags, Tags, TargetTags  # optional dependency

        return Tags(
            estimator_type="regressor",
            # outputs (N, ny), one or several: a model of every output at once
            target_tags=TargetTags(required=False, multi_output=True, single_output=True),
            regressor_tags=RegressorTags(),
        )

    def _validate_params(self) -> None:
        """Check hyperparameters that can be checked without data (override)."""

    def __repr__(self) -> str:
        params = self.get_params(deep=False)
        defaults = {
            p.name: p.default
            for p in inspect.signature(type(self).__init__).parameters.values()
            if p.default is not inspect.Parameter.empty
        }
        shown = []
        for k, v in params.items():
            d = defaults.get(k, inspect.Parameter.empty)
            try:
                same = bool(np.all(v == d)) if d is not inspect.Parameter.empty else False
            except (ValueError, TypeError):
                same = False
            if not same:
                shown.append(f"{k}={v!r}")
        return f"{type(self).__name__}({', '.join(shown)})"

    # -------------------------------------------------------------- fitting
    def fit(self, data: IOData | Sequence[IOData] | ArrayLike, y: ArrayLike | None = None) -> Self:
        """Identify the model from one experiment or a sequence of experiments; return self.

            ``data`` is an :class:`~sysid.data.IOData` (or a sequence of them),
            which carries its outputs: ``y`` must then be None (scikit-learn's
            model selection passes ``y=None``). Or, as scikit-learn's ``fit(X, y)``:
            ``data`` the inputs (N, nu) and ``y`` the outputs (N, ny) of one
            experiment, as arrays, sampled at dt = 1 (time in samples); then
            scikit-learn's own scorers (``scoring="r2"``, ...) compare
            :meth:`predict` of the inputs with the outputs.

        Parameters
        ----------
        data : IOData, sequence of IOData, or array_like (N, nu) or (N, nu + ny)
            The experiments; or, with ``y``, one record's inputs (or the record
            ``np.column_stack([u, y])``, recognised by its last columns equal to ``y``).
        y : array_like (N, ny), optional
            The outputs, with array inputs only.

        Returns
        -------
        Estimator
            self, fitted.
        """
        self._y_was_1d = False  # an array fit of a 1-D y says otherwise
        experiments = self._experiments(data, y, f"{type(self).__name__}.fit", dt=1.0)
        self._validate_params()
        level_warnings(experiments, type(self).__name__)
        first = experiments[0]
        self._fit(experiments)
        self.n_inputs_ = first.n_inputs
        self.n_outputs_ = first.n_outputs
        self.input_names_ = first.input_names
        self.output_names_ = first.output_names
        self.dt_ = first.dt
        self._diagnose(experiments)
        return self

    def _experiments(
        self,
        data: Any,
        y: Any,
        where: str,
        dt: float,
        names: tuple[Sequence[str], Sequence[str]] | None = None,
    ) -> list[IOData]:
        """The experiments of ``data``: IOData, a sequence of them, or inputs with their outputs
        ``y`` (one experiment at ``dt``, its channels named ``names`` if given)."""
        if isinstance(data, IOData) or (
            isinstance(data, Sequence) and not isinstance(data, (str, bytes))
            and len(data) > 0 and all(isinstance(d, IOData) for d in data)
        ):  # fmt: skip
            if y is not None:
                raise TypeError(
                    f"{where}(data, y): the outputs are in the IOData; y must be None"
                    + (" (the horizon is a keyword: score(data, horizon=1))"
                       if where.endswith(".score") else "")
                )  # fmt: skip
            return as_experiments(data)
        if y is None:
            raise TypeError(
                f"{where}: data must be an IOData, a sequence of IOData, or the inputs (N, nu) "
                f"with their outputs y (N, ny); got {type(data).__name__} and no y"
            )
        u, out = _two_d(f"{where}: the inputs", data), _as_channels(f"{where}: y", y)
        if where.endswith(".fit") or "n_outputs_" not in vars(self):
            self.n_features_in_ = int(u.shape[1])
            self._y_was_1d = np.asarray(y).ndim == 1
            u = _inputs_of_record(u, out, where)
        else:
            u = self._inputs_of(u, out, where)
        if names is None:
            return [IOData(u=u, y=out, dt=dt)]
        return [IOData(u=u, y=out, dt=dt, input_names=names[0], output_names=names[1])]

    def _inputs_of(self, X: np.ndarray, y: np.ndarray, where: str) -> np.ndarray:
        """The inputs of an array ``X`` scored against ``y`` by a fitted estimator.

        ``nu`` columns are the inputs; ``nu + ny`` the record, whose outputs must be ``y``.
        """
        nu, ny = self.n_inputs_, self.n_outputs_
        if X.shape[1] == nu + ny and X.shape[0] == y.shape[0]:
            if not _same_outputs(X[:, nu:], y):
                raise ValueError(
                    f"{where}: X has {nu + ny} columns, the record of {nu} inputs and {ny} "
                    "outputs, but its last columns are not the outputs y scored against"
                )
            return X[:, :nu]
        if X.shape[1] != nu:
            self._array_record(X, None, where)  # the columns' error
        return X

    def _input_memory(self) -> int:
        """How many samples of each input the fitted model's output depends on (override)."""
        memory = getattr(getattr(self, "model_", None), "input_memory", None)
        return int(memory) if memory is not None else max(1, self._initial_window())

    def _diagnose(self, experiments: list[IOData]) -> None:
        """After a fit: what the training inputs can identify (:mod:`sysid.excitation`).

        Keeps the report as ``excitation_`` and warns with an
        :class:`~sysid.exceptions.IdentifiabilityWarning` when the inputs
        cannot separate the model's transfer paths. Subclasses extend it
        (stability of an LTI model).
        """
        self.excitation_ = excitation(experiments, self._input_memory())
        if not self.excitation_.identifiable:
            warnings.warn(
                f"{type(self).__name__}: " + "; ".join(self.excitation_.problems()),
                IdentifiabilityWarning,
                stacklevel=3,
            )
        model = self._linear_model()
        if model is not None:
            from sysid.models.stability import diagnose

            self.stability_ = diagnose(type(self).__name__, model, experiments)
            self.out_of_band_poles_ = self.stability_.out_of_band

    def _fit(self, experiments: list[IOData]) -> None:
        raise NotImplementedError

    def _check_fitted(self) -> None:
        if "n_outputs_" not in vars(self):
            raise exceptions.NotFittedError(
                f"this {type(self).__name__} is not fitted yet; "
                "call fit(data) before predict or score"
            )

    @property
    def n_initial_(self) -> int:
        """Length of the initial window: samples whose measured outputs a simulation may read."""
        self._check_fitted()
        return self._initial_window()

    def _initial_window(self) -> int:
        model = getattr(self, "model_", None)
        return int(getattr(model, "n_initial", 0))

    # ----------------------------------------------------------- prediction
    def _check_data(self, data: object, where: str) -> IOData:
        """Channels, dt and length of data to predict from."""
        data = self._check_channels(data, where)
        if data.n_samples <= self.n_initial_:
            raise ValueError(
                f"{where}: data have {data.n_samples} samples, not more than the initial window of "
                f"{self.n_initial_}"
            )
        return data

    def _check_channels(self, data: object, where: str) -> IOData:
        """An IOData with the fitted model's channel counts and dt."""
        if not isinstance(data, IOData):
            raise TypeError(f"{where} takes one IOData; got {type(data).__name__}")
        if data.n_inputs != self.n_inputs_ or data.n_outputs != self.n_outputs_:
            raise ValueError(
                f"{where}: data have {data.n_inputs} inputs and {data.n_outputs} outputs but the "
                f"model was fitted on {self.n_inputs_} inputs and {self.n_outputs_} outputs"
            )
        for role, names, fitted in (
            ("inputs", data.input_names, self.input_names_),
            ("outputs", data.output_names, self.output_names_),
        ):
            if tuple(names) != tuple(fitted) and sorted(names) == sorted(fitted):
                raise ValueError(
                    f"{where}: data have {role} {tuple(names)} but the model was fitted on "
                    f"{tuple(fitted)}: the same channels in another order; reorder the columns"
                )
        if data.dt != self.dt_:
            raise ValueError(
                f"{where}: data have dt = {data.dt} s but the model was identified at "
                f"dt = {self.dt_} s; "
                "resample the data first"
            )
        return data

    def predict(self, data: IOData | ArrayLike, horizon: int | None = None) -> np.ndarray:
        """Predict the outputs of ``data``: simulation (None), one-step (1) or k-step (k).

        Parameters
        ----------
        data : IOData or array_like
            The record to predict. As an array (scikit-learn's ``predict(X)``):
            the record ``np.column_stack([u, y])`` (N, nu + ny), read exactly
            as the IOData of the same samples — the measured outputs set the
            state in the initial window, and a horizon reads them — or the
            inputs (N, nu) alone: then there is no past to start from, the
            outputs are simulated from rest (the initial window's outputs
            taken as zero) with an :class:`~sysid.exceptions.InitialConditionWarning`,
            and a prediction that needs the measured outputs (a horizon) is refused.
        horizon : int or None
            None: free-run simulation; 1: one step ahead; k: k steps ahead.

        Returns
        -------
        ndarray, shape (N, ny)
            The first ``n_initial_`` rows are the measured outputs of the
            initial window, not predictions; :meth:`score_table` leaves them out.
            Shape (N,) for arrays when the estimator was fitted on a 1-D ``y``
            (scikit-learn's convention).
        """
        self._check_fitted()
        horizon = _check_horizon(horizon)
        where = f"{type(self).__name__}.predict"
        if isinstance(data, Sequence) and any(isinstance(d, IOData) for d in data):
            raise TypeError(
                f"{where} takes one IOData (or the inputs as an array); got a sequence of "
                f"{len(data)}: predict each experiment"
            )
        arrays = not isinstance(data, IOData)
        if arrays:
            data = self._array_record(data, horizon, where)
        data = self._check_data(data, where)
        with np.errstate(over="ignore", invalid="ignore"):
            yhat = np.asarray(self._predict(data, horizon), dtype=np.float64)
        expected = (data.n_samples, data.n_outputs)
        if yhat.shape != expected:
            raise RuntimeError(
                f"{type(self).__name__}._predict returned shape {yhat.shape}; expected {expected}"
            )
        self._check_prediction(yhat, horizon)
        if arrays and vars(self).get("_y_was_1d") and yhat.shape[1] == 1:
            return yhat[:, 0]  # scikit-learn's convention: y fitted 1-D, predicted 1-D
        return yhat

    def _array_record(self, X: object, horizon: int | None, where: str) -> IOData:
        """The record of an array ``X``: the inputs then the outputs, or the inputs alone.

        With the outputs (``nu + ny`` columns, as ``np.column_stack([u, y])``)
        the prediction reads their initial window exactly as from an
        :class:`~sysid.data.IOData`. With the inputs alone (``nu`` columns)
        there is no past to start from: the simulation starts from rest, and
        says so (:class:`~sysid.exceptions.InitialConditionWarning`).
        """
        arr = _two_d(f"{where}: X", X)
        nu, ny = self.n_inputs_, self.n_outputs_
        names: dict[str, Any] = {"dt": self.dt_, "input_names": self.input_names_,
                                 "output_names": self.output_names_}  # fmt: skip
        if arr.shape[1] == nu + ny:
            return IOData(u=arr[:, :nu], y=arr[:, nu:], **names)
        if arr.shape[1] != nu:
            expected = vars(self).get("n_features_in_", nu)
            raise ValueError(
                f"{where}: X has {arr.shape[1]} features, but {type(self).__name__} is expecting "
                f"{expected} features as input: the model has {nu} inputs and {ny} outputs; "
                f"pass the record, the inputs then the outputs ({nu + ny} columns, "
                f"np.column_stack([u, y])), or the inputs alone ({nu} columns)"
            )
        if horizon is not None:
            raise TypeError(
                f"{where}: a {horizon}-step prediction reads the measured outputs: pass the "
                f"record (the inputs then the outputs, {nu + ny} columns) or an IOData"
            )
        warnings.warn(
            f"{where}: X holds the inputs alone, no past of the outputs: simulating from rest "
            f"(zero initial state). Pass the record np.column_stack([u, y]) ({nu + ny} columns) "
            "to start from the measured outputs' initial window, as predict(IOData) and "
            "score(u, y) do",
            exceptions.InitialConditionWarning,
            stacklevel=3,
        )
        return IOData(u=arr, y=np.zeros((len(arr), ny)), **names)

    def _check_prediction(self, yhat: np.ndarray, horizon: int | None) -> None:
        """Warn (once per call) when a prediction is not finite: what was computed is returned.

        Simulating a linear model that is unstable warns of that instead.
        """
        model = self._linear_model()
        if horizon is None and model is not None and model.spectral_radius >= 1.0:
            warnings.warn(
                f"{type(self).__name__}: simulating an unstable model (largest pole |z| = "
                f"{model.spectral_radius:.4g}); the result grows without bound and is returned "
                "as computed",
                UnstableModelWarning,
                stacklevel=3,
            )
            return
        bad = ~np.all(np.isfinite(yhat[self.n_initial_ :]), axis=1)
        if bad.any():
            k = int(np.flatnonzero(bad)[0]) + self.n_initial_
            warnings.warn(
                f"{type(self).__name__}: the {horizon_label(horizon)} is not finite from sample "
                f"{k} on: the model is unstable; score_table() reports +inf dB for it",
                UnstableModelWarning,
                stacklevel=3,
            )

    def _predict(self, data: IOData, horizon: int | None) -> np.ndarray:
        """The fitted model's prediction (``model_.predict``); override without a model."""
        model = getattr(self, "model_", None)
        if model is None:
            raise NotImplementedError(f"{type(self).__name__} sets no model_ and no _predict")
        return np.asarray(model.predict(data, horizon))

    def score(
        self,
        data: IOData | Sequence[IOData] | ArrayLike,
        y: ArrayLike | None = None,
        *,
        horizon: int | None = None,
    ) -> float:
        """One number, higher is better, as every scikit-learn estimator's ``score``.

            The mean **fit %** (NRMSE fit, 100 (1 - |y - ŷ| / |y - ȳ|), MATLAB's
            ``compare``) over the outputs — and the experiments, given several — of
            the free-run simulation (``horizon=None``; ``horizon=1``: one-step
            prediction), after the initial window. ``y`` must be None when
            ``data`` is IOData, whose outputs it holds; with ``data`` the inputs
            as an array (scikit-learn's ``score(X, y)``), ``y`` are the outputs.
            The metrics per output are :meth:`score_table`'s.

        Parameters
        ----------
        data : IOData, sequence of IOData, or array_like
            The data to score (as for :meth:`fit`).
        y : array_like, optional
            The outputs, with array inputs only.
        horizon : int or None
            None: the free-run simulation; k: the k-step prediction.

        Returns
        -------
        float
            The mean fit % (higher is better).
        """
        self._check_fitted()
        names = (self.input_names_, self.output_names_)
        experiments = self._experiments(data, y, f"{type(self).__name__}.score", self.dt_, names)
        fits = [
            self.score_table(e, horizon)["fit_percent"].to_numpy(dtype=float) for e in experiments
        ]
        return float(np.mean(np.concatenate(fits)))

    def score_table(self, data: IOData, horizon: int | None = None) -> pd.DataFrame:
        """Metrics per output channel, after the initial window.

            Returns
            -------
            DataFrame
                One row per output (index ``output``), the columns of
                :data:`sysid.metrics.METRICS` (``rmse_db`` relative to the signal,
                ``rmse_db_abs`` re 1 unit), plus ``mode`` (simulation, one-step,
                k-step), ``n_samples`` scored and a ``note`` (``unstable`` when
                the prediction diverged: it then scores +inf dB and never raises).

        Parameters
        ----------
        data : IOData
            The experiment to score.
        horizon : int or None
            None: the free-run simulation; k: the k-step prediction.
        """
        return score_table(data, self.predict(data, horizon), self.n_initial_, horizon)

    # --------------------------------------------------------- the model
    def _linear_model(self) -> LinearModel | None:
        """``model_`` when it is a fitted linear model (:mod:`sysid.models`), else None."""
        from sysid.models.base import LinearModel

        model = getattr(self, "model_", None)
        return model if isinstance(model, LinearModel) else None

    def _require_linear(self, what: str) -> LinearModel:
        self._check_fitted()
        model = self._linear_model()
        if model is None:
            raise TypeError(
                f"{type(self).__name__}'s model is not linear (no sysid.models model_): it has "
                f"no {what}"
            )
        return model

    @property
    def poles_(self) -> np.ndarray:
        """Poles of the fitted linear model (discrete time: |z| < 1 is stable)."""
        return np.asarray(self._require_linear("poles").poles())

    @property
    def spectral_radius_(self) -> float:
        """The largest pole magnitude |z| of the fitted linear model; stable below 1."""
        poles = self.poles_
        return float(np.max(np.abs(poles))) if poles.size else 0.0

    def frequency_response(self, freqs_hz: ArrayLike) -> np.ndarray:
        """The fitted linear model's ``G(e^{jωdt})`` at ``freqs_hz`` (Hz), shape (len, ny, nu).

        Parameters
        ----------
        freqs_hz : array_like
            Frequencies, Hz.

        Returns
        -------
        ndarray, shape (len(freqs_hz), ny, nu)
            Complex.
        """
        return self._require_linear("frequency response").frequency_response(freqs_hz)

    def to_control(self) -> ControlSystems:
        """The fitted plant G and noise model H as python-control systems of one kind.

        Returns
        -------
        ControlSystems
            ``(plant, noise, noise_covariance)``: two ``control.StateSpace``
            with ``dt`` set (:meth:`sysid.models.LinearModel.to_control`).
        """
        return self._require_linear("python-control system").to_control()

    def _stability_line(self) -> str:
        """The summary's line on the poles (:func:`sysid.models.stability.stability_line`)."""
        from sysid.models.stability import StabilityFinding, stability_line

        model = self._require_linear("poles")
        return stability_line(model, vars(self).get("stability_", StabilityFinding()))

    # ------------------------------------------------------------ artifacts
    def artifacts(self, freqs_hz: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The arrays a study stores with this fitted estimator for its report.

            The keys are those of :mod:`sysid.artifacts`. The default gives the
            frequency response on ``freqs_hz`` when the estimator is tagged
            ``lti_model``, and an iterative fit's iterations (``n_iter_``) with
            its limit (``max_iter``); subclasses add what else they have (a
            parameter trajectory, a loss curve) by extending the parent's dictionary.

        Parameters
        ----------
        freqs_hz : ndarray, optional
            The frequencies (Hz) of the stored frequency response; None: none stored.

        Returns
        -------
        dict of str to ndarray
            The arrays, by :mod:`sysid.artifacts` key.
        """
        self._check_fitted()
        out: dict[str, np.ndarray] = {}
        n_iter = getattr(self, "n_iter_", None)
        if n_iter is not None:
            out[art.ITERATIONS] = np.atleast_1d(np.asarray(n_iter, dtype=np.int64))
            limit = getattr(self, "max_iter", None)
            if isinstance(limit, (int, np.integer)) and not isinstance(limit, bool):
                out[art.ITERATION_LIMIT] = np.array([int(limit)], dtype=np.int64)
        if freqs_hz is not None and self.__sysid_tags__().lti_model:
            response = getattr(self, "frequency_response", None)
            if response is None:
                raise TypeError(
                    f"{type(self).__name__} is tagged lti_model but has no "
                    "frequency_response(freqs_hz) method"
                )
            out.update(art.frequency_response(freqs_hz, response(freqs_hz)))
        return out


#: What a metric is for a prediction that is not finite (an unstable model).
DIVERGED = {
    "rmse": np.inf,
    "rmse_db": np.inf,
    "rmse_db_abs": np.inf,
    "correlation": np.nan,
    "spectral_correlation": np.nan,
    "fit_percent": -np.inf,
}
#: A finite prediction this many times larger than the signal is noted as diverged.
DIVERGED_RATIO = 1e6


def score_table(data: IOData, yhat: np.ndarray, k0: int, horizon: int | None) -> pd.DataFrame:
    """The metrics table of :meth:`Estimator.score_table` for predictions ``yhat`` of ``data``.

    Samples before ``k0`` (the initial window) are left out. Also used for
    reference predictions that come from no estimator (a known true model).
    It never raises on a prediction that is not finite: that output scores
    +inf dB, a NaN correlation and -inf fit, and its ``note`` says
    ``unstable``; a finite prediction that grew beyond a million times the
    signal is scored as it is and noted too.
    """
    import pandas as pd  # here: slow to import, and only scoring needs it

    label = horizon_label(_check_horizon(horizon))
    y, yh = data.y[k0:], np.asarray(yhat, dtype=np.float64)[k0:]
    finite = np.all(np.isfinite(yh), axis=0)
    table = {name: np.full(y.shape[1], DIVERGED.get(name, np.nan)) for name in metrics.METRICS}
    if finite.any():
        cols = np.flatnonzero(finite)
        for name, fn in metrics.METRICS.items():
            table[name][cols] = fn(y[:, cols], yh[:, cols])
    notes = []
    for i in range(y.shape[1]):
        if not finite[i]:
            first = int(np.flatnonzero(~np.isfinite(yh[:, i]))[0]) + k0
            notes.append(f"{label} diverged (non-finite from sample {first}): unstable")
        elif np.max(np.abs(yh[:, i])) > DIVERGED_RATIO * max(np.max(np.abs(y[:, i])), 1e-300):
            # how far it grew is round-off of the growth: the note gives the bound it passed
            notes.append(f"{label} diverged (|ŷ| above {DIVERGED_RATIO:.0e} |y|): unstable")
        else:
            notes.append("")
    df = pd.DataFrame(table, index=pd.Index(list(data.output_names), name="output"))
    df.insert(0, "mode", label)
    df["n_samples"] = y.shape[0]
    df["note"] = notes
    return df


EstimatorT = TypeVar("EstimatorT", bound=Estimator)


def clone(estimator: EstimatorT) -> EstimatorT:
    """An unfitted copy of ``estimator`` with deep copies of its hyperparameters.

    Parameters
    ----------
    estimator : Estimator
        The estimator to copy.

    Returns
    -------
    Estimator
        The same class with the same hyperparameters, not fitted.
    """
    if not isinstance(estimator, Estimator):
        raise TypeError(f"clone() takes an Estimator; got {type(estimator).__name__}")
    params = {k: copy.deepcopy(v) for k, v in estimator.get_params(deep=False).items()}
    return type(estimator)(**params)
