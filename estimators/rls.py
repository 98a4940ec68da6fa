"""Recursive least squares for the CAR/ARX model, with exponential forgetting.

RLS solves the least-squares problem of seed Eq. 16 one sample at a time,
by the recursion of :mod:`estimators.recursive` with ``Q = 0`` and ``R = λ``:
after k rows, θ(k) minimises ``Σ_i λ^{k-i} (y(i) - φ(i)ᵀθ)²`` (plus the small
prior term ``δ ||θ||²``, from ``P(0) = I/δ``). With ``λ = 1`` it ends where
batch least squares ends (up to that prior); with ``λ < 1`` old samples fade
with a memory of about ``1 / (1 - λ)`` samples, so the estimate follows a
system whose dynamics change — a specimen that cracks and loses stiffness.

Example
-------
>>> rls = RLS(na=4, nb=4, nk=1, lam=0.98, history=True).fit(data)   # doctest: +SKIP
>>> rls.theta_history_.shape          # θ(k) for every regressor row  # doctest: +SKIP
>>> rls.update(phi, y)                # one more step, filterpy-style  # doctest: +SKIP
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from estimators.least_squares import solve_least_squares
from estimators.recursive import Group, RecursiveARX
from sysid.data import IOData

__all__ = ["RLS"]


class RLS(RecursiveARX):
    """Recursive least squares with forgetting factor, on the ARX structure of seed Eq. 16.

    Parameters
    ----------
    na, nb, nk, structure :
        Orders and structure as for :class:`~estimators.arx.ARX`.
    lam : float
        Forgetting factor λ in (0, 1]; memory ≈ 1 / (1 - λ) samples. After a
        step change of the system, the estimate settles to within 5 % of the
        change in about ``5 / (1 - λ)`` rows when the data are well excited
        and the noise is low (250 rows for λ = 0.98; a test checks it).
    delta : float
        Initial covariance ``P(0) = I / δ``, δ > 0. A small δ (a large P(0))
        makes the start uninformative; the difference from batch least
        squares is a prior ``δ ||θ||²`` (1e-8 relative with δ = 1e-10).
    warm_start : int
        If > 0, the first ``warm_start`` samples are fitted by batch least
        squares (:class:`~estimators.arx.ARX`'s solver) and RLS starts from
        that θ with ``P = (ΦᵀΦ)⁻¹`` — the exact continuation of least squares.
    history : bool
        Keep θ(k), trace P(k) and the time of every row (for plots).

    Attributes
    ----------
    theta_, P_, n_updates_, innovations_, innovation_variances_ :
        See :class:`~estimators.recursive.RecursiveARX`.
    theta_history_, trace_history_, time_history_ :
        With ``history=True``.
    """

    def __init__(
        self,
        na: Any = 4,
        nb: Any = 4,
        nk: Any = 1,
        structure: str = "full",
        lam: float = 1.0,
        delta: float = 1e-6,
        warm_start: int = 0,
        history: bool = False,
    ) -> None:
        self.na = na
        self.nb = nb
        self.nk = nk
        self.structure = structure
        self.lam = lam
        self.delta = delta
        self.warm_start = warm_start
        self.history = history

    def _validate_params(self) -> None:
        self._check_structure_params()
        lam = self.lam
        if isinstance(lam, bool) or not isinstance(lam, (int, float)) or not 0.0 < lam <= 1.0:
            raise ValueError(f"lam (the forgetting factor λ) must lie in (0, 1]; got {lam!r}")
        d = self.delta
        if isinstance(d, bool) or not isinstance(d, (int, float)) or not math.isfinite(d) or d <= 0:
            raise ValueError(f"delta must be positive (P(0) = I/delta); got {d!r}")
        w = self.warm_start
        if isinstance(w, bool) or not isinstance(w, (int, np.integer)) or w < 0:
            raise ValueError(f"warm_start must be a non-negative number of samples; got {w!r}")
        if not isinstance(self.history, bool):
            raise TypeError(f"history must be True or False; got {self.history!r}")

    def _noise(self, group: Group) -> tuple[float, np.ndarray | None, np.ndarray]:
        """RLS is the recursion with Q = 0 and R = λ."""
        return float(self.lam), None, np.array([[float(self.lam)]])

    def _initial_covariance(self, group: Group) -> np.ndarray:
        return np.eye(group.size) / float(self.delta)

    def _warm_start(self, first: IOData) -> int:
        n = int(self.warm_start)
        if n == 0:
            return 0
        struct = self.structure_
        if n > first.n_samples:
            raise ValueError(
                f"warm_start = {n} exceeds the {first.n_samples} samples of the first experiment"
            )
        phi, Y = struct.regressor(first[:n])
        theta = np.zeros((struct.n_columns, struct.ny))
        covs = []
        for group in self._groups(struct):
            cols, outs = group.columns, list(group.outputs)
            sol = solve_least_squares(phi[:, cols], Y[:, outs], [struct.names[c] for c in cols])
            theta[np.ix_(cols, np.asarray(outs))] = sol.theta
            covs.append(sol.gram_inverse())
        self._set_theta(struct, theta)
        self._set_covariances(covs)
        self.n_updates_ = phi.shape[0]
        return n
