"""Models in innovations state-space form: prediction, initial states, export.

An identified linear model with a noise model can always be written in the
*innovations form* (Ljung, *System Identification*, 2nd ed., Sec. 4.3)

.. math::

    x(t+1) = A\\,x(t) + B\\,u(t) + K\\,e(t), \\qquad
    y(t)   = C\\,x(t) + D\\,u(t) + e(t),

with e(t) the white one-step prediction error (the innovations, covariance
``noise_covariance_``) and K the Kalman gain. Subspace identification
(:mod:`estimators.n4sid`) returns it directly; the prediction-error
polynomial models (:mod:`estimators.pem`) are realised in it. From it follow
every prediction the contract asks for:

* **simulation** (``horizon=None``): ``x(t+1) = A x + B u`` from the state at
  the end of the initial window, no measured output read after it;
* **one-step prediction** (``horizon=1``): the Kalman predictor
  ``x̂(t+1) = A x̂ + B u + K (y - C x̂ - D u)``;
* **k-step prediction** ``ŷ(t | t-k)``: the predictor's state at ``t-k+1``
  propagated ``k-1`` steps without measurements — the noise model enters
  through K.

The state at the end of the initial window (``n_initial_`` samples, whose
measured outputs any prediction may read) is estimated from that window by
least squares (:func:`window_state`), or, for a model with a natural initial
condition, by the subclass (:meth:`StateSpaceModel._window_state`).
"""

from __future__ import annotations

import dataclasses

import control
import numba
import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from estimators import ss_pem
from estimators.lti_model import LTIModel
from sysid.data import IOData
from sysid.tags import EstimatorTags

__all__ = ["StateSpaceModel", "innovations_run", "least_squares", "window_state"]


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


def _impulse(A: np.ndarray, C: np.ndarray, n_samples: int, block: int = 64) -> np.ndarray:
    """``C Aᵗ`` for t = 0 .. n_samples - 1, shape (n_samples, ny, n).

    Built a block of ``block`` lags at a time: the first block by repeated
    products, the others as that block times ``A^(kb)``.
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


class StateSpaceModel(LTIModel):
    """Base of estimators whose fitted model is in innovations form (module docstring).

    Subclasses set ``A_``, ``B_``, ``C_``, ``D_``, ``K_`` and
    ``noise_covariance_`` in ``_fit`` and say how long the initial window is
    (``_initial_window``); prediction, the frequency response, poles and the
    python-control export follow.
    """

    A_: np.ndarray
    B_: np.ndarray
    C_: np.ndarray
    D_: np.ndarray
    K_: np.ndarray
    noise_covariance_: np.ndarray
    state_covariance_: np.ndarray
    residual_variance_: np.ndarray
    initial_states_: list[np.ndarray]

    def __sysid_tags__(self) -> EstimatorTags:
        """Linear, with an LTI model; a prediction-error criterion unless a subclass says."""
        return dataclasses.replace(super().__sysid_tags__(), error_criterion="prediction error")

    @property
    def n_states_(self) -> int:
        """The number of states of the fitted model."""
        self._check_fitted()
        return int(self.A_.shape[0])

    def _poles(self) -> np.ndarray:
        return np.linalg.eigvals(self.A_) if self.A_.size else np.zeros(0)

    def _input_memory(self) -> int:
        return max(1, self.A_.shape[0] // max(1, self.C_.shape[0]) + 1)

    # ------------------------------------------------------------ prediction
    def _calibrate_window(
        self, experiments: list[IOData], initial_states: list[np.ndarray] | None = None
    ) -> None:
        """What the initial-state estimate weighs (:func:`window_state`), from the training data.

        ``state_covariance_``: covariance of the states along the training
        experiments, simulated from their initial states (least squares over
        each whole experiment, unless the fit already estimated them);
        ``residual_variance_``: the variance per output of what that
        simulation leaves unexplained (noise and model error).
        """
        n, ny = self.A_.shape[0], self.C_.shape[0]
        scatter = np.zeros((n, n))
        sq = np.zeros(ny)
        power = np.zeros(ny)
        rows = 0
        for k, e in enumerate(experiments):
            u, y = np.asarray(e.u, dtype=np.float64), np.asarray(e.y, dtype=np.float64)
            if initial_states is not None:
                x0 = initial_states[k]
            else:
                forced, _, _ = innovations_run(self.A_, self.B_, self.C_, self.D_, None, u, None,
                                               np.zeros(n))  # fmt: skip
                impulse = _impulse(self.A_, self.C_, u.shape[0])
                x0 = np.zeros(n)  # an unstable model's impulse response overflows: from rest
                if np.all(np.isfinite(impulse)) and np.all(np.isfinite(forced)):
                    x0 = least_squares(impulse.reshape(-1, n), (y - forced).reshape(-1))[0]
            sim, states, _ = innovations_run(self.A_, self.B_, self.C_, self.D_, None, u, None, x0)
            resid = y - sim
            if not np.all(np.isfinite(resid)):
                resid = y
            sq += np.sum(resid**2, axis=0)
            power += np.sum(y**2, axis=0)
            states = np.where(np.isfinite(states), states, 0.0)
            scatter += states.T @ states
            rows += u.shape[0]
        floor = 1e-24 * np.maximum(power / rows, 1e-300)
        self.residual_variance_ = np.maximum(sq / rows, floor)
        self.state_covariance_ = scatter / rows

    def _window_state(self, data: IOData, predictor: bool) -> np.ndarray:
        """x(k0) from the initial window: of the simulation model, or of the Kalman predictor."""
        k0 = self._initial_window()
        prior = getattr(self, "state_covariance_", None)
        if not np.any(self.K_):  # no noise model: the predictor is the simulation
            predictor = False
        if not predictor:
            noise = getattr(self, "residual_variance_", None)
            return window_state(
                self.A_, self.B_, self.C_, self.D_, data.u, data.y, k0, prior, noise
            )
        A, B = self.predictor_matrices()
        D = np.hstack([self.D_, np.zeros((self.C_.shape[0],) * 2)])
        noise = np.diag(self.noise_covariance_) if prior is not None else None
        if noise is not None:
            noise = np.maximum(noise, getattr(self, "residual_variance_", noise) * 1e-12)
        return window_state(A, B, self.C_, D, np.hstack([data.u, data.y]), data.y, k0, prior, noise)

    def predictor_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A - K C, [B - K D, K])``: the one-step predictor with inputs ``[u, y]``."""
        self._check_fitted()
        K = self.K_
        return self.A_ - K @ self.C_, np.hstack([self.B_ - K @ self.D_, K])

    def _predict(self, data: IOData, horizon: int | None) -> np.ndarray:
        k0 = self._initial_window()
        u, y = np.asarray(data.u, dtype=np.float64), np.asarray(data.y, dtype=np.float64)
        n_samples = u.shape[0]
        if horizon is None or horizon >= n_samples - k0:
            x0 = self._window_state(data, predictor=False)
            yhat, _, _ = innovations_run(self.A_, self.B_, self.C_, self.D_, None, u, None, x0, k0)
        else:
            x0 = self._window_state(data, predictor=True)
            yhat, states, _ = innovations_run(
                self.A_, self.B_, self.C_, self.D_, self.K_, u, y, x0, k0
            )
            if horizon > 1:
                yhat = self._k_step(states, u, x0, k0, horizon)
        yhat[:k0] = y[:k0]
        return yhat

    def _k_step(
        self, states: np.ndarray, u: np.ndarray, x0: np.ndarray, k0: int, horizon: int
    ) -> np.ndarray:
        """ŷ(t | t-k): the predictor state x̂(t-k+1 | t-k) propagated k-1 steps by A, B.

        All time origins at once, lead by lead: ``Z_h(t) = A Z_{h-1}(t-1) + B u(t-1)``
        with ``Z_0`` the one-step predictor's states and ``Z_h(k0) = x(k0)``.
        """
        z = states[k0:].copy()
        bu = u[k0:-1] @ self.B_.T
        for _ in range(horizon - 1):
            nxt = np.empty_like(z)
            nxt[0] = x0
            nxt[1:] = z[:-1] @ self.A_.T + bu
            z = nxt
        out = np.zeros((u.shape[0], self.C_.shape[0]))
        out[k0:] = z @ self.C_.T + u[k0:] @ self.D_.T
        return out

    # ---------------------------------------------------------------- export
    def frequency_response(self, freqs_hz: ArrayLike) -> np.ndarray:
        """``G(e^{jωdt}) = C (zI - A)⁻¹ B + D``, shape (len(freqs), ny, nu)."""
        self._check_fitted()
        z = np.exp(2j * np.pi * np.asarray(freqs_hz, dtype=float) * self.dt_)
        n = self.A_.shape[0]
        if n == 0:
            return np.broadcast_to(self.D_, (z.size, *self.D_.shape)).astype(complex)
        resolvent = np.linalg.solve(z[:, None, None] * np.eye(n) - self.A_, self.B_)
        return self.C_ @ resolvent + self.D_

    def frequency_response_std(self, freqs_hz: ArrayLike) -> np.ndarray:
        """Standard deviation ``sqrt(E|Ĝ - G|²)`` of the frequency response, (len, ny, nu).

        From ``parameter_covariance_`` (the prediction-error covariance of the
        fully parameterised innovations form, :mod:`estimators.ss_pem`) by the
        delta method; first-order asymptotics, valid when the model's
        structure contains the system. Kept by :class:`~estimators.ssest.SSEST`
        and by ``N4SID(covariance=True)``.
        """
        self._check_fitted()
        layout = getattr(self, "_layout", None)
        cov = getattr(self, "parameter_covariance_", None)
        if layout is None or cov is None:
            raise AttributeError(
                f"this {type(self).__name__} keeps no parameter covariance; fit "
                "N4SID(covariance=True) or SSEST to get the frequency response's uncertainty"
            )
        z = np.exp(2j * np.pi * np.atleast_1d(np.asarray(freqs_hz, dtype=float)) * self.dt_)
        theta = layout.pack(self.A_, self.B_, self.C_, self.D_, self.K_, self.initial_states_)
        return ss_pem.frequency_response_std(layout, theta, cov, z)

    def to_state_space(self) -> control.StateSpace:
        """The deterministic part ``(A, B, C, D)`` as a python-control discrete-time system."""
        self._check_fitted()
        return control.ss(
            self.A_, self.B_, self.C_, self.D_, self.dt_,
            inputs=list(self.input_names_), outputs=list(self.output_names_),
        )  # fmt: skip

    def noise_state_space(self) -> control.StateSpace:
        """The noise model ``H(z) = C (zI - A)⁻¹ K + I`` (from e to y) as python-control system."""
        self._check_fitted()
        ny = self.C_.shape[0]
        return control.ss(
            self.A_, self.K_, self.C_, np.eye(ny), self.dt_,
            inputs=[f"e{i + 1}" for i in range(ny)], outputs=list(self.output_names_),
        )  # fmt: skip

    def to_control(self) -> control.LTI:
        """The model as a python-control system (state space here; subclasses may refine)."""
        return self.to_state_space()
