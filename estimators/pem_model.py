"""The Estimator side of the prediction-error polynomial models: fit, realise, report.

:class:`PredictionErrorModel` fits one general polynomial model per output
with the engine of :mod:`estimators.pem`, from each of several initial
estimates (:mod:`estimators.pem_init`), keeping the lowest criterion, and
realises the whole multi-output model in innovations form
(:mod:`estimators.statespace`) path by path, as the engine filters: for
output i, one observer-canonical block per input, ``B_ij / (A_i F_ij)`` —
or, when the inputs share one denominator (``denominator="shared"``), one
block ``(Σ_j B_ij u_j) / (A_i F_i)`` driven by all of them — and one for the
noise model less its direct term, ``(C_i - A_i D_i) / (A_i D_i)``, driven by
the innovations (the Kalman gain K). A model without
F (ARMAX) is one block ``A_i D_i y = Σ D_i B_ij u_j + C_i e``, whose
predictor's poles are the roots of C_i even where A_i is unstable. Every
prediction (simulation, one-step, k-step) is that of the state-space base;
a prediction estimates the state at the end of its initial window from the
window's data (:func:`~sysid.models.innovations.window_state`, with the
training states as prior). :class:`~estimators.OE`, :class:`~estimators.ARMAX`
and :class:`~estimators.BJ` say which polynomials are free and where to start.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any, ClassVar

import numpy as np
from threadpoolctl import threadpool_limits

from estimators import pem
from estimators.pem import DENOMINATORS, INITIAL_CONDITIONS, Fit, PolynomialOrders
from estimators.polynomial import check_order_arg
from estimators.regressor import _order_matrix
from estimators.statespace import calibrate_window, state_space_tags
from sysid.data import IOData
from sysid.estimator import Estimator
from sysid.exceptions import ConvergenceWarning, OrderLimitError, RankDeficientWarning
from sysid.models import PolynomialModel
from sysid.tags import EstimatorTags

__all__ = ["PredictionErrorModel", "order_vector", "output_orders"]

#: One output and the inputs of each experiment.
PEMData = list[tuple[np.ndarray, np.ndarray]]

#: Iterations every start gets before the lowest loss among them goes on to convergence.
SCREEN_ITERATIONS = 3


def order_vector(name: str, value: Any, ny: int) -> np.ndarray:
    """An order that is one per output (``na``, ``nc``, ``nd``): an int or ``ny`` ints."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return _order_matrix(name, value, (ny, 1))[:, 0]
    arr = np.asarray(value)
    if arr.ndim == 1:
        arr = arr[:, None]
    return _order_matrix(name, arr, (ny, 1))[:, 0]


def output_orders(
    ny: int, nu: int, *, nb: Any, nk: Any, nf: Any = 0, na: Any = 0, nc: Any = 0, nd: Any = 0,
    denominator: str = "per_input",
) -> list[PolynomialOrders]:  # fmt: skip
    """Each output's :class:`~estimators.pem.PolynomialOrders` from orders given as for MATLAB.

    ``nb``, ``nk``: an int or an (ny, nu) matrix; ``na``, ``nc``, ``nd``: an
    int or ``ny`` ints; ``nf``: an int or an (ny, nu) matrix, or with
    ``denominator="shared"`` (one F per output, shared by its inputs) an int
    or ``ny`` ints. An input with ``nb = 0`` gets no F; an output none of
    whose inputs has a B, no shared F.
    """
    _check_denominator(denominator)
    nb_m = _order_matrix("nb", nb, (ny, nu))
    nk_m = _order_matrix("nk", nk, (ny, nu))
    na_v, nc_v, nd_v = (order_vector(n, v, ny) for n, v in (("na", na), ("nc", nc), ("nd", nd)))
    shared = denominator == "shared"
    nf_rows: list[tuple[int, ...]]
    if shared:
        _check_shared_nf(nf, ny)
        nf_v = order_vector("nf", nf, ny)
        nf_rows = [(int(nf_v[i]) if nb_m[i].any() else 0,) for i in range(ny)]
    else:
        nf_m = _order_matrix("nf", nf, (ny, nu))
        nf_rows = [
            tuple(int(f) if b else 0 for b, f in zip(nb_m[i], nf_m[i], strict=True))
            for i in range(ny)
        ]
    return [
        PolynomialOrders(
            int(na_v[i]),
            tuple(int(v) for v in nb_m[i]),
            int(nc_v[i]),
            int(nd_v[i]),
            nf_rows[i],
            tuple(int(v) for v in nk_m[i]),
            shared,
        )
        for i in range(ny)
    ]


def _check_denominator(denominator: object) -> None:
    if not isinstance(denominator, str) or denominator not in DENOMINATORS:
        raise ValueError(
            f"denominator must be one of {', '.join(map(repr, DENOMINATORS))}; got {denominator!r}"
        )


def _check_shared_nf(nf: Any, ny: int) -> None:
    """A shared denominator's ``nf``: an int or one int per output (``ny`` of them)."""
    if isinstance(nf, (int, np.integer)):
        return
    shape = np.shape(nf)
    if len(shape) != 1 or shape[0] != ny:
        raise ValueError(
            f"nf: with denominator='shared' each output has one F shared by its inputs, so nf "
            f"is an int or one int per output ({ny}); got {np.asarray(nf).tolist()!r}"
        )


class PredictionErrorModel(Estimator):
    """Base of OE, ARMAX and BJ: one general polynomial model per output (module docstring).

    Subclasses set :attr:`structure_name`, implement :meth:`_output_orders`
    (the per-output orders from the hyperparameters) and :meth:`_start` (the
    initial estimate), and list their order hyperparameters in
    :attr:`order_params`. Those with a choice of denominators (OE, BJ) take
    a ``denominator`` hyperparameter (:data:`~estimators.pem.DENOMINATORS`).

    Attributes (after ``fit``)
    --------------------------
    orders_ : list of PolynomialOrders
        Each output's orders.
    polynomials_ : list of Polynomials
        Each output's A, B_j, C, D, F_j (coefficients of q⁰, q⁻¹, …); with
        ``denominator="shared"`` F holds the output's one F.
    parameters_ : list of ndarray
        Each output's θ, in MATLAB's order ``[a, b_1, …, c, d, f_1, …]``
        (``[…, d, f]`` with a shared F).
    parameter_names_ : list of list of str
    covariance_ : list of ndarray
        Asymptotic covariance of each output's θ.
    fits_ : list of :class:`~estimators.pem.Fit`
        Everything the minimisation left, per output: loss, AIC/BIC/FPE,
        iterations, why it stopped, confidence intervals, the start it came from.
    starts_ : list of list of :class:`~estimators.pem.Fit`
        Per output, the minimisation from every initial estimate tried
        (``fits_[i]`` is the one with the lowest loss).
    loss_ : ndarray (ny,)
        Mean squared one-step prediction error per output.
    n_iter_ : list of int
    stop_reason_ : list of str
    A_, B_, C_, D_, K_, noise_covariance_ :
        The innovations-form realisation (:mod:`estimators.statespace`).
    """

    compiled_kernels = True  # numba loops: warmed before a timed fit (Estimator.warm_up)

    structure_name: ClassVar[str] = "general"
    order_params: ClassVar[tuple[str, ...]] = ()
    #: One F per input (MATLAB's form) or one per output shared by its inputs (OE, BJ set it).
    denominator: str = "per_input"
    tol: float
    max_iter: int
    initial_condition: str

    def __sysid_tags__(self) -> EstimatorTags:
        """Linear, an LTI model, fitted on the one-step prediction error; its polynomial orders."""
        crit = "prediction error" if self.uses_measured_outputs else "output error"
        return dataclasses.replace(
            state_space_tags(super().__sysid_tags__()),
            error_criterion=crit,
            order_params=tuple(self.order_params),
        )

    # ------------------------------------------------------------- hooks
    def _output_orders(self, ny: int, nu: int) -> list[PolynomialOrders]:
        raise NotImplementedError

    def _starts(self, orders: PolynomialOrders, data: PEMData) -> list[tuple[str, np.ndarray]]:
        """The named initial estimates to minimise from (at least one)."""
        raise NotImplementedError

    def _validate_params(self) -> None:
        for name in self.order_params:
            check_order_arg(name, getattr(self, name), ndims=(1, 2))
        tol = self.tol
        if isinstance(tol, bool) or not isinstance(tol, (int, float)) or not 0 < tol < 1:
            raise ValueError(f"tol must be a number in (0, 1); got {tol!r}")
        it = self.max_iter
        if isinstance(it, bool) or not isinstance(it, (int, np.integer)) or it < 1:
            raise ValueError(f"max_iter must be an integer >= 1; got {it!r}")
        if self.initial_condition not in INITIAL_CONDITIONS:
            raise ValueError(
                "initial_condition must be one of "
                f"{', '.join(map(repr, INITIAL_CONDITIONS))}; got {self.initial_condition!r}"
            )

    # --------------------------------------------------------------- fit
    def _fit(self, experiments: list[IOData]) -> None:
        first = experiments[0]
        ny, nu = first.n_outputs, first.n_inputs
        orders = self._output_orders(ny, nu)
        for i, o in enumerate(orders):
            if o.n_params == 0:
                raise ValueError(
                    f"{type(self).__name__}: output {first.output_names[i]!r} has no parameters "
                    "(every order is zero)"
                )
        k0 = max(o.n_initial for o in orders)
        free = len(experiments) * k0 if self.initial_condition != "zero" else 0
        rows = sum(e.n_samples for e in experiments) - free
        for i, o in enumerate(orders):
            if rows <= o.n_params:
                raise OrderLimitError(
                    f"{type(self).__name__}: the orders leave {rows} prediction errors (the "
                    f"samples of {len(experiments)} experiment(s), n_samples = "
                    f"{sum(e.n_samples for e in experiments)}, less {free} initial conditions) "
                    f"for {o.n_params} parameters of output {first.output_names[i]!r}; use more "
                    "data or lower orders"
                )
        fits: list[Fit] = []
        starts: list[list[Fit]] = []
        with threadpool_limits(limits=1):  # small dense algebra: BLAS threads only cost here
            for i, o in enumerate(orders):
                data = [self._output_data(e, i) for e in experiments]
                tried = self._minimise_from_starts(o, self._starts(o, data), data)
                best = min(tried, key=lambda f: f.loss if np.isfinite(f.loss) else np.inf)
                self._report_fit(best, first.output_names[i])
                fits.append(best)
                starts.append(tried)
        self._k0 = k0
        self._n_u = nu
        self.orders_ = orders
        self.fits_ = fits
        self.starts_ = starts
        self.parameters_ = [f.theta for f in fits]
        self.parameter_names_ = [self._parameter_names(o, first, i) for i, o in enumerate(orders)]
        self.covariance_ = [f.covariance for f in fits]
        self.polynomials_ = [o.unpack(f.theta) for o, f in zip(orders, fits, strict=True)]
        self.loss_ = np.array([f.loss for f in fits])
        self.n_iter_ = [f.n_iter for f in fits]
        self.stop_reason_ = [f.stop_reason for f in fits]
        self._realise()
        errors = np.column_stack([f.errors for f in fits])
        self.noise_covariance_ = errors.T @ errors / errors.shape[0]
        self.state_covariance_, self.residual_variance_ = calibrate_window(
            (self.A_, self.B_, self.C_, self.D_), experiments
        )

    def _output_data(self, e: IOData, i: int) -> tuple[np.ndarray, np.ndarray]:
        """Output i and what its equation reads besides: the inputs (and, coupled, -y_k)."""
        y = np.asarray(e.y, dtype=np.float64)
        u = np.asarray(e.u, dtype=np.float64)
        if not self._coupled():
            return y[:, i], u
        others = [k for k in range(y.shape[1]) if k != i]
        return y[:, i], np.hstack([u, -y[:, others]])

    def _regressor_names(self, first: IOData, i: int) -> list[str]:
        names = list(first.input_names)
        if self._coupled():
            names += [n for k, n in enumerate(first.output_names) if k != i]
        return names

    def _parameter_names(self, o: PolynomialOrders, first: IOData, i: int) -> list[str]:
        """θ's names; a coupled output's coefficient of y_k(t-l) is ``a(y_k)l``."""
        names = o.names(self._regressor_names(first, i))
        others = {f"b({n})" for k, n in enumerate(first.output_names) if k != i}
        if self._coupled():
            names = [("a" + n[1:]) if n.split(")")[0] + ")" in others else n for n in names]
        return names

    def _coupled(self) -> bool:
        """True when each output's equation reads the other outputs (a full matrix A)."""
        return False

    def _minimise_from_starts(
        self, o: PolynomialOrders, starts: list[tuple[str, np.ndarray]], data: PEMData
    ) -> list[Fit]:
        """Every start minimised for :data:`SCREEN_ITERATIONS`, the best one on to convergence."""
        max_iter = int(self.max_iter)
        options: dict[str, Any] = {"initial": self.initial_condition, "tol": float(self.tol)}
        screen = min(SCREEN_ITERATIONS, max_iter)
        tried = [
            pem.minimise(o, theta0, data, max_iter=screen, start=name, **options)
            for name, theta0 in starts
        ]
        losses = [f.loss if np.isfinite(f.loss) else np.inf for f in tried]
        k = int(np.argmin(losses))
        first = tried[k]
        if not first.converged and first.n_iter == screen and max_iter > screen:
            more = pem.minimise(
                o, first.theta, data, max_iter=max_iter - screen, start=first.start, **options
            )
            total = first.n_iter + more.n_iter
            reason = more.stop_reason
            if reason.startswith("reached max_iter"):  # the budget of the whole fit, not the rest
                reason = f"reached max_iter = {max_iter} iterations"
            tried[k] = dataclasses.replace(
                more, n_iter=total, initial_loss=first.initial_loss, stop_reason=reason
            )
        return tried

    def _report_fit(self, fit: Fit, output: str) -> None:
        name = type(self).__name__
        if not fit.converged:
            warnings.warn(
                f"{name}, output {output!r}: {fit.stop_reason}; the estimate may not be the "
                "minimum (raise max_iter, or try other orders)",
                ConvergenceWarning,
                stacklevel=5,
            )
        J = fit.jacobian
        scale = np.linalg.norm(J, axis=0)
        s = np.linalg.svd(J / np.where(scale > 0, scale, 1.0), compute_uv=False)
        rank = int(np.sum(s > s[0] * max(J.shape) * 1e3 * np.finfo(float).eps)) if s.size else 0
        if rank < J.shape[1]:
            warnings.warn(
                f"{name}, output {output!r}: the prediction errors determine only {rank} of "
                f"{J.shape[1]} parameters at the estimate (orders above the system's, or inputs "
                "that do not excite every path); the covariance is the pseudo-inverse",
                RankDeficientWarning,
                stacklevel=5,
            )

    def _polynomial_model(self, **fields: Any) -> PolynomialModel:
        """The :class:`~sysid.models.PolynomialModel` of ``polynomials_`` (module docstring).

        A coupled output's coefficients of the other outputs (its B entries
        past the inputs, which multiply ``-y_k``) are its row's A_ik.
        """
        nu, ny = self._n_u, len(self.polynomials_)
        A, B, F = [], [], []
        for i, p in enumerate(self.polynomials_):
            others = [k for k in range(ny) if k != i]
            row = [np.zeros(1) for _ in range(ny)]
            row[i] = p.A
            for m, k in enumerate(others):
                if nu + m < len(p.B):
                    row[k] = p.B[nu + m]
            A.append(row)
            B.append(list(p.B[:nu]))
            F.append(list(p.F[:1] if self.orders_[i].shared else p.F[:nu]))
        return PolynomialModel(
            A=A, B=B, C=[p.C for p in self.polynomials_], D=[p.D for p in self.polynomials_],
            F=F, delays=[list(o.nk[:nu]) for o in self.orders_],
            shared_denominator=any(o.shared for o in self.orders_), **fields,
        )  # fmt: skip

    def _realise(self) -> None:
        """The innovations form (:meth:`sysid.models.PolynomialModel.to_state_space`)."""
        ss = self._polynomial_model().to_state_space()
        # read-only: the model is made from the polynomials, these are its realisation
        self.A_, self.B_, self.C_, self.D_, self.K_ = (ss.A, ss.B, ss.C, ss.D, ss.K)

    @property
    def n_states_(self) -> int:
        """The number of states of the innovations-form realisation."""
        self._check_fitted()
        return int(self.A_.shape[0])

    @property
    def model_(self) -> PolynomialModel:
        """The fitted model: a :class:`~sysid.models.PolynomialModel` (per output A, B, C, D, F)."""
        self._check_fitted()
        own = vars(self)
        arrays: list[np.ndarray | None] = [
            a for p in self.polynomials_ for a in (p.A, *p.B, p.C, p.D, *p.F)
        ]
        arrays += [own.get("state_covariance_"), own.get("residual_variance_"),
                   self.noise_covariance_, *self.covariance_]  # fmt: skip
        key = (*(b"" if a is None else np.asarray(a).tobytes() for a in arrays), self.dt_)
        cached = own.get("_model_cache")
        if cached is not None and cached[0] == key:
            return cached[1]
        model = self._polynomial_model(
            dt=self.dt_, noise_covariance=self.noise_covariance_,
            input_names=self.input_names_, output_names=self.output_names_,
            n_initial=self._initial_window(), state_covariance=own.get("state_covariance_"),
            residual_variance=own.get("residual_variance_"),
            parameter_covariance=self.covariance_,
        )  # fmt: skip
        self._model_cache: tuple[Any, PolynomialModel] = (key, model)
        return model

    def _initial_text(self) -> str:
        if self.initial_condition == "zero":
            return "zero (the system at rest before each record)"
        if self.initial_condition == "backcast":
            return (
                f"backcast, {self._k0} per experiment and output: least squares at every "
                "iterate, held fixed in each step"
            )
        return (
            f"estimated, {self._k0} per experiment and output, by least squares in the "
            "criterion (variable projection)"
        )

    def _initial_window(self) -> int:
        n, ny = self.A_.shape[0], self.C_.shape[0]
        return max(int(self._k0), 10, 2 * math.ceil(n / ny))

    def _input_memory(self) -> int:
        return max(
            1,
            *(
                o.na + max((b + o.path_nf(j) for j, b in enumerate(o.nb)), default=0)
                for o in self.orders_
            ),
        )

    # ----------------------------------------------------------- results
    @property
    def aic_(self) -> float:
        """Akaike's criterion, summed over the outputs (each output's ``N log V + 2p``)."""
        self._check_fitted()
        return float(sum(f.aic for f in self.fits_))

    @property
    def bic_(self) -> float:
        """The Bayesian information criterion, summed over the outputs."""
        self._check_fitted()
        return float(sum(f.bic for f in self.fits_))

    def summary(self, level: float = 0.99) -> str:
        """Per output: orders, estimates with ``level`` intervals, loss, AIC/BIC/FPE, stopping.

        Parameters
        ----------
        level : float, default 0.99
            Probability of the confidence intervals.

        Returns
        -------
        str
            The summary, one block per output.
        """
        self._check_fitted()
        lines = [
            f"{type(self).__name__} ({self.structure_name}) model by prediction-error "
            f"minimisation; dt = {self.dt_} s",
            f"  initial conditions: {self._initial_text()}",
        ]
        for i, (o, fit) in enumerate(zip(self.orders_, self.fits_, strict=True)):
            nf = f"{o.nf[0]} (one F shared by the inputs)" if o.shared else f"{list(o.nf)}"
            lines.append(
                f"  output {self.output_names_[i]}: na={o.na} nb={list(o.nb)} nc={o.nc} "
                f"nd={o.nd} nf={nf} nk={list(o.nk)}"
            )
            lines += pem.fit_summary_rows(fit, self.parameter_names_[i], level)
            lines.append(
                f"    loss (mean squared prediction error) {fit.loss:.6g} over {fit.nobs} samples "
                f"(start: {fit.initial_loss:.6g}); AIC {fit.aic:.6g}, BIC {fit.bic:.6g}, "
                f"FPE {fit.fpe:.6g}"
            )
            lines.append(
                f"    {fit.n_iter} iterations from the {fit.start} start; {fit.stop_reason}"
            )
            others = [f for f in self.starts_[i] if f is not fit]
            if others:
                lines.append(
                    "    other starts: "
                    + "; ".join(
                        f"{f.start} ended at loss {f.loss:.6g}"
                        + ("" if f.converged else " (not converged)")
                        for f in others
                    )
                )
        lines.append(f"  {self._stability_line()}")
        lines.append(f"  Excitation: {self.excitation_.summary()}.")
        return "\n".join(lines)
