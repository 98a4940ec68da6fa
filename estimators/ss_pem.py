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
Levenberg-Marquardt step is taken in the row space of the column-scaled
Jacobian only (singular values below ``1e-9`` of the largest are dropped):
the minimum-norm step, which moves the model and not its coordinates — the
same effect as McKelvey's data-driven local coordinates. A step whose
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


@numba.njit(cache=True, fastmath=False)
def _sensitivities(
    A, B, C, D, K, u, y, x0, PA, PB, PC, PD, PK, P0, errors, jac
):  # pragma: no cover - compiled
    """Prediction errors (N, ny) and ∂ε/∂η (N, ny, d) of one experiment along θ = θ₀ + P η.

    ``PA`` (n, n, d), ``PB`` (n, nu, d), ``PC`` (ny, n, d), ``PD`` (ny, nu, d),
    ``PK`` (n, ny, d) and ``P0`` (n, d) are the rows of the basis P for each
    matrix and for this experiment's initial state (module docstring).
    """
    n = A.shape[0]
    ny = C.shape[0]
    nu = B.shape[1]
    N = u.shape[0]
    d = jac.shape[2]
    Ab = A - K @ C
    Bb = B - K @ D
    x = x0.copy()
    xn = np.empty(n)
    S = P0.copy()
    Sn = np.empty((n, d))
    eps = np.empty(ny)
    XC = np.empty((ny, d))
    for t in range(N):
        for i in range(ny):
            acc = y[t, i]
            for k in range(n):
                acc -= C[i, k] * x[k]
            for k in range(nu):
                acc -= D[i, k] * u[t, k]
            eps[i] = acc
            errors[t, i] = acc
        # (∂C) x̂ + (∂D) u along each direction (the direction index innermost: contiguous)
        for r in range(ny):
            for c in range(d):
                XC[r, c] = 0.0
            for j in range(n):
                xj = x[j]
                for c in range(d):
                    XC[r, c] += PC[r, j, c] * xj
            for j in range(nu):
                uj = u[t, j]
                for c in range(d):
                    XC[r, c] += PD[r, j, c] * uj
        # ∂ε/∂η = -C S - (∂C) x̂ - (∂D) u
        for r in range(ny):
            for c in range(d):
                jac[t, r, c] = -XC[r, c]
            for k in range(n):
                crk = C[r, k]
                for c in range(d):
                    jac[t, r, c] -= crk * S[k, c]
        # S(t+1) = Ā S(t) + (∂A) x̂ + (∂B) u - K[(∂C) x̂ + (∂D) u] + (∂K) ε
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
        for i in range(n):
            acc = 0.0
            for k in range(n):
                acc += Ab[i, k] * x[k]
            for k in range(nu):
                acc += Bb[i, k] * u[t, k]
            for k in range(ny):
                acc += K[i, k] * y[t, k]
            xn[i] = acc
        for i in range(n):
            x[i] = xn[i]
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


@numba.njit(cache=True)
def _errors(A, B, C, D, K, u, y, x0, errors):  # pragma: no cover - compiled
    n = A.shape[0]
    ny = C.shape[0]
    nu = B.shape[1]
    Ab = A - K @ C
    Bb = B - K @ D
    x = x0.copy()
    xn = np.empty(n)
    for t in range(u.shape[0]):
        for i in range(ny):
            acc = y[t, i]
            for k in range(n):
                acc -= C[i, k] * x[k]
            for k in range(nu):
                acc -= D[i, k] * u[t, k]
            errors[t, i] = acc
        for i in range(n):
            acc = 0.0
            for k in range(n):
                acc += Ab[i, k] * x[k]
            for k in range(nu):
                acc += Bb[i, k] * u[t, k]
            for k in range(ny):
                acc += K[i, k] * y[t, k]
            xn[i] = acc
        for i in range(n):
            x[i] = xn[i]


Data = list[tuple[np.ndarray, np.ndarray]]  # (y (N, ny), u (N, nu)) per experiment


def errors_and_jacobian(
    layout: Parameters,
    theta: np.ndarray,
    data: Data,
    jacobian: bool = True,
    basis: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray | None]:
    """ε(θ) stacked over experiments (rows = samples × outputs) and its Jacobian.

    The Jacobian is ``∂ε/∂θ · P`` for a basis ``P`` (p × d) of the directions
    asked for (None: every parameter, P = I).
    """
    A, B, C, D, K, x0 = layout.unpack(np.asarray(theta, dtype=np.float64))
    A, B, C, D, K = (np.ascontiguousarray(M) for M in (A, B, C, D, K))
    n, nu, ny = layout.n, layout.nu, layout.ny
    errs, jacs = [], []
    blocks = None
    if jacobian:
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
        P0 = P[edges[5] :]
    for k, (y, u) in enumerate(data):
        e = np.empty(y.shape)
        start = np.ascontiguousarray(x0[k], dtype=np.float64)
        if blocks is not None:
            J = np.empty((y.shape[0], ny, d))
            first = (
                np.ascontiguousarray(P0[k * n : (k + 1) * n])
                if layout.initial_states
                else np.zeros((n, d))
            )
            _sensitivities(A, B, C, D, K, u, y, start, *blocks, first, e, J)
            jacs.append(J.reshape(-1, d))
        else:
            _errors(A, B, C, D, K, u, y, start, e)
        errs.append(e.reshape(-1))
    return np.concatenate(errs), (np.vstack(jacs) if jacs else None)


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

    ``weight`` is ``L⁻¹`` with ``Λ = L Lᵀ`` (ny × ny): the errors are whitened
    by it. Stops when a full Gauss-Newton step would lower V by less than
    ``tol`` · V, when two accepted steps in a row lowered ``2V`` (−2 log-likelihood
    of Gaussian innovations, up to a constant) by less than
    :data:`INSIGNIFICANT` — a change no likelihood-ratio test could see —,
    when the whitened errors are at round-off, or after ``max_iter``
    iterations. ``converged`` is True only for the tolerance and round-off
    stops. The damping follows Nielsen
    (1999): ``μ`` scaled by ``max(1/3, 1 - (2ρ - 1)³)`` after a step whose
    actual/predicted decrease is ρ, doubled and redoubled after a refused one;
    every iteration first tries the full Gauss-Newton step (quadratic
    convergence where the residuals are small) and keeps it when it gains at
    least a quarter of its predicted decrease. ``project=False`` (backcasting):
    the initial states are still the least-squares ones at every θ, but each
    step holds them fixed (the Jacobian is not projected off Φ); the gradient,
    hence the minimum, is the same, but the stopping test's Gauss-Newton gain
    is never larger than the projected one's, so it may stop a little
    earlier. The covariance uses the projected Jacobian either way (the
    initial states are estimated from the data). ``stable_model``: a step
    whose A has a pole on or outside the unit circle is refused like one
    whose predictor is unstable (module docstring); θ₀'s A must be stable.
    """
    ny = layout.ny
    model = dataclasses.replace(layout, initial_states=False)
    m = model.n_parameters
    theta = np.asarray(theta0, dtype=np.float64)[:m].copy()
    data = [(np.ascontiguousarray(y, np.float64), np.ascontiguousarray(u, np.float64))
            for y, u in data]  # fmt: skip
    power = float(np.mean(np.concatenate([(y @ weight.T).ravel() for y, _ in data]) ** 2))

    def whitened(
        th: np.ndarray, basis: np.ndarray | None, projected: bool = project
    ) -> tuple[np.ndarray, np.ndarray | None, list[np.ndarray]]:
        """Whitened errors, Jacobian (with a basis) and initial states, by variable projection.

        ε is affine in x̂(0): ``ε = ε₀ - Φ x̂(0)`` with ``Φ(t) = C (A - KC)ᵗ``. The initial
        states are the least-squares ones at every θ, and the Jacobian is Kaufman's: the
        sensitivities at fixed x̂(0), projected off the columns of Φ (pem uses the same).
        Without a basis the errors are ``ε₀ - Φ x̂(0)`` itself: one predictor run.
        """
        matrices = model.unpack(th)[:5]
        A, _, C, _, K = matrices
        full_basis = None
        if basis is not None:
            full_basis = np.vstack([basis, np.zeros((layout.n_parameters - m, basis.shape[1]))])
        errs, jacs, x0s = [], [], []
        for y, u in data:
            e0, _ = errors_and_jacobian(model, th, [(y, u)], jacobian=False)
            e0 = (e0.reshape(-1, ny) @ weight.T).ravel()
            x0, phi = np.zeros(layout.n), None
            if layout.initial_states and layout.n:
                with np.errstate(all="ignore"):
                    phi = np.einsum("ij,tjn->tin", weight, _markov(A - K @ C, C, y.shape[0]))
                phi = phi.reshape(-1, layout.n)
                if np.all(np.isfinite(phi)):
                    x0 = np.linalg.lstsq(phi, e0, rcond=None)[0]
                else:
                    phi = None
            x0s.append(x0)
            if full_basis is None:
                errs.append(e0 if phi is None else e0 - phi @ x0)
                continue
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
        return np.concatenate(errs), (np.vstack(jacs) if jacs else None), x0s

    P = coordinate_free_basis(model, theta)
    e, J, starts = whitened(theta, P)
    rows = e.size
    V = 0.5 * float(e @ e)
    V0 = V_before = V
    small = 0  # consecutive steps that gained less than tol
    mu, nu = 0.0, 2.0  # Levenberg-Marquardt damping and its growth (Nielsen 1999)
    reason, converged, it = f"stopped after max_iter = {max_iter} iterations", False, 0
    s = Vt = scale = None
    while True:
        assert J is not None
        scale = np.linalg.norm(J, axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        # R of [J/scale | e]: its last column holds Qᵀe, so b = Uᵀ Qᵀ e needs no Q
        R = np.asarray(np.linalg.qr(np.column_stack([J / scale, e]), mode="r"))
        U, s, Vt = np.linalg.svd(R[: J.shape[1], : J.shape[1]])
        keep = s > s[0] * NULL_SPACE if s.size and s[0] > 0 else np.zeros(s.size, bool)
        b = U[:, keep].T @ R[: J.shape[1], -1]
        gain = 0.5 * float(b @ b)  # what a full Gauss-Newton step would remove from V
        if 2 * V / rows <= ROUND_OFF * max(power, 1e-300):
            reason, converged = "converged: the prediction errors are at round-off", True
            break
        if gain <= tol * V:
            reason, converged = f"converged: a Gauss-Newton step gains < tol = {tol:g}", True
            break
        small = small + 1 if it and 2 * (V_before - V) < INSIGNIFICANT else 0
        if small == 2:
            reason = (
                "stopped: two steps in a row lowered -2 log-likelihood by less than "
                f"{INSIGNIFICANT:g} (statistically insignificant progress) while a Gauss-Newton "
                f"step still promised {gain / V:.2g} of the criterion: near, not at, its minimum"
            )
            break
        if it >= max_iter:
            break
        sk = s[keep]
        accepted = False
        unstable = 0
        # a full Gauss-Newton step first, kept when it gains at least a quarter of its promise
        for damping in (0.0, *([None] * 40)):
            if damping is None:
                mu = mu * nu if mu > 0 else 1e-3 * float(sk[0] ** 2)  # Nielsen's τ = 1e-3
                nu *= 2.0
            current = 0.0 if damping == 0.0 else mu
            step = P @ (-(Vt[keep].T @ (sk / (sk**2 + current) * b)) / scale)
            trial = theta + step
            predicted = 0.5 * float(np.sum(b**2 * (1.0 - (current / (sk**2 + current)) ** 2)))
            if not _stable(model, trial, stable_model):
                unstable += 1
                continue
            e_t, _, _ = whitened(trial, None)
            V_t = 0.5 * float(e_t @ e_t)
            if not (np.isfinite(V_t) and V_t < V):
                continue
            rho = (V - V_t) / max(predicted, 1e-300)
            if current == 0.0 and rho < 0.25:
                continue
            if current > 0.0:
                mu *= max(1.0 / 3.0, 1.0 - (2.0 * rho - 1.0) ** 3)
                nu = 2.0
            accepted = True
            break
        if not accepted:
            reason = "stopped: no damped step lowers the criterion" + (
                " (the steps that would make the predictor A - KC"
                + (" or the model A" if stable_model else "")
                + " unstable were refused)"
                if unstable
                else " (a local minimum)"
            )
            converged = unstable == 0
            break
        theta, V_before, V = trial, V, V_t
        it += 1
        P = coordinate_free_basis(model, theta)
        e, J, starts = whitened(theta, P)
    assert s is not None and Vt is not None and scale is not None
    if not project:  # the initial states were estimated from these data: the projected J
        _, J, _ = whitened(theta, P, True)
        assert J is not None
        scale = np.linalg.norm(J, axis=0)
        scale = np.where(scale > 0, scale, 1.0)
        _, s, Vt = np.linalg.svd(np.asarray(np.linalg.qr(J / scale, mode="r")))
    covariance, rank = _covariance(s, Vt, scale, P, 2 * V, rows)
    full = layout.pack(*model.unpack(theta)[:5], starts)
    return Minimised(full, 2 * V / rows, 2 * V0 / rows, it, converged, reason, covariance, rank)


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
