"""Prediction-error identification of polynomial models: one engine for OE, ARMAX and BJ.

Each output ``y`` of a multi-input system gets its own model of the general
polynomial form (Ljung, *System Identification*, 2nd ed., Eq. 4.33; MATLAB's
``idpoly``), one model per output as MATLAB identifies multi-output data:

.. math::

    A(q)\\, y(t) = \\sum_j \\frac{B_j(q)}{F_j(q)}\\, u_j(t) + \\frac{C(q)}{D(q)}\\, e(t)

with ``B_j(q) = q^{-nk_j}(b_{j,0} + b_{j,1} q^{-1} + … )`` and monic A, C,
D, F_j. OE is ``A = C = D = 1``, ARMAX ``D = F_j = 1``, Box-Jenkins ``A = 1``.

**Criterion.** The parameters minimise the sum of squared one-step
prediction errors ``V(θ) = ½ Σ e(t)²`` over the samples after the initial
window ``t ≥ k0`` (several experiments: summed over all). Multiplied out, the
model is the ARMAX form ``Ā y = Σ B̄_j u_j + C̄ e`` with ``Ā = A D ΠF``,
``B̄_j = D B_j Π_{l≠j} F_l`` and ``C̄ = C ΠF``, so

.. math::

    e(t) = \\frac{1}{\\bar C(q)}\\Big[\\bar A(q) y(t) - \\sum_j \\bar B_j(q) u_j(t)\\Big],
    \\qquad e(t) = 0 \\text{ for } t < k_0,

``k0`` being the largest degree of Ā, B̄_j and C̄: the bracket only ever
reads measured data, and the predictor starts from the measured window
exactly as MATLAB ``compare`` and the toolkit's ARX do (for OE: the
simulated output equals the measured one in the window).

**Solver.** Levenberg-Marquardt on column-scaled analytic Jacobians: each
derivative ``∂e/∂θ`` is a lagged, FIR-filtered data signal passed through
``1/C̄`` — the "filtered regressors" of Ljung Sec. 10.3. F, C and D are kept
stable: a step that puts a root on or outside the unit circle has the root
reflected inside (``r → 1/r̄``), as MATLAB does. It stops when the
Gauss-Newton step would improve V by less than ``tol`` (relative), or the
last step did, and says which.

**Statistics.** At the minimum, ``σ² = 2V / (N - p)`` and the asymptotic
covariance ``σ² (JᵀJ)⁻¹`` (Ljung Eq. 9.18) give standard errors and
confidence intervals; AIC, BIC and FPE follow from the loss.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import reduce

import numpy as np
import scipy.signal
import scipy.stats

__all__ = [
    "Fit",
    "PolynomialOrders",
    "Polynomials",
    "expanded",
    "jacobian",
    "minimise",
    "prediction_errors",
    "reflect_unstable_roots",
]

#: Roots on or outside the unit circle are reflected to 1/r̄, pulled in to at most this radius.
REFLECT_RADIUS = 0.999


def _prod(polys: Sequence[np.ndarray]) -> np.ndarray:
    return reduce(np.convolve, polys, np.ones(1))


def reflect_unstable_roots(poly: np.ndarray) -> np.ndarray:
    """The monic polynomial (coefficients of q⁰, q⁻¹, …) with its roots |z| ≥ 1 reflected inside.

    A root r on or outside the unit circle becomes ``1/r̄`` (at most
    :data:`REFLECT_RADIUS` in modulus); the others are kept. For C and D
    this keeps the noise spectrum's shape; for F it is the projection MATLAB
    applies to keep the predictor stable.
    """
    poly = np.asarray(poly, dtype=float)
    if poly.size <= 1:
        return poly.copy()
    roots = np.roots(poly)
    bad = np.abs(roots) >= 1.0
    if not bad.any():
        return poly.copy()
    moved = 1.0 / np.conj(roots[bad])
    moved *= np.minimum(1.0, REFLECT_RADIUS / np.abs(moved))
    roots = roots.copy()
    roots[bad] = moved
    return np.real(np.poly(roots))


@dataclass(frozen=True)
class Polynomials:
    """One output's polynomials as coefficients of q⁰, q⁻¹, … (``B[j]`` leads with nk zeros)."""

    A: np.ndarray
    B: tuple[np.ndarray, ...]
    C: np.ndarray
    D: np.ndarray
    F: tuple[np.ndarray, ...]


def expanded(p: Polynomials) -> tuple[np.ndarray, list[np.ndarray], np.ndarray]:
    """``(Ā, [B̄_j], C̄)`` of the multiplied-out ARMAX form (module docstring)."""
    P = _prod(p.F)
    Abar = _prod([p.A, p.D, P])
    Bbar = [
        _prod([p.D, p.B[j], *[p.F[k] for k in range(len(p.F)) if k != j]]) for j in range(len(p.B))
    ]
    Cbar = np.convolve(p.C, P)
    return Abar, Bbar, Cbar


@dataclass(frozen=True)
class PolynomialOrders:
    """The orders of one output's general polynomial model.

    ``nb[j]`` coefficients of B_j after a delay of ``nk[j]`` samples; ``nf[j]``
    of F_j; ``na``, ``nc``, ``nd`` of A, C, D. The parameter vector θ is
    ``[a, b_1, …, b_nu, c, d, f_1, …, f_nu]`` (MATLAB's order).
    """

    na: int
    nb: tuple[int, ...]
    nc: int
    nd: int
    nf: tuple[int, ...]
    nk: tuple[int, ...]

    @property
    def n_inputs(self) -> int:
        """Number of inputs."""
        return len(self.nb)

    @property
    def n_params(self) -> int:
        """Number of parameters."""
        return self.na + sum(self.nb) + self.nc + self.nd + sum(self.nf)

    @property
    def k0(self) -> int:
        """Largest degree of Ā, B̄_j and C̄: the first sample with a prediction error."""
        sf = sum(self.nf)
        degs = [self.na + self.nd + sf, self.nc + sf]
        for j in range(self.n_inputs):
            if self.nb[j]:
                degs.append(self.nd + self.nk[j] + self.nb[j] - 1 + sf - self.nf[j])
        return max(degs)

    def slices(self) -> dict[tuple[str, int], slice]:
        """Where each polynomial's coefficients sit in θ: keys ``("a", 0)``, ``("b", j)``, …."""
        out: dict[tuple[str, int], slice] = {}
        pos = 0

        def take(key: tuple[str, int], n: int) -> None:
            nonlocal pos
            out[key] = slice(pos, pos + n)
            pos += n

        take(("a", 0), self.na)
        for j, n in enumerate(self.nb):
            take(("b", j), n)
        take(("c", 0), self.nc)
        take(("d", 0), self.nd)
        for j, n in enumerate(self.nf):
            take(("f", j), n)
        return out

    def names(self, input_names: Sequence[str]) -> list[str]:
        """Readable name of each entry of θ: ``a1``, ``b(ref1)2``, ``c1``, ``f(ref2)1``, …."""
        names: list[str] = []
        for (kind, j), sl in self.slices().items():
            n = sl.stop - sl.start
            if kind == "b":
                names += [f"b({input_names[j]}){self.nk[j] + k}" for k in range(n)]
            elif kind == "f":
                names += [f"f({input_names[j]}){k + 1}" for k in range(n)]
            else:
                names += [f"{kind}{k + 1}" for k in range(n)]
        return names

    def unpack(self, theta: np.ndarray) -> Polynomials:
        """The polynomials of θ."""
        sl = self.slices()

        def monic(key: tuple[str, int]) -> np.ndarray:
            return np.concatenate([[1.0], theta[sl[key]]])

        B = tuple(
            np.concatenate([np.zeros(self.nk[j]), theta[sl[("b", j)]]])
            for j in range(self.n_inputs)
        )
        F = tuple(monic(("f", j)) for j in range(self.n_inputs))
        return Polynomials(monic(("a", 0)), B, monic(("c", 0)), monic(("d", 0)), F)

    def pack(self, p: Polynomials) -> np.ndarray:
        """θ of polynomials (inverse of :meth:`unpack`; shorter ones are zero-padded)."""
        theta = np.zeros(self.n_params)
        sl = self.slices()

        def put(key: tuple[str, int], coef: np.ndarray) -> None:
            n = sl[key].stop - sl[key].start
            vals = np.zeros(n)
            vals[: min(n, coef.size)] = coef[:n]
            theta[sl[key]] = vals

        put(("a", 0), p.A[1:])
        put(("c", 0), p.C[1:])
        put(("d", 0), p.D[1:])
        for j in range(self.n_inputs):
            put(("b", j), p.B[j][self.nk[j] :])
            put(("f", j), p.F[j][1:])
        return theta

    def stabilise(self, theta: np.ndarray) -> np.ndarray:
        """θ with the roots of C, D and every F_j reflected inside the unit circle."""
        theta = theta.copy()
        for key, sl in self.slices().items():
            if key[0] in ("c", "d", "f") and sl.stop > sl.start:
                poly = reflect_unstable_roots(np.concatenate([[1.0], theta[sl]]))
                theta[sl] = poly[1:]
        return theta


def _fir(poly: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``poly(q) x`` from rest, same length as x."""
    return np.convolve(x, poly)[: x.size]


def _errors_one(
    orders: PolynomialOrders, p: Polynomials, y: np.ndarray, u: np.ndarray, k0: int
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray], np.ndarray]:
    Abar, Bbar, Cbar = expanded(p)
    r = _fir(Abar, y)
    for j in range(orders.n_inputs):
        if orders.nb[j]:
            r -= _fir(Bbar[j], u[:, j])
    e = scipy.signal.lfilter([1.0], Cbar, r[k0:])
    return e, Abar, Bbar, Cbar


def prediction_errors(
    orders: PolynomialOrders, theta: np.ndarray, data: Sequence[tuple[np.ndarray, np.ndarray]],
    k0: int,
) -> np.ndarray:  # fmt: skip
    """The one-step prediction errors e(t), t ≥ k0, of every experiment ``(y, u)``, stacked."""
    p = orders.unpack(np.asarray(theta, dtype=float))
    return np.concatenate([_errors_one(orders, p, y, u, k0)[0] for y, u in data])


def _jacobian_one(
    orders: PolynomialOrders, p: Polynomials, y: np.ndarray, u: np.ndarray, k0: int,
    e: np.ndarray, Cbar: np.ndarray,
) -> np.ndarray:  # fmt: skip
    """∂e/∂θ for t ≥ k0 (rows) of one experiment (module docstring; Ljung Sec. 10.3)."""
    n = y.size
    nu = orders.n_inputs
    e_full = np.concatenate([np.zeros(k0), e])
    F = p.F
    P = _prod(F)

    def others(*skip: int) -> np.ndarray:
        return _prod([F[k] for k in range(nu) if k not in skip])

    def u_part(poly_of_l: dict[int, np.ndarray]) -> np.ndarray:
        acc = np.zeros(n)
        for l_, poly in poly_of_l.items():
            if orders.nb[l_]:
                acc += _fir(poly, u[:, l_])
        return acc

    raw = np.empty((n - k0, orders.n_params))
    col = 0

    def put(g: np.ndarray, lags: Sequence[int]) -> None:
        nonlocal col
        for lag in lags:
            raw[:, col] = g[k0 - lag : n - lag]
            col += 1

    if orders.na:
        put(_fir(_prod([p.D, P]), y), range(1, orders.na + 1))
    for j in range(nu):
        if orders.nb[j]:
            g = -_fir(_prod([p.D, others(j)]), u[:, j])
            put(g, range(orders.nk[j], orders.nk[j] + orders.nb[j]))
    if orders.nc:
        put(-_fir(P, e_full), range(1, orders.nc + 1))
    if orders.nd:
        g = _fir(_prod([p.A, P]), y) - u_part(
            {l_: _prod([p.B[l_], others(l_)]) for l_ in range(nu)}
        )
        put(g, range(1, orders.nd + 1))
    for j in range(nu):
        if orders.nf[j]:
            g = _fir(_prod([p.A, p.D, others(j)]), y)
            g -= u_part({l_: _prod([p.D, p.B[l_], others(j, l_)]) for l_ in range(nu) if l_ != j})
            g -= _fir(_prod([p.C, others(j)]), e_full)
            put(g, range(1, orders.nf[j] + 1))
    return scipy.signal.lfilter([1.0], Cbar, raw, axis=0)


def _evaluate(
    orders: PolynomialOrders, theta: np.ndarray, data: Sequence[tuple[np.ndarray, np.ndarray]],
    k0: int, jacobian: bool,
) -> tuple[np.ndarray, np.ndarray | None]:  # fmt: skip
    p = orders.unpack(theta)
    es, js = [], []
    for y, u in data:
        e, _, _, Cbar = _errors_one(orders, p, y, u, k0)
        es.append(e)
        if jacobian:
            js.append(_jacobian_one(orders, p, y, u, k0, e, Cbar))
    return np.concatenate(es), (np.vstack(js) if jacobian else None)


def jacobian(
    orders: PolynomialOrders, theta: np.ndarray, data: Sequence[tuple[np.ndarray, np.ndarray]],
    k0: int,
) -> np.ndarray:  # fmt: skip
    """The analytic ∂e/∂θ (rows t ≥ k0 of every experiment, stacked; one column per parameter)."""
    J = _evaluate(orders, np.asarray(theta, dtype=float), data, k0, jacobian=True)[1]
    assert J is not None
    return J


@dataclass(frozen=True)
class Fit:
    """The outcome of :func:`minimise` for one output.

    Attributes
    ----------
    theta : ndarray (p,)
        The estimate.
    errors : ndarray
        The prediction errors at the estimate (t ≥ k0, experiments stacked).
    jacobian : ndarray (rows, p)
        ∂e/∂θ at the estimate.
    n_iter : int
        Levenberg-Marquardt iterations taken.
    stop_reason : str
        Why the iterations stopped.
    converged : bool
        True when the stop was the tolerance (not the iteration limit or a
        step that no damping could make descend).
    initial_loss : float
        V at the initial estimate (mean squared prediction error).
    """

    theta: np.ndarray
    errors: np.ndarray
    jacobian: np.ndarray
    n_iter: int
    stop_reason: str
    converged: bool
    initial_loss: float

    @property
    def nobs(self) -> int:
        """Number of prediction errors in the criterion."""
        return int(self.errors.size)

    @property
    def n_params(self) -> int:
        """Number of estimated parameters."""
        return int(self.theta.size)

    @property
    def loss(self) -> float:
        """Mean squared prediction error ``Σ e² / N`` (MATLAB's ``LossFcn`` for one output)."""
        return float(self.errors @ self.errors) / max(1, self.nobs)

    @property
    def noise_variance(self) -> float:
        """Unbiased estimate of the innovation variance ``Σ e² / (N - p)``."""
        return float(self.errors @ self.errors) / max(1, self.nobs - self.n_params)

    @property
    def covariance(self) -> np.ndarray:
        """Asymptotic covariance ``σ² (JᵀJ)⁻¹`` of θ (pseudo-inverse where J is rank-deficient)."""
        J = self.jacobian
        scale = np.linalg.norm(J, axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        _, s, vt = np.linalg.svd(J / scale, full_matrices=False)
        tol = s[0] * max(J.shape) * np.finfo(float).eps if s.size else 0.0
        keep = s > tol
        inv = (vt[keep].T / s[keep] ** 2) @ vt[keep]
        return self.noise_variance * inv / np.outer(scale, scale)

    @property
    def std_errors(self) -> np.ndarray:
        """Standard errors of θ."""
        return np.sqrt(np.maximum(np.diag(self.covariance), 0.0))

    def confidence_intervals(self, level: float = 0.99) -> np.ndarray:
        """``(p, 2)`` lower and upper ``level`` confidence limits (normal approximation)."""
        z = scipy.stats.norm.ppf(0.5 + level / 2)
        se = self.std_errors
        return np.column_stack([self.theta - z * se, self.theta + z * se])

    @property
    def aic(self) -> float:
        """Akaike's criterion ``N log V + 2p`` (V the mean squared prediction error)."""
        return self.nobs * math.log(max(self.loss, 1e-300)) + 2 * self.n_params

    @property
    def bic(self) -> float:
        """The Bayesian criterion ``N log V + p log N``."""
        return self.nobs * math.log(max(self.loss, 1e-300)) + self.n_params * math.log(self.nobs)

    @property
    def fpe(self) -> float:
        """Akaike's final prediction error ``V (1 + p/N) / (1 - p/N)``."""
        ratio = self.n_params / max(1, self.nobs)
        return self.loss * (1 + ratio) / (1 - ratio) if ratio < 1 else math.inf


def minimise(
    orders: PolynomialOrders,
    theta0: np.ndarray,
    data: Sequence[tuple[np.ndarray, np.ndarray]],
    k0: int,
    *,
    tol: float = 1e-10,
    max_iter: int = 100,
) -> Fit:
    """Levenberg-Marquardt minimisation of ``½ Σ e(t)²`` (module docstring).

    Parameters
    ----------
    orders : PolynomialOrders
    theta0 : ndarray
        Initial estimate (made stable first).
    data : sequence of ``(y, u)``
        One output ``y`` (N,) and the inputs ``u`` (N, nu) of each experiment.
    k0 : int
        First sample of the criterion (at least ``orders.k0``).
    tol : float
        Stop when the Gauss-Newton step would lower V by less than ``tol · V``,
        or the last accepted step lowered it by less.
    max_iter : int
        Largest number of iterations.
    """
    if k0 < orders.k0:
        raise ValueError(f"k0 = {k0} is below the orders' initial window {orders.k0}")
    theta = orders.stabilise(np.asarray(theta0, dtype=float))
    e, J = _evaluate(orders, theta, data, k0, jacobian=True)
    assert J is not None
    V = 0.5 * float(e @ e)
    initial_loss = 2 * V / max(1, e.size)
    reason, converged, it = f"reached max_iter = {max_iter} iterations", False, 0
    if theta.size == 0:
        return Fit(theta, e, J, 0, "no parameters to estimate", True, initial_loss)
    lam, nu = -1.0, 2.0
    for it in range(1, max_iter + 1):
        # the column-scaled normal equations, diagonalised: Jsᵀ Js = W diag(s²) Wᵀ
        scale = np.linalg.norm(J, axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        Js = J / scale
        s2, W = np.linalg.eigh(Js.T @ Js)
        s2 = np.maximum(s2, 0.0)
        w = W.T @ (Js.T @ e)
        keep = s2 > s2.max() * 1e-13
        expected = 0.5 * float(np.sum(w[keep] ** 2 / s2[keep]))  # a full Gauss-Newton step's gain
        if V == 0.0 or expected <= tol * V:
            reason = (
                f"converged: the Gauss-Newton step would lower the loss by {expected / V:.2e} "
                f"(relative) <= tol = {tol:g}"
                if V > 0
                else "converged: zero prediction error"
            )
            converged, it = True, it - 1
            break
        if lam < 0:
            lam = 1e-3 * float(s2.max())
        accepted = False
        while lam <= 1e16 * max(float(s2.max()), 1e-300):
            step = -(W @ (w / (s2 + lam))) / scale
            predicted = float(np.sum(w**2 * (s2 + 2 * lam) / (2 * (s2 + lam) ** 2)))
            trial = orders.stabilise(theta + step)
            e_t, _ = _evaluate(orders, trial, data, k0, jacobian=False)
            V_t = 0.5 * float(e_t @ e_t)
            rho = (V - V_t) / predicted if predicted > 0 else -1.0
            if np.isfinite(V_t) and V_t < V and rho > 0:
                lam *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)  # Nielsen's update
                nu = 2.0
                accepted = True
                break
            lam *= nu
            nu *= 2.0
        if not accepted:
            reason = (
                "stopped: no damped step lowers the loss (the estimate is at a minimum to "
                "round-off, or against a stability boundary)"
            )
            converged = expected <= 1e3 * tol * V
            break
        actual, predicted_rel = (V - V_t) / V, predicted / V
        small_step = np.linalg.norm(trial - theta) <= 1e-12 * (1e-12 + np.linalg.norm(theta))
        theta = trial
        e, J = _evaluate(orders, theta, data, k0, jacobian=True)
        assert J is not None
        V = 0.5 * float(e @ e)
        if small_step:
            reason, converged = "converged: the step is below round-off", True
            break
        if actual <= tol and predicted_rel <= tol:
            reason = (
                f"converged: the last step lowered the loss by {actual:.2e} (relative), "
                f"predicted {predicted_rel:.2e}, both <= tol = {tol:g}"
            )
            converged = True
            break
    return Fit(theta, e, J, it, reason, converged, initial_loss)


def fit_summary_rows(fit: Fit, names: Sequence[str], level: float) -> list[str]:
    """The parameter table of one output: name, estimate, standard error, interval."""
    ci = fit.confidence_intervals(level)
    se = fit.std_errors
    rows = [f"    {'parameter':<16}{'estimate':>12}{'std err':>12}   {level:.0%} interval"]
    for k, name in enumerate(names):
        rows.append(
            f"    {name:<16}{fit.theta[k]:>12.5g}{se[k]:>12.3g}   [{ci[k, 0]:.5g}, {ci[k, 1]:.5g}]"
        )
    return rows
