"""Prediction-error identification of polynomial models: one engine for OE, ARMAX and BJ.

Each output ``y`` of a multi-input system gets its own model of the general
polynomial form (Ljung, *System Identification*, 2nd ed., Eq. 4.33; MATLAB's
``idpoly``), one model per output as MATLAB identifies multi-output data:

.. math::

    A(q)\\, y(t) = \\sum_j \\frac{B_j(q)}{F_j(q)}\\, u_j(t) + \\frac{C(q)}{D(q)}\\, e(t)

with ``B_j(q) = q^{-nk_j}(b_{j,0} + b_{j,1} q^{-1} + … )`` and monic A, C,
D, F_j. OE is ``A = C = D = 1``, ARMAX ``D = F_j = 1``, Box-Jenkins ``A = 1``.

**One denominator per input, or one for them all.** The form above gives
each input's path its own F_j (MATLAB's convention). Where every input
excites the same modes — both inputs of a table share its poles — the
structure is one denominator per output, shared by the inputs
(:attr:`PolynomialOrders.shared`; SIPPY's MISO form):

.. math::

    A(q)\\, y(t) = \\frac{1}{F(q)} \\sum_j B_j(q)\\, u_j(t) + \\frac{C(q)}{D(q)}\\, e(t),

with ``nf`` parameters of F once instead of ``Σ_j nf_j``. It is the
per-input form with every ``F_j = F``, less the redundant copies: the
formulas below hold with ``F_j`` replaced by ``F``, ``Π_j F_j`` by ``F``
(one filter) and the paths by their one sum ``s = (1/F) Σ_j B_j u_j``.
With one input the two forms are the same model.

**Prediction errors, path by path.** Each input's path is simulated with its
own filter, ``s_j = (B_j / F_j) u_j``, and

.. math::

    e(t) = \\frac{D(q)}{C(q)}\\Big[A(q) y(t) - \\sum_j s_j(t)\\Big] + \\psi(t),

never through the multiplied-out denominator ``Π_j F_j``: when two inputs
share their modes (``F_1 ≈ F_2``, the dual table's case) that product has
double roots near the unit circle, and a criterion built on it turns the
noise of the first samples into a long transient that biases the estimate.
With a shared denominator there is one path, ``s = (1/F) Σ_j B_j u_j``: the
inputs are summed through their B_j and filtered by F once.

**Initial conditions** (MATLAB's ``InitialCondition``). The data before the
record are unknown. Whatever they were, their effect on ``e`` is a free
response ``ψ = (1 / (C Π_j F_j)) ω`` with ``ω`` nonzero only on the first
:attr:`PolynomialOrders.n_initial` samples (the order of the model's
difference equation); ``1/(C Π F_j)`` is applied as a cascade of the
separate filters, never as one product polynomial.

* ``"estimate"`` (the default): ``ω`` is estimated by least squares for each
  experiment at every θ, and the criterion is the one that is left
  (variable projection, Golub and Pereyra 1973; the Jacobian is Kaufman's
  projected one). Unbiased on data that do not start at rest, as recorded
  earthquake tests do not.
* ``"zero"``: ``ω = 0``, the system at rest before the record (right for
  data that start at rest, biased otherwise).
* ``"backcast"``: ω is re-estimated at every θ as with ``"estimate"``, but,
  as MATLAB's backcasting does, it is not a parameter of the search: each
  Gauss-Newton step holds it fixed (the Jacobian is not projected). The
  gradient is the same, so the search has the same minimum, by steps that
  ignore how the initial conditions move with θ; its stopping test (the
  unprojected Gauss-Newton gain, never larger than the projected one) may
  end it a little earlier. MATLAB computes its backcast by a backward
  filter pass, an approximation of this least-squares ω; here it is exact
  for the criterion. The covariance and standard errors use the projected
  Jacobian, as with ``"estimate"``: ω is estimated from the same data.

**Criterion.** The parameters minimise ``V(θ) = ½ Σ e(t)²`` over every
sample of every experiment.

**Solver.** Damped Gauss-Newton on column-scaled analytic Jacobians
(:mod:`estimators.gauss_newton`, on the normal equations): the full
Gauss-Newton step when it lowers V by at least a quarter of what it
promises, else a Levenberg-Marquardt step (Nielsen's damping). Each
derivative ``∂e/∂θ`` is a lagged data signal through one path's filters —
the "filtered regressors" of Ljung Sec. 10.3:

* ``∂e/∂a_l = (D/C) y(t-l)``, ``∂e/∂b_{jl} = -(D/(C F_j)) u_j(t-l)``,
* ``∂e/∂f_{jl} = (D/(C F_j)) s_j(t-l) - (1/F_j) ψ(t-l)``,
* ``∂e/∂c_l = -(1/C) e(t-l)``, ``∂e/∂d_l = (1/C) v(t-l)`` with
  ``v = A y - Σ s_j``;

and with a shared F, whose coefficient f_l enters every path (``∂s/∂f_l =
-(1/F) s(t-l)``; ``ψ = ω / (C F)``, so ``∂ψ/∂f_l = -(1/F) ψ(t-l)`` at fixed
ω),

* ``∂e/∂b_{jl} = -(D/(C F)) u_j(t-l)``,
  ``∂e/∂f_l = (D/(C F)) Σ_j s_j(t-l) - (1/F) ψ(t-l)``;

with ``"estimate"`` each column is projected off the free responses. F, C
and D are kept stable: a step that puts a root on or outside the unit
circle has the root reflected inside (``r → 1/r̄``), as MATLAB does. It
stops when the Gauss-Newton step would improve V by less than ``tol``
(relative), or the last step did, and says which.

**Statistics.** At the minimum, ``σ² = 2V / (N - p - n_ω)`` (``n_ω`` the
initial conditions estimated) and the asymptotic covariance ``σ² (JᵀJ)⁻¹``
(Ljung Eq. 9.18) give standard errors and confidence intervals; AIC, BIC
and FPE follow from the loss.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, get_args

import numpy as np
import scipy.linalg
import scipy.signal
import scipy.stats

from estimators import gauss_newton

__all__ = [
    "DENOMINATORS",
    "Denominator",
    "Fit",
    "InitialCondition",
    "PolynomialOrders",
    "Polynomials",
    "jacobian",
    "minimise",
    "prediction_errors",
    "reflect_unstable_roots",
]

#: How the initial conditions enter the criterion (module docstring).
InitialCondition = Literal["estimate", "zero", "backcast"]
INITIAL_CONDITIONS: tuple[str, ...] = get_args(InitialCondition)

#: How the inputs' paths of one output share denominators: one F_j per input, or one F for all.
Denominator = Literal["per_input", "shared"]
DENOMINATORS: tuple[str, ...] = get_args(Denominator)

#: Roots on or outside the unit circle are reflected to 1/r̄, pulled in to at most this radius.
REFLECT_RADIUS = 0.999

#: Prediction errors below this fraction of the outputs (RMS, -240 dB) are round-off: exact fit.
ROUND_OFF = 1e-12


def reflect_unstable_roots(poly: np.ndarray) -> np.ndarray:
    """The monic polynomial (coefficients of q⁰, q⁻¹, …) with its roots |z| ≥ 1 reflected inside.

    A root r on or outside the unit circle becomes ``1/r̄`` (at most
    :data:`REFLECT_RADIUS` in modulus); the others are kept. For C and D
    this keeps the noise spectrum's shape; for F it is the projection MATLAB
    applies to keep the predictor stable.
    """
    poly = np.asarray(poly, dtype=float)
    if poly.size <= 1 or _schur_stable(poly):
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


def _schur_stable(poly: np.ndarray) -> bool:
    """True when the Schur-Cohn step-down proves every root of the monic poly inside |z| < 1.

    The reflection coefficients of ``poly`` (Levinson's recursion run
    backwards) all lie in (-1, 1) exactly when it is stable; far cheaper
    than its roots. A False (or a doubt from round-off) sends the caller to
    the roots.
    """
    a = poly / poly[0]
    for m in range(a.size - 1, 0, -1):
        k = a[m]
        if not abs(k) < 1.0 - 1e-12:
            return False
        a = (a[:m] - k * a[m:0:-1]) / (1.0 - k * k)
    return True


@dataclass(frozen=True)
class Polynomials:
    """One output's polynomials as coefficients of q⁰, q⁻¹, … (``B[j]`` leads with nk zeros).

    ``F`` holds one denominator per input, or, for a model whose inputs share
    one (:attr:`PolynomialOrders.shared`), that one alone:
    :meth:`PolynomialOrders.denominator_of` says which F is input j's.
    """

    A: np.ndarray
    B: tuple[np.ndarray, ...]
    C: np.ndarray
    D: np.ndarray
    F: tuple[np.ndarray, ...]


@dataclass(frozen=True)
class PolynomialOrders:
    """The orders of one output's general polynomial model.

    ``nb[j]`` coefficients of B_j after a delay of ``nk[j]`` samples; ``nf[j]``
    of F_j; ``na``, ``nc``, ``nd`` of A, C, D. The parameter vector θ is
    ``[a, b_1, …, b_nu, c, d, f_1, …, f_nu]`` (MATLAB's order).

    With ``shared=True`` the inputs share one denominator F (module
    docstring): ``nf`` is then its one order, ``(nf,)``, and θ is ``[a, b_1,
    …, b_nu, c, d, f]``.
    """

    na: int
    nb: tuple[int, ...]
    nc: int
    nd: int
    nf: tuple[int, ...]
    nk: tuple[int, ...]
    shared: bool = False

    def __post_init__(self) -> None:
        if self.shared and len(self.nf) != 1:
            raise ValueError(
                f"a shared denominator has one order: nf must be (n,); got nf = {self.nf}"
            )

    @property
    def n_inputs(self) -> int:
        """Number of inputs."""
        return len(self.nb)

    def denominator_of(self, j: int) -> int:
        """Index in ``nf`` (and in :attr:`Polynomials.F`) of input j's denominator."""
        return 0 if self.shared else j

    def path_nf(self, j: int) -> int:
        """Order of input j's denominator."""
        return self.nf[self.denominator_of(j)]

    @property
    def n_params(self) -> int:
        """Number of parameters."""
        return self.na + sum(self.nb) + self.nc + self.nd + sum(self.nf)

    @property
    def n_initial(self) -> int:
        """Initial conditions of one experiment: the order of the whole difference equation.

        The degree of ``C D A Π F_j`` and of each ``D B_j Π_{l≠j} F_l`` (the
        model's one difference equation), the length of ``ω`` (module
        docstring); also the number of samples a prediction needs to settle
        the model's state. With a shared F the equation is ``C F e = D A F y -
        D Σ_j B_j u_j``: of the degree of ``C F``, ``D A F`` and each ``D B_j``.
        """
        sf = sum(self.nf)
        degs = [self.na + self.nd + sf, self.nc + sf]
        for j in range(self.n_inputs):
            if self.nb[j]:
                others = 0 if self.shared else sf - self.nf[j]  # the other paths' F_l
                degs.append(self.nd + self.nk[j] + self.nb[j] - 1 + others)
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
        """Readable name of each entry of θ: ``a1``, ``b(ref1)2``, ``c1``, ``f(ref2)1``, ….

        A shared denominator's coefficients are ``f1``, ``f2``, … (no input's).
        """
        names: list[str] = []
        for (kind, j), sl in self.slices().items():
            n = sl.stop - sl.start
            if kind == "b":
                names += [f"b({input_names[j]}){self.nk[j] + k}" for k in range(n)]
            elif kind == "f" and not self.shared:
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
        F = tuple(monic(("f", k)) for k in range(len(self.nf)))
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
        for k in range(len(self.nf)):
            put(("f", k), p.F[k][1:])
        return theta

    def stabilise(self, theta: np.ndarray) -> np.ndarray:
        """θ with the roots of C, D and every F reflected inside the unit circle."""
        theta = theta.copy()
        for key, sl in self.slices().items():
            if key[0] in ("c", "d", "f") and sl.stop > sl.start:
                poly = reflect_unstable_roots(np.concatenate([[1.0], theta[sl]]))
                theta[sl] = poly[1:]
        return theta


def _lag(x: np.ndarray, lag: int) -> np.ndarray:
    """``x(t - lag)`` with zeros before the record."""
    if lag == 0:
        return x
    out = np.zeros_like(x)
    out[lag:] = x[: x.size - lag]
    return out


def _filter(b: np.ndarray, a: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``(b(q) / a(q)) x`` from rest (a monic); trivial filters cost nothing."""
    if a.size == 1:
        if b.size == 1:
            return x if b[0] == 1.0 else b[0] * x
        return np.convolve(x, b)[: x.size]
    return scipy.signal.lfilter(b, a, x)


_ONE = np.ones(1)


def _through_paths(x: np.ndarray, C: np.ndarray, F: Sequence[np.ndarray]) -> np.ndarray:
    """``x / (C Π_j F_j)`` as a cascade of the separate filters (never one product polynomial)."""
    out = _filter(_ONE, C, x)
    for Fj in F:
        out = _filter(_ONE, Fj, out)
    return out


@dataclass(frozen=True)
class _Errors:
    """One experiment's prediction errors at θ and the signals the Jacobian reads."""

    e: np.ndarray
    paths: tuple[np.ndarray, ...]  # per denominator k: s_k = (B_k / F_k) u_k, or (Σ B_j u_j) / F
    v: np.ndarray  # A y - Σ s_j
    free: np.ndarray  # ψ, the estimated free response (zeros with "zero")
    basis: np.ndarray | None  # orthonormal basis of the free responses (None with "zero")
    rows: int  # the free responses are zero to round-off after this many samples
    projected: bool = True  # the Jacobian is projected off the free responses ("estimate")


def _errors_one(
    orders: PolynomialOrders, p: Polynomials, y: np.ndarray, u: np.ndarray,
    initial: InitialCondition,
) -> _Errors:  # fmt: skip
    n = y.size
    paths = _paths(orders, p, u, n)
    v = _filter(p.A, _ONE, y) - sum(paths, np.zeros(n))
    e0 = _filter(p.D, p.C, v)
    m = min(orders.n_initial, n)
    if initial == "zero" or m == 0:
        return _Errors(e0, paths, v, np.zeros(n), None, 0)
    impulse = np.zeros(n)
    impulse[0] = 1.0
    h = _through_paths(impulse, p.C, p.F)
    rows = _support(h, m)
    free_basis = np.zeros((rows, m), order="F")
    for k in range(m):
        free_basis[k:, k] = h[: rows - k]
    basis = _orthonormal(free_basis)
    free = np.zeros(n)
    free[:rows] = -(basis @ (basis.T @ e0[:rows]))
    return _Errors(e0 + free, paths, v, free, basis, rows, initial == "estimate")


def _paths(
    orders: PolynomialOrders, p: Polynomials, u: np.ndarray, n: int
) -> tuple[np.ndarray, ...]:
    """The simulated paths from rest, one per denominator (module docstring).

    Per input: ``s_j = (B_j / F_j) u_j``; shared: ``s = (1/F) Σ_j B_j u_j``,
    the inputs summed through their B_j and filtered by F once.
    """
    if not orders.shared:
        return tuple(
            _filter(p.B[j], p.F[j], u[:, j]) if orders.nb[j] else np.zeros(n)
            for j in range(orders.n_inputs)
        )
    driven = np.zeros(n)
    for j in range(orders.n_inputs):
        if orders.nb[j]:
            driven += _filter(p.B[j], _ONE, u[:, j])
    return (_filter(_ONE, p.F[0], driven),)


def _support(h: np.ndarray, m: int) -> int:
    """Samples after which every lag < m of the impulse response h is zero to round-off.

    The energy of h after sample ``T - m`` is below ``1e-32`` of its total:
    the free responses are exact to double precision on the first T
    samples and negligible after (a stable model's response decays).
    """
    energy = h * h
    if not np.all(np.isfinite(energy)):
        return h.size
    tail = np.cumsum(energy[::-1])[::-1]  # tail[t] = Σ_{s ≥ t} h(s)²
    after = np.flatnonzero(tail <= 1e-32 * tail[0])
    return int(min(h.size, (after[0] if after.size else h.size) + m))


def _orthonormal(X: np.ndarray) -> np.ndarray:
    """An orthonormal basis of the column space of X.

    Cholesky QR twice (accurate to round-off while X's condition number is
    below about 1e7, and a few times faster than Householder QR on these
    tall matrices); column-pivoted QR, which drops round-off columns, when
    the first pass shows X worse conditioned.
    """
    norms = np.sqrt(np.einsum("ij,ij->j", X, X))
    if not np.all(norms > 0):
        X = X[:, norms > 0]
        norms = norms[norms > 0]
    if X.shape[1] == 0:
        return X
    X = X / norms
    try:
        Q = X @ np.linalg.inv(np.linalg.cholesky(X.T @ X)).T
        gram = Q.T @ Q
        if np.abs(gram - np.eye(gram.shape[0])).max() < 0.1:
            return Q @ np.linalg.inv(np.linalg.cholesky(gram)).T
    except np.linalg.LinAlgError:
        pass
    Q, R, _ = scipy.linalg.qr(X, mode="economic", pivoting=True, check_finite=False)
    d = np.abs(np.diag(R))
    rank = int(np.sum(d > d[0] * max(X.shape) * np.finfo(float).eps))
    return Q[:, :rank]


def prediction_errors(
    orders: PolynomialOrders, theta: np.ndarray, data: Sequence[tuple[np.ndarray, np.ndarray]],
    initial: InitialCondition = "estimate",
) -> np.ndarray:  # fmt: skip
    """The one-step prediction errors e(t) of every experiment ``(y, u)``, stacked."""
    _check_initial(initial)
    return _stacked_errors(_evaluate(orders, np.asarray(theta, dtype=float), data, initial))


def _check_initial(initial: object) -> None:
    if initial not in INITIAL_CONDITIONS:
        raise ValueError(
            f"initial_condition must be one of {', '.join(map(repr, INITIAL_CONDITIONS))}; "
            f"got {initial!r}"
        )


def _jacobian_one(
    orders: PolynomialOrders, p: Polynomials, y: np.ndarray, u: np.ndarray, ev: _Errors
) -> np.ndarray:
    """∂e/∂θ of one experiment (module docstring; Ljung Sec. 10.3), projected with "estimate"."""
    n = y.size
    raw = np.zeros((n, orders.n_params), order="F")
    col = 0

    def put(g: np.ndarray, lags: range) -> None:
        nonlocal col
        for lag in lags:
            raw[lag:, col] = g[: n - lag]
            col += 1

    if orders.na:
        put(_filter(p.D, p.C, y), range(1, orders.na + 1))
    for j in range(orders.n_inputs):
        if orders.nb[j]:
            uf = _filter(p.D, p.C, _filter(_ONE, p.F[orders.denominator_of(j)], u[:, j]))
            put(-uf, range(orders.nk[j], orders.nk[j] + orders.nb[j]))
    if orders.nc:
        put(-_filter(_ONE, p.C, ev.e), range(1, orders.nc + 1))
    if orders.nd:
        put(_filter(_ONE, p.C, ev.v), range(1, orders.nd + 1))
    for k, nf in enumerate(orders.nf):  # one block per denominator F_k (F alone when shared)
        if nf:
            through = _filter(p.D, p.C, _filter(_ONE, p.F[k], ev.paths[k]))  # (D / (C F_k)) s_k
            put(through - _filter(_ONE, p.F[k], ev.free), range(1, nf + 1))
    if ev.basis is not None and ev.projected:
        top = raw[: ev.rows]
        top -= ev.basis @ (ev.basis.T @ top)
    return raw


def _evaluate(
    orders: PolynomialOrders, theta: np.ndarray, data: Sequence[tuple[np.ndarray, np.ndarray]],
    initial: InitialCondition,
) -> list[_Errors]:  # fmt: skip
    """Every experiment's prediction errors at θ."""
    p = orders.unpack(theta)
    return [_errors_one(orders, p, y, u, initial) for y, u in data]


def _stacked_jacobian(
    orders: PolynomialOrders, theta: np.ndarray, data: Sequence[tuple[np.ndarray, np.ndarray]],
    evs: list[_Errors],
) -> np.ndarray:  # fmt: skip
    p = orders.unpack(theta)
    blocks = [_jacobian_one(orders, p, y, u, ev) for (y, u), ev in zip(data, evs, strict=True)]
    return blocks[0] if len(blocks) == 1 else np.vstack(blocks)


def _stacked_errors(evs: list[_Errors]) -> np.ndarray:
    return evs[0].e if len(evs) == 1 else np.concatenate([ev.e for ev in evs])


def jacobian(
    orders: PolynomialOrders, theta: np.ndarray, data: Sequence[tuple[np.ndarray, np.ndarray]],
    initial: InitialCondition = "estimate",
) -> np.ndarray:  # fmt: skip
    """The analytic ∂e/∂θ (rows: every sample of every experiment; one column per parameter).

    With ``"estimate"`` it is Kaufman's Jacobian of the criterion with the
    initial conditions projected out: each column with its component along
    the free responses removed.
    """
    _check_initial(initial)
    theta = np.asarray(theta, dtype=float)
    return _stacked_jacobian(orders, theta, data, _evaluate(orders, theta, data, initial))


@dataclass(frozen=True)
class Fit:
    """The outcome of :func:`minimise` for one output.

    Attributes
    ----------
    theta : ndarray (p,)
        The estimate.
    errors : ndarray
        The prediction errors at the estimate (every sample, experiments stacked).
    jacobian : ndarray (rows, p)
        ∂e/∂θ at the estimate (projected off the free responses unless ``"zero"``).
    n_iter : int
        Levenberg-Marquardt iterations taken.
    stop_reason : str
        Why the iterations stopped.
    converged : bool
        True when the stop was the tolerance (not the iteration limit or a
        step that no damping could make descend).
    initial_loss : float
        V at the initial estimate (mean squared prediction error).
    initial_condition : str
        How the initial conditions entered the criterion (module docstring).
    n_initial_conditions : int
        Initial conditions estimated, over all experiments (0 with ``"zero"``).
    start : str
        Which initial estimate the minimisation started from.
    """

    theta: np.ndarray
    errors: np.ndarray
    jacobian: np.ndarray
    n_iter: int
    stop_reason: str
    converged: bool
    initial_loss: float
    initial_condition: str = "estimate"
    n_initial_conditions: int = 0
    start: str = "given"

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
        """Unbiased estimate of the innovation variance ``Σ e² / (N - p - n_ω)``."""
        dof = self.nobs - self.n_params - self.n_initial_conditions
        return float(self.errors @ self.errors) / max(1, dof)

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


class _Criterion:
    """One output's prediction-error criterion as :func:`estimators.gauss_newton.minimise` sees it.

    The residuals are the prediction errors of every experiment, stacked; a
    step moves θ and reflects the unstable roots of C, D and every F inside
    the unit circle (:meth:`PolynomialOrders.stabilise`); every θ is admissible.
    """

    def __init__(
        self, orders: PolynomialOrders, data: Sequence[tuple[np.ndarray, np.ndarray]],
        initial: InitialCondition,
    ) -> None:  # fmt: skip
        self.orders, self.data, self.initial = orders, data, initial

    def evaluate(self, theta: np.ndarray) -> tuple[np.ndarray, list[_Errors]]:
        """The stacked prediction errors at θ and each experiment's signals."""
        with np.errstate(all="ignore"):
            evs = _evaluate(self.orders, theta, self.data, self.initial)
        return _stacked_errors(evs), evs

    def linearise(
        self, theta: np.ndarray, evs: list[_Errors] | None
    ) -> tuple[np.ndarray, np.ndarray, list[_Errors]]:
        """The prediction errors, their Jacobian and the experiments' signals at θ."""
        if evs is None:
            _, evs = self.evaluate(theta)
        with np.errstate(all="ignore"):
            J = _stacked_jacobian(self.orders, theta, self.data, evs)
        return _stacked_errors(evs), J, evs

    def move(self, theta: np.ndarray, step: np.ndarray, at: list[_Errors]) -> np.ndarray:
        """θ + step with the unstable roots reflected inside."""
        return self.orders.stabilise(theta + step)

    def admissible(self, theta: np.ndarray) -> bool:
        """Every (stabilised) θ is."""
        return True


#: Relative eigenvalue of the scaled normal equations below which a direction is not stepped along.
NULL_SPACE = 1e-13


def _normal_equations(jacobian: np.ndarray, residuals: np.ndarray) -> gauss_newton.StepSolver:
    return gauss_newton.NormalEquations(jacobian, residuals, NULL_SPACE)


def _options(
    data: Sequence[tuple[np.ndarray, np.ndarray]], tol: float, max_iter: int
) -> gauss_newton.Options:
    """The search of the module docstring: Nielsen's damping from the first step, μ up to
    1e16 times the curvature, the post-step tests, and the data's round-off floor."""
    return gauss_newton.Options(
        tol=tol,
        max_iter=max_iter,
        # errors at this level are round-off: the data are fitted exactly (-240 dB)
        floor=0.5 * ROUND_OFF**2 * sum(float(y @ y) for y, _ in data),
        solver=_normal_equations,
        damping=gauss_newton.Damping(max_ratio=1e16),
        step_tol=1e-12,
        decrease_test=True,
        test_last_iterate=False,
        no_descent_slack=1e3,
    )


def _reason(out: gauss_newton.Outcome[list[_Errors]], tol: float, max_iter: int) -> str:
    """Why the minimisation stopped, in words."""
    Stop, V, before = gauss_newton.Stop, out.criterion, out.previous_criterion
    if out.stop is Stop.NOT_FINITE:
        return "stopped: the initial estimate's prediction errors are not finite"
    if out.stop is Stop.NO_PARAMETERS:
        return "no parameters to estimate"
    if out.stop is Stop.ROUND_OFF:
        return "converged: the prediction errors are at round-off"
    if out.stop is Stop.GAIN:
        return (
            f"converged: the Gauss-Newton step would lower the loss by {out.gain / V:.2e} "
            f"(relative) <= tol = {tol:g}"
        )
    if out.stop is Stop.NO_DESCENT:
        return (
            "stopped: no damped step lowers the loss (the estimate is at a minimum to "
            "round-off, or against a stability boundary)"
        )
    if out.stop is Stop.SMALL_STEP:
        return "converged: the step is below round-off"
    if out.stop is Stop.SMALL_DECREASE:
        return (
            f"converged: the last step lowered the loss by {(before - V) / before:.2e} "
            f"(relative), predicted {out.predicted / before:.2e}, both <= tol = {tol:g}"
        )
    return f"reached max_iter = {max_iter} iterations"


def minimise(
    orders: PolynomialOrders,
    theta0: np.ndarray,
    data: Sequence[tuple[np.ndarray, np.ndarray]],
    *,
    initial: InitialCondition = "estimate",
    tol: float = 1e-10,
    max_iter: int = 100,
    start: str = "given",
) -> Fit:
    """Levenberg-Marquardt minimisation of ``½ Σ e(t)²`` (module docstring).

    The search is :func:`estimators.gauss_newton.minimise` on the normal
    equations, with the roots of C, D and every F reflected inside the unit
    circle after every step.

    Parameters
    ----------
    orders : PolynomialOrders
        The model's orders.
    theta0 : ndarray
        Initial estimate (made stable first).
    data : sequence of ``(y, u)``
        One output ``y`` (N,) and the inputs ``u`` (N, nu) of each experiment.
    initial : {"estimate", "zero", "backcast"}
        How the initial conditions enter the criterion (module docstring).
    tol : float
        Stop when the Gauss-Newton step would lower V by less than ``tol · V``,
        or the last accepted step lowered it by less.
    max_iter : int
        Largest number of iterations.
    start : str
        The name of the initial estimate, kept in the :class:`Fit`.

    Returns
    -------
    Fit
        The estimate, its prediction errors and Jacobian, and how the search
        went; ``n_iter`` counts the iterations taken, a last one that found
        no step included.
    """
    _check_initial(initial)
    theta = orders.stabilise(np.asarray(theta0, dtype=float))
    criterion = _Criterion(orders, data, initial)
    out = gauss_newton.minimise(criterion, theta, _options(data, tol, max_iter))
    evs, final = out.at, out.jacobian
    if initial == "backcast":  # ω was estimated from these data: the projected Jacobian
        projected = [dataclasses.replace(ev, projected=True) for ev in evs]
        _, final, _ = criterion.linearise(out.theta, projected)
    n_free = sum(0 if ev.basis is None else ev.basis.shape[1] for ev in evs)
    n_iter = out.n_iter + (out.stop is gauss_newton.Stop.NO_DESCENT)
    initial_loss = 2 * out.initial_criterion / max(1, out.residuals.size)
    return Fit(
        out.theta, out.residuals, final, n_iter, _reason(out, tol, max_iter), out.converged,
        initial_loss, initial, n_free, start,
    )  # fmt: skip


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
