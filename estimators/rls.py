"""Recursive least squares for the CAR/ARX model, with exponential forgetting.

RLS solves the least-squares problem of seed Eq. 16 one sample at a time,
by the recursion of :mod:`estimators.recursive` with ``Q = 0`` and ``R = λ``,
in Potter's square-root form: after k rows, θ(k) minimises ``Σ_i λ^{k-i}
(y(i) - φ(i)ᵀθ)²``. By default it starts from the batch least-squares
solution of the first rows that determine θ (no prior to bias it), so with
``λ = 1`` it ends where batch least squares ends — to 1e-9 on the paper's
ill-conditioned data, where the covariance form, or a prior ``P(0) = I/δ``,
leave it 30 dB away. With ``λ < 1`` old samples fade with a memory of about
``1 / (1 - λ)`` samples, so the estimate follows a system whose dynamics
change — a specimen that cracks and loses stiffness.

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

from estimators.recursive import Group, RecursiveARX

__all__ = ["DEFAULT_DELTA", "RLS"]

#: The prior δ when there is no warm start and none is given.
DEFAULT_DELTA = 1e-6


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
    delta : float or None
        A prior instead of the default warm start: ``P(0) = I / δ``, δ > 0,
        θ(0) = 0. Its bias is the prior term ``δ ||θ||²``, which on
        ill-conditioned data (the paper's, condition number 2e8) is not small:
        δ = 1e-6 moves θ by 100 %. None (default): no prior — the recursion
        starts from a batch solve (``warm_start``).
    warm_start : "auto" or int
        ``"auto"`` (default, with ``delta=None``): the first rows that
        determine θ well are fitted by batch least squares (QR) and RLS
        continues from that θ with ``P = (ΦᵀΦ)⁻¹`` — the exact continuation of
        least squares, so with λ = 1 RLS ends at the batch estimate
        (:meth:`~estimators.recursive.RecursiveARX._warm_start`). An int n > 0:
        the first n samples; 0: no warm start (the prior; ``delta=None`` then
        means δ = 1e-6). scikit-learn's flag reads the same: True is ``"auto"``,
        False is 0.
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
        delta: float | None = None,
        warm_start: int | str = "auto",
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
        if d is not None and (
            isinstance(d, bool) or not isinstance(d, (int, float)) or not math.isfinite(d) or d <= 0
        ):
            raise ValueError(f"delta must be None or positive (P(0) = I/delta); got {d!r}")
        w = self.warm_start
        if w != "auto" and (not isinstance(w, (int, np.integer)) or w < 0):
            raise ValueError(
                f"warm_start must be 'auto', a non-negative number of samples, or True/False "
                f"(scikit-learn's flag: 'auto' / none); got {w!r}"
            )
        if not isinstance(self.history, bool):
            raise TypeError(f"history must be True or False; got {self.history!r}")

    def _noise(self, group: Group) -> tuple[float, np.ndarray | None, np.ndarray]:
        """RLS is the recursion with Q = 0 and R = λ."""
        return float(self.lam), None, np.array([[float(self.lam)]])

    def _prior_scale(self, group: Group) -> np.ndarray:
        """A warm start's covariance is ``(ΦᵀΦ)⁻¹``: RLS's P is the inverse information."""
        return np.array([[1.0]])

    def _prior_text(self) -> str:
        delta = DEFAULT_DELTA if self.delta is None else float(self.delta)
        return f"P(0) = I/δ with δ = {delta:g}, θ(0) = 0"

    def _initial_covariance(self, group: Group) -> np.ndarray:
        delta = DEFAULT_DELTA if self.delta is None else float(self.delta)
        return np.eye(group.size) / delta

    def _warm_start_rows(self) -> int | str | None:
        if self.warm_start == "auto" or self.warm_start is True:
            return "auto" if self.delta is None else None
        return int(self.warm_start) or None
