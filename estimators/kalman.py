"""Kalman-filter tracking of the ARX parameters: θ as a random walk.

The parameters of seed Eq. 16 are the state of a linear Gaussian model,

.. math::

    θ(k) = θ(k-1) + w(k),\\quad w \\sim N(0, Q), \\qquad
    y(k) = φ(k)^T θ(k) + v(k),\\quad v \\sim N(0, R),

so the Kalman filter gives the minimum-variance estimate θ(k|k) at every
sample, and the Rauch-Tung-Striebel smoother the estimate θ(k|N) from all
the data. ``Q`` says how fast the parameters may wander: ``Q = 0`` is a
constant system (and with ``R = 1``, ``P(0) = I/δ`` the filter *is*
recursive least squares with ``λ = 1``); a larger ``Q`` follows changes
faster at the price of a noisier estimate.

It runs the one recursion of :mod:`estimators.recursive` with ``λ = 1``
(RLS is the same recursion with ``Q = 0``, ``R = λ``). Two engines compute
the same numbers: ``engine="filterpy"`` steps ``filterpy.kalman.KalmanFilter``
— the readable textbook reference, for teaching — and ``engine="fast"``
(default), the compiled recursion, which agrees with it to 1e-10.

Example
-------
>>> kf = KalmanTracker(na=4, nb=4, nk=1, q=1e-6, r=1e-4, history=True)   # doctest: +SKIP
>>> kf.fit(damaged)             # θ(k) in kf.theta_history_               # doctest: +SKIP
>>> kf.whiteness()              # Ljung-Box on the normalised innovations  # doctest: +SKIP
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from estimators.recursive import Group, RecursiveARX
from estimators.regressor import ARXStructure

__all__ = ["DEFAULT_P0", "ENGINES", "KalmanTracker"]

#: The prior P(0) = p0·I when there is no warm start and none is given.
DEFAULT_P0 = 1e6

ENGINES = ("fast", "filterpy")


def _as_matrix(name: str, value: object, psd: bool) -> np.ndarray | float:
    """A scalar or a square matrix, checked for (semi-)definiteness; error names ``name``."""
    kind = "positive semi-definite" if psd else "positive definite"
    if isinstance(value, bool):
        raise TypeError(f"{name} must be a number or a square matrix; got {value!r}")
    if isinstance(value, (int, float, np.integer, np.floating)):
        v = float(value)
        if not math.isfinite(v) or (v < 0 if psd else v <= 0):
            raise ValueError(f"{name} must be {kind}; got {value!r}")
        return v
    arr = np.asarray(value, dtype=float)
    if arr.ndim == 1:
        arr = np.diag(arr)
    if arr.ndim != 2 or arr.shape[0] != arr.shape[1]:
        raise ValueError(
            f"{name} must be a scalar, a vector of variances or a square matrix; "
            f"got shape {arr.shape}"
        )
    if not np.all(np.isfinite(arr)) or not np.allclose(arr, arr.T, rtol=1e-12, atol=0.0):
        raise ValueError(f"{name} must be a finite symmetric matrix")
    low = float(np.linalg.eigvalsh(arr).min())
    tol = 1e-12 * max(1.0, float(np.abs(arr).max()))
    if low < -tol or (not psd and low <= 0):
        raise ValueError(f"{name} must be {kind}; its smallest eigenvalue is {low:.3g}")
    return 0.5 * (arr + arr.T)  # exactly symmetric, so the recursion keeps P exactly symmetric


class KalmanTracker(RecursiveARX):
    """Kalman-filter tracking of the ARX parameters θ (random-walk model), seed Eq. 16 layout.

    Parameters
    ----------
    na, nb, nk, structure :
        Orders and structure as for :class:`~estimators.arx.ARX`.
    q : float or array_like
        Process-noise covariance Q of the parameter random walk (per
        regressor row, in units of θ²): a scalar (``q·I``), a ``(d, d)``
        matrix applied to every output's parameters, or a ``(d·ny, d·ny)``
        matrix over the stacked parameters of all outputs. Must be positive
        semi-definite. ``q = 0``: constant parameters.
    r : float or array_like
        Measurement-noise covariance R: a scalar, a vector of variances per
        output, or an ``(ny, ny)`` positive definite matrix.
    p0 : float, array_like or None
        A prior: the initial parameter covariance P(0), a scalar (``p0·I``)
        or a ``(d, d)`` positive definite matrix, with θ(0) = 0. None
        (default): no prior — the filter starts from the batch least-squares
        solution of the first rows that determine θ, with ``P = R ⊗
        (ΦᵀΦ)⁻¹`` (:meth:`~estimators.recursive.RecursiveARX._warm_start`), so
        with ``q = 0`` it ends at the batch estimate.
    engine : {"fast", "filterpy"}
        Compiled loop (default) or ``filterpy.kalman.KalmanFilter`` stepped
        sample by sample; both give the same numbers to 1e-10.
    smooth : bool
        Also run the Rauch-Tung-Striebel smoother: ``theta_smoothed_``
        (rows, n_columns, ny) holds θ(k|N). Keeps P(k) for every row.
    history : bool
        Keep θ(k|k), trace P(k) and the time of every row.

    Notes
    -----
    With a scalar ``q``, the estimate follows a step change of the system
    with a time constant of about ``τ = sqrt(r / (q λ_min))`` rows, where
    ``λ_min`` is the smallest eigenvalue of ``E[φ φᵀ]`` (the least excited
    direction); it settles to within 5 % in about 5 τ (a test checks it).
    Outputs with equal R and a shared regressor share one d x d covariance
    (``covariance_mode_ = "shared"``); unequal variances give one covariance
    per output; a full R or Q couples all outputs (``"full"``; then ``P_`` is
    ``(d·ny, d·ny)`` and the structure must share one regressor).
    """

    def __init__(
        self,
        na: Any = 4,
        nb: Any = 4,
        nk: Any = 1,
        structure: str = "full",
        q: Any = 0.0,
        r: Any = 1.0,
        p0: Any = None,
        engine: str = "fast",
        smooth: bool = False,
        history: bool = False,
    ) -> None:
        self.na = na
        self.nb = nb
        self.nk = nk
        self.structure = structure
        self.q = q
        self.r = r
        self.p0 = p0
        self.engine = engine
        self.smooth = smooth
        self.history = history

    def _validate_params(self) -> None:
        self._check_structure_params()
        _as_matrix("q", self.q, psd=True)
        _as_matrix("r", self.r, psd=False)
        if self.p0 is not None:
            _as_matrix("p0", self.p0, psd=False)
        if self.engine not in ENGINES:
            raise ValueError(f"engine must be one of {list(ENGINES)}; got {self.engine!r}")
        for name in ("smooth", "history"):
            if not isinstance(getattr(self, name), bool):
                raise TypeError(f"{name} must be True or False; got {getattr(self, name)!r}")

    # --------------------------------------------------------- noise layout
    def _covariance_mode(self, struct: ARXStructure) -> str:
        q = _as_matrix("q", self.q, psd=True)
        r = _as_matrix("r", self.r, psd=False)
        d, ny = struct.n_columns, struct.ny
        full_q = isinstance(q, np.ndarray) and q.shape == (d * ny, d * ny) and ny > 1
        full_r = isinstance(r, np.ndarray) and not np.allclose(r, np.diag(np.diag(r)))
        if isinstance(r, np.ndarray) and r.shape != (ny, ny):
            raise ValueError(
                f"r must be a scalar, {ny} variances or a ({ny}, {ny}) matrix; got shape {r.shape}"
            )
        if full_q or full_r:
            if not struct.shared:
                raise ValueError(
                    "a full (coupling) R or a stacked (d·ny, d·ny) Q needs one regressor shared by "
                    "all outputs: structure='full' with equal orders"
                )
            return "full"
        if isinstance(q, np.ndarray) and q.shape != (d, d):
            raise ValueError(
                f"q must be a scalar, a ({d}, {d}) or a ({d * ny}, {d * ny}) matrix; "
                f"got shape {q.shape}"
            )
        variances = np.diag(r) if isinstance(r, np.ndarray) else np.full(ny, r)
        if struct.shared and np.all(variances == variances[0]):
            return "shared"
        return "per-output"

    def _r_of(self, c: int) -> float:
        r = _as_matrix("r", self.r, psd=False)
        return float(np.diag(r)[c]) if isinstance(r, np.ndarray) else float(r)

    def _q_block(self, cols: np.ndarray) -> np.ndarray:
        q = _as_matrix("q", self.q, psd=True)
        if isinstance(q, np.ndarray):
            return np.ascontiguousarray(q[np.ix_(cols, cols)])
        return np.eye(cols.size) * q

    def _p0_block(self, cols: np.ndarray) -> np.ndarray:
        p0 = _as_matrix("p0", DEFAULT_P0 if self.p0 is None else self.p0, psd=False)
        if isinstance(p0, np.ndarray):
            if p0.shape != (self.structure_.n_columns,) * 2:
                n = self.structure_.n_columns
                raise ValueError(
                    f"p0 must be a scalar or a ({n}, {n}) matrix; got shape {p0.shape}"
                )
            return np.array(p0[np.ix_(cols, cols)])
        return np.eye(cols.size) * p0

    # ------------------------------------------------------ RecursiveARX hooks
    def _noise(self, group: Group) -> tuple[float, np.ndarray | None, np.ndarray]:
        """λ = 1 and the group's Q (None when zero) and R (stacked when ``blocks > 1``)."""
        if group.blocks > 1:
            Q = self._full_q()
            return 1.0, (Q if np.any(Q) else None), self._full_r()
        Q = self._q_block(group.columns)
        return 1.0, (Q if np.any(Q) else None), np.array([[self._r_of(group.outputs[0])]])

    def _warm_start_rows(self) -> int | str | None:
        return "auto" if self.p0 is None else None

    def _prior_text(self) -> str:
        p0 = DEFAULT_P0 if self.p0 is None else self.p0
        shown = f"{p0:g}·I" if isinstance(p0, (int, float)) else "the given matrix"
        return f"P(0) = {shown}, θ(0) = 0"

    def _stacked_covariance(self, n_columns: int, ny: int) -> bool:
        q = _as_matrix("q", self.q, psd=True)
        r = _as_matrix("r", self.r, psd=False)
        full_q = isinstance(q, np.ndarray) and q.shape == (n_columns * ny,) * 2 and ny > 1
        full_r = isinstance(r, np.ndarray) and not np.allclose(r, np.diag(np.diag(r)))
        return bool(full_q or full_r)

    def _initial_covariance(self, group: Group) -> np.ndarray:
        block = self._p0_block(group.columns)
        return np.kron(np.eye(group.blocks), block) if group.blocks > 1 else block

    def _run_rows(self, phi: np.ndarray, Y: np.ndarray, times: np.ndarray) -> None:
        if self.engine == "filterpy":
            self._run_filterpy(phi, Y, times)
        else:
            super()._run_rows(phi, Y, times)

    def _full_q(self) -> np.ndarray:
        struct = self.structure_
        d, ny = struct.n_columns, struct.ny
        q = _as_matrix("q", self.q, psd=True)
        if isinstance(q, np.ndarray) and q.shape == (d * ny, d * ny):
            return np.array(q)
        return np.kron(np.eye(ny), self._q_block(np.arange(d)))

    def _full_r(self) -> np.ndarray:
        r = _as_matrix("r", self.r, psd=False)
        ny = self.structure_.ny
        return np.array(r) if isinstance(r, np.ndarray) else np.eye(ny) * r

    # -------------------------------------------------------- filterpy path
    def _stacked(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x0, P0, Q) over the stacked state x[c*d + i] = θ[i, c] (zero where not free)."""
        struct = self.structure_
        d, ny = struct.n_columns, struct.ny
        P = np.zeros((d * ny, d * ny))
        Q = np.zeros((d * ny, d * ny))
        for group, cov in zip(self._groups(struct), self._covariances(), strict=True):
            _, q, _ = self._noise(group)
            qc = np.zeros_like(cov) if q is None else q
            for idx in self._stacked_indices(group, d):
                P[np.ix_(idx, idx)] = cov
                Q[np.ix_(idx, idx)] = qc
        return self.theta_.T.reshape(-1).copy(), P, Q

    @staticmethod
    def _stacked_indices(group: Group, d: int) -> list[np.ndarray]:
        """Where a group's covariance sits in the stacked one (once per output sharing it)."""
        if group.blocks > 1:
            return [np.concatenate([o * d + group.columns for o in group.outputs])]
        return [o * d + group.columns for o in group.outputs]

    def _group_covariance(self, P: np.ndarray, group: Group) -> np.ndarray:
        """A group's covariance read back from the stacked P (its first block when shared)."""
        idx = self._stacked_indices(group, self.structure_.n_columns)[0]
        return np.array(P[np.ix_(idx, idx)])

    def _run_filterpy(self, phi: np.ndarray, Y: np.ndarray, times: np.ndarray) -> None:
        """The same recursion stepped by ``filterpy.kalman.KalmanFilter`` (the reference)."""
        from filterpy.kalman import KalmanFilter

        struct = self.structure_
        d, ny, n = struct.n_columns, struct.ny, phi.shape[0]
        groups = self._groups(struct)
        x0, P0, Q = self._stacked()
        kf = KalmanFilter(dim_x=d * ny, dim_z=ny)
        kf.x = x0.reshape(-1, 1)
        kf.P = P0
        kf.F = np.eye(d * ny)
        kf.Q = Q
        kf.R = self._full_r()
        mask = struct.free.T.reshape(-1).astype(float)
        rec = self._keep_history()
        th_hist = np.zeros((n if rec else 0, d, ny))
        tr_hist = np.zeros(n if rec else 0)
        innov, svar = np.zeros((n, ny)), np.zeros((n, ny))
        p_post: list[list[np.ndarray]] = [[] for _ in groups]
        H = np.zeros((ny, d * ny))
        for k in range(n):
            for c in range(ny):
                H[c, c * d : (c + 1) * d] = phi[k] * mask[c * d : (c + 1) * d]
            kf.H = H
            kf.predict()
            kf.update(Y[k].reshape(-1, 1))
            innov[k] = kf.y[:, 0]
            svar[k] = np.diag(kf.S)
            covs = [self._group_covariance(kf.P, g) for g in groups]
            if rec:
                th_hist[k] = kf.x[:, 0].reshape(ny, d).T
                tr_hist[k] = sum(float(np.trace(cv)) for cv in covs)
            if self.smooth:
                for c, cv in enumerate(covs):
                    p_post[c].append(cv)
        self.theta_ = np.where(struct.free, kf.x[:, 0].reshape(ny, d).T, 0.0)
        self._set_covariances([self._group_covariance(kf.P, g) for g in groups])
        if self.smooth:
            for c in range(len(groups)):
                self._p_history[c].append(np.array(p_post[c]))
        self._append(innov, svar, th_hist, tr_hist, times)
