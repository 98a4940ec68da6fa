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
4. A numerically rank-deficient Φ raises
   :class:`~sysid.exceptions.RankDeficientRegressorError` naming the condition
   number and the columns that depend on the others.

The solution records which path was taken (``solver``) and the condition
number, so a fit result can say so.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
import scipy.linalg
from scipy.linalg import lapack

from sysid.exceptions import IllConditionedWarning, RankDeficientRegressorError

__all__ = ["LeastSquaresSolution", "solve_least_squares"]

SOLVERS = ("auto", "cholesky", "qr")
#: Condition number (scaled Φ) above which the estimate is reported as ill-conditioned.
WARN_CONDITION = 1e8


@dataclass
class LeastSquaresSolution:
    """The least-squares estimate and how it was obtained.

    Attributes
    ----------
    theta : ndarray, shape (d, g)
        Estimates, one column per right-hand side.
    solver : {"cholesky", "qr"}
        The factorisation used.
    condition_number : float
        2-norm condition number of the column-scaled Φ (estimated from the
        Cholesky factor, exact from the QR factor).
    """

    theta: np.ndarray
    solver: str
    condition_number: float
    _scale: np.ndarray = field(repr=False)
    _factor: tuple = field(repr=False)

    def gram_inverse(self) -> np.ndarray:
        """``(ΦᵀΦ)⁻¹``, the unscaled parameter covariance, from the stored factor."""
        d = self._scale.shape[0]
        if self.solver == "cholesky":
            inv_s = scipy.linalg.cho_solve(self._factor, np.eye(d))
        else:
            r, piv = self._factor
            rinv = scipy.linalg.solve_triangular(r, np.eye(d))
            inv_p = rinv @ rinv.T
            inv_s = np.empty_like(inv_p)
            inv_s[np.ix_(piv, piv)] = inv_p
        return inv_s / np.outer(self._scale, self._scale)


def _rank_error(
    cond: float, dependent: Sequence[str], rank: int, d: int
) -> RankDeficientRegressorError:
    return RankDeficientRegressorError(
        f"the regressor is rank-deficient: numerical rank {rank} of {d} columns, condition number "
        f"{cond:.3g}. Columns that depend on the others: {list(dependent)}. The parameters are not "
        "identifiable from these data: excite the inputs independently (e.g. not the same signal "
        "on both tables) or lower the orders."
    )


def solve_least_squares(
    phi: np.ndarray,
    Y: np.ndarray,
    names: Sequence[str] | None = None,
    *,
    solver: str = "auto",
    qr_threshold: float = 1e3,
) -> LeastSquaresSolution:
    """Least-squares solution of ``Φ θ ≈ Y`` (module docstring for the method).

    Parameters
    ----------
    phi : ndarray, shape (n, d)
    Y : ndarray, shape (n, g)
    names : sequence of str, optional
        Column names, used in error messages.
    solver : {"auto", "cholesky", "qr"}
        ``auto`` uses Cholesky unless the condition estimate exceeds ``qr_threshold``.
    qr_threshold : float
        Condition number of the scaled Φ above which ``auto`` switches to QR.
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
    if zero.size:
        raise _rank_error(np.inf, [names[c] for c in zero], d - zero.size, d)
    gram_s = gram / np.outer(scale, scale)
    try:
        factor = scipy.linalg.cho_factor(gram_s, lower=False, check_finite=False)
        rcond, info = lapack.dpocon(factor[0], np.abs(gram_s).sum(axis=0).max(), uplo="U")
        cond = float(np.sqrt(1.0 / rcond)) if info == 0 and rcond > 0 else np.inf
    except np.linalg.LinAlgError:
        factor, cond = None, np.inf
    use_chol = factor is not None and (
        solver == "cholesky" or (solver == "auto" and cond <= qr_threshold)
    )
    if solver == "cholesky" and (factor is None or cond > 1.0 / np.sqrt(np.finfo(float).eps)):
        raise RankDeficientRegressorError(
            f"solver='cholesky': the normal equations are numerically singular (condition number "
            f"of the regressor {cond:.3g}); use solver='auto' or 'qr', which name the dependent "
            "columns"
        )
    if use_chol:
        rhs = (phi.T @ Y) / scale[:, None]
        theta_s = scipy.linalg.cho_solve(factor, rhs, check_finite=False)
        sol = LeastSquaresSolution(theta_s / scale[:, None], "cholesky", cond, scale, factor)
    else:
        q, r, piv = scipy.linalg.qr(phi / scale, mode="economic", pivoting=True, check_finite=False)
        sv = np.linalg.svd(r, compute_uv=False)
        cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else np.inf
        tol = sv[0] * max(n, d) * np.finfo(float).eps
        rank = int(np.sum(sv > tol))
        if rank < d:
            raise _rank_error(cond, [names[c] for c in piv[rank:]], rank, d)
        theta_s = np.empty((d, Y.shape[1]))
        theta_s[piv] = scipy.linalg.solve_triangular(r, q.T @ Y, check_finite=False)
        sol = LeastSquaresSolution(theta_s / scale[:, None], "qr", cond, scale, (r, piv))
    if sol.condition_number > WARN_CONDITION:
        warnings.warn(
            f"the regressor is ill-conditioned (condition number {sol.condition_number:.3g}): "
            "parameters are poorly determined and their standard errors large",
            IllConditionedWarning,
            stacklevel=3,
        )
    return sol
