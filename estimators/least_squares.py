"""Numerically sound linear least squares for regressor matrices.

Solves ``min_θ ||Y - Φ θ||`` for one or several right-hand sides without ever
forming an explicit inverse:

1. The columns of Φ are scaled to unit length (equilibration), so signals in
   different units (m/s², V) do not inflate the condition number.
2. The normal equations ``ΦᵀΦ θ = ΦᵀY`` are solved by Cholesky factorisation —
   the fast path, one pass over the data — guarded by LAPACK's condition
   estimate of the factor (``dpocon``).
3. When the estimated condition number of the scaled Φ exceeds ``qr_threshold``
   (the normal equations would square it), the problem is solved by a
   column-pivoted QR factorisation of Φ itself.
4. A numerically rank-deficient Φ — more parameters than the data determine,
   as a high-order model of a plant with fewer states has — gets the
   **minimum-norm** solution, from the singular value decomposition, and a
   :class:`~sysid.exceptions.RankDeficientWarning` that names the rank and the
   columns that depend on the others (``solver="lstsq"`` asks for that
   solution directly). The predictions of such a model on data like the
   training data are right; its individual parameters are not determined.
   ``strict=True`` raises :class:`~sysid.exceptions.RankDeficientRegressorError`
   instead.
5. ``solver="ridge"`` adds a Tikhonov penalty ``α ||θ_s||²`` on the scaled
   parameters, with ``α`` given or chosen by generalised cross-validation
   (Golub, Heath and Wahba, 1979).

The solution records which path was taken (``solver``), the numerical rank
and the condition number, so a fit result can say so.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
from scipy.linalg import lapack

from sysid.exceptions import (
    IllConditionedWarning,
    RankDeficientRegressorError,
    RankDeficientWarning,
)

__all__ = ["LeastSquaresSolution", "gcv_penalty", "solve_least_squares"]

SOLVERS = ("auto", "cholesky", "qr", "lstsq", "ridge")
#: Condition number (scaled Φ) above which the estimate is reported as ill-conditioned.
WARN_CONDITION = 1e8
#: The penalties generalised cross-validation chooses from, relative to the largest s².
GCV_GRID = np.logspace(-16, 0, 97)


@dataclass
class LeastSquaresSolution:
    """The least-squares estimate and how it was obtained.

    Attributes
    ----------
    theta : ndarray, shape (d, g)
        Estimates, one column per right-hand side.
    solver : {"cholesky", "qr", "lstsq", "ridge"}
        The factorisation used (``lstsq``: singular value decomposition,
        minimum-norm solution).
    condition_number : float
        2-norm condition number of the column-scaled Φ (estimated from the
        Cholesky factor, exact from QR or SVD; inf when rank-deficient).
    rank : int
        Numerical rank of Φ (its number of columns when full rank).
    alpha : float
        The ridge penalty used (relative to the scaled Φ; 0 without one).
    """

    theta: np.ndarray
    solver: str
    condition_number: float
    _scale: np.ndarray = field(repr=False)
    _factor: Any = field(repr=False)
    rank: int = -1
    alpha: float = 0.0

    def __post_init__(self) -> None:
        if self.rank < 0:
            self.rank = int(self._scale.shape[0])

    @property
    def rank_deficient(self) -> bool:
        """True when the data determine fewer parameters than the model has."""
        return self.rank < self._scale.shape[0]

    def gram_inverse(self) -> np.ndarray:
        """``(ΦᵀΦ)⁻¹``, the unscaled parameter covariance, from the stored factor.

        For a rank-deficient fit it is the pseudo-inverse: the covariance
        within the directions the data determine (zero across the others);
        for a ridge fit ``(ΦᵀΦ + α S²)⁻¹``.
        """
        d = self._scale.shape[0]
        if self.solver == "cholesky":
            inv_s = scipy.linalg.cho_solve(self._factor, np.eye(d))
        elif self.solver == "qr":
            r, piv = self._factor
            rinv = scipy.linalg.solve_triangular(r, np.eye(d))
            inv_p = rinv @ rinv.T
            inv_s = np.empty_like(inv_p)
            inv_s[np.ix_(piv, piv)] = inv_p
        else:
            s, vt, rank = self._factor
            w = s[:rank] ** 2 + self.alpha
            inv_s = (vt[:rank].T / w) @ vt[:rank]
        return inv_s / np.outer(self._scale, self._scale)


def _rank_message(cond: float, dependent: Sequence[str], rank: int, d: int) -> str:
    return (
        f"the regressor is rank-deficient: numerical rank {rank} of {d} columns, condition number "
        f"{cond:.3g}. Columns that depend on the others: {list(dependent)}"
    )


def _rank_error(
    cond: float, dependent: Sequence[str], rank: int, d: int
) -> RankDeficientRegressorError:
    return RankDeficientRegressorError(
        _rank_message(cond, dependent, rank, d) + ". The parameters are not identifiable from "
        "these data: excite the inputs independently (e.g. not the same signal on both tables) "
        "or lower the orders; without strict=True the fit returns the minimum-norm solution."
    )


def gcv_penalty(s: np.ndarray, c: np.ndarray, resid0: float, n: int) -> float:
    """The ridge penalty α minimising generalised cross-validation.

    ``s`` are the singular values of the scaled Φ, ``c = Uᵀ Y`` (d, g) the
    data's coordinates, ``resid0`` the part of ``||Y||²`` outside the range
    of Φ and ``n`` the number of rows. ``GCV(α) = n ||(I - H_α) Y||² /
    (n - tr H_α)²`` over the grid :data:`GCV_GRID` · s_max².
    """
    best, best_alpha = np.inf, 0.0
    c2 = np.sum(c**2, axis=1)
    for alpha in GCV_GRID * float(s[0] ** 2):
        shrink = alpha / (s**2 + alpha)
        resid = resid0 + float(np.sum(shrink**2 * c2))
        dof = n - float(np.sum(s**2 / (s**2 + alpha)))
        if dof <= 0:
            continue
        score = n * resid / dof**2
        if score < best:
            best, best_alpha = score, float(alpha)
    return best_alpha


def _svd_solve(
    phi_s: np.ndarray,
    Y: np.ndarray,
    scale: np.ndarray,
    alpha: float | None,
    ridge: bool,
) -> LeastSquaresSolution:
    """Minimum-norm (or ridge) solution on the scaled Φ from its SVD."""
    n, d = phi_s.shape
    u, s, vt = np.linalg.svd(phi_s, full_matrices=False)
    tol = s[0] * max(n, d) * np.finfo(float).eps if s.size else 0.0
    rank = int(np.sum(s > tol))
    c = u.T @ Y
    cond = float(s[0] / s[-1]) if s.size and s[-1] > 0 else np.inf
    a = 0.0
    if ridge:
        resid0 = max(float(np.sum(Y**2) - np.sum(c**2)), 0.0)
        a = gcv_penalty(s, c, resid0, n) if alpha is None else float(alpha)
    if a > 0:
        w, used = s / (s**2 + a), d
    else:
        w, used = np.zeros_like(s), rank
        w[:rank] = 1.0 / s[:rank]
    theta_s = vt.T @ (w[:, None] * c)
    return LeastSquaresSolution(
        theta_s / scale[:, None],
        "ridge" if ridge else "lstsq",
        cond,
        scale,
        (s, vt, used),
        rank=rank,
        alpha=a,
    )


def _dependent_columns(phi_s: np.ndarray, rank: int, names: Sequence[str]) -> list[str]:
    """The columns a pivoted QR puts last: those that depend on the others."""
    _, _, piv = scipy.linalg.qr(phi_s, mode="economic", pivoting=True, check_finite=False)
    return [names[c] for c in piv[rank:]]


def _cholesky_factor(gram_s: np.ndarray) -> tuple[Any, float]:
    """Cholesky factor of the scaled Gram matrix and the condition number of the scaled Φ.

    The condition number is the square root of LAPACK's estimate for the
    Gram matrix (``dpocon``); ``(None, inf)`` when the factorisation fails.
    """
    try:
        factor = scipy.linalg.cho_factor(gram_s, lower=False, check_finite=False)
        rcond, info = lapack.dpocon(factor[0], np.abs(gram_s).sum(axis=0).max(), uplo="U")
        cond = float(np.sqrt(1.0 / rcond)) if info == 0 and rcond > 0 else np.inf
    except np.linalg.LinAlgError:
        factor, cond = None, np.inf
    return factor, cond


def _cholesky_solve(
    phi: np.ndarray, Y: np.ndarray, scale: np.ndarray, factor: Any, cond: float
) -> LeastSquaresSolution:
    """Solution of the scaled normal equations from their Cholesky factor.

    ``(S⁻¹ΦᵀΦS⁻¹) θ_s = S⁻¹ΦᵀY`` with S the diagonal of column norms, and ``θ = S⁻¹ θ_s``.
    """
    rhs = (phi.T @ Y) / scale[:, None]
    theta_s = scipy.linalg.cho_solve(factor, rhs, check_finite=False)
    return LeastSquaresSolution(theta_s / scale[:, None], "cholesky", cond, scale, factor)


def _qr_solve(
    phi_s: np.ndarray,
    Y: np.ndarray,
    scale: np.ndarray,
    names: Sequence[str],
    refuse_rank: bool,
) -> LeastSquaresSolution | None:
    """Solution on the scaled Φ by column-pivoted QR; None when Φ is rank-deficient.

    The rank and the exact condition number come from the singular values
    of R. A rank-deficient Φ raises instead with ``refuse_rank``, naming the
    columns the pivoting puts last.
    """
    n, d = phi_s.shape
    q, r, piv = scipy.linalg.qr(phi_s, mode="economic", pivoting=True, check_finite=False)
    sv = np.linalg.svd(r, compute_uv=False)
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else np.inf
    tol = sv[0] * max(n, d) * np.finfo(float).eps
    rank = int(np.sum(sv > tol))
    if rank < d:
        if refuse_rank:
            raise _rank_error(cond, [names[c] for c in piv[rank:]], rank, d)
        return None
    theta_s = np.empty((d, Y.shape[1]))
    theta_s[piv] = scipy.linalg.solve_triangular(r, q.T @ Y, check_finite=False)
    return LeastSquaresSolution(theta_s / scale[:, None], "qr", cond, scale, (r, piv))


def solve_least_squares(
    phi: np.ndarray,
    Y: np.ndarray,
    names: Sequence[str] | None = None,
    *,
    solver: str = "auto",
    qr_threshold: float = 1e3,
    strict: bool = False,
    alpha: float | None = None,
) -> LeastSquaresSolution:
    """Least-squares solution of ``Φ θ ≈ Y`` (module docstring for the method).

    Parameters
    ----------
    phi : ndarray, shape (n, d)
    Y : ndarray, shape (n, g)
    names : sequence of str, optional
        Column names, used in messages.
    solver : {"auto", "cholesky", "qr", "lstsq", "ridge"}
        ``auto`` uses Cholesky unless the condition estimate exceeds
        ``qr_threshold``, then QR, and the minimum-norm SVD solution when Φ is
        rank-deficient. ``lstsq`` always solves by SVD (minimum norm);
        ``ridge`` with the penalty ``alpha``. ``cholesky`` and ``qr`` raise on
        a rank-deficient Φ.
    qr_threshold : float
        Condition number of the scaled Φ above which ``auto`` switches to QR.
    strict : bool
        Raise :class:`~sysid.exceptions.RankDeficientRegressorError` on a
        rank-deficient Φ instead of returning the minimum-norm solution.
    alpha : float, optional
        The ridge penalty, relative to the column-scaled Φ (whose columns have
        unit norm); None chooses it by generalised cross-validation.
    """
    if solver not in SOLVERS:
        raise ValueError(f"solver must be one of {list(SOLVERS)}; got {solver!r}")
    n, d = phi.shape
    names = list(names) if names is not None else [f"column {c}" for c in range(d)]
    if n < d:
        raise ValueError(f"{n} regressor rows for {d} parameters: need at least as many rows")
    gram = phi.T @ phi
    scale = np.sqrt(np.diag(gram))
    zero = np.flatnonzero(scale == 0.0)
    if zero.size and (strict or solver in ("cholesky", "qr")):
        raise _rank_error(np.inf, [names[c] for c in zero], d - zero.size, d)
    scale = np.where(scale == 0.0, 1.0, scale)
    phi_s = phi / scale
    if solver in ("lstsq", "ridge") or zero.size:
        sol = _svd_solve(phi_s, Y, scale, alpha, ridge=solver == "ridge")
        if sol.rank_deficient and solver != "ridge":
            _warn_rank(sol, phi_s, names)
        return sol
    gram_s = gram / np.outer(scale, scale)
    factor, cond = _cholesky_factor(gram_s)
    use_chol = factor is not None and (
        solver == "cholesky" or (solver == "auto" and cond <= qr_threshold)
    )
    if solver == "cholesky" and (factor is None or cond > 1.0 / np.sqrt(np.finfo(float).eps)):
        raise RankDeficientRegressorError(
            f"solver='cholesky': the normal equations are numerically singular (condition number "
            f"of the regressor {cond:.3g}); use solver='auto' or 'qr', which name the dependent "
            "columns"
        )
    solved: LeastSquaresSolution | None
    if use_chol:
        solved = _cholesky_solve(phi, Y, scale, factor, cond)
    else:
        solved = _qr_solve(phi_s, Y, scale, names, refuse_rank=strict or solver == "qr")
    if solved is None:  # rank-deficient: the minimum-norm solution, with a warning
        sol = _svd_solve(phi_s, Y, scale, None, ridge=False)
        _warn_rank(sol, phi_s, names)
        return sol
    if solved.condition_number > WARN_CONDITION:
        warnings.warn(
            f"the regressor is ill-conditioned (condition number {solved.condition_number:.3g}): "
            "parameters are poorly determined and their standard errors large",
            IllConditionedWarning,
            stacklevel=3,
        )
    return solved


def _warn_rank(sol: LeastSquaresSolution, phi_s: np.ndarray, names: Sequence[str]) -> None:
    d = phi_s.shape[1]
    dependent = _dependent_columns(phi_s, sol.rank, names)
    warnings.warn(
        _rank_message(sol.condition_number, dependent, sol.rank, d)
        + ". The fit returned the minimum-norm solution: its predictions on data like these are "
        "right, its individual parameters are not determined (strict=True raises instead)",
        RankDeficientWarning,
        stacklevel=4,
    )
