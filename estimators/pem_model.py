"""The Estimator side of the prediction-error polynomial models: fit, realise, report.

:class:`PredictionErrorModel` fits one general polynomial model per output
with the engine of :mod:`estimators.pem` and realises the whole multi-output
model in innovations form (:mod:`estimators.statespace`): one observer-
canonical block per output, built from the multiplied-out ``Ā, B̄_j, C̄``,
with the Kalman gain ``K = c̄ - ā`` of that form, so that every prediction
(simulation, one-step, k-step) is that of the state-space base. The fit's
criterion starts from the measured window (past prediction errors zero,
:mod:`estimators.pem`); a prediction estimates the state at the end of its
initial window from the window's data (:func:`~estimators.statespace.window_state`,
with the training states as prior), which on data at rest there is the same
state, and on data that start mid-motion does not excite the lightly damped
modes of a high-order multiplied-out denominator as a state taken from the
raw measured outputs would. :class:`~estimators.OE`, :class:`~estimators.ARMAX` and
:class:`~estimators.BJ` say which polynomials are free and where to start.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from typing import Any, ClassVar

import control
import numpy as np
import scipy.linalg

from estimators import pem
from estimators.pem import Fit, PolynomialOrders
from estimators.polynomial import check_order_arg
from estimators.regressor import _order_matrix
from estimators.statespace import StateSpaceModel
from sysid import lti
from sysid.data import IOData
from sysid.exceptions import ConvergenceWarning, OrderLimitError, RankDeficientWarning
from sysid.tags import EstimatorTags

__all__ = ["PredictionErrorModel", "order_vector", "output_orders"]

#: One output and the inputs of each experiment.
PEMData = list[tuple[np.ndarray, np.ndarray]]


def order_vector(name: str, value: Any, ny: int) -> np.ndarray:
    """An order that is one per output (``na``, ``nc``, ``nd``): an int or ``ny`` ints."""
    if isinstance(value, (int, np.integer)) and not isinstance(value, bool):
        return _order_matrix(name, value, (ny, 1))[:, 0]
    arr = np.asarray(value)
    if arr.ndim == 1:
        arr = arr[:, None]
    return _order_matrix(name, arr, (ny, 1))[:, 0]


def output_orders(
    ny: int, nu: int, *, nb: Any, nk: Any, nf: Any = 0, na: Any = 0, nc: Any = 0, nd: Any = 0
) -> list[PolynomialOrders]:
    """Each output's :class:`~estimators.pem.PolynomialOrders` from orders given as for MATLAB.

    ``nb``, ``nf``, ``nk``: an int or an (ny, nu) matrix; ``na``, ``nc``,
    ``nd``: an int or ``ny`` ints. An input with ``nb = 0`` gets no F.
    """
    nb_m = _order_matrix("nb", nb, (ny, nu))
    nf_m = _order_matrix("nf", nf, (ny, nu))
    nk_m = _order_matrix("nk", nk, (ny, nu))
    na_v, nc_v, nd_v = (order_vector(n, v, ny) for n, v in (("na", na), ("nc", nc), ("nd", nd)))
    return [
        PolynomialOrders(
            int(na_v[i]),
            tuple(int(v) for v in nb_m[i]),
            int(nc_v[i]),
            int(nd_v[i]),
            tuple(int(f) if b else 0 for b, f in zip(nb_m[i], nf_m[i], strict=True)),
            tuple(int(v) for v in nk_m[i]),
        )
        for i in range(ny)
    ]


class PredictionErrorModel(StateSpaceModel):
    """Base of OE, ARMAX and BJ: one general polynomial model per output (module docstring).

    Subclasses set :attr:`structure_name`, implement :meth:`_output_orders`
    (the per-output orders from the hyperparameters) and :meth:`_start` (the
    initial estimate), and list their order hyperparameters in
    :attr:`order_params`.

    Attributes (after ``fit``)
    --------------------------
    orders_ : list of PolynomialOrders
        Each output's orders.
    polynomials_ : list of Polynomials
        Each output's A, B_j, C, D, F_j (coefficients of q⁰, q⁻¹, …).
    parameters_ : list of ndarray
        Each output's θ, in MATLAB's order ``[a, b_1, …, c, d, f_1, …]``.
    parameter_names_ : list of list of str
    covariance_ : list of ndarray
        Asymptotic covariance of each output's θ.
    fits_ : list of :class:`~estimators.pem.Fit`
        Everything the minimisation left, per output: loss, AIC/BIC/FPE,
        iterations, why it stopped, confidence intervals.
    loss_ : ndarray (ny,)
        Mean squared one-step prediction error per output.
    n_iter_ : list of int
    stop_reason_ : list of str
    A_, B_, C_, D_, K_, noise_covariance_ :
        The innovations-form realisation (:mod:`estimators.statespace`).
    """

    structure_name: ClassVar[str] = "general"
    order_params: ClassVar[tuple[str, ...]] = ()
    tol: float
    max_iter: int

    def __sysid_tags__(self) -> EstimatorTags:
        """Linear, an LTI model, fitted on the one-step prediction error; its polynomial orders."""
        crit = "prediction error" if self.uses_measured_outputs else "output error"
        return dataclasses.replace(
            super().__sysid_tags__(), error_criterion=crit, order_params=tuple(self.order_params)
        )

    # ------------------------------------------------------------- hooks
    def _output_orders(self, ny: int, nu: int) -> list[PolynomialOrders]:
        raise NotImplementedError

    def _start(self, orders: PolynomialOrders, data: PEMData) -> np.ndarray:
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
        k0 = max(o.k0 for o in orders)
        rows = sum(max(0, e.n_samples - k0) for e in experiments)
        for i, o in enumerate(orders):
            if rows <= o.n_params:
                raise OrderLimitError(
                    f"{type(self).__name__}: the orders leave {rows} prediction errors (N - k0 "
                    f"over {len(experiments)} experiment(s), k0 = {k0}) for {o.n_params} "
                    f"parameters of output {first.output_names[i]!r}; use more data or lower orders"
                )
        fits: list[Fit] = []
        for i, o in enumerate(orders):
            data = [
                (np.asarray(e.y[:, i], dtype=np.float64), np.asarray(e.u, dtype=np.float64))
                for e in experiments
            ]
            theta0 = self._start(o, data)
            fit = pem.minimise(
                o, theta0, data, k0, tol=float(self.tol), max_iter=int(self.max_iter)
            )
            self._report_fit(fit, first.output_names[i])
            fits.append(fit)
        self._k0 = k0
        self.orders_ = orders
        self.fits_ = fits
        self.parameters_ = [f.theta for f in fits]
        self.parameter_names_ = [o.names(first.input_names) for o in orders]
        self.covariance_ = [f.covariance for f in fits]
        self.polynomials_ = [o.unpack(f.theta) for o, f in zip(orders, fits, strict=True)]
        self.loss_ = np.array([f.loss for f in fits])
        self.n_iter_ = [f.n_iter for f in fits]
        self.stop_reason_ = [f.stop_reason for f in fits]
        self._realise()
        errors = np.column_stack([f.errors for f in fits])
        self.noise_covariance_ = errors.T @ errors / errors.shape[0]
        self._calibrate_window(experiments)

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

    def _realise(self) -> None:
        """Innovations-form blocks, one per output, from the multiplied-out polynomials."""
        nu = self.orders_[0].n_inputs
        blocks = []
        for p in self.polynomials_:
            Abar, Bbar, Cbar = pem.expanded(p)
            deg = max(Abar.size, Cbar.size, *(b.size for b in Bbar)) - 1
            size = max(deg, 1) + 1
            A = np.zeros((size, 1, 1))
            A[: Abar.size, 0, 0] = Abar
            B = np.zeros((size, 1, nu + 1))
            for j, b in enumerate(Bbar):
                B[: b.size, 0, j] = b
            B[: Cbar.size, 0, nu] = Cbar
            blocks.append((lti.state_space_matrices(A, B), Abar, Bbar))
        self._blocks = [(F.shape[0], Abar, Bbar) for (F, *_), Abar, Bbar in blocks]
        ny = len(blocks)
        self.A_ = scipy.linalg.block_diag(*[F for (F, *_), _, _ in blocks])
        self.B_ = np.vstack([G[:, :nu] for (_, G, _, _), _, _ in blocks])
        n = self.A_.shape[0]
        self.K_ = np.zeros((n, ny))
        self.C_ = np.zeros((ny, n))
        self.D_ = np.zeros((ny, nu))
        pos = 0
        for i, ((F, G, _, Dm), _, _) in enumerate(blocks):
            m = F.shape[0]
            self.K_[pos : pos + m, i] = G[:, nu]
            self.C_[i, pos] = 1.0
            self.D_[i] = Dm[0, :nu]
            pos += m

    def _initial_window(self) -> int:
        n, ny = self.A_.shape[0], self.C_.shape[0]
        return max(int(self._k0), 10, 2 * math.ceil(n / ny))

    def _input_memory(self) -> int:
        return max(
            1,
            *(
                o.na + max((b + f for b, f in zip(o.nb, o.nf, strict=True)), default=0)
                for o in self.orders_
            ),
        )

    # ------------------------------------------------------------ export
    def to_control(self) -> control.TransferFunction:
        """G(z) as a python-control transfer matrix: entry (i, j) is ``B_ij / (A_i F_ij)``."""
        self._check_fitted()
        nums, dens = [], []
        for p in self.polynomials_:
            row_n, row_d = [], []
            for j in range(len(p.B)):
                num, den = _z_pair(p.B[j], np.convolve(p.A, p.F[j]))
                row_n.append(num)
                row_d.append(den)
            nums.append(row_n)
            dens.append(row_d)
        return control.tf(
            nums, dens, self.dt_, inputs=list(self.input_names_), outputs=list(self.output_names_)
        )

    def noise_to_control(self) -> control.TransferFunction:
        """The noise model H(z), diagonal: entry (i, i) is ``C_i / (A_i D_i)``."""
        self._check_fitted()
        ny = len(self.polynomials_)
        nums = [[[0.0] for _ in range(ny)] for _ in range(ny)]
        dens = [[[1.0] for _ in range(ny)] for _ in range(ny)]
        for i, p in enumerate(self.polynomials_):
            nums[i][i], dens[i][i] = _z_pair(p.C, np.convolve(p.A, p.D))
        return control.tf(
            nums, dens, self.dt_,
            inputs=[f"e{i + 1}" for i in range(ny)], outputs=list(self.output_names_),
        )  # fmt: skip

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
        """Per output: orders, estimates with ``level`` intervals, loss, AIC/BIC/FPE, stopping."""
        self._check_fitted()
        lines = [
            f"{type(self).__name__} ({self.structure_name}) model by prediction-error "
            f"minimisation; dt = {self.dt_} s",
            f"  initial window k0 = {self._k0} samples",
        ]
        for i, (o, fit) in enumerate(zip(self.orders_, self.fits_, strict=True)):
            lines.append(
                f"  output {self.output_names_[i]}: na={o.na} nb={list(o.nb)} nc={o.nc} "
                f"nd={o.nd} nf={list(o.nf)} nk={list(o.nk)}"
            )
            lines += pem.fit_summary_rows(fit, self.parameter_names_[i], level)
            lines.append(
                f"    loss (mean squared prediction error) {fit.loss:.6g} over {fit.nobs} samples "
                f"(start: {fit.initial_loss:.6g}); AIC {fit.aic:.6g}, BIC {fit.bic:.6g}, "
                f"FPE {fit.fpe:.6g}"
            )
            lines.append(f"    {fit.n_iter} iterations; {fit.stop_reason}")
        lines.append(f"  {self._stability_line()}")
        lines.append(f"  Excitation: {self.excitation_.summary()}.")
        return "\n".join(lines)


def _z_pair(num_q: np.ndarray, den_q: np.ndarray) -> tuple[list[float], list[float]]:
    """Coefficients in q⁻¹ as python-control's descending powers of z (equal lengths)."""
    n = max(num_q.size, den_q.size)
    num = np.zeros(n)
    num[: num_q.size] = num_q
    den = np.zeros(n)
    den[: den_q.size] = den_q
    nz = np.flatnonzero(num)
    if nz.size == 0:
        return [0.0], [1.0]
    return num.tolist(), den.tolist()
