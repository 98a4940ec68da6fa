"""Discrete-time MIMO difference equations in polynomial-matrix form.

The CAR/ARX model of seed Eq. 14, extended to ny outputs and nu inputs, is

.. math::

    A(q^{-1})\\, y(k) = B(q^{-1})\\, u(k) + \\xi(k), \\qquad
    A(q^{-1}) = I + A_1 q^{-1} + \\dots + A_{n_a} q^{-n_a}, \\quad
    B(q^{-1}) = B_0 + B_1 q^{-1} + \\dots + B_{n_b} q^{-n_b}

with ``A_l`` of shape (ny, ny) and ``B_l`` of shape (ny, nu); the pure delay
``d`` of Eq. 14 shows as leading zero matrices ``B_0 .. B_{d-1}``.

Arrays here follow MATLAB's polynomial-matrix convention: ``A`` has shape
``(na + 1, ny, ny)`` with ``A[0] = I`` and ``B`` has shape ``(nb + 1, ny, nu)``,
``B[l]`` multiplying ``u(k - l)``. Plants (to generate data from a known
system) and estimators (to predict from an identified one) share these
functions, so a known system and its estimate are simulated by the same code.
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = [
    "check_polynomials",
    "frequency_response",
    "modes",
    "poles",
    "predict",
    "simulate",
    "state_space_matrices",
    "state_space_response",
]


def check_polynomials(A: np.ndarray, B: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Validate and return ``(A, B)`` as float64 arrays of the documented shapes.

    Parameters
    ----------
    A : array_like, shape (na + 1, ny, ny)
        Output polynomial matrix; ``A[0]`` must be the identity.
    B : array_like, shape (nb + 1, ny, nu)
        Input polynomial matrix, with as many rows ``ny`` as ``A``.

    Returns
    -------
    A : ndarray
        ``A`` as a float64 array.
    B : ndarray
        ``B`` as a float64 array.

    Raises
    ------
    ValueError
        A shape other than the documented ones, or ``A[0]`` not the identity.
    """
    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64)
    if A.ndim != 3 or A.shape[1] != A.shape[2]:
        raise ValueError(f"A must have shape (na + 1, ny, ny); got {A.shape}")
    if B.ndim != 3 or B.shape[1] != A.shape[1]:
        raise ValueError(
            f"B must have shape (nb + 1, ny, nu) with ny = {A.shape[1]}; got {B.shape}"
        )
    if not np.array_equal(A[0], np.eye(A.shape[1])):
        raise ValueError("A[0] must be the identity matrix (monic A polynomial)")
    return A, B


@numba.njit(cache=True)
def _simulate_loop(A, B, u, y, k0):  # pragma: no cover - compiled
    n, ny = y.shape
    nu = u.shape[1]
    pa = A.shape[0]
    pb = B.shape[0]
    for t in range(k0, n):
        for i in range(ny):
            acc = 0.0
            for lag in range(1, pa):
                for j in range(ny):
                    acc -= A[lag, i, j] * y[t - lag, j]
            for lag in range(pb):
                for m in range(nu):
                    acc += B[lag, i, m] * u[t - lag, m]
            y[t, i] = acc
    return y


def _window(A: np.ndarray, B: np.ndarray, k0: int | None) -> int:
    need = max(A.shape[0] - 1, B.shape[0] - 1)
    if k0 is None:
        return need
    if k0 < need:
        raise ValueError(
            f"initial window k0 = {k0} is shorter than the model's memory ({need} samples)"
        )
    return int(k0)


def simulate(
    A: np.ndarray,
    B: np.ndarray,
    u: np.ndarray,
    y_init: np.ndarray | None = None,
    k0: int | None = None,
    noise: np.ndarray | None = None,
) -> np.ndarray:
    """Free-run simulation of ``A(q) y = B(q) u (+ noise)``.

    Parameters
    ----------
    A, B : ndarray
        Polynomial matrices (module docstring).
    u : ndarray, shape (N, nu)
        Inputs.
    y_init : ndarray, shape (>= k0, ny), optional
        Outputs of the initial window ``0 .. k0-1`` (measured ones, as MATLAB
        ``compare`` uses them). Without it the system starts from rest (zero
        inputs and outputs before sample 0) and every sample is simulated.
    k0 : int, optional
        With ``y_init``: first simulated sample; default the model's memory
        ``max(na, nb)``.
    noise : ndarray, shape (N, ny), optional
        Equation error ξ(k) of seed Eq. 14 added at every simulated step.

    Returns
    -------
    ndarray, shape (N, ny)
        With ``y_init``, rows ``< k0`` are ``y_init`` and rows ``>= k0`` are
        simulated from the inputs alone (and the noise), never from measured
        outputs.
    """
    A, B = check_polynomials(A, B)
    u = np.ascontiguousarray(u, dtype=np.float64)
    if u.ndim != 2 or u.shape[1] != B.shape[2]:
        raise ValueError(f"u must have shape (N, {B.shape[2]}); got {u.shape}")
    n, ny = u.shape[0], A.shape[1]
    if noise is not None:
        noise = np.asarray(noise, dtype=np.float64)
        if noise.shape != (n, ny):
            raise ValueError(f"noise must have shape {(n, ny)}; got {noise.shape}")
        # the noise enters like an extra input with an identity B_0
        B_ext = np.zeros((B.shape[0], ny, B.shape[2] + ny))
        B_ext[:, :, : B.shape[2]] = B
        B_ext[0, :, B.shape[2] :] = np.eye(ny)
        B, u = B_ext, np.hstack([u, noise])
    if y_init is None:
        if k0 not in (None, 0):
            raise ValueError(
                "k0 applies only with y_init; without it the simulation starts from rest"
            )
        # from rest: zero inputs and outputs before sample 0
        pad = _window(A, B, None)
        u_pad = np.vstack([np.zeros((pad, u.shape[1])), u])
        y = _simulate_loop(A, B, u_pad, np.zeros((n + pad, ny)), pad)
        return y[pad:]
    k0 = _window(A, B, k0)
    y_init = np.asarray(y_init, dtype=np.float64)
    if y_init.ndim != 2 or y_init.shape[1] != ny or y_init.shape[0] < min(k0, n):
        raise ValueError(f"y_init must have shape (>= {k0}, {ny}); got {y_init.shape}")
    y = np.zeros((n, ny))
    y[: min(k0, n)] = y_init[: min(k0, n)]
    return _simulate_loop(A, B, u, y, k0)


def predict(
    A: np.ndarray,
    B: np.ndarray,
    u: np.ndarray,
    y: np.ndarray,
    horizon: int | None,
    k0: int | None = None,
) -> np.ndarray:
    """k-step-ahead prediction ``ŷ(t | t - k)`` of an ARX model; ``None`` = simulation.

    ``ŷ(t | t-k)`` uses measured outputs up to ``t - k`` (and, always, those of
    the initial window ``< k0``) and inputs up to ``t``. ``horizon = 1`` is the
    one-step predictor ``φ(t)ᵀθ`` of seed Eq. 16; ``horizon >= N - k0`` (or None)
    is free-run simulation.

    The predictors for all t are computed together, lead by lead:
    ``P_h(t) = -Σ_l A_l P_{h-l}(t-l) + Σ_l B_l u(t-l)`` with ``P_{m<=0} = y``,
    which costs ``O(k · N)`` rather than one recursion per time origin.

    Parameters
    ----------
    A : ndarray, shape (na + 1, ny, ny)
        Monic output polynomial matrix, ``A[0] = I`` (module docstring).
    B : ndarray, shape (nb + 1, ny, nu)
        Input polynomial matrix, ``B[l]`` multiplying ``u(k - l)``.
    u : ndarray, shape (N, nu)
        Inputs.
    y : ndarray, shape (N, ny)
        Measured outputs.
    horizon : int or None
        Prediction horizon k in samples, >= 1; None is free-run simulation.
    k0 : int, optional
        First predicted sample; earlier rows are the measured ``y``. Default: the
        model's memory ``max(na, nb)``.

    Returns
    -------
    ndarray, shape (N, ny)
        ``ŷ(t | t - k)`` for ``t >= k0``; rows ``< k0`` are the measured outputs.

    Raises
    ------
    ValueError
        ``horizon < 1``, or ``k0`` shorter than the model's memory.
    """
    A, B = check_polynomials(A, B)
    u = np.asarray(u, dtype=np.float64)
    y = np.asarray(y, dtype=np.float64)
    n = u.shape[0]
    k0 = _window(A, B, k0)
    if horizon is None or horizon >= n - k0:
        return simulate(A, B, u, y, k0)
    if horizon < 1:
        raise ValueError(f"horizon must be None or an integer >= 1; got {horizon}")
    pa = A.shape[0] - 1
    if k0 >= n:
        return y.copy()
    base = np.zeros((n - k0, A.shape[1]))
    for lag in range(B.shape[0]):
        base += u[k0 - lag : n - lag] @ B[lag].T
    recent = [y] * pa  # recent[j] = P_{h-1-j}; leads <= 0 are the measured outputs
    p_h = y.copy()
    p_h[k0:] = base
    for _ in range(horizon if pa else 1):
        acc = base.copy()
        for lag in range(1, pa + 1):
            acc -= recent[lag - 1][k0 - lag : n - lag] @ A[lag].T
        p_h = y.copy()
        p_h[k0:] = acc
        recent = [p_h, *recent[:-1]]
    return p_h


def state_space_matrices(
    A: np.ndarray, B: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A block observer-canonical state-space form ``(F, G, H, D)`` of ``A(q) y = B(q) u``.

    With ``p = max(na, nb)`` blocks of ny states::

        x(k+1) = F x(k) + G u(k),   y(k) = H x(k) + D u(k)
        F = [[-A_1, I, 0, ...], [-A_2, 0, I, ...], ..., [-A_p, 0, ..., 0]]
        G = [B_l - A_l B_0]_l,  H = [I, 0, ..., 0],  D = B_0

    Parameters
    ----------
    A : ndarray, shape (na + 1, ny, ny)
        Monic output polynomial matrix, ``A[0] = I`` (module docstring).
    B : ndarray, shape (nb + 1, ny, nu)
        Input polynomial matrix, ``B[l]`` multiplying ``u(k - l)``.

    Returns
    -------
    F : ndarray, shape (p·ny, p·ny)
        State matrix.
    G : ndarray, shape (p·ny, nu)
        Input matrix.
    H : ndarray, shape (ny, p·ny)
        Output matrix.
    D : ndarray, shape (ny, nu)
        Feedthrough, ``B_0``.
    """
    A, B = check_polynomials(A, B)
    ny, nu = A.shape[1], B.shape[2]
    p = max(A.shape[0] - 1, B.shape[0] - 1, 1)
    Al = np.zeros((p + 1, ny, ny))
    Al[: A.shape[0]] = A
    Bl = np.zeros((p + 1, ny, nu))
    Bl[: B.shape[0]] = B
    n = p * ny
    F = np.zeros((n, n))
    G = np.zeros((n, nu))
    for i in range(p):
        F[i * ny : (i + 1) * ny, :ny] = -Al[i + 1]
        if i + 1 < p:
            F[i * ny : (i + 1) * ny, (i + 1) * ny : (i + 2) * ny] = np.eye(ny)
        G[i * ny : (i + 1) * ny] = Bl[i + 1] - Al[i + 1] @ Bl[0]
    H = np.zeros((ny, n))
    H[:, :ny] = np.eye(ny)
    return F, G, H, Bl[0].copy()


def frequency_response(A: np.ndarray, B: np.ndarray, freqs_hz: np.ndarray, dt: float) -> np.ndarray:
    """``G(e^{jωdt}) = A(e^{-jωdt})^{-1} B(e^{-jωdt})`` at ``freqs_hz``; shape (F, ny, nu).

    Parameters
    ----------
    A : ndarray, shape (na + 1, ny, ny)
        Monic output polynomial matrix, ``A[0] = I`` (module docstring).
    B : ndarray, shape (nb + 1, ny, nu)
        Input polynomial matrix, ``B[l]`` multiplying ``u(k - l)``.
    freqs_hz : array_like, shape (F,)
        Frequencies, Hz.
    dt : float
        Sample interval, s.

    Returns
    -------
    ndarray of complex, shape (F, ny, nu)
        The transfer matrix from inputs to outputs at each frequency.
    """
    A, B = check_polynomials(A, B)
    zinv = np.exp(-2j * np.pi * np.asarray(freqs_hz, dtype=float) * dt)
    Az = np.tensordot(zinv[:, None] ** np.arange(A.shape[0]), A, axes=(1, 0))
    Bz = np.tensordot(zinv[:, None] ** np.arange(B.shape[0]), B, axes=(1, 0))
    return np.linalg.solve(Az, Bz)


def poles(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """Poles of ``A(q) y = B(q) u``: the eigenvalues of its observer-form realisation.

    (:func:`state_space_matrices`; B's length sets the realisation's size, so a
    long B adds poles at the origin: its delays.)

    Parameters
    ----------
    A, B : ndarray
        The polynomial matrices, ``(na + 1, ny, ny)`` and ``(nb + 1, ny, nu)``.

    Returns
    -------
    ndarray of complex
    """
    F, *_ = state_space_matrices(A, B)
    return np.linalg.eigvals(F)


def modes(A: np.ndarray, B: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies (Hz) and damping ratios of the oscillatory poles of ``A(q)``.

    Each discrete pole z maps to ``s = ln(z) / dt``; poles on the negative
    real axis or at the origin (no continuous equivalent) are left out, and a
    complex pair is reported once. Sorted by frequency.

    Parameters
    ----------
    A : ndarray, shape (na + 1, ny, ny)
        Monic output polynomial matrix, ``A[0] = I``.
    B : ndarray
        Input polynomial matrix; not used (the poles are those of ``A``), taken for a
        signature like the other functions'.
    dt : float
        Sample interval, s.

    Returns
    -------
    freqs : ndarray
        Natural frequencies ``|s| / 2π``, Hz, ascending.
    damping : ndarray
        Damping ratios ``-Re(s) / |s|`` of the same poles.
    """
    F, *_ = state_space_matrices(A, np.zeros((1, A.shape[1], 1)))
    z = np.linalg.eigvals(F)
    z = z[(np.abs(z) > 1e-12) & (z.imag >= 0) & ~((z.imag == 0) & (z.real <= 0))]
    s = np.log(z.astype(complex)) / dt
    freqs = np.abs(s) / (2 * np.pi)
    damping = -s.real / np.abs(s)
    order = np.argsort(freqs)
    return freqs[order], damping[order]


def state_space_response(
    A: np.ndarray, B: np.ndarray, C: np.ndarray, D: np.ndarray, points: np.ndarray
) -> np.ndarray:
    """``C (pI - A)⁻¹ B + D`` at each complex point ``p`` (``s = jω`` or ``z = e^{jωdt}``).

    Evaluated directly on a balanced realisation (``scipy.linalg.matrix_balance``:
    a diagonal similarity that equalises row and column norms), one LU solve
    per point. The result does not depend on what else is installed: the
    dual table's model has ‖A‖ ≈ 10¹⁰ (hydraulic stiffness next to metres),
    and python-control's evaluation with slycot installed (``tb05ad``) loses
    it (``|G12|`` at 4 Hz 0.028 instead of 0.104). Returns shape (F, ny, nu).

    Parameters
    ----------
    A : array_like, shape (n, n)
        State matrix.
    B : array_like, shape (n, nu)
        Input matrix.
    C : array_like, shape (ny, n)
        Output matrix.
    D : array_like, shape (ny, nu)
        Feedthrough matrix.
    points : array_like of complex, shape (F,)
        Points of the complex plane: ``s = 2πj f`` (rad/s) for a continuous model,
        ``z = exp(2πj f dt)`` for a discrete one.

    Returns
    -------
    ndarray of complex, shape (F, ny, nu)
        The transfer matrix at each point.

    Raises
    ------
    ValueError
        Matrix shapes that do not make a state-space model.
    """
    import scipy.linalg

    A = np.asarray(A, dtype=np.float64)
    B = np.asarray(B, dtype=np.float64)
    C = np.asarray(C, dtype=np.float64)
    D = np.asarray(D, dtype=np.float64)
    n = A.shape[0]
    shapes_ok = A.shape == (n, n) and B.shape[0] == n and C.shape[1] == n
    if not shapes_ok or D.shape != (C.shape[0], B.shape[1]):
        raise ValueError(
            f"state_space_response: shapes A {A.shape}, B {B.shape}, C {C.shape}, D {D.shape} "
            "do not make a state-space model"
        )
    _, (scale, _) = scipy.linalg.matrix_balance(A, permute=False, separate=True)
    Ab = A * (1.0 / scale)[:, None] * scale[None, :]
    Bb = B / scale[:, None]
    Cb = C * scale[None, :]
    points = np.atleast_1d(np.asarray(points, dtype=complex))
    eye = np.eye(n)
    out = np.empty((points.size, C.shape[0], B.shape[1]), dtype=complex)
    for k, p in enumerate(points):
        out[k] = Cb @ np.linalg.solve(p * eye - Ab, Bb) + D
    return out
