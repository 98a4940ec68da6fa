"""The innovations state-space form's computations: running it, and its initial state.

The innovations form (Ljung, *System Identification*, 2nd ed., Sec. 4.3)

.. math::

    x(t+1) = A\\,x(t) + B\\,u(t) + K\\,e(t), \\qquad
    y(t)   = C\\,x(t) + D\\,u(t) + e(t),

is run by one compiled loop (:func:`innovations_run`): with K and the
measured outputs it is the one-step (Kalman) predictor, without them the
simulation. :func:`window_state` estimates the state at the end of an initial
window of measured samples. Every state-space model of the toolkit — a fitted
:class:`~sysid.models.StateSpaceModel`, the prediction-error fits of its
estimators — runs through these functions.
"""

from __future__ import annotations

import numba
import numpy as np
import scipy.linalg

__all__ = ["impulse_matrices", "innovations_run", "least_squares", "window_state"]


@numba.njit(cache=True)
def _run(A, B, C, D, K, u, y, x0, start, feedback, yhat, states):  # pragma: no cover - compiled
    n = A.shape[0]
    ny = C.shape[0]
    nu = B.shape[1]
    x = x0.copy()
    xn = np.empty(n)
    e = np.zeros(ny)
    for t in range(start, u.shape[0]):
        for i in range(n):
            states[t, i] = x[i]
        for i in range(ny):
            acc = 0.0
            for k in range(n):
                acc += C[i, k] * x[k]
            for k in range(nu):
                acc += D[i, k] * u[t, k]
            yhat[t, i] = acc
            if feedback:
                e[i] = y[t, i] - acc
        for i in range(n):
            acc = 0.0
            for k in range(n):
                acc += A[i, k] * x[k]
            for k in range(nu):
                acc += B[i, k] * u[t, k]
            if feedback:
                for k in range(ny):
                    acc += K[i, k] * e[k]
            xn[i] = acc
        for i in range(n):
            x[i] = xn[i]
    return x


def innovations_run(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: np.ndarray,
    K: np.ndarray | None,
    u: np.ndarray,
    y: np.ndarray | None,
    x0: np.ndarray,
    start: int = 0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Run the innovations model from ``x(start) = x0``: ``(ŷ, states, x(N))``.

    With ``K`` and ``y`` it is the one-step (Kalman) predictor; with
    ``K = None`` the simulation. Rows before ``start`` of ``ŷ`` and of the
    states are zero.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        State matrix.
    B : ndarray, shape (n, nu)
        Input matrix.
    C : ndarray, shape (ny, n)
        Output matrix.
    D : ndarray, shape (ny, nu)
        Feedthrough matrix.
    K : ndarray, shape (n, ny), optional
        Kalman gain; None for the simulation.
    u : ndarray, shape (N, nu)
        Inputs.
    y : ndarray, shape (N, ny), optional
        Measured outputs, fed back through ``K`` (only with ``K``).
    x0 : ndarray, shape (n,)
        The state at sample ``start``.
    start : int, default 0
        First sample run.

    Returns
    -------
    yhat : ndarray, shape (N, ny)
        Predicted (or simulated) outputs.
    states : ndarray, shape (N, n)
        The state at each sample (before its update).
    x_end : ndarray, shape (n,)
        The state after the last sample, ``x(N)``.
    """
    u = np.ascontiguousarray(u, dtype=np.float64)
    n_samples, ny = u.shape[0], C.shape[0]
    n = A.shape[0]
    feedback = K is not None and y is not None
    Kc = np.ascontiguousarray(K if K is not None else np.zeros((n, ny)), dtype=np.float64)
    yc = np.ascontiguousarray(y if y is not None else np.zeros((n_samples, ny)), dtype=np.float64)
    yhat = np.zeros((n_samples, ny))
    states = np.zeros((n_samples, n))
    x_end = _run(
        np.ascontiguousarray(A, dtype=np.float64),
        np.ascontiguousarray(B, dtype=np.float64),
        np.ascontiguousarray(C, dtype=np.float64),
        np.ascontiguousarray(D, dtype=np.float64),
        Kc, u, yc, np.ascontiguousarray(x0, dtype=np.float64), int(start), bool(feedback),
        yhat, states,
    )  # fmt: skip
    return yhat, states, x_end


def window_state(
    A: np.ndarray,
    B: np.ndarray,
    C: np.ndarray,
    D: np.ndarray,
    u: np.ndarray,
    y: np.ndarray,
    k0: int,
    prior: np.ndarray | None = None,
    noise: np.ndarray | None = None,
) -> np.ndarray:
    """The state ``x(k0)`` that best explains the first ``k0`` samples.

    ``y(t) = C Aᵗ x(0) + (response to u from rest) + v(t)`` for ``t < k0`` is
    solved for ``x(0)``, which is then propagated to ``k0`` through the
    inputs. Without ``prior`` it is plain (minimum-norm) least squares. With
    ``prior`` (the covariance of the state, n × n) and ``noise`` (the
    variance of v per output) it is the maximum a-posteriori estimate
    ``argmin Σ |v(t)|²/σ² + x(0)ᵀ P⁻¹ x(0)``: a reduced-order model, which
    cannot match the window exactly, is not driven to a huge initial state
    along directions the short window barely observes, while an exact model
    (σ² at round-off) still gets the exact state.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        State matrix.
    B : ndarray, shape (n, nu)
        Input matrix.
    C : ndarray, shape (ny, n)
        Output matrix.
    D : ndarray, shape (ny, nu)
        Feedthrough matrix.
    u : ndarray, shape (>= k0, nu)
        Inputs; the first ``k0`` samples are read.
    y : ndarray, shape (>= k0, ny)
        Measured outputs; the first ``k0`` samples are read.
    k0 : int
        Length of the initial window, samples.
    prior : ndarray, shape (n, n), optional
        Covariance of the state; with ``noise``, the estimate is the MAP one.
    noise : ndarray, shape (ny,), optional
        Variance of the output error v per output; used only with ``prior``.

    Returns
    -------
    ndarray, shape (n,)
        ``x(k0)``; zeros for a model without states or an empty window.
    """
    n, ny = A.shape[0], C.shape[0]
    if n == 0 or k0 == 0:
        return np.zeros(n)
    forced, _, x_forced = innovations_run(A, B, C, D, None, u[:k0], None, np.zeros(n))
    obs = np.empty((k0 * ny, n))
    M = np.array(C, dtype=np.float64)
    for t in range(k0):
        obs[t * ny : (t + 1) * ny] = M
        M = M @ A
    rhs = (np.asarray(y[:k0]) - forced).reshape(-1)
    if prior is not None and noise is not None:
        weight = np.tile(1.0 / np.sqrt(np.asarray(noise, dtype=float)), k0)
        lam, V = np.linalg.eigh((prior + prior.T) / 2)
        lam = np.maximum(lam, max(float(lam.max()), 1e-300) * 1e-12)
        obs = np.vstack([obs * weight[:, None], (V / np.sqrt(lam)).T])
        rhs = np.concatenate([rhs * weight, np.zeros(n)])
    with np.errstate(all="ignore"):
        x = np.linalg.lstsq(obs, rhs, rcond=None)[0]
        for _ in range(k0):
            x = A @ x
    return x + x_forced


def impulse_matrices(A: np.ndarray, C: np.ndarray, n_samples: int, block: int = 64) -> np.ndarray:
    """``C Aᵗ`` for t = 0 .. n_samples - 1, shape (n_samples, ny, n).

    Built a block of ``block`` lags at a time: the first block by repeated
    products, the others as that block times ``A^(kb)``.

    Parameters
    ----------
    A : ndarray, shape (n, n)
        State matrix.
    C : ndarray, shape (ny, n)
        Output matrix.
    n_samples : int
        Number of lags t.
    block : int, default 64
        Lags computed per block.

    Returns
    -------
    ndarray, shape (n_samples, ny, n)
        ``C Aᵗ`` at each lag (overflow gives inf, without a warning).
    """
    ny, n = C.shape
    out = np.empty((n_samples, ny, n))
    if n_samples == 0:
        return out
    b = min(block, n_samples)
    M = np.array(C, dtype=np.float64)
    with np.errstate(over="ignore", invalid="ignore"):
        for t in range(b):
            out[t] = M
            M = M @ A
        first = out[:b].reshape(b * ny, n)
        step = np.linalg.matrix_power(np.asarray(A, dtype=np.float64), b)
        power = step.copy()
        for start in range(b, n_samples, b):
            stop = min(start + b, n_samples)
            out[start:stop] = (first @ power).reshape(b, ny, n)[: stop - start]
            power = power @ step
    return out


#: Condition number of the column-scaled normal equations up to which they are solved directly.
NORMAL_EQUATIONS_CONDITION = 1e8


def least_squares(X: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, int]:
    """Least squares ``X θ ≈ y``: ``(θ, rank)``.

    The column-scaled normal equations by Cholesky when they are well
    conditioned (condition number at most :data:`NORMAL_EQUATIONS_CONDITION`,
    so that no accuracy is lost), otherwise column-pivoted QR (LAPACK
    ``gelsy``), which also gives the minimum-norm-like basic solution of a
    rank-deficient X. The same choice ARX's ``solver="auto"`` makes.

    Parameters
    ----------
    X : ndarray, shape (N, p)
        Regressor matrix.
    y : ndarray, shape (N,) or (N, m)
        Right-hand side(s).

    Returns
    -------
    theta : ndarray, shape (p,) or (p, m)
        The least-squares solution.
    rank : int
        The numerical rank of X (``p`` when the normal equations were solved).
    """
    raw = X.T @ X  # the Gram matrix scaled afterwards: no scaled copy of X
    scale = np.sqrt(np.maximum(np.diag(raw), 0.0))
    scale = np.where(scale > 0, scale, 1.0)
    gram = raw / np.outer(scale, scale)
    try:
        factor = scipy.linalg.cho_factor(gram, lower=False, check_finite=False)
        rcond, info = scipy.linalg.lapack.dpocon(factor[0], np.abs(gram).sum(axis=0).max())
        if info == 0 and rcond > 0 and 1.0 / rcond <= NORMAL_EQUATIONS_CONDITION:
            rhs = ((X.T @ y).T / scale).T
            theta = scipy.linalg.cho_solve(factor, rhs, check_finite=False)
            return (theta.T / scale).T, X.shape[1]
    except (np.linalg.LinAlgError, ValueError):
        pass
    Xs = X / scale
    theta, _, rank, _ = scipy.linalg.lstsq(Xs, y, lapack_driver="gelsy", check_finite=False)
    return (theta.T / scale).T, int(rank)
