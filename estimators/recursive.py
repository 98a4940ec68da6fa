"""Recursive estimation of the ARX parameters: the machinery RLS and the Kalman tracker share.

Both estimate θ of seed Eq. 16 one regressor row at a time. With ``φ(k)``
the regressor and ``P`` the parameter covariance, one step is

.. math::

    P^- &= P + Q                      &\\text{(Kalman: random-walk prediction)}\\\\
    S &= r + φ^T P^- φ,\\quad K = P^- φ / S   &\\text{(innovation variance, gain)}\\\\
    e &= y(k) - φ^T θ,\\quad θ \\leftarrow θ + K e  &\\text{(a priori error, update)}\\\\
    P &= (P^- - K φ^T P^-) / λ          &\\text{(RLS: forgetting)}

RLS is the case ``Q = 0``, ``r = λ`` and Kalman the case ``λ = 1``. With one
regressor shared by all outputs (``structure="full"`` with equal orders), one
covariance update serves all outputs: θ is a ``(d, ny)`` matrix and ``P`` is
``d x d``. Otherwise every output has its own regressor columns and its own
``P``.

The update of ``P`` is computed on its upper triangle and mirrored, so ``P``
stays exactly symmetric; its diagonal and the innovation variance are checked
at every step and a Cholesky factorisation every ``check_every`` rows, so a
covariance that stops being positive definite is reported with the sample
where it happened. The loops are compiled (numba).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numba
import numpy as np
import pandas as pd

from estimators.polynomial import PolynomialModel
from estimators.regressor import ARXStructure
from sysid.data import IOData, as_experiments
from sysid.diagnostics import ljung_box
from sysid.exceptions import NotFittedError

__all__ = ["CovarianceError", "RecursiveARX", "recursive_update"]

CHECK_EVERY = 512


class CovarianceError(FloatingPointError):
    """The parameter covariance P stopped being positive definite (names the sample)."""


@numba.njit(cache=True)
def _is_pd(P):  # pragma: no cover - compiled
    """Cholesky test of positive definiteness (no allocation of the factor's inverse)."""
    d = P.shape[0]
    L = np.zeros((d, d))
    for j in range(d):
        s = P[j, j]
        for m in range(j):
            s -= L[j, m] * L[j, m]
        if not s > 0.0:
            return False
        L[j, j] = math.sqrt(s)
        for i in range(j + 1, d):
            t = P[i, j]
            for m in range(j):
                t -= L[i, m] * L[j, m]
            L[i, j] = t / L[j, j]
    return True


@numba.njit(cache=True, fastmath={"nsz", "arcp", "contract", "afn", "reassoc"})
def recursive_update(
    phi, Y, theta, P, lam, Q, r, use_q, record, th_hist, tr_hist, P_hist, innov, svar, check_every
):  # pragma: no cover - compiled
    """Run the recursion of the module docstring over the rows of ``phi`` (in place).

    Returns -1 on success, else ``k`` if the covariance stopped being positive
    definite at (or, for the periodic Cholesky test, before) row ``k``.
    """
    n, d = phi.shape
    g = Y.shape[1]
    Pphi = np.empty(d)
    rec_p = P_hist.shape[0] > 0
    inv_lam = 1.0 / lam
    q_diag = True
    if use_q:
        for i in range(d):
            for j in range(d):
                if i != j and Q[i, j] != 0.0:
                    q_diag = False
    for k in range(n):
        if use_q:
            if q_diag:
                for i in range(d):
                    P[i, i] += Q[i, i]
            else:
                for i in range(d):
                    for j in range(d):
                        P[i, j] += Q[i, j]
        den = r
        for i in range(d):
            s = 0.0
            for j in range(d):
                s += P[i, j] * phi[k, j]
            Pphi[i] = s
            den += phi[k, i] * s
        if not den > 0.0 or not math.isfinite(den):
            return k
        for c in range(g):
            e = Y[k, c]
            for i in range(d):
                e -= phi[k, i] * theta[i, c]
            innov[k, c] = e
            svar[k, c] = den
            f = e / den
            for i in range(d):
                theta[i, c] += Pphi[i] * f
        for i in range(d):
            ki = Pphi[i] / den
            for j in range(i, d):
                v = (P[i, j] - ki * Pphi[j]) * inv_lam
                P[i, j] = v
                P[j, i] = v
            if not P[i, i] > 0.0 or not math.isfinite(P[i, i]):
                return k
        if (k + 1) % check_every == 0 and not _is_pd(P):
            return k
        if record:
            tr = 0.0
            for i in range(d):
                tr += P[i, i]
                for c in range(g):
                    th_hist[k, i, c] = theta[i, c]
            tr_hist[k] = tr
        if rec_p:
            for i in range(d):
                for j in range(d):
                    P_hist[k, i, j] = P[i, j]
    if not _is_pd(P):
        return n - 1
    return -1


class RecursiveARX(PolynomialModel):
    """Base of the recursive estimators (RLS, Kalman tracker): state, online API, history.

    Subclasses provide ``_step_constants()`` → ``(lam, Q, r, use_q)`` and
    ``_initial_covariance(d)``; they may override ``_initial_theta``.

    Learned state (inspectable after ``fit``/``partial_fit``/``update``):

    * ``theta_`` — θ (seed Eq. 16 layout), ``(n_columns, ny)``;
    * ``P_`` — the parameter covariance: ``(d, d)`` when one regressor is
      shared by all outputs (``covariance_mode_ == "shared"``), else a list
      with one matrix per output (``"per-output"``);
    * ``n_updates_`` — regressor rows processed;
    * with ``history=True``: ``theta_history_`` (rows, n_columns, ny),
      ``trace_history_`` (rows,) and ``time_history_`` (rows,) in seconds;
    * ``innovations_`` (rows, ny): the a priori errors ``y(k) - φ(k)ᵀθ(k-1)``,
      and ``innovation_variances_`` (rows, ny).
    """

    # ----------------------------------------------------------- subclass API
    def _step_constants(self, c: int) -> tuple[float, np.ndarray, float, bool]:
        raise NotImplementedError

    def _initial_covariance(self, d: int, c: int) -> np.ndarray:
        raise NotImplementedError

    # ---------------------------------------------------------------- state
    def _covariance_mode(self, struct: ARXStructure) -> str:
        """``"shared"`` when one regressor serves all outputs, else ``"per-output"``."""
        return "shared" if struct.shared else "per-output"

    def _keep_history(self) -> bool:
        return bool(self.history)

    def _groups(self, struct: ARXStructure) -> list[tuple[np.ndarray, list[int]]]:
        """(columns, outputs) per covariance: one group if shared, else one per output."""
        if self.covariance_mode_ == "shared":
            return [(np.arange(struct.n_columns), list(range(struct.ny)))]
        return [(np.flatnonzero(struct.free[:, i]), [i]) for i in range(struct.ny)]

    def initialize(
        self,
        input_names: Sequence[str] = ("u1", "u2"),
        output_names: Sequence[str] = ("y1", "y2"),
        dt: float = 1.0,
    ) -> RecursiveARX:
        """Start a fresh recursion for these channels (for :meth:`update` without data)."""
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
        struct = self._make_structure(first)
        self._set_theta(struct, np.zeros((struct.n_columns, struct.ny)))
        self.covariance_mode_ = self._covariance_mode(struct)
        if self.covariance_mode_ != "full":
            groups = self._groups(struct)
            covs = [self._initial_covariance(cols.size, c) for c, (cols, _) in enumerate(groups)]
            self.P_ = covs[0] if self.covariance_mode_ == "shared" else covs
        self.n_updates_ = 0
        self.innovations_ = np.zeros((0, struct.ny))
        self.innovation_variances_ = np.zeros((0, struct.ny))
        if self._keep_history():
            self.theta_history_ = np.zeros((0, struct.n_columns, struct.ny))
            self.trace_history_ = np.zeros(0)
            self.time_history_ = np.zeros(0)
        self._tail: IOData | None = None
        self.n_inputs_ = first.n_inputs
        self.n_outputs_ = first.n_outputs
        self.input_names_ = first.input_names
        self.output_names_ = first.output_names
        self.dt_ = first.dt

    def _covariances(self) -> list[np.ndarray]:
        return [self.P_] if self.covariance_mode_ == "shared" else list(self.P_)

    # ------------------------------------------------------------ recursion
    def _run_rows(self, phi: np.ndarray, Y: np.ndarray, times: np.ndarray) -> None:
        struct = self.structure_
        n = phi.shape[0]
        rec = self._keep_history()
        theta = np.array(self.theta_)
        covs = self._covariances()
        innov = np.zeros((n, struct.ny))
        svar = np.zeros((n, struct.ny))
        th_hist = np.zeros((n if rec else 0, struct.n_columns, struct.ny))
        tr_hist = np.zeros(n if rec else 0)
        for c, (cols, outs) in enumerate(self._groups(struct)):
            lam, Q, r, use_q = self._step_constants(c)
            sub_theta = np.ascontiguousarray(theta[np.ix_(cols, outs)])
            P = np.ascontiguousarray(covs[c])
            e = np.zeros((n, len(outs)))
            s = np.zeros((n, len(outs)))
            h = np.zeros((n if rec else 0, cols.size, len(outs)))
            t = np.zeros(n if rec else 0)
            p_hist = self._p_history_buffer(n, cols.size)
            bad = recursive_update(
                np.ascontiguousarray(phi[:, cols]),
                np.ascontiguousarray(Y[:, outs]),
                sub_theta,
                P,
                float(lam),
                Q,
                float(r),
                use_q,
                rec,
                h,
                t,
                p_hist,
                e,
                s,
                CHECK_EVERY,
            )
            if bad >= 0:
                self._covariance_failed(bad, times)
            theta[np.ix_(cols, outs)] = sub_theta
            covs[c] = P
            innov[:, outs] = e
            svar[:, outs] = s
            self._store_p_history(c, p_hist)
            if rec:
                th_hist[:, cols[:, None], outs] = h
                tr_hist += t
        self.theta_ = np.where(struct.free, theta, 0.0)
        self.P_ = covs[0] if self.covariance_mode_ == "shared" else covs
        self._append(innov, svar, th_hist, tr_hist, times)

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

    def _p_history_buffer(self, n: int, d: int) -> np.ndarray:
        return np.zeros((0, d, d))

    def _store_p_history(self, c: int, p_hist: np.ndarray) -> None:
        """Hook for estimators that keep the covariance history (RTS smoothing)."""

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

    # ------------------------------------------------------------ public API
    def _fit(self, experiments: list[IOData]) -> None:
        self._start(experiments[0])
        used = self._warm_start(experiments[0])
        k0 = self.structure_.k0
        for i, e in enumerate(experiments):
            if i == 0 and used:
                self._tail = e[used - k0 : used] if k0 else None
                if used < e.n_samples:
                    self._consume(e[used:], new_experiment=False)
            else:
                self._consume(e, new_experiment=True)

    def _warm_start(self, first: IOData) -> int:
        """Hook: initialise θ and P from the start of the data; return the samples used."""
        return 0

    def partial_fit(
        self, data: IOData | Sequence[IOData], new_experiment: bool = False
    ) -> RecursiveARX:
        """Continue the recursion with more data; return self.

        Consecutive calls continue one experiment (rows straddle the chunk
        boundary as if the data were one record) unless ``new_experiment``;
        the first call starts the recursion.
        """
        experiments = as_experiments(data)
        if "n_outputs_" not in vars(self):
            self._validate_params()
            self._start(experiments[0])
            new_experiment = True
        for i, e in enumerate(experiments):
            self._check_channels(e, f"{type(self).__name__}.partial_fit")
            self._consume(e, new_experiment=new_experiment or i > 0)
        return self

    def update(self, phi: Any, y: Any) -> np.ndarray:
        """One recursion step with a regressor row ``phi`` (n_columns,) and outputs ``y`` (ny,).

        Returns the a priori prediction error ``y - φᵀθ`` of this step.
        ``phi`` follows ``regressor_names_`` (build it with
        ``structure_.regressor`` or by hand, as in seed Eq. 16).
        """
        if "n_outputs_" not in vars(self):
            raise NotFittedError(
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
        return self.innovations_[-1].copy()

    # --------------------------------------------------------------- analysis
    def whiteness(self, lags: int = 20) -> pd.DataFrame:
        """Ljung-Box test of the normalised innovations ``e / sqrt(S)`` per output."""
        self._check_fitted()
        z = self.innovations_ / np.sqrt(self.innovation_variances_)
        return ljung_box(z, self.output_names_, lags)
