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

Two engines compute the same numbers: ``engine="filterpy"`` steps
``filterpy.kalman.KalmanFilter`` — the readable textbook reference, for
teaching — and ``engine="fast"`` (default), a compiled loop that agrees with
it to 1e-10.

Example
-------
>>> kf = KalmanTracker(na=4, nb=4, nk=1, q=1e-6, r=1e-4, history=True)   # doctest: +SKIP
>>> kf.fit(damaged)             # θ(k) in kf.theta_history_               # doctest: +SKIP
>>> kf.whiteness()              # Ljung-Box on the normalised innovations  # doctest: +SKIP
"""

from __future__ import annotations

import math
from typing import Any

import numba
import numpy as np
import scipy.linalg

from estimators.recursive import CHECK_EVERY, RecursiveARX
from estimators.regressor import ARXStructure
from sysid.data import IOData

__all__ = ["ENGINES", "KalmanTracker"]

ENGINES = ("fast", "filterpy")


def _as_matrix(name: str, value: Any, psd: bool) -> np.ndarray | float:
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
    return arr


@numba.njit(cache=True)
def _kalman_full(
    phi, Y, x, P, Q, R, record, th_hist, tr_hist, P_hist, innov, svar, check_every
):  # pragma: no cover - compiled
    """Kalman filter for the stacked state x[c*d + i] = θ[i, c] with a full R (ny x ny)."""
    n, d = phi.shape
    ny = Y.shape[1]
    nx = d * ny
    PHT = np.empty((nx, ny))
    S = np.empty((ny, ny))
    e = np.empty(ny)
    rec_p = P_hist.shape[0] > 0
    for k in range(n):
        for a in range(nx):
            for b in range(nx):
                P[a, b] += Q[a, b]
        for a in range(nx):
            for c in range(ny):
                s = 0.0
                for i in range(d):
                    s += P[a, c * d + i] * phi[k, i]
                PHT[a, c] = s
        for a in range(ny):
            for c in range(ny):
                s = R[a, c]
                for i in range(d):
                    s += phi[k, i] * PHT[a * d + i, c]
                S[a, c] = s
        for c in range(ny):
            s = Y[k, c]
            for i in range(d):
                s -= phi[k, i] * x[c * d + i]
            e[c] = s
            innov[k, c] = s
            svar[k, c] = S[c, c]
        Sinv = np.linalg.inv(S)
        K = PHT @ Sinv
        x += K @ e
        KS = K @ S
        for a in range(nx):
            for b in range(a, nx):
                v = P[a, b]
                for c in range(ny):
                    v -= KS[a, c] * K[b, c]
                P[a, b] = v
                P[b, a] = v
            if P[a, a] < 0.0 or not math.isfinite(P[a, a]):
                return k
        if (k + 1) % check_every == 0:
            for c in range(ny):
                if not math.isfinite(S[c, c]) or S[c, c] <= 0.0:
                    return k
        if record:
            tr = 0.0
            for a in range(nx):
                tr += P[a, a]
            tr_hist[k] = tr
            for c in range(ny):
                for i in range(d):
                    th_hist[k, i, c] = x[c * d + i]
        if rec_p:
            for a in range(nx):
                for b in range(nx):
                    P_hist[k, a, b] = P[a, b]
    return -1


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
    p0 : float or array_like
        Initial parameter covariance P(0): a scalar (``p0·I``) or a ``(d, d)``
        positive definite matrix.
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
        p0: Any = 1e6,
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
        p0 = _as_matrix("p0", self.p0, psd=False)
        if isinstance(p0, np.ndarray):
            if p0.shape != (self.structure_.n_columns,) * 2:
                n = self.structure_.n_columns
                raise ValueError(
                    f"p0 must be a scalar or a ({n}, {n}) matrix; got shape {p0.shape}"
                )
            return np.array(p0[np.ix_(cols, cols)])
        return np.eye(cols.size) * p0

    # ------------------------------------------------------ RecursiveARX hooks
    def _keep_history(self) -> bool:
        return bool(self.history or self.smooth)  # the smoother needs θ(k|k)

    def _start(self, first: IOData) -> None:
        super()._start(first)
        struct = self.structure_
        if self.covariance_mode_ == "full":
            self.P_ = np.kron(np.eye(struct.ny), self._p0_block(np.arange(struct.n_columns)))
        self._p_history: list[list[np.ndarray]] = [[] for _ in range(struct.ny)]

    def _step_constants(self, c: int) -> tuple[float, np.ndarray, float, bool]:
        cols, outs = self._groups(self.structure_)[c]
        return 1.0, self._q_block(cols), self._r_of(outs[0]), True

    def _initial_covariance(self, d: int, c: int) -> np.ndarray:
        cols, _ = self._groups(self.structure_)[c]
        return self._p0_block(cols)

    def _p_history_buffer(self, n: int, d: int) -> np.ndarray:
        return np.zeros((n if self.smooth else 0, d, d))

    def _store_p_history(self, c: int, p_hist: np.ndarray) -> None:
        if self.smooth:
            self._p_history[c].append(p_hist)

    def _run_rows(self, phi: np.ndarray, Y: np.ndarray, times: np.ndarray) -> None:
        if self.engine == "filterpy":
            self._run_filterpy(phi, Y, times)
        elif self.covariance_mode_ == "full":
            self._run_full(phi, Y, times)
        else:
            super()._run_rows(phi, Y, times)

    # ------------------------------------------------------------ full path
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

    def _run_full(self, phi: np.ndarray, Y: np.ndarray, times: np.ndarray) -> None:
        struct = self.structure_
        n, d, ny = phi.shape[0], struct.n_columns, struct.ny
        x = np.ascontiguousarray(self.theta_.T.reshape(-1))
        P = np.ascontiguousarray(self.P_)
        rec = self._keep_history()
        th_hist = np.zeros((n if rec else 0, d, ny))
        tr_hist = np.zeros(n if rec else 0)
        p_hist = np.zeros((n if self.smooth else 0, d * ny, d * ny))
        innov, svar = np.zeros((n, ny)), np.zeros((n, ny))
        bad = _kalman_full(
            np.ascontiguousarray(phi),
            np.ascontiguousarray(Y),
            x,
            P,
            self._full_q(),
            self._full_r(),
            rec,
            th_hist,
            tr_hist,
            p_hist,
            innov,
            svar,
            CHECK_EVERY,
        )
        if bad >= 0:
            self._covariance_failed(bad, times)
        self.theta_ = np.where(struct.free, x.reshape(ny, d).T, 0.0)
        self.P_ = P
        self._store_p_history(0, p_hist)
        self._append(innov, svar, th_hist, tr_hist, times)

    # -------------------------------------------------------- filterpy path
    def _stacked(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(x0, P0, Q) over the stacked state x[c*d + i] = θ[i, c] (zero where not free)."""
        struct = self.structure_
        d, ny = struct.n_columns, struct.ny
        if self.covariance_mode_ == "full":
            return self.theta_.T.reshape(-1).copy(), np.array(self.P_), self._full_q()
        P = np.zeros((d * ny, d * ny))
        Q = np.zeros((d * ny, d * ny))
        for c, (cols, outs) in enumerate(self._groups(struct)):
            qc = self._q_block(cols)
            for o in outs:
                idx = o * d + cols
                P[np.ix_(idx, idx)] = self._covariances()[c]
                Q[np.ix_(idx, idx)] = qc
        return self.theta_.T.reshape(-1).copy(), P, Q

    def _unstack(self, P: np.ndarray) -> Any:
        struct = self.structure_
        d = struct.n_columns
        if self.covariance_mode_ == "full":
            return P
        blocks = []
        for cols, outs in self._groups(struct):
            idx = outs[0] * d + cols
            blocks.append(P[np.ix_(idx, idx)])
        return blocks[0] if self.covariance_mode_ == "shared" else blocks

    def _run_filterpy(self, phi: np.ndarray, Y: np.ndarray, times: np.ndarray) -> None:
        from filterpy.kalman import KalmanFilter

        struct = self.structure_
        d, ny, n = struct.n_columns, struct.ny, phi.shape[0]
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
        p_post = []
        H = np.zeros((ny, d * ny))
        for k in range(n):
            for c in range(ny):
                H[c, c * d : (c + 1) * d] = phi[k] * mask[c * d : (c + 1) * d]
            kf.H = H
            kf.predict()
            kf.update(Y[k].reshape(-1, 1))
            innov[k] = kf.y[:, 0]
            svar[k] = np.diag(kf.S)
            if rec:
                th_hist[k] = kf.x[:, 0].reshape(ny, d).T
                tr_hist[k] = np.trace(self._trace_block(kf.P))
            if self.smooth:
                p_post.append(kf.P.copy())
        self.theta_ = np.where(struct.free, kf.x[:, 0].reshape(ny, d).T, 0.0)
        self.P_ = self._unstack(kf.P)
        self._store_p_history(0, np.array(p_post))
        self._append(innov, svar, th_hist, tr_hist, times)

    def _trace_block(self, P: np.ndarray) -> np.ndarray:
        """The part of the stacked P whose trace the fast engine reports (its own covariances)."""
        return self._unstack(P) if self.covariance_mode_ == "shared" else P

    # ------------------------------------------------------------- smoothing
    def _fit(self, experiments: list[IOData]) -> None:
        super()._fit(experiments)
        if self.smooth:
            self.theta_smoothed_ = self._rts()

    def _rts(self) -> np.ndarray:
        """Rauch-Tung-Striebel smoother for the random walk (F = I): θ(k|N) for every row."""
        struct = self.structure_
        filt = self.theta_history_
        out = np.array(filt)
        n = filt.shape[0]
        d, ny = struct.n_columns, struct.ny
        if self.engine == "filterpy" or self.covariance_mode_ == "full":
            Ps = np.concatenate(self._p_history[0])
            Q = self._stacked()[2] if self.engine == "filterpy" else self._full_q()
            xs = filt.transpose(0, 2, 1).reshape(n, -1)
            sm = xs.copy()
            idx = np.flatnonzero(struct.free.T.reshape(-1))  # the states that are estimated
            Ps, Q = Ps[:, idx][:, :, idx], Q[np.ix_(idx, idx)]
            for k in range(n - 2, -1, -1):
                pred = Ps[k] + Q
                gain = scipy.linalg.solve(pred.T, Ps[k].T, assume_a="sym").T
                sm[k, idx] = xs[k, idx] + gain @ (sm[k + 1, idx] - xs[k, idx])
            return np.where(struct.free[None], sm.reshape(n, ny, d).transpose(0, 2, 1), 0.0)
        for c, (cols, outs) in enumerate(self._groups(struct)):
            Ps = np.concatenate(self._p_history[c])
            Q = self._q_block(cols)
            sub = filt[:, cols][:, :, outs]
            sm = sub.copy()
            for k in range(n - 2, -1, -1):
                pred = Ps[k] + Q
                gain = scipy.linalg.solve(pred.T, Ps[k].T, assume_a="sym").T
                sm[k] = sub[k] + gain @ (sm[k + 1] - sub[k])
            out[:, cols[:, None], outs] = sm
        return out
