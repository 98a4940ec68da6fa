"""Recursive estimation of the ARX parameters: the one recursion RLS and the Kalman tracker share.

Both estimate θ of seed Eq. 16 one regressor row at a time, by the Kalman
filter of a random-walk parameter model with exponential forgetting. With
``φ(k)`` the regressor row, ``H = I_m ⊗ φᵀ`` and ``P`` the parameter
covariance, one step is

.. math::

    P^- &= P + Q                          &\\text{(random-walk prediction)}\\\\
    S &= R + H P^- H^T                     &\\text{(innovation covariance)}\\\\
    e &= y(k) - Θ^T φ(k),\\quad K = P^- H^T S^{-1}   &\\text{(a priori error, gain)}\\\\
    Θ &\\leftarrow Θ + K e                  &\\text{(update)}\\\\
    P &= (P^- - K S K^T) / λ               &\\text{(forgetting)}

with forgetting factor ``λ``, process noise ``Q`` and measurement noise
``R``. **RLS** is the setting ``Q = 0``, ``R = λ``: then ``K = Pφ / (λ +
φᵀPφ)`` and ``P = (P - KφᵀP) / λ``, the textbook recursion. **The Kalman
tracker** is ``λ = 1`` with its own ``Q`` and ``R``.

The outputs are grouped by what they share (``covariance_mode_``):

* ``"shared"`` — one regressor serves all outputs and their measurement
  noises are equal: one ``d x d`` covariance serves them all (``m = 1``;
  θ is a ``d x ny`` matrix updated with one gain);
* ``"per-output"`` — each output has its own regressor columns or its own
  noise variance: one ``d_i x d_i`` covariance per output;
* ``"full"`` — a full R (correlated output noises) or a Q over the stacked
  parameters couples the outputs: the state is θ stacked output by output,
  ``x[c·d + i] = θ[i, c]``, with one ``(d·ny) x (d·ny)`` covariance
  (``m = ny``).

One compiled kernel (:func:`recursive_update`) runs every group; it does no
floating-point reassociation (no ``fastmath``), so the same data give the
same bits on every run. The update of ``P`` is computed on its upper
triangle and mirrored, so ``P`` stays exactly symmetric; its diagonal and
the innovation covariance are checked at every step and a Cholesky
factorisation every ``check_every`` rows, so a covariance that stops being
positive definite is reported with the sample where it happened. One
Rauch-Tung-Striebel smoother (:meth:`RecursiveARX._rts`) serves every group.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numba
import numpy as np
import pandas as pd
import scipy.linalg
from numpy.typing import ArrayLike

from estimators.polynomial import ARXStructureMixin, polynomial_tags
from estimators.regressor import ARXStructure, check_rows, structure_size
from sysid import artifacts as art
from sysid import exceptions
from sysid._memory import check_allocation
from sysid.data import IOData
from sysid.diagnostics import ljung_box
from sysid.estimator import Estimator
from sysid.exceptions import PriorWarning, RankDeficientWarning
from sysid.tags import EstimatorTags

if sys.version_info >= (3, 11):
    from typing import Self
else:  # pragma: no cover - Python 3.10
    from typing_extensions import Self

__all__ = [
    "CHECK_EVERY",
    "CovarianceError",
    "Group",
    "RecursionBuffers",
    "RecursionNoise",
    "RecursiveARX",
    "recursive_update",
]

CHECK_EVERY = 512


class CovarianceError(FloatingPointError):
    """The parameter covariance P stopped being positive definite (names the sample)."""


@numba.njit(cache=True)
def _cholesky(S, L):  # pragma: no cover - compiled
    """Fill the lower triangle of ``L`` with the Cholesky factor of S; False if S is not PD."""
    m = S.shape[0]
    for j in range(m):
        s = S[j, j]
        for p in range(j):
            s -= L[j, p] * L[j, p]
        if not s > 0.0:
            return False
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, m):
            t = S[i, j]
            for p in range(j):
                t -= L[i, p] * L[j, p]
            L[i, j] = t / L[j, j]
    return True


@numba.njit(cache=True)
def _is_pd(P):  # pragma: no cover - compiled
    """Cholesky test of positive definiteness."""
    return _cholesky(P, np.zeros(P.shape))


@numba.njit(cache=True)
def _cholesky_solve(S, L, B, out):  # pragma: no cover - compiled
    """``out = S⁻¹ B`` for a small symmetric positive definite S (m x m), B (m x r).

    Returns False when S is not positive definite. ``L`` is scratch space.
    """
    if not _cholesky(S, L):
        return False
    m = S.shape[0]
    for q in range(B.shape[1]):
        for i in range(m):  # forward: L z = b
            t = B[i, q]
            for p in range(i):
                t -= L[i, p] * out[p, q]
            out[i, q] = t / L[i, i]
        for i in range(m - 1, -1, -1):  # backward: Lᵀ x = z
            t = out[i, q]
            for p in range(i + 1, m):
                t -= L[p, i] * out[p, q]
            out[i, q] = t / L[i, i]
    return True


class RecursionNoise(NamedTuple):
    """The noise model of one group's recursion (module docstring)."""

    #: Forgetting factor λ.
    lam: float
    #: Process noise Q, shape (d·m, d·m) (read only when ``use_q``).
    Q: np.ndarray
    #: Measurement noise R, shape (m, m).
    R: np.ndarray
    #: Add Q at every step (the random-walk prediction).
    use_q: bool


class RecursionBuffers(NamedTuple):
    """What :func:`recursive_update` fills in, one entry per regressor row.

    The histories may have no rows: they are then not kept.
    """

    #: The a priori errors, shape (n, g).
    innov: np.ndarray
    #: Their variances, shape (n, g).
    svar: np.ndarray
    #: θ(k), shape (n or 0, d, g).
    theta: np.ndarray
    #: trace P(k), shape (n or 0,).
    trace: np.ndarray
    #: P(k), shape (n or 0, d·m, d·m).
    P: np.ndarray


# Each form of the recursion keeps its own loop over the rows: a compiled call that is not
# inlined counts a reference up and down per array argument, as much as a small row's
# arithmetic, so inside a loop only small helpers are called, and larger ones only where the
# row's work (the stacked state's) outweighs the call.


@numba.njit(cache=True)
def _is_diagonal(Q):  # pragma: no cover - compiled
    """True when Q has no nonzero entry off its diagonal."""
    nx = Q.shape[0]
    for a in range(nx):
        for b in range(nx):
            if a != b and Q[a, b] != 0.0:
                return False
    return True


@numba.njit(cache=True)
def _add_process_noise(P, Q, q_diag):  # pragma: no cover - compiled
    """The random-walk prediction ``P⁻ = P + Q`` in place (only the diagonal when Q is diagonal)."""
    nx = P.shape[0]
    if q_diag:
        for a in range(nx):
            P[a, a] += Q[a, a]
    else:
        for a in range(nx):
            for b in range(nx):
                P[a, b] += Q[a, b]


@numba.njit(cache=True)
def _a_priori_error(y, phi, k, X, offset, q):  # pragma: no cover - compiled
    """``e = y - Σᵢ φᵢ(k) X[offset + i, q]``, summed over i in order."""
    e = y
    for i in range(phi.shape[1]):
        e -= phi[k, i] * X[offset + i, q]
    return e


@numba.njit(cache=True)
def _record_theta(k, X, P, sqrt_form, theta, trace):  # pragma: no cover - compiled
    """Keep θ(k) and trace P(k) (``P = S Sᵀ`` in the square-root form: the sum of S²)."""
    nx = P.shape[0]
    d = theta.shape[1]
    r = X.shape[1]
    tr = 0.0
    if sqrt_form:
        for a in range(nx):
            for j in range(nx):
                tr += P[a, j] * P[a, j]
    else:
        for a in range(nx):
            tr += P[a, a]
    trace[k] = tr
    for c in range(theta.shape[2]):
        j, q = c // r, c % r
        for i in range(d):
            theta[k, i, c] = X[j * d + i, q]


@numba.njit(cache=True)
def _record_covariance(k, P, sqrt_form, P_hist):  # pragma: no cover - compiled
    """Keep P(k) (formed as ``S Sᵀ`` in the square-root form)."""
    nx = P.shape[0]
    for a in range(nx):
        for b in range(nx):
            if sqrt_form:
                v = 0.0
                for j in range(nx):
                    v += P[a, j] * P[b, j]
                P_hist[k, a, b] = v
            else:
                P_hist[k, a, b] = P[a, b]


@numba.njit(cache=True)
def _potter_rows(phi, Y, X, S, noise, out):  # pragma: no cover - compiled
    """Potter's square-root form over the rows: ``P = S Sᵀ``, S updated in place.

    Per row, with ``f = Sᵀφ`` and ``α = R + fᵀf``: ``Θ += K e`` with
    ``K = S f / α``, and ``S ← (S - γ K fᵀ) / sqrt(λ)`` with
    ``γ = 1 / (1 + sqrt(R / α))``. Returns the row at which α stops being
    positive and finite, else -1.
    """
    n, d = phi.shape
    nx = S.shape[0]
    fv = np.empty(nx)
    pht = np.empty(nx)
    lam, Q, R, use_q = noise
    innov, svar, th_hist, tr_hist, P_hist = out
    record, rec_p = th_hist.shape[0] > 0, P_hist.shape[0] > 0
    q_diag = use_q and _is_diagonal(Q)
    inv_sqrt_lam = 1.0 / math.sqrt(lam)
    for k in range(n):
        if use_q:
            _add_process_noise(S, Q, q_diag)
        for j in range(nx):
            fv[j] = 0.0
        for i in range(d):
            pi = phi[k, i]
            row = S[i]
            for j in range(nx):
                fv[j] += row[j] * pi
        alpha = R[0, 0]
        for j in range(nx):
            alpha += fv[j] * fv[j]
        if not alpha > 0.0 or not math.isfinite(alpha):
            return k
        for a in range(nx):  # K α = S f: each row's sum in four interleaved parts,
            v0 = 0.0  # in a fixed order the compiler keeps (no reassociation)
            v1 = 0.0
            v2 = 0.0
            v3 = 0.0
            row = S[a]
            j = 0
            while j + 3 < nx:
                v0 += row[j] * fv[j]
                v1 += row[j + 1] * fv[j + 1]
                v2 += row[j + 2] * fv[j + 2]
                v3 += row[j + 3] * fv[j + 3]
                j += 4
            while j < nx:
                v0 += row[j] * fv[j]
                j += 1
            pht[a] = (v0 + v1) + (v2 + v3)
        inv_alpha = 1.0 / alpha
        for q in range(X.shape[1]):
            e = _a_priori_error(Y[k, q], phi, k, X, 0, q)
            innov[k, q] = e
            svar[k, q] = alpha
            fe = e * inv_alpha
            for a in range(nx):
                X[a, q] += pht[a] * fe
        gamma = inv_alpha / (1.0 + math.sqrt(R[0, 0] * inv_alpha))
        for a in range(nx):
            ka = pht[a] * gamma
            row = S[a]
            for j in range(nx):
                row[j] = (row[j] - ka * fv[j]) * inv_sqrt_lam
        if record:
            _record_theta(k, X, S, True, th_hist, tr_hist)
        if rec_p:
            _record_covariance(k, S, True, P_hist)
    return -1


@numba.njit(cache=True)
def _covariance_rows(phi, Y, X, P, noise, out, check_every):  # pragma: no cover - compiled
    """The covariance form over the rows, one covariance for all the group's outputs.

    Per row ``S = R + φᵀP⁻φ``, ``Θ += P⁻φ e / S`` and ``P = (P⁻ - P⁻φφᵀP⁻ / S)
    / λ``, exactly symmetric. Every loop runs over an index its sums do not
    depend on, so the compiler can vectorise it without reordering any sum:
    the same bits on every run. Returns the row at which S or P stops being
    positive definite (the periodic Cholesky test: before which), else -1.
    """
    n, d = phi.shape
    nx = P.shape[0]
    pht = np.empty(nx)
    lam, Q, R, use_q = noise
    innov, svar, th_hist, tr_hist, P_hist = out
    record, rec_p = th_hist.shape[0] > 0, P_hist.shape[0] > 0
    q_diag = use_q and _is_diagonal(Q)
    inv_lam = 1.0 / lam
    for k in range(n):
        if use_q:
            _add_process_noise(P, Q, q_diag)
        for a in range(nx):
            pht[a] = 0.0
        for i in range(d):  # P⁻φ, summed over i in order (P⁻ is symmetric)
            pi = phi[k, i]
            for a in range(nx):
                pht[a] += P[i, a] * pi
        den = R[0, 0]  # S = R + φᵀP⁻φ
        for i in range(d):
            den += phi[k, i] * pht[i]
        if not den > 0.0 or not math.isfinite(den):
            return k
        for q in range(X.shape[1]):
            e = _a_priori_error(Y[k, q], phi, k, X, 0, q)
            innov[k, q] = e
            svar[k, q] = den
            f = e / den
            for a in range(nx):
                X[a, q] += pht[a] * f
        inv_den = 1.0 / den
        for a in range(nx):  # P = (P⁻ - P⁻φφᵀP⁻ / S) / λ
            pa = pht[a]
            for b in range(nx):
                P[a, b] = (P[a, b] - (pa * pht[b]) * inv_den) * inv_lam
            if not P[a, a] > 0.0 or not math.isfinite(P[a, a]):
                return k
        if (k + 1) % check_every == 0 and not _is_pd(P):
            return k
        if record:
            _record_theta(k, X, P, False, th_hist, tr_hist)
        if rec_p:
            _record_covariance(k, P, False, P_hist)
    return -1


@numba.njit(cache=True)
def _stacked_innovation_covariance(k, phi, P, R, PHT, PHTt, S):  # pragma: no cover - compiled
    """Fill ``P⁻Hᵀ`` (and its transpose) and ``S = R + H P⁻ Hᵀ`` of the stacked state.

    False when a diagonal entry of S is not positive and finite.
    """
    nx = P.shape[0]
    d = phi.shape[1]
    m = S.shape[0]
    for a in range(nx):
        for j in range(m):
            s = 0.0
            for i in range(d):
                s += P[a, j * d + i] * phi[k, i]
            PHT[a, j] = s
            PHTt[j, a] = s
    for j1 in range(m):
        for j2 in range(m):
            s = R[j1, j2]
            for i in range(d):
                s += phi[k, i] * PHT[j1 * d + i, j2]
            S[j1, j2] = s
        if not S[j1, j1] > 0.0 or not math.isfinite(S[j1, j1]):
            return False
    return True


@numba.njit(cache=True)
def _stacked_correction(X, P, PHT, W, Kt, inv_lam):  # pragma: no cover - compiled
    """``Θ += P⁻Hᵀ W`` with ``W = S⁻¹ e``, and ``P = (P⁻ - K S Kᵀ) / λ`` on its upper triangle.

    ``Kt`` holds the gain's transpose ``S⁻¹ H P⁻``, so ``K S Kᵀ = K (P⁻Hᵀ)ᵀ``;
    the lower triangle is mirrored. False when a diagonal entry of P is not
    positive and finite.
    """
    nx = P.shape[0]
    m = W.shape[0]
    for a in range(nx):  # Θ += K e = P⁻Hᵀ S⁻¹ e
        for q in range(X.shape[1]):
            s = 0.0
            for j in range(m):
                s += PHT[a, j] * W[j, q]
            X[a, q] += s
    for a in range(nx):
        for b in range(a, nx):
            v = P[a, b]
            for j in range(m):
                v -= Kt[j, a] * PHT[b, j]
            v *= inv_lam
            P[a, b] = v
            P[b, a] = v
        if not P[a, a] > 0.0 or not math.isfinite(P[a, a]):
            return False
    return True


@numba.njit(cache=True)
def _stacked_rows(phi, Y, X, P, noise, out, check_every):  # pragma: no cover - compiled
    """The stacked state of coupled outputs over the rows (S is m x m, solved by Cholesky).

    Returns the row at which S or P stops being positive definite (the
    periodic Cholesky test: before which), else -1.
    """
    n, d = phi.shape
    nx = P.shape[0]
    m = nx // d
    r = X.shape[1]
    PHT = np.empty((nx, m))
    PHTt = np.empty((m, nx))
    S = np.empty((m, m))
    L = np.zeros((m, m))
    E = np.empty((m, r))
    W = np.empty((m, r))
    Kt = np.empty((m, nx))
    lam, Q, R, use_q = noise
    innov, svar, th_hist, tr_hist, P_hist = out
    record, rec_p = th_hist.shape[0] > 0, P_hist.shape[0] > 0
    q_diag = use_q and _is_diagonal(Q)
    inv_lam = 1.0 / lam
    for k in range(n):
        if use_q:
            _add_process_noise(P, Q, q_diag)
        if not _stacked_innovation_covariance(k, phi, P, R, PHT, PHTt, S):
            return k
        for c in range(Y.shape[1]):  # a priori errors: output c is column c % r of block c // r
            j, q = c // r, c % r
            e = _a_priori_error(Y[k, c], phi, k, X, j * d, q)
            E[j, q] = e
            innov[k, c] = e
            svar[k, c] = S[j, j]
        # W = S⁻¹ E and the gain's transpose Kᵀ = S⁻¹ H P⁻
        if not _cholesky_solve(S, L, E, W) or not _cholesky_solve(S, L, PHTt, Kt):
            return k
        if not _stacked_correction(X, P, PHT, W, Kt, inv_lam):
            return k
        if (k + 1) % check_every == 0 and not _is_pd(P):
            return k
        if record:
            _record_theta(k, X, P, False, th_hist, tr_hist)
        if rec_p:
            _record_covariance(k, P, False, P_hist)
    return -1


@numba.njit(cache=True)
def recursive_update(phi, Y, X, P, noise, out, sqrt_form, check_every):  # pragma: no cover
    """Run the recursion of the module docstring over the rows of ``phi`` (in place).

    Parameters
    ----------
    phi : ndarray, shape (n, d)
        Regressor rows.
    Y : ndarray, shape (n, g)
        Outputs of the group.
    X : ndarray, shape (d·m, r)
        Parameter state, updated in place; ``g = m·r`` and output ``c`` is
        column ``c % r`` of block ``c // r`` (``m = 1``: X is θ, d x g;
        ``m = g``: the stacked θ, one column).
    P : ndarray, shape (d·m, d·m)
        Covariance, updated in place; with ``sqrt_form`` its square root S
        (``P = S Sᵀ``) instead.
    noise : RecursionNoise
        λ, Q, R and whether Q is added.
    out : RecursionBuffers
        The a priori errors and their variances, filled in, and the
        histories θ(k), trace P(k) and P(k), filled in where they have rows.
    sqrt_form : bool
        Run Potter's square-root form (``m = 1`` and no Q): as accurate as a
        batch QR solve on ill-conditioned data, where the covariance form
        loses half the digits.
    check_every : int
        Rows between Cholesky tests of P.

    Returns
    -------
    int
        -1 on success, else the row ``k`` at which (or, for the periodic
        Cholesky test, before which) the covariance stopped being positive
        definite.
    """
    if sqrt_form:
        return _potter_rows(phi, Y, X, P, noise, out)
    if P.shape[0] // phi.shape[1] == 1:  # m = 1: one covariance for the group's outputs
        bad = _covariance_rows(phi, Y, X, P, noise, out, check_every)
    else:
        bad = _stacked_rows(phi, Y, X, P, noise, out, check_every)
    if bad < 0 and not _is_pd(P):
        return phi.shape[0] - 1
    return bad


def _square_root(P: np.ndarray) -> np.ndarray:
    """A square root S of a symmetric positive semi-definite P (Cholesky, or by eigenvalues)."""
    try:
        return np.linalg.cholesky(P)
    except np.linalg.LinAlgError:
        w, v = np.linalg.eigh(0.5 * (P + P.T))
        return v * np.sqrt(np.clip(w, 0.0, None))


#: Largest condition number of the column-scaled regressor an automatic warm start accepts.
WARM_CONDITION = 1e10
#: Largest condition number of a covariance the covariance form starts from.
COVARIANCE_CONDITION = 1e8


def _capped(P: np.ndarray, keep_null: bool = False) -> np.ndarray:
    """P with its largest eigenvalues capped at ``COVARIANCE_CONDITION`` times the smallest.

    The covariance form of the recursion (with process noise) cannot carry a
    covariance whose condition number approaches 1/eps: a warm start on
    ill-conditioned rows is made that well-conditioned by a weak prior in the
    directions those rows hardly determine. A minimum-norm warm start's
    covariance is singular on purpose (zero in the directions no data
    determine): with ``keep_null`` those zero eigenvalues are kept, and only
    the others capped. The square-root form needs no cap.
    """
    P = 0.5 * (P + P.T)
    w, v = np.linalg.eigh(P)
    null = w <= float(w[-1]) * P.shape[0] * np.finfo(float).eps
    if not keep_null:
        null[:] = False
        w = np.maximum(w, float(w[-1]) * np.finfo(float).eps)
    if not (~null).any():
        return P
    low = float(w[~null].min())
    if w[-1] <= COVARIANCE_CONDITION * low:
        return P
    kept = np.where(null, 0.0, np.minimum(np.maximum(w, low), COVARIANCE_CONDITION * low))
    capped = (v * kept) @ v.T
    return 0.5 * (capped + capped.T)


def _rank(sub: np.ndarray) -> tuple[int, float]:
    """Numerical rank of the column-scaled rows (ARX's rule) and the condition of that part."""
    scale = np.linalg.norm(sub, axis=0)
    scale[scale == 0] = 1.0
    sv = np.linalg.svd(sub / scale, compute_uv=False)
    if not sv.size or sv[0] == 0:
        return 0, np.inf
    rank = int(np.sum(sv > sv[0] * max(sub.shape) * np.finfo(float).eps))
    return rank, float(sv[0] / sv[rank - 1])


def _warm_rows(phi: np.ndarray, groups: list[Group]) -> int | None:
    """The fewest rows (doubling from twice the parameters) that determine every group well.

    "Determine" is: the rows reach the rank all of the experiment's rows have
    (full, or — a model of more parameters than the data hold — the rank of
    all of them, so the minimum-norm solution is the one every row supports),
    with a condition number of the determined part below ``WARM_CONDITION``
    if any number of rows gets there. None when the rows determine nothing.
    """
    d = max(g.columns.size for g in groups)
    target = [_rank(phi[:, g.columns])[0] for g in groups]
    if min(target) == 0:
        return None
    best = None
    m = 2 * d
    while True:
        m = min(m, phi.shape[0])
        found = [_rank(phi[:m, g.columns]) for g in groups]
        spans = all(r == t for (r, _), t in zip(found, target, strict=True))
        if spans and best is None:
            best = m
        if (spans and all(c <= WARM_CONDITION for _, c in found)) or m == phi.shape[0]:
            return m if spans else best
        m *= 2


@dataclass(frozen=True)
class Group:
    """Outputs that share one covariance: their regressor columns and the number of blocks.

    ``blocks = 1``: the outputs share one ``d x d`` covariance; ``blocks =
    len(outputs)``: θ of the outputs is stacked into one state (``"full"``).
    """

    columns: np.ndarray
    outputs: tuple[int, ...]
    blocks: int

    @property
    def size(self) -> int:
        """Dimension of the group's covariance."""
        return int(self.columns.size) * self.blocks

    def to_state(self, theta: np.ndarray) -> np.ndarray:
        """θ (n_columns, ny) to the group's state X (d·m, r) (see :func:`recursive_update`)."""
        sub = theta[np.ix_(self.columns, np.asarray(self.outputs))]
        if self.blocks == 1:
            return np.ascontiguousarray(sub)
        return np.ascontiguousarray(sub.T.reshape(-1, 1))

    def from_state(self, X: np.ndarray) -> np.ndarray:
        """The group's state X back to θ's columns and outputs, shape (d, g)."""
        if self.blocks == 1:
            return X
        return X[:, 0].reshape(len(self.outputs), -1).T

    def history_states(self, theta_history: np.ndarray) -> np.ndarray:
        """θ(k) history (rows, n_columns, ny) as states (rows, d·m, r)."""
        sub = theta_history[:, self.columns][:, :, np.asarray(self.outputs)]
        if self.blocks == 1:
            return sub
        return sub.transpose(0, 2, 1).reshape(sub.shape[0], -1, 1)


class RecursiveARX(Estimator, ARXStructureMixin):
    """Base of the recursive estimators (RLS, Kalman tracker): state, online API, history.

    Subclasses provide :meth:`_noise` (λ, Q, R of a group),
    :meth:`_initial_covariance` and, where the noise layout decides it,
    :meth:`_covariance_mode`; they may override :meth:`_warm_start`.

    Learned state (inspectable after ``fit``/``partial_fit``/``update``):

    * ``theta_`` — θ (seed Eq. 16 layout), ``(n_columns, ny)``;
    * ``P_`` — the parameter covariance: ``(d, d)`` when one regressor is
      shared by all outputs (``covariance_mode_ == "shared"``), a list with
      one matrix per output (``"per-output"``), or ``(d·ny, d·ny)`` over the
      stacked parameters (``"full"``);
    * ``n_updates_`` — regressor rows processed;
    * with ``history=True``: ``theta_history_`` (rows, n_columns, ny),
      ``trace_history_`` (rows,) and ``time_history_`` (rows,) in seconds;
    * ``innovations_`` (rows, ny): the a priori errors ``y(k) - φ(k)ᵀθ(k-1)``,
      and ``innovation_variances_`` (rows, ny).
    """

    #: scikit-learn's checks that do not apply (:mod:`sysid.testing.sklearn`).
    sklearn_not_applicable = (
        "check_methods_sample_order_invariance",
        "check_methods_subset_invariance",
        "check_regressor_multioutput",
    )

    @classmethod
    def _sklearn_check_params(cls) -> dict[str, Any]:
        return {"na": 1, "nb": 1, "nk": 0}

    compiled_kernels = True  # numba loops: warmed before a timed fit (Estimator.warm_up)

    history: bool
    smooth: bool = False

    def __sysid_tags__(self) -> EstimatorTags:
        """A recursive equation-error estimator of an ARX model, with θ(k)."""
        return dataclasses.replace(
            polynomial_tags(super().__sysid_tags__()), recursive=True, parameter_trajectory=True
        )

    def _model_noise_covariance(self) -> np.ndarray | None:
        """The covariance of the a priori prediction errors ``innovations_`` (the model's noise).

        Over the second half of the rows: the first holds the learning transient
        (errors of estimates still far from the final θ).
        """
        e = vars(self).get("innovations_")
        if e is None:
            return None
        e = e[e.shape[0] // 2 :]
        e = e[np.all(np.isfinite(e), axis=1)]
        return e.T @ e / e.shape[0] if e.shape[0] else None

    # ----------------------------------------------------------- subclass API
    def _noise(self, group: Group) -> tuple[float, np.ndarray | None, np.ndarray]:
        """(λ, Q or None for none, R of shape (m, m)) of one group."""
        raise NotImplementedError

    def _initial_covariance(self, group: Group) -> np.ndarray:
        """P(0) of a group when the recursion starts from a prior (no warm start)."""
        raise NotImplementedError

    def _warm_start_rows(self) -> int | str | None:
        """Samples of the first experiment to start from by batch least squares.

        ``"auto"``: as many as determine θ well (:meth:`_warm_start`); an int:
        that many samples; None: no warm start (the prior of
        :meth:`_initial_covariance`).
        """
        return None

    def _prior_text(self) -> str:
        """The prior the recursion starts from without a warm start, in words (for a warning)."""
        return "θ(0) = 0"

    def _prior_scale(self, group: Group) -> np.ndarray:
        """R of a group: a warm start's covariance is ``R ⊗ (ΦᵀΦ)⁻¹``."""
        return self._noise(group)[2]

    def _covariance_mode(self, struct: ARXStructure) -> str:
        """``"shared"`` when one regressor serves all outputs, else ``"per-output"``."""
        return "shared" if struct.shared else "per-output"

    # ---------------------------------------------------------------- state
    def _keep_history(self) -> bool:
        return bool(self.history or self.smooth)  # the smoother needs θ(k|k)

    def _groups(self, struct: ARXStructure) -> list[Group]:
        """The covariance groups of ``covariance_mode_`` (module docstring)."""
        mode = self.covariance_mode_
        everything = np.arange(struct.n_columns)
        if mode == "shared":
            return [Group(everything, tuple(range(struct.ny)), 1)]
        if mode == "full":
            return [Group(everything, tuple(range(struct.ny)), struct.ny)]
        return [Group(np.flatnonzero(struct.free[:, i]), (i,), 1) for i in range(struct.ny)]

    def initialize(
        self,
        input_names: Sequence[str] = ("u1", "u2"),
        output_names: Sequence[str] = ("y1", "y2"),
        dt: float = 1.0,
    ) -> Self:
        """Start a fresh recursion for these channels (for :meth:`update` without data).

        Parameters
        ----------
        input_names : sequence of str, default ("u1", "u2")
            The input channels (their number is nu).
        output_names : sequence of str, default ("y1", "y2")
            The output channels (their number is ny).
        dt : float, default 1.0
            Sample interval, s (the time axis of the history).

        Returns
        -------
        Self
            This estimator, θ = 0 and P at its initial value.

        Raises
        ------
        ValueError
            Invalid hyperparameters.
        """
        self._validate_params()
        first = IOData(
            u=np.zeros((1, len(input_names))),
            y=np.zeros((1, len(output_names))),
            dt=dt,
            input_names=input_names,
            output_names=output_names,
        )
        self._start(first)
        return self

    def _start(self, first: IOData) -> None:
        self._check_size([first], rows=False)
        struct = self._make_structure(first)
        self._set_theta(struct, np.zeros((struct.n_columns, struct.ny)))
        self.covariance_mode_ = self._covariance_mode(struct)
        covs = [self._initial_covariance(g) for g in self._groups(struct)]
        self._set_covariances(covs)
        self.n_updates_ = 0
        self.innovations_ = np.zeros((0, struct.ny))
        self.innovation_variances_ = np.zeros((0, struct.ny))
        if self._keep_history():
            self.theta_history_ = np.zeros((0, struct.n_columns, struct.ny))
            self.trace_history_ = np.zeros(0)
            self.time_history_ = np.zeros(0)
        self._p_history: list[list[np.ndarray]] = [[] for _ in self._groups(struct)]
        self._tail: IOData | None = None
        self.n_inputs_ = first.n_inputs
        self.n_outputs_ = first.n_outputs
        self.input_names_ = first.input_names
        self.output_names_ = first.output_names
        self.dt_ = first.dt

    def _covariances(self) -> list[np.ndarray]:
        """``P_`` as one matrix per group."""
        return list(self.P_) if self.covariance_mode_ == "per-output" else [self.P_]

    def _publish(self, covs: list[np.ndarray]) -> None:
        self.P_: Any = covs if self.covariance_mode_ == "per-output" else covs[0]

    def _sqrt_form(self, group: Group) -> bool:
        """Square-root (Potter) form: one covariance for the group and no process noise."""
        return group.blocks == 1 and self._noise(group)[1] is None

    def _set_covariances(self, covs: list[np.ndarray]) -> None:
        """Set P per group (and the recursion's factors: S with P = S Sᵀ where square-root)."""
        groups = self._groups(self.structure_)
        self._factors = [
            _square_root(P) if self._sqrt_form(g) else np.array(P)
            for g, P in zip(groups, covs, strict=True)
        ]
        self._publish([np.array(P) for P in covs])

    def _set_factors(self, factors: list[np.ndarray]) -> None:
        """Set the recursion's factors (S or P per group) and publish P = S Sᵀ."""
        groups = self._groups(self.structure_)
        self._factors = [np.array(f) for f in factors]
        covs = []
        for g, f in zip(groups, self._factors, strict=True):
            if self._sqrt_form(g):
                M = f @ f.T
                covs.append(0.5 * (M + M.T))
            else:
                covs.append(f)
        self._publish(covs)

    # ------------------------------------------------------------ recursion
    def _run_rows(self, phi: np.ndarray, Y: np.ndarray, times: np.ndarray) -> None:
        """Run the recursion over regressor rows, group by group, and keep the books."""
        struct = self.structure_
        n = phi.shape[0]
        rec = self._keep_history()
        theta = np.array(self.theta_)
        factors = list(self._factors)
        innov = np.zeros((n, struct.ny))
        svar = np.zeros((n, struct.ny))
        th_hist = np.zeros((n if rec else 0, struct.n_columns, struct.ny))
        tr_hist = np.zeros(n if rec else 0)
        for c, group in enumerate(self._groups(struct)):
            outs = list(group.outputs)
            lam, Q, R = self._noise(group)
            X = group.to_state(theta)
            sqrt_form = self._sqrt_form(group)
            P = np.ascontiguousarray(
                factors[c] if sqrt_form else 0.5 * (factors[c] + factors[c].T)  # exactly symmetric
            )
            e = np.zeros((n, len(outs)))
            s = np.zeros((n, len(outs)))
            h = np.zeros((n if rec else 0, group.columns.size, len(outs)))
            t = np.zeros(n if rec else 0)
            p_hist = np.zeros((n if self.smooth else 0, group.size, group.size))
            every = group.columns.size == phi.shape[1]  # all columns: Φ as it is, no copy
            bad = recursive_update(
                phi if every else np.asfortranarray(phi[:, group.columns]),
                np.ascontiguousarray(Y if len(outs) == Y.shape[1] else Y[:, outs]),
                X,
                P,
                RecursionNoise(
                    float(lam),
                    np.zeros((1, 1)) if Q is None else np.ascontiguousarray(Q, dtype=float),
                    np.ascontiguousarray(R, dtype=float),
                    Q is not None,
                ),
                RecursionBuffers(e, s, h, t, p_hist),
                sqrt_form,
                CHECK_EVERY,
            )
            if bad >= 0:
                self._covariance_failed(bad, times)
            theta[np.ix_(group.columns, np.asarray(outs))] = group.from_state(X)
            factors[c] = P
            self._keep_step(c, e, s, h, t, p_hist, innov, svar, th_hist, tr_hist, group)
        self.theta_ = np.where(struct.free, theta, 0.0)
        self._set_factors(factors)
        self._append(innov, svar, th_hist, tr_hist, times)

    def _keep_step(
        self,
        c: int,
        e: np.ndarray,
        s: np.ndarray,
        h: np.ndarray,
        t: np.ndarray,
        p_hist: np.ndarray,
        innov: np.ndarray,
        svar: np.ndarray,
        th_hist: np.ndarray,
        tr_hist: np.ndarray,
        group: Group,
    ) -> None:
        """File one group's innovations, θ(k), trace and P(k) into the run's buffers."""
        outs = list(group.outputs)
        innov[:, outs] = e
        svar[:, outs] = s
        if th_hist.shape[0]:
            th_hist[:, group.columns[:, None], outs] = h
            tr_hist += t
        if self.smooth:
            self._p_history[c].append(p_hist)

    def _covariance_failed(self, bad: int, times: np.ndarray) -> None:
        k = self.n_updates_ + bad
        raise CovarianceError(
            f"{type(self).__name__}: the parameter covariance P stopped being positive definite at "
            f"regressor row {k} (t = {times[bad]:.4g} s); the data do not excite all parameters "
            "(or the forgetting is too fast for them): raise delta/p0 or lambda, or excite the "
            "inputs"
        )

    def _append(
        self,
        innov: np.ndarray,
        svar: np.ndarray,
        th_hist: np.ndarray,
        tr_hist: np.ndarray,
        times: np.ndarray,
    ) -> None:
        """Book-keeping after a batch of rows: counters, innovations, history."""
        self.n_updates_ += innov.shape[0]
        self.innovations_ = np.vstack([self.innovations_, innov])
        self.innovation_variances_ = np.vstack([self.innovation_variances_, svar])
        if self._keep_history():
            self.theta_history_ = np.concatenate([self.theta_history_, th_hist])
            self.trace_history_ = np.concatenate([self.trace_history_, tr_hist])
            self.time_history_ = np.concatenate([self.time_history_, times])

    def _consume(self, data: IOData, new_experiment: bool) -> None:
        struct = self.structure_
        k0 = struct.k0
        if not new_experiment and self._tail is not None:
            joined = IOData(
                u=np.vstack([self._tail.u, data.u]),
                y=np.vstack([self._tail.y, data.y]),
                dt=data.dt,
                t0=data.t0 - k0 * data.dt,
                input_names=data.input_names,
                output_names=data.output_names,
            )
        else:
            joined = data
        if joined.n_samples > k0:
            phi, Y = struct.regressor(joined)
            times = joined.time[k0:]
            self._run_rows(phi, Y, times)
        self._tail = joined[joined.n_samples - k0 :] if k0 and joined.n_samples >= k0 else None

    # ------------------------------------------------------------- smoothing
    def _rts(self) -> np.ndarray:
        """Rauch-Tung-Striebel smoother of the random walk (F = I): θ(k|N) for every row.

        ``x(k|N) = x(k|k) + G(k) (x(k+1|N) - x(k|k))`` with
        ``G(k) = P(k|k) (P(k|k) + Q)⁻¹``, per covariance group.
        """
        struct = self.structure_
        filt = self.theta_history_
        out = np.array(filt)
        n = filt.shape[0]
        for c, group in enumerate(self._groups(struct)):
            Ps = np.concatenate(self._p_history[c])
            _, Q, _ = self._noise(group)
            Qc = np.zeros((group.size, group.size)) if Q is None else Q
            xs = group.history_states(filt)
            sm = xs.copy()
            for k in range(n - 2, -1, -1):
                pred = Ps[k] + Qc
                gain = scipy.linalg.solve(pred.T, Ps[k].T, assume_a="sym").T
                sm[k] = xs[k] + gain @ (sm[k + 1] - xs[k])
            outs = list(group.outputs)
            for k in range(n):
                out[k][np.ix_(group.columns, np.asarray(outs))] = group.from_state(sm[k])
        return np.where(struct.free[None], out, 0.0)

    # ------------------------------------------------------------ public API
    def _check_size(self, experiments: list[IOData], rows: bool) -> None:
        """Refuse, before allocating, orders the data cannot estimate or memory cannot hold."""
        first = experiments[0]
        size = structure_size(
            self.na, self.nb, self.nk, first.n_outputs, first.n_inputs, self.structure
        )
        n = sum(max(0, e.n_samples - size.k0) for e in experiments)
        name = type(self).__name__
        if rows:
            check_rows(size, experiments, " (partial_fit and update run on any number of rows)")
        stacked = self._stacked_covariance(size.n_columns, first.n_outputs)
        cov = size.n_columns * (first.n_outputs if stacked else 1)
        per_row = size.n_columns * first.n_outputs * (2 if self._keep_history() else 0)
        need = 8.0 * (4 * cov**2 + n * (size.n_columns + per_row) + (n * cov**2) * self.smooth)
        check_allocation(need, f"{name} with {size.n_columns} regressor columns (a {cov} x {cov} "
                         "covariance)")  # fmt: skip

    def _stacked_covariance(self, n_columns: int, ny: int) -> bool:
        """True when the outputs' parameters share one stacked covariance (``"full"``)."""
        return False

    def _fit(self, experiments: list[IOData]) -> None:
        self._check_size(experiments, rows=True)
        self._begin(experiments[0])
        for e in experiments[1:]:
            self._consume(e, new_experiment=True)
        if self.smooth:
            self.theta_smoothed_ = self._rts()

    def _begin(self, first: IOData) -> None:
        """Start the recursion on an experiment: warm start, then the rows after it."""
        self._start(first)
        used = self._warm_start(first)
        k0 = self.structure_.k0
        if used:
            self._tail = first[used - k0 : used] if k0 else None
            if used < first.n_samples:
                self._consume(first[used:], new_experiment=False)
        else:
            why = (
                "no warm start was asked for"
                if self._warm_start_rows() is None
                else "the first experiment's rows determine no parameter"
            )
            warnings.warn(
                f"{type(self).__name__}: the recursion starts from the prior {self._prior_text()} "
                f"({why}); its bias fades only as the data outweigh it",
                PriorWarning,
                stacklevel=4,
            )
            self._consume(first, new_experiment=True)

    def _warm_start(self, first: IOData) -> int:
        """Start from the batch least-squares solution of the first rows; return the samples used.

        With ``m`` rows Φₘ, θ(m) is their least-squares estimate and
        ``P(m) = R ⊗ (ΦₘᵀΦₘ)⁻¹`` (for RLS R = 1): exactly where the recursion
        would be after those rows from a diffuse prior, so with λ = 1 the
        recursion then ends at the batch estimate of all the data — no prior
        biases it. ``"auto"`` takes the fewest rows (doubling from twice the
        parameter count) whose column-scaled regressor has full rank and a
        condition number below 1e10; when no part of the first experiment
        does, the recursion starts from the prior instead. The rows are
        computed by QR, and the square-root factor ``R⁻¹`` is kept, never
        formed as a product.
        """
        rows = self._warm_start_rows()
        if rows is None:
            return 0
        struct = self.structure_
        k0 = struct.k0
        if first.n_samples <= k0:
            return 0
        phi, Y = struct.regressor(first)
        groups = self._groups(struct)
        if rows == "auto":
            m = _warm_rows(phi, groups)
            if m is None:
                return 0
        else:
            if not isinstance(rows, (int, np.integer)) or rows > first.n_samples:
                raise ValueError(
                    f"warm_start = {rows} exceeds the {first.n_samples} samples of the first "
                    "experiment"
                )
            m = max(0, int(rows) - k0)
            if m == 0:
                return 0
        theta = np.zeros((struct.n_columns, struct.ny))
        factors = []
        for group in groups:
            cols, outs = group.columns, list(group.outputs)
            sub = phi[:m, cols]
            scale = np.linalg.norm(sub, axis=0)
            scale[scale == 0] = 1.0
            deficient = _rank(sub)[0] < cols.size
            if deficient:
                solved, root = self._minimum_norm_start(sub / scale, Y[:m, outs], m)
            else:
                q, r = np.linalg.qr(sub / scale)
                solved = scipy.linalg.solve_triangular(r, q.T @ Y[:m, outs])
                root = scipy.linalg.solve_triangular(r, np.eye(cols.size))  # R⁻¹
            theta[np.ix_(cols, np.asarray(outs))] = solved / scale[:, None]
            root = root / scale[:, None]
            noise = np.atleast_2d(np.asarray(self._prior_scale(group), dtype=float))
            if self._sqrt_form(group):
                factors.append(np.sqrt(noise[0, 0]) * root)
            else:
                factors.append(_capped(np.kron(noise, root @ root.T), keep_null=deficient))
        self._set_theta(struct, theta)
        self._set_factors(factors)
        self.n_updates_ = m
        return k0 + m

    def _minimum_norm_start(
        self, scaled: np.ndarray, Y: np.ndarray, m: int
    ) -> tuple[np.ndarray, np.ndarray]:
        """θ and the factor S (P = S Sᵀ) of a rank-deficient warm start, in scaled columns.

        θ is the minimum-norm least-squares solution, as ARX's (the SVD, the
        same tolerance), and ``P = (ΦᵀΦ)⁺`` — zero in the directions the rows
        do not determine, so the recursion never moves θ there: with λ = 1 it
        ends at ARX's minimum-norm estimate, with no prior to bias it. Warns,
        naming the rank, like ARX.
        """
        u, sv, vt = np.linalg.svd(scaled, full_matrices=False)
        rank = int(np.sum(sv > sv[0] * max(scaled.shape) * np.finfo(float).eps))
        inv = np.zeros_like(sv)
        inv[:rank] = 1.0 / sv[:rank]
        solved = vt.T @ (inv[:, None] * (u.T @ Y))
        d = scaled.shape[1]
        root = np.zeros((d, d))
        root[:, : sv.size] = vt.T * inv  # columns beyond the rank are zero: P = V Σ⁺² Vᵀ
        warnings.warn(
            f"{type(self).__name__}: the regressor is rank-deficient (numerical rank {rank} of "
            f"{d} columns in the first {m} rows): the warm start is the minimum-norm "
            "least-squares solution, as ARX's, and the parameters the data do not determine "
            "stay at zero",
            RankDeficientWarning,
            stacklevel=4,
        )
        return solved, root

    def partial_fit(
        self,
        data: IOData | Sequence[IOData] | ArrayLike,
        y: ArrayLike | None = None,
        *,
        new_experiment: bool = False,
    ) -> Self:
        """Continue the recursion with more data; return self.

        Consecutive calls continue one experiment (rows straddle the chunk
        boundary as if the data were one record) unless ``new_experiment``;
        the first call starts the recursion (with the warm start of ``fit``).
        ``data`` is an IOData (or a sequence of them), or, as scikit-learn's
        ``partial_fit(X, y)``, the inputs (or the record) with the outputs ``y``.

        Parameters
        ----------
        data : IOData, sequence of IOData, or array_like
            The next samples: experiments, or an array of inputs (N, nu) (or of the
            record ``[u, y]``) as scikit-learn's ``X``.
        y : array_like, shape (N, ny), optional
            The outputs, with an array ``data``.
        new_experiment : bool, default False
            Start a new experiment: the first rows of ``data`` do not reach back
            into the previous call's samples.

        Returns
        -------
        Self
            This estimator, its recursion advanced.
        """
        where = f"{type(self).__name__}.partial_fit"
        fitted = "n_outputs_" in vars(self)
        names = (self.input_names_, self.output_names_) if fitted else None
        experiments = self._experiments(data, y, where, self.dt_ if fitted else 1.0, names)
        if "n_outputs_" not in vars(self):
            self._validate_params()
            self._begin(experiments[0])
            experiments, new_experiment = experiments[1:], True
        for i, e in enumerate(experiments):
            self._check_channels(e, f"{type(self).__name__}.partial_fit")
            self._consume(e, new_experiment=new_experiment or i > 0)
        return self

    def update(self, phi: ArrayLike, y: ArrayLike) -> np.ndarray:
        """One recursion step with a regressor row ``phi`` (n_columns,) and outputs ``y`` (ny,).

        Returns the a priori prediction error ``y - φᵀθ`` of this step.
        ``phi`` follows ``regressor_names_`` (build it with
        ``structure_.regressor`` or by hand, as in seed Eq. 16).

        Parameters
        ----------
        phi : array_like, shape (n_columns,)
            The regressor row φ(k).
        y : array_like, shape (ny,)
            The outputs y(k).

        Returns
        -------
        ndarray, shape (ny,)
            The a priori prediction error ``y - φᵀθ``.

        Raises
        ------
        NotFittedError
            Before :meth:`initialize`, ``fit`` or :meth:`partial_fit`.
        ValueError
            ``phi`` or ``y`` of the wrong size, or not finite.
        """
        if "n_outputs_" not in vars(self):
            raise exceptions.NotFittedError(
                f"{type(self).__name__}.update needs a started recursion: call initialize(...), "
                "fit(data) or partial_fit(data) first"
            )
        struct = self.structure_
        phi = np.asarray(phi, dtype=float).reshape(-1)
        y = np.asarray(y, dtype=float).reshape(-1)
        if phi.size != struct.n_columns:
            raise ValueError(
                f"phi must have {struct.n_columns} entries ({struct.names}); got {phi.size}"
            )
        if y.size != struct.ny:
            raise ValueError(f"y must have {struct.ny} entries; got {y.size}")
        if not (np.all(np.isfinite(phi)) and np.all(np.isfinite(y))):
            raise ValueError("phi and y must be finite (NaN or inf given)")
        t = self.n_updates_ * self.dt_
        self._run_rows(phi[None, :], y[None, :], np.array([t]))
        return np.array(self.innovations_[-1])

    # --------------------------------------------------------------- analysis
    def whiteness(self, lags: int = 20) -> pd.DataFrame:
        """Ljung-Box test of the normalised innovations ``e / sqrt(S)`` per output.

        Parameters
        ----------
        lags : int, default 20
            Number of lags tested, samples.

        Returns
        -------
        pandas.DataFrame
            One row per output: ``lags``, ``lb_stat``, ``lb_pvalue``
            (:func:`sysid.diagnostics.ljung_box`).
        """
        self._check_fitted()
        z = self.innovations_ / np.sqrt(self.innovation_variances_)
        return ljung_box(z, self.output_names_, lags)

    def artifacts(self, freqs_hz: np.ndarray | None = None) -> dict[str, np.ndarray]:
        """The ARX model's artifacts and, with ``history=True``, the trajectory θ(k).

        Parameters
        ----------
        freqs_hz : ndarray, optional
            Frequencies (Hz) of the frequency response stored; None for none.

        Returns
        -------
        dict of str to ndarray
            The arrays by the keys of :mod:`sysid.artifacts`.
        """
        out = super().artifacts(freqs_hz)
        if self.history:
            out.update(
                art.trajectory(self.time_history_, self.theta_history_, self.regressor_names_)
            )
        return out
