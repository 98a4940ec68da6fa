"""The prediction-error criterion of a model in innovations form, its gradient and minimiser.

The one-step predictor of the innovations form (:mod:`estimators.statespace`)

.. math::

    \\hat x(t+1) = (A - KC)\\,\\hat x(t) + (B - KD)\\,u(t) + K\\,y(t), \\qquad
    \\varepsilon(t) = y(t) - C\\,\\hat x(t) - D\\,u(t)

gives the prediction errors ε(θ) of the *fully parameterised* model
θ = (A, B, C, D, K, x̂(0) per experiment) (Ljung, *System Identification*,
2nd ed., Sec. 4.3 and 10.3; MATLAB ``ssest``). The criterion is

.. math::

    V(\\theta) = \\tfrac12 \\sum_t \\varepsilon(t)^T \\Lambda^{-1} \\varepsilon(t),

with Λ a fixed weighting — the innovations covariance of the starting
model, which makes V the Gaussian negative log-likelihood up to constants.

**Gradient.** The sensitivities ``S(t) = ∂x̂(t)/∂θ`` obey the predictor's own
recursion, forced by the derivative of its matrices (:func:`errors_and_jacobian`):
an entry ``A_ij`` forces ``e_i x̂_j(t)``, ``B_ij`` forces ``e_i u_j(t)``,
``K_ij`` forces ``e_i ε_j(t)``, ``C_ij`` forces ``-K_{:,i} x̂_j(t)`` and enters
ε_i directly as ``-x̂_j(t)``, ``D_ij`` likewise with ``u_j``; an initial state
starts ``S(0)`` at the identity. The Jacobian is exact (a test compares it
with finite differences).

**Over-parameterisation.** Every similarity transform ``T`` gives the same
predictor, so the Jacobian has an ``n²``-dimensional null space. The
Levenberg-Marquardt step (:mod:`estimators.gauss_newton`, on the QR/SVD
factorisation) is taken along the directions that change the predictor
(:func:`coordinate_free_basis`) and in the row space of the column-scaled
Jacobian only (singular values below :data:`NULL_SPACE` of the largest are
dropped): the minimum-norm step, which moves the model and not its
coordinates — McKelvey's data-driven local coordinates. A step whose
predictor ``A - KC`` is not stable is refused (the damping grows), so the
criterion is always that of a stable predictor; with ``stable_model`` a step
whose A is not stable is refused as well, so a search that starts from a
stable model ends at one (a stabilised prediction-error refinement: with K ≠ 0
the predictor can be stable while the simulation ``x(t+1) = A x + B u``
diverges).

**Initial states.** ε is affine in the initial state of each experiment,
``ε = ε₀ - Φ x̂(0)`` with ``Φ(t) = C (A - KC)ᵗ``: :func:`minimise` eliminates
them (variable projection, Golub-Pereyra; Kaufman's Jacobian — the
sensitivities at fixed x̂(0) projected off Φ's columns), so that the
strongly nonlinear coupling of A and x̂(0) never slows the search.

**Covariance.** At the optimum ``cov θ = σ̂² (JᵀJ)⁺`` with ``σ̂²`` the whitened
residual variance; its pseudo-inverse is the covariance in the coordinates
of the estimate's row space, from which the covariance of every
coordinate-free quantity (the frequency response,
:func:`frequency_response_covariance`) follows by the delta method.
"""

from __future__ import annotations

import dataclasses

import numba
import numpy as np

from estimators import gauss_newton

__all__ = [
    "Minimised",
    "Parameters",
    "errors_and_jacobian",
    "frequency_response_std",
    "minimise",
    "stable",
    "whitening",
]

#: Relative singular value below which a direction of the Jacobian is a change of coordinates.
NULL_SPACE = 1e-6
#: A step that lowers 2V (-2 log-likelihood for Gaussian innovations of covariance Λ, up to a
#: constant) by less than this is statistically insignificant; two in a row stop the search.
INSIGNIFICANT = 1.0
#: Mean square of the whitened errors against the data's below which they are at round-off.
ROUND_OFF = 1e-18


@dataclasses.dataclass(frozen=True)
class Parameters:
    """Which matrices of the innovations form are free, and their sizes.

    Attributes
    ----------
    n, nu, ny : int
        States, inputs, outputs.
    feedthrough : bool
        D is estimated (else fixed at zero).
    noise_model : bool
        K is estimated (else fixed at zero: an output-error model).
    n_experiments : int
        Experiments, each with its own initial state when ``initial_states``.
    initial_states : bool
        x̂(0) of every experiment is estimated (else zero).
    """

    n: int
    nu: int
    ny: int
    feedthrough: bool
    noise_model: bool
    n_experiments: int
    initial_states: bool

    @property
    def sizes(self) -> tuple[int, int, int, int, int, int]:
        """Number of free entries of A, B, C, D, K and of the initial states."""
        n, nu, ny = self.n, self.nu, self.ny
        return (
            n * n,
            n * nu,
            ny * n,
            ny * nu if self.feedthrough else 0,
            n * ny if self.noise_model else 0,
            n * self.n_experiments if self.initial_states else 0,
        )

    @property
    def n_parameters(self) -> int:
        """Length of θ."""
        return sum(self.sizes)

    @property
    def n_model_parameters(self) -> int:
        """Length of θ without the initial states."""
        return sum(self.sizes[:5])

    def pack(
        self,
        A: np.ndarray,
        B: np.ndarray,
        C: np.ndarray,
        D: np.ndarray,
        K: np.ndarray,
        x0: list[np.ndarray],
    ) -> np.ndarray:
        """θ from the matrices (entries row by row)."""
        parts = [A.ravel(), B.ravel(), C.ravel()]
        if self.feedthrough:
            parts.append(D.ravel())
        if self.noise_model:
            parts.append(K.ravel())
        if self.initial_states:
            parts.extend(np.asarray(x, dtype=float).ravel() for x in x0)
        return np.concatenate(parts).astype(np.float64)

    def unpack(
        self, theta: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, list[np.ndarray]]:
        """``(A, B, C, D, K, initial states)`` from θ."""
        n, nu, ny = self.n, self.nu, self.ny
        edges = np.cumsum((0, *self.sizes))
        A = theta[edges[0] : edges[1]].reshape(n, n)
        B = theta[edges[1] : edges[2]].reshape(n, nu)
        C = theta[edges[2] : edges[3]].reshape(ny, n)
        D = theta[edges[3] : edges[4]].reshape(ny, nu) if self.feedthrough else np.zeros((ny, nu))
        K = theta[edges[4] : edges[5]].reshape(n, ny) if self.noise_model else np.zeros((n, ny))
        if self.initial_states:
            x0 = [
                theta[edges[5] + k * n : edges[5] + (k + 1) * n] for k in range(self.n_experiments)
            ]
        else:
            x0 = [np.zeros(n) for _ in range(self.n_experiments)]
        return A, B, C, D, K, x0


@numba.njit(cache=True, inline="always")
def _innovation(C, D, x, u, y, t, eps):  # pragma: no cover - compiled
    """``ε(t) = y(t) - C x̂(t) - D u(t)`` into ``eps``."""
    for i in range(C.shape[0]):
        acc = y[t, i]
        for k in range(C.shape[1]):
            acc -= C[i, k] * x[k]
        for k in range(D.shape[1]):
            acc -= D[i, k] * u[t, k]
        eps[i] = acc


@numba.njit(cache=True, inline="always")
def _predict(Ab, Bb, K, x, u, y, t, xn):  # pragma: no cover - compiled
    """``x̂ ← Ā x̂ + B̄ u(t) + K y(t)`` (``xn`` a scratch vector)."""
    n = Ab.shape[0]
    for i in range(n):
        acc = 0.0
        for k in range(n):
            acc += Ab[i, k] * x[k]
        for k in range(Bb.shape[1]):
            acc += Bb[i, k] * u[t, k]
        for k in range(K.shape[1]):
            acc += K[i, k] * y[t, k]
        xn[i] = acc
    for i in range(n):
        x[i] = xn[i]


@numba.njit(cache=True, inline="always")
def _output_directions(PC, PD, x, u, t, XC):  # pragma: no cover - compiled
    """``(∂C) x̂ + (∂D) u(t)`` along each direction into ``XC`` (ny, d), direction innermost."""
    d = XC.shape[1]
    for r in range(XC.shape[0]):
        for c in range(d):
            XC[r, c] = 0.0
        for j in range(PC.shape[1]):
            xj = x[j]
            for c in range(d):
                XC[r, c] += PC[r, j, c] * xj
        for j in range(PD.shape[1]):
            uj = u[t, j]
            for c in range(d):
                XC[r, c] += PD[r, j, c] * uj


@numba.njit(cache=True, inline="always")
def _error_sensitivity(C, S, XC, jac, t):  # pragma: no cover - compiled
    """``∂ε(t)/∂η = -C S - (∂C) x̂ - (∂D) u`` into ``jac[t]``."""
    d = XC.shape[1]
    for r in range(C.shape[0]):
        for c in range(d):
            jac[t, r, c] = -XC[r, c]
        for k in range(C.shape[1]):
            crk = C[r, k]
            for c in range(d):
                jac[t, r, c] -= crk * S[k, c]


@numba.njit(cache=True)
def _sensitivities(
    A, B, C, D, K, u, y, x0, PA, PB, PC, PD, PK, P0, errors, jac
):  # pragma: no cover - compiled
    """Prediction errors (N, ny) and ∂ε/∂η (N, ny, d) of one experiment along θ = θ₀ + P η.

    ``PA`` (n, n, d), ``PB`` (n, nu, d), ``PC`` (ny, n, d), ``PD`` (ny, nu, d),
    ``PK`` (n, ny, d) and ``P0`` (n, d) are the rows of the basis P for each
    matrix and for this experiment's initial state (module docstring). With
    ``d = 0`` it is the predictor alone: the prediction errors.
    """
    n = A.shape[0]
    ny = C.shape[0]
    nu = B.shape[1]
    d = jac.shape[2]
    Ab = A - K @ C
    Bb = B - K @ D
    x = x0.copy()
    xn = np.empty(n)
    eps = np.empty(ny)
    if d == 0:  # the predictor alone (a loop of its own: it compiles to a tighter one)
        for t in range(u.shape[0]):
            _innovation(C, D, x, u, y, t, eps)
            for i in range(ny):
                errors[t, i] = eps[i]
            _predict(Ab, Bb, K, x, u, y, t, xn)
        return
    S = P0.copy()
    Sn = np.empty((n, d))
    XC = np.empty((ny, d))
    for t in range(u.shape[0]):
        _innovation(C, D, x, u, y, t, eps)
        for i in range(ny):
            errors[t, i] = eps[i]
        _output_directions(PC, PD, x, u, t, XC)
        _error_sensitivity(C, S, XC, jac, t)
        # S(t+1) = Ā S(t) + (∂A) x̂ + (∂B) u - K[(∂C) x̂ + (∂D) u] + (∂K) ε (kept in this loop:
        # as a function of its own it compiles to a slower one)
        for i in range(n):
            for c in range(d):
                Sn[i, c] = 0.0
            for k in range(n):
                a = Ab[i, k]
                xk = x[k]
                for c in range(d):
                    Sn[i, c] += a * S[k, c] + PA[i, k, c] * xk
            for j in range(nu):
                uj = u[t, j]
                for c in range(d):
                    Sn[i, c] += PB[i, j, c] * uj
            for r in range(ny):
                kr = K[i, r]
                er = eps[r]
                for c in range(d):
                    Sn[i, c] += PK[i, r, c] * er - kr * XC[r, c]
        _predict(Ab, Bb, K, x, u, y, t, xn)
        for i in range(n):
            for c in range(d):
                S[i, c] = Sn[i, c]


@numba.njit(cache=True)
def _markov(A, C, N):  # pragma: no cover - compiled
    """``C Aᵗ`` for t = 0 .. N - 1, shape (N, ny, n): the free response of each state."""
    ny, n = C.shape
    out = np.empty((N, ny, n))
    M = C.copy()
    for t in range(N):
        out[t] = M
        M = M @ A
    return out


Data = list[tuple[np.ndarray, np.ndarray]]  # (y (N, ny), u (N, nu)) per experiment


def errors_and_jacobian(
    layout: Parameters,
    theta: np.ndarray,
    data: Data,
    jacobian: bool = True,
    basis: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """ε(θ) stacked over experiments (rows = samples × outputs) and its Jacobian.

    One compiled loop, the predictor with its sensitivities, gives both; without
    the Jacobian it runs along no direction (the predictor alone).

    Parameters
    ----------
    layout : Parameters
        Which matrices θ holds.
    theta : ndarray
        The parameters (initial states included when ``layout`` has them).
    data : list of ``(y, u)``
        The outputs (N, ny) and inputs (N, nu) of each experiment.
    jacobian : bool
        Compute the Jacobian as well.
    basis : ndarray (p, d) or None
        The directions ``P`` of the Jacobian ``∂ε/∂θ · P`` (None: every
        parameter, P = I).

    Returns
    -------
    errors : ndarray (rows,)
        The prediction errors, sample by sample, outputs innermost.
    jacobian : ndarray (rows, d) or None
        Their Jacobian (None without ``jacobian``).
    """
    A, B, C, D, K, x0 = layout.unpack(np.asarray(theta, dtype=np.float64))
    A, B, C, D, K = (np.ascontiguousarray(M) for M in (A, B, C, D, K))
    n, nu, ny = layout.n, layout.nu, layout.ny
    if not jacobian:
        P = np.zeros((layout.n_parameters, 0))
    else:
        P = np.eye(layout.n_parameters) if basis is None else np.asarray(basis, np.float64)
    d = P.shape[1]
    edges = np.cumsum((0, *layout.sizes))

    def rows(k: int, shape: tuple[int, int]) -> np.ndarray:
        part = P[edges[k] : edges[k + 1]]
        if part.shape[0] == 0:
            return np.zeros((*shape, d))
        return np.ascontiguousarray(part.reshape(*shape, d))

    blocks = (rows(0, (n, n)), rows(1, (n, nu)), rows(2, (ny, n)), rows(3, (ny, nu)),
              rows(4, (n, ny)))  # fmt: skip
    errs, jacs = [], []
    for k, (y, u) in enumerate(data):
        e = np.empty(y.shape)
        J = np.empty((y.shape[0], ny, d))
        start = np.ascontiguousarray(x0[k], dtype=np.float64)
        at = edges[5] + k * n
        first = P[at : at + n] if layout.initial_states else np.zeros((n, d))
        _sensitivities(A, B, C, D, K, u, y, start, *blocks, np.ascontiguousarray(first), e, J)
        errs.append(e.reshape(-1))
        jacs.append(J.reshape(y.size, d))
    return np.concatenate(errs), (np.vstack(jacs) if jacobian else None)


def coordinate_free_basis(layout: Parameters, theta: np.ndarray) -> np.ndarray:
    """An orthonormal basis (p × d) of the directions that change the predictor.

    A similarity transform ``T = I + E`` moves θ along ``δA = EA - AE``,
    ``δB = EB``, ``δC = -CE``, ``δK = EK``, ``δx₀ = Ex₀`` (``δD = 0``) and
    leaves every prediction unchanged; these ``n²`` directions are removed
    (McKelvey's data-driven local coordinates).
    """
    A, B, C, D, K, x0 = layout.unpack(theta)
    n = layout.n
    p = layout.n_parameters
    if n == 0:
        return np.eye(p)
    Q = np.empty((p, n * n))
    for a in range(n):
        for b in range(n):
            E = np.zeros((n, n))
            E[a, b] = 1.0
            Q[:, a * n + b] = layout.pack(E @ A - A @ E, E @ B, -C @ E, np.zeros_like(D), E @ K,
                                          [E @ x for x in x0])  # fmt: skip
    U, sv, _ = np.linalg.svd(Q, full_matrices=True)
    rank = int(np.count_nonzero(sv > sv[0] * 1e-10)) if sv.size and sv[0] > 0 else 0
    return U[:, rank:]


@dataclasses.dataclass(frozen=True)
class Minimised:
    """The outcome of :func:`minimise`.

    Attributes
    ----------
    theta : ndarray
        The estimate.
    loss : float
        V(θ)/(N·ny): the mean whitened squared prediction error.
    initial_loss : float
        The same at the start.
    n_iter : int
        Accepted iterations.
    converged : bool
        The stop was a criterion, not the iteration limit.
    stop_reason : str
        Why the iterations stopped.
    covariance : ndarray (m, m)
        ``σ̂² (JᵀJ)⁺`` of the model's entries (A, B, C, D, K: the initial
        states are eliminated) at the estimate (module docstring).
    rank : int
        Directions of θ the data determine (p minus the similarity null space).
    """

    theta: np.ndarray
    loss: float
    initial_loss: float
    n_iter: int
    converged: bool
    stop_reason: str
    covariance: np.ndarray
    rank: int


def stable(M: np.ndarray) -> bool:
    """All eigenvalues of M strictly inside the unit circle (an empty M is stable)."""
    return M.size == 0 or bool(np.max(np.abs(np.linalg.eigvals(M))) < 1.0)


def _stable(layout: Parameters, theta: np.ndarray, model: bool = False) -> bool:
    """The predictor ``A - KC`` is stable (and, with ``model``, A itself)."""
    A, _, C, _, K, _ = layout.unpack(theta)
    return stable(A - K @ C) and (not model or stable(A))


def whitening(cov: np.ndarray, output_variance: float) -> np.ndarray:
    """``L⁻¹`` with ``L Lᵀ = Λ``: Λ the innovations covariance, floored at 1e-12 of the
    outputs' variance so that noise-free data (Λ at round-off) still give a weighting."""
    ny = cov.shape[0]
    lam = (cov + cov.T) / 2 + 1e-12 * max(output_variance, 1e-300) * np.eye(ny)
    return np.linalg.inv(np.linalg.cholesky(lam))


class _Criterion:
    """The whitened prediction errors of the innovations form for
    :func:`estimators.gauss_newton.minimise` (module docstring).

    θ holds the model's entries only: the initial states are eliminated by
    variable projection. ε is affine in x̂(0), ``ε = ε₀ - Φ x̂(0)`` with
    ``Φ(t) = C (A - KC)ᵗ``; the initial states are the least-squares ones at
    every θ, and the Jacobian is Kaufman's: the sensitivities at fixed x̂(0)
    (along the coordinate-free directions P of the iterate), projected off
    the columns of Φ (pem uses the same) unless ``project`` is False. A step
    η of those coordinates moves θ to ``θ + P η``; a θ whose predictor
    (with ``stable_model`` also whose A) is not stable is not admissible.
    """

    def __init__(
        self, layout: Parameters, data: Data, weight: np.ndarray, project: bool,
        stable_model: bool,
    ) -> None:  # fmt: skip
        self.layout, self.data, self.weight = layout, data, weight
        self.model = dataclasses.replace(layout, initial_states=False)
        self.project, self.stable_model = project, stable_model

    def _start(
        self, theta: np.ndarray, y: np.ndarray, u: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """One experiment's whitened ε₀, least-squares x̂(0) and whitened Φ (None: none)."""
        layout, weight = self.layout, self.weight
        A, _, C, _, K, _ = self.model.unpack(theta)
        e0, _ = errors_and_jacobian(self.model, theta, [(y, u)], jacobian=False)
        e0 = (e0.reshape(-1, layout.ny) @ weight.T).ravel()
        x0, phi = np.zeros(layout.n), None
        if layout.initial_states and layout.n:
            with np.errstate(all="ignore"):
                phi = np.einsum("ij,tjn->tin", weight, _markov(A - K @ C, C, y.shape[0]))
            phi = phi.reshape(-1, layout.n)
            if np.all(np.isfinite(phi)):
                x0 = np.linalg.lstsq(phi, e0, rcond=None)[0]
            else:
                phi = None
        return e0, x0, phi

    def evaluate(self, theta: np.ndarray) -> tuple[np.ndarray, list[np.ndarray]]:
        """The whitened errors ``ε₀ - Φ x̂(0)`` (one predictor run) and the initial states."""
        errs, x0s = [], []
        for y, u in self.data:
            e0, x0, phi = self._start(theta, y, u)
            errs.append(e0 if phi is None else e0 - phi @ x0)
            x0s.append(x0)
        return np.concatenate(errs), x0s

    def linearise(
        self, theta: np.ndarray, evaluation: list[np.ndarray] | None
    ) -> tuple[np.ndarray, np.ndarray, tuple[np.ndarray, list[np.ndarray]]]:
        """Errors and Jacobian along the coordinate-free basis P; P and the initial states."""
        P = coordinate_free_basis(self.model, theta)
        e, J, x0s = self.jacobian(theta, P, self.project)
        return e, J, (P, x0s)

    def jacobian(
        self, theta: np.ndarray, basis: np.ndarray, projected: bool
    ) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
        """Whitened errors, Jacobian along ``basis`` (projected off Φ) and initial states."""
        layout, weight, ny = self.layout, self.weight, self.layout.ny
        matrices = self.model.unpack(theta)[:5]
        extra = np.zeros((layout.n_parameters - self.model.n_parameters, basis.shape[1]))
        full_basis = np.vstack([basis, extra])
        errs, jacs, x0s = [], [], []
        for y, u in self.data:
            _, x0, phi = self._start(theta, y, u)
            x0s.append(x0)
            full = layout.pack(*matrices, [x0] * layout.n_experiments)
            e, J = errors_and_jacobian(layout, full, [(y, u)], True, full_basis)
            assert J is not None
            errs.append((e.reshape(-1, ny) @ weight.T).ravel())
            J = np.einsum("ij,tjp->tip", weight, J.reshape(-1, ny, J.shape[1]))
            J = J.reshape(-1, J.shape[2])
            if phi is not None and projected:
                Q = np.linalg.qr(phi)[0]
                J = J - Q @ (Q.T @ J)
            jacs.append(J)
        return np.concatenate(errs), np.vstack(jacs), x0s

    def move(
        self, theta: np.ndarray, step: np.ndarray, at: tuple[np.ndarray, list[np.ndarray]]
    ) -> np.ndarray:
        """``θ + P η``: the step along the iterate's coordinate-free directions."""
        return theta + at[0] @ step

    def admissible(self, theta: np.ndarray) -> bool:
        """The predictor ``A - KC`` is stable (with ``stable_model``, A as well)."""
        return _stable(self.model, theta, self.stable_model)


def _solver(jacobian: np.ndarray, residuals: np.ndarray) -> gauss_newton.StepSolver:
    return gauss_newton.QRSVD(jacobian, residuals, NULL_SPACE)


def _options(tol: float, max_iter: int, floor: float) -> gauss_newton.Options:
    """The search of :func:`minimise`: μ₀ at the first damped trial, regrown every iteration,
    40 damped trials at most, and the insignificant-progress stop."""
    return gauss_newton.Options(
        tol=tol,
        max_iter=max_iter,
        floor=floor,
        solver=_solver,
        damping=gauss_newton.Damping(regrow=True, max_trials=40),
        insignificant=INSIGNIFICANT,
    )


_Outcome = gauss_newton.Outcome[tuple[np.ndarray, list[np.ndarray]]]


def _reason(out: _Outcome, tol: float, max_iter: int, stable_model: bool) -> str:
    """Why the minimisation stopped, in words."""
    Stop = gauss_newton.Stop
    if out.stop is Stop.NOT_FINITE:
        return "stopped: the initial model's prediction errors are not finite"
    if out.stop is Stop.NO_PARAMETERS:
        return "no parameters to estimate"
    if out.stop is Stop.ROUND_OFF:
        return "converged: the prediction errors are at round-off"
    if out.stop is Stop.GAIN:
        return f"converged: a Gauss-Newton step gains < tol = {tol:g}"
    if out.stop is Stop.INSIGNIFICANT:
        return (
            "stopped: two steps in a row lowered -2 log-likelihood by less than "
            f"{INSIGNIFICANT:g} (statistically insignificant progress) while a Gauss-Newton "
            f"step still promised {out.gain / out.criterion:.2g} of the criterion: near, not "
            "at, its minimum"
        )
    if out.stop is Stop.NO_DESCENT:
        return "stopped: no damped step lowers the criterion" + (
            " (the steps that would make the predictor A - KC"
            + (" or the model A" if stable_model else "")
            + " unstable were refused)"
            if out.refused
            else " (a local minimum)"
        )
    return f"stopped after max_iter = {max_iter} iterations"


def minimise(
    layout: Parameters,
    theta0: np.ndarray,
    data: Data,
    weight: np.ndarray,
    *,
    tol: float = 1e-8,
    max_iter: int = 100,
    project: bool = True,
    stable_model: bool = False,
) -> Minimised:
    """Levenberg-Marquardt on V(θ) from θ₀ in the Jacobian's row space (module docstring).

    The search is :func:`estimators.gauss_newton.minimise` on the QR/SVD
    factorisation of the Jacobian along the coordinate-free directions. It
    stops when a full Gauss-Newton step would lower V by less than ``tol`` ·
    V, when two accepted steps in a row lowered ``2V`` (−2 log-likelihood of
    Gaussian innovations, up to a constant) by less than
    :data:`INSIGNIFICANT` — a change no likelihood-ratio test could see —,
    when the whitened errors are at round-off, or after ``max_iter``
    iterations; ``converged`` is True only for the tolerance and round-off
    stops. The damping follows Nielsen (1999), every iteration trying the
    full Gauss-Newton step first (:mod:`estimators.gauss_newton`); μ₀ is set
    at the first damped trial, and each iteration's damped trials (40 at
    most) start from μ doubled.

    Parameters
    ----------
    layout : Parameters
        Which matrices θ holds.
    theta0 : ndarray
        The start (its initial states, if any, are not used: they are
        re-estimated at every θ).
    data : list of ``(y, u)``
        The outputs (N, ny) and inputs (N, nu) of each experiment.
    weight : ndarray (ny, ny)
        ``L⁻¹`` with ``Λ = L Lᵀ``: the errors are whitened by it.
    tol : float
        The relative Gauss-Newton gain at which the search has converged.
    max_iter : int
        Accepted steps, at most.
    project : bool
        False (backcasting): the initial states are still the least-squares
        ones at every θ, but each step holds them fixed (the Jacobian is not
        projected off Φ); the gradient, hence the minimum, is the same, but
        the stopping test's Gauss-Newton gain is never larger than the
        projected one's, so it may stop a little earlier. The covariance uses
        the projected Jacobian either way (the initial states are estimated
        from the data).
    stable_model : bool
        A step whose A has a pole on or outside the unit circle is refused
        like one whose predictor is unstable (module docstring); θ₀'s A must
        be stable.

    Returns
    -------
    Minimised
        The estimate (initial states included), its loss, the accepted
        steps, why the search stopped and the covariance.
    """
    model = dataclasses.replace(layout, initial_states=False)
    theta = np.asarray(theta0, dtype=np.float64)[: model.n_parameters].copy()
    data = [(np.ascontiguousarray(y, np.float64), np.ascontiguousarray(u, np.float64))
            for y, u in data]  # fmt: skip
    power = float(np.mean(np.concatenate([(y @ weight.T).ravel() for y, _ in data]) ** 2))
    rows = sum(y.size for y, _ in data)
    criterion = _Criterion(layout, data, weight, project, stable_model)
    floor = 0.5 * rows * ROUND_OFF * max(power, 1e-300)
    out = gauss_newton.minimise(criterion, theta, _options(tol, max_iter, floor))
    P, starts = out.at
    covariance, rank = _final_covariance(criterion, out, P, rows)
    full = layout.pack(*model.unpack(out.theta)[:5], starts)
    return Minimised(
        full, 2 * out.criterion / rows, 2 * out.initial_criterion / rows, out.n_iter,
        out.converged, _reason(out, tol, max_iter, stable_model), covariance, rank,
    )  # fmt: skip


def _final_covariance(
    criterion: _Criterion, out: _Outcome, P: np.ndarray, rows: int
) -> tuple[np.ndarray, int]:
    """The covariance at the estimate from its projected Jacobian (module docstring)."""
    solver = out.solver
    if not criterion.project or not isinstance(solver, gauss_newton.QRSVD):
        if not np.isfinite(out.criterion):
            m = P.shape[0]
            return np.full((m, m), np.nan), 0
        _, J, _ = criterion.jacobian(out.theta, P, True)
        scale = np.linalg.norm(J, axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        _, s, Vt = np.linalg.svd(np.asarray(np.linalg.qr(J / scale, mode="r")))
    else:
        s, Vt, scale = solver.s, solver.Vt, solver.scale
    return _covariance(s, Vt, scale, P, 2 * out.criterion, rows)


def _covariance(
    s: np.ndarray, Vt: np.ndarray, scale: np.ndarray, P: np.ndarray, sse: float, rows: int
) -> tuple[np.ndarray, int]:
    """``σ̂² P (JᵀJ)⁺ Pᵀ`` from the SVD of the scaled reduced Jacobian, and its rank."""
    keep = s > s[0] * NULL_SPACE if s.size and s[0] > 0 else np.zeros(s.size, bool)
    rank = int(np.count_nonzero(keep))
    sigma2 = sse / max(rows - rank, 1)
    Vk = P @ (Vt[keep].T / scale[:, None])
    return sigma2 * (Vk / s[keep] ** 2) @ Vk.T, rank


def covariance(
    layout: Parameters, theta: np.ndarray, data: Data, weight: np.ndarray
) -> tuple[np.ndarray, int]:
    """The asymptotic covariance of θ at a given estimate (any estimator's), and its rank.

    The prediction-error covariance ``σ̂² (JᵀJ)⁺`` of the whitened errors
    ``L⁻¹ ε`` (``weight = L⁻¹``), in the coordinate-free directions: for an
    estimate that is not the prediction-error minimum (a subspace model) it is
    the covariance the prediction-error estimate near it would have.
    """
    P = coordinate_free_basis(layout, theta)
    e, J = errors_and_jacobian(layout, theta, data, True, P)
    assert J is not None
    ny = layout.ny
    e = (e.reshape(-1, ny) @ weight.T).ravel()
    J = np.einsum("ij,tjp->tip", weight, J.reshape(-1, ny, J.shape[1])).reshape(-1, J.shape[1])
    scale = np.linalg.norm(J, axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    R = np.asarray(np.linalg.qr(J / scale, mode="r"))
    _, s, Vt = np.linalg.svd(R)
    return _covariance(s, Vt, scale, P, float(e @ e), e.size)


def frequency_response_std(
    layout: Parameters, theta: np.ndarray, covariance: np.ndarray, z: np.ndarray
) -> np.ndarray:
    """``sqrt(E|Ĝ - G|²)`` of ``G(z) = C (zI - A)⁻¹ B + D`` by the delta method, (len(z), ny, nu).

    The gradient of each entry of G with respect to A, B, C and D is
    ``∂G/∂A_ij = (C R)_{:,i} (R B)_{j,:}``, ``∂G/∂B_ij = (C R)_{:,i} e_jᵀ``,
    ``∂G/∂C_ij = e_i (R B)_{j,:}``, ``∂G/∂D_ij = e_i e_jᵀ`` with ``R = (zI - A)⁻¹``;
    the variance is ``gᴴ Σ g`` (K and the initial states do not enter G).
    """
    A, B, C, _, _, _ = layout.unpack(theta)
    n, nu, ny = layout.n, layout.nu, layout.ny
    m = layout.n_model_parameters
    Sigma = covariance[:m, :m]
    out = np.empty((z.size, ny, nu))
    eye = np.eye(n)
    for f, zf in enumerate(z):
        R = np.linalg.inv(zf * eye - A)
        CR, RB = C @ R, R @ B
        g = np.zeros((ny, nu, m), dtype=complex)
        g[:, :, : n * n] = np.einsum("ai,jb->abij", CR, RB).reshape(ny, nu, n * n)
        oB = n * n
        for j in range(nu):
            g[:, j, oB + j : oB + n * nu : nu] = CR
        oC = oB + n * nu
        for i in range(ny):
            g[i, :, oC + i * n : oC + (i + 1) * n] = RB.T
        if layout.feedthrough:
            oD = oC + ny * n
            for i in range(ny):
                for j in range(nu):
                    g[i, j, oD + i * nu + j] = 1.0
        var = np.einsum("abp,pq,abq->ab", g.conj(), Sigma, g).real
        out[f] = np.sqrt(np.maximum(var, 0.0))
    return out
