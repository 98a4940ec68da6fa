"""State-space prediction-error identification (MATLAB's ``ssest``).

The innovations form ``x(t+1) = A x + B u + K e``, ``y = C x + D u + e``
(:mod:`estimators.statespace`) is fitted by the prediction-error method:
every entry of A, B, C, K (and D with ``feedthrough``) and the initial state
of each experiment is a parameter, and the criterion

.. math::

    V(\\theta) = \\tfrac12 \\sum_t \\varepsilon(t)^T \\Lambda^{-1} \\varepsilon(t), \\qquad
    \\varepsilon(t) = y(t) - \\hat y(t \\mid t-1, \\theta)

is minimised by Levenberg-Marquardt with its exact gradient
(:mod:`estimators.ss_pem`), starting from the subspace estimate
(:class:`~estimators.n4sid.N4SID`, of the same order). Λ is the innovations
covariance, re-estimated once (when it moved by more than 10 %) and the
criterion minimised again — an approximation of the minimum of
``det Σ ε εᵀ``, the Gaussian maximum-likelihood criterion (Ljung, *System
Identification*, 2nd ed., Sec. 7.3). The subspace estimate is consistent
but not efficient; the minimum of the prediction-error criterion is
asymptotically efficient for Gaussian innovations. The search stops at that
minimum (Gauss-Newton gain below ``tol``, or round-off) or, on noisy data
where the last stretch is a slow crawl along weakly determined directions,
when two steps in a row gain less than one unit of −2 log-likelihood — then
the estimate is near, not at, the minimum, and a
:class:`~sysid.exceptions.ConvergenceWarning` says so. The parameter
covariance is kept (``parameter_covariance_``) and gives the uncertainty of
the frequency response (:meth:`SSEST.frequency_response_std`).

With ``noise_model=False`` K = 0 and the criterion is the simulation error: a
state-space output-error model.

Example
-------
>>> from estimators import SSEST
>>> model = SSEST(order=10).fit(train)                 # doctest: +SKIP
>>> print(model.summary())                             # doctest: +SKIP
>>> model.frequency_response_std([1.0, 5.0])           # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any

import numpy as np
from threadpoolctl import threadpool_limits

from estimators import ss_pem
from estimators.n4sid import N4SID
from estimators.statespace import InnovationsFitMixin, state_space_tags
from sysid.data import IOData
from sysid.estimator import Estimator
from sysid.exceptions import ConvergenceWarning
from sysid.tags import EstimatorTags

__all__ = ["INITIAL_CONDITIONS", "SSEST"]

#: How the initial state of each experiment enters the criterion.
INITIAL_CONDITIONS = ("estimate", "zero", "backcast")

_INITIAL_TEXT = {
    "estimate": "estimated",
    "zero": "zero",
    "backcast": "backcast (least squares at every iterate, held fixed in each step)",
}


class SSEST(Estimator, InnovationsFitMixin):
    """Innovations-form state-space model fitted by prediction error (module docstring).

    Parameters
    ----------
    order : int, optional
        Number of states. None: the order :class:`~estimators.n4sid.N4SID`
        chooses (by validation, its default), stated in :meth:`summary`.
    horizon : int
        Block rows of the subspace start (:class:`~estimators.n4sid.N4SID`).
    weighting : str
        Weighting of the subspace start (``"cva"``, the default, ``"auto"`` or one of
        :data:`~estimators.n4sid.WEIGHTINGS`).
    max_order : int, optional
        Largest order the start considers when ``order`` is None.
    feedthrough : bool
        Estimate a direct term D (False: D = 0).
    noise_model : bool
        Estimate K (False: K = 0, the simulation-error criterion).
    enforce_stability : bool
        Keep the model stable (the default): the subspace start is stabilised
        as :class:`~estimators.n4sid.N4SID` does it (its ``enforce_stability``),
        and the search refuses every step whose A has a pole on or outside
        the unit circle (:func:`estimators.ss_pem.minimise`, ``stable_model``)
        — with K ≠ 0 the predictor ``A - KC`` can be stable while the
        simulation diverges. A search stopped against that boundary says so
        (``stop_reason_``). False: only the predictor is kept stable.
    initial_condition : {"estimate", "zero", "backcast"}
        ``"estimate"`` (default) fits the initial state of each experiment
        with the model — unbiased on records that do not start at rest;
        ``"zero"`` assumes rest; ``"backcast"`` re-estimates the initial
        states at every iterate but holds them fixed in each step, as
        MATLAB's backcasting does (the same minimum; its stopping test may
        end a little earlier; the covariance accounts for the initial states
        either way).
    tol : float
        Stop when a full Gauss-Newton step would lower the criterion by less
        than this fraction (1e-4: MATLAB's default ``Tolerance`` of 0.01 %), or
        when two steps in a row lowered ``2V`` by less than one
        (:func:`estimators.ss_pem.minimise`).
    max_iter : int
        Largest number of Levenberg-Marquardt iterations per pass.

    Attributes
    ----------
    A_, B_, C_, D_, K_ : ndarray
        The innovations form.
    noise_covariance_ : ndarray (ny, ny)
        Covariance of the innovations at the estimate.
    order_ : int
        Number of states.
    start_ : N4SID
        The subspace model the minimisation started from.
    parameter_covariance_ : ndarray (m, m)
        Covariance of the model's free entries (A, B, C, D, K in the
        ``ss_pem`` layout; the initial states are eliminated), in the
        estimate's coordinates (module docstring of :mod:`estimators.ss_pem`).
    n_free_ : int
        Free entries of A, B, C, K (and D); ``n_identifiable_`` of them are
        determined by the data (the others change coordinates only). The
        initial states are not counted: they are eliminated, the least-squares
        ones at every step (variable projection, :func:`estimators.ss_pem.minimise`).
    n_identifiable_ : int
        Rank of the Jacobian at the estimate.
    n_iter_ : int
        Levenberg-Marquardt iterations, both passes.
    converged_ : bool
        The last pass stopped on its criterion, not on ``max_iter``.
    stop_reason_ : str
        Why the last pass stopped.
    initial_loss_, loss_ : float
        Mean whitened squared prediction error at the start and the estimate.
    initial_states_ : list of ndarray
        The initial state of each training experiment.
    """

    #: scikit-learn's checks that do not apply (:mod:`sysid.testing.sklearn`).
    sklearn_not_applicable = (
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
        "check_regressor_multioutput",
        "check_regressors_no_decision_function",
        "check_estimators_nan_inf",
        "check_n_features_in_after_fitting",
        "check_estimators_dtypes",
        "check_fit2d_1feature",
    )

    @classmethod
    def _sklearn_check_params(cls) -> dict[str, Any]:
        return {"order": 1, "horizon": 2}

    compiled_kernels = True  # numba loops: warmed before a timed fit (Estimator.warm_up)

    def __init__(
        self,
        order: int | None = None,
        horizon: int = 20,
        weighting: str = "cva",
        max_order: int | None = None,
        feedthrough: bool = False,
        noise_model: bool = True,
        enforce_stability: bool = True,
        initial_condition: str = "estimate",
        tol: float = 1e-4,
        max_iter: int = 100,
    ) -> None:
        self.order = order
        self.horizon = horizon
        self.weighting = weighting
        self.max_order = max_order
        self.feedthrough = feedthrough
        self.noise_model = noise_model
        self.enforce_stability = enforce_stability
        self.initial_condition = initial_condition
        self.tol = tol
        self.max_iter = max_iter

    def __sysid_tags__(self) -> EstimatorTags:
        """Linear, an LTI model, fitted by prediction error; order, horizon, max_order."""
        return dataclasses.replace(
            state_space_tags(super().__sysid_tags__()),
            order_params=("order", "horizon", "max_order"),
        )

    @classmethod
    def _conformance_params(cls) -> list[dict[str, Any]]:
        return [{"order": 3, "horizon": 6}, {"order": 2, "horizon": 6, "initial_condition": "zero"}]

    def _validate_params(self) -> None:
        self._start_model()._validate_params()
        if self.initial_condition not in INITIAL_CONDITIONS:
            raise ValueError(
                f"initial_condition must be one of {list(INITIAL_CONDITIONS)}; "
                f"got {self.initial_condition!r}"
            )
        if not isinstance(self.tol, (int, float)) or not math.isfinite(self.tol) or self.tol <= 0:
            raise ValueError(f"tol must be a positive number; got {self.tol!r}")
        if isinstance(self.max_iter, bool) or not isinstance(self.max_iter, (int, np.integer)):
            raise ValueError(f"max_iter must be an integer >= 0; got {self.max_iter!r}")
        if self.max_iter < 0:
            raise ValueError(f"max_iter must be an integer >= 0; got {self.max_iter!r}")

    def _start_model(self) -> N4SID:
        return N4SID(
            order=self.order,
            horizon=self.horizon,
            weighting=self.weighting,
            max_order=self.max_order,
            feedthrough=self.feedthrough,
            noise_model=self.noise_model,
            enforce_stability=self.enforce_stability,
        )

    # ------------------------------------------------------------------ fit
    def _fit(self, experiments: list[IOData]) -> None:
        start = self._start_model()
        start._validate_params()
        start._fit(experiments)
        start.n_inputs_, start.n_outputs_ = experiments[0].n_inputs, experiments[0].n_outputs
        start.input_names_, start.output_names_ = (
            experiments[0].input_names,
            experiments[0].output_names,
        )
        start.dt_ = experiments[0].dt
        n, ny, nu = start.order_, experiments[0].n_outputs, experiments[0].n_inputs
        layout = ss_pem.Parameters(
            n, nu, ny, bool(self.feedthrough), bool(self.noise_model), len(experiments),
            self.initial_condition != "zero",
        )  # fmt: skip
        rows = sum(e.n_samples for e in experiments) * ny
        if rows <= layout.n_parameters:
            raise ValueError(
                f"SSEST(order={n}) has {layout.n_parameters} free entries; the data give only "
                f"{rows} prediction errors: give more data or a lower order"
            )
        data = [(np.asarray(e.y, np.float64), np.asarray(e.u, np.float64)) for e in experiments]
        K0 = start.K_ if self.noise_model else np.zeros((n, ny))
        theta = layout.pack(start.A_, start.B_, start.C_, start.D_, K0, start.initial_states_)
        if not ss_pem.stable(start.A_ - K0 @ start.C_):
            K0 = np.zeros((n, ny))  # the predictor must start stable; K = 0 is when A is
            theta = layout.pack(start.A_, start.B_, start.C_, start.D_, K0, start.initial_states_)
        scale = np.cov(np.vstack([y for y, _ in data]).T).reshape(ny, ny)
        cov = start.noise_covariance_ if self.noise_model else np.diag(start.residual_variance_)
        n_iter = 0
        first_loss = math.nan
        used = cov
        keep_stable = bool(self.enforce_stability) and ss_pem.stable(start.A_)
        with threadpool_limits(1):
            for k in range(2):  # the weighting re-estimated once at the optimum (module docstring)
                if k and not _changed(cov, used, scale):
                    break
                used = cov
                weight = ss_pem.whitening(cov, float(np.trace(scale)) / ny)
                result = ss_pem.minimise(
                    layout, theta, data, weight, tol=float(self.tol), max_iter=int(self.max_iter),
                    project=self.initial_condition != "backcast", stable_model=keep_stable,
                )  # fmt: skip
                first_loss = result.initial_loss if math.isnan(first_loss) else first_loss
                n_iter += result.n_iter
                theta = result.theta
                e, _ = ss_pem.errors_and_jacobian(layout, theta, data, jacobian=False)
                cov = np.atleast_2d(e.reshape(-1, ny).T @ e.reshape(-1, ny)) / (rows / ny)
        A, B, C, D, K, x0 = layout.unpack(theta)
        self.A_, self.B_, self.C_, self.D_, self.K_ = A, B, C, D, K
        self.noise_covariance_ = (cov + cov.T) / 2
        self.order_ = n
        self.start_ = start
        self.parameter_covariance_ = result.covariance
        self.n_free_ = layout.n_model_parameters
        self.n_identifiable_ = result.rank
        self.n_iter_ = n_iter
        self.converged_ = result.converged
        self.stop_reason_ = result.stop_reason
        self.initial_loss_ = float(first_loss)
        self.loss_ = result.loss
        self.initial_states_ = x0
        self._layout = layout
        if not result.converged:
            warnings.warn(
                f"SSEST(order={n}): {result.stop_reason}"
                + ("; raise max_iter" if result.stop_reason.startswith("stopped after") else ""),
                ConvergenceWarning,
                stacklevel=4,
            )
        self._calibrate_window(experiments, x0)

    def _diagnose(self, experiments: list[IOData]) -> None:
        super()._diagnose(experiments)
        self.start_.excitation_ = self.excitation_

    def _initial_window(self) -> int:
        n, ny = self.A_.shape[0], self.C_.shape[0]
        return max(10, 2 * math.ceil(n / ny))

    # -------------------------------------------------------------- results
    def summary(self) -> str:
        """Order and its source, the criterion before and after, convergence, stability.

        Returns
        -------
        str
            The summary, with the innovations variance per output and the excitation.
        """
        self._check_fitted()
        source = (
            "given" if self.order is not None else f"chosen by N4SID: {self.start_.order_note_}"
        )
        lines = [
            "SSEST state-space model (innovations form, prediction-error method)",
            f"  order: {self.order_} ({source})",
            f"  inputs: {list(self.input_names_)}, outputs: {list(self.output_names_)}, "
            f"dt = {self.dt_} s",
            f"  start: N4SID ({self.start_.weighting_}, horizon {self.horizon}); "
            f"feedthrough D: {'estimated' if self.feedthrough else 'zero'}; "
            f"K: {'estimated' if self.noise_model else 'zero (simulation-error criterion)'}; "
            f"initial states: {_INITIAL_TEXT[str(self.initial_condition)]}",
            f"  criterion (mean whitened squared prediction error): {self.initial_loss_:.6g} at "
            f"the start -> {self.loss_:.6g}",
            f"  {self.n_iter_} iterations; {self.stop_reason_}",
            f"  free entries: {self.n_free_}, determined by the data: {self.n_identifiable_} "
            "(the rest change coordinates only)",
            "  innovations variance per output: "
            + ", ".join(f"{v:.4g}" for v in np.diag(self.noise_covariance_)),
            f"  {self._stability_line()}",
            f"  Excitation: {self.excitation_.summary()}.",
        ]
        return "\n".join(lines)


def _changed(new: np.ndarray, old: np.ndarray, scale: np.ndarray) -> bool:
    """The weighting moved by more than 10 % (single outputs: the weighting does not matter)."""
    if new.shape[0] == 1:
        return False
    floor = 1e-12 * max(float(np.trace(scale)), 1e-300)
    return bool(np.linalg.norm(new - old) > 0.1 * (np.linalg.norm(old) + floor))
