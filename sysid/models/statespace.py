"""A fitted linear model in innovations state-space form, as a value (MATLAB's ``idss``).

.. math::

    x(t+1) = A\\,x(t) + B\\,u(t) + K\\,e(t), \\qquad
    y(t)   = C\\,x(t) + D\\,u(t) + e(t),

with e(t) the white one-step prediction error (the innovations, covariance
``noise_covariance``) and K the Kalman gain (Ljung, *System Identification*,
2nd ed., Sec. 4.3). The plant is ``G(z) = C (zI - A)⁻¹ B + D``, the noise
model ``H(z) = C (zI - A)⁻¹ K + I``. A :class:`StateSpaceModel` is immutable:
it is kept, compared, saved (:meth:`StateSpaceModel.save`) and passed on
apart from the estimator that made it. From it follow every prediction the
Estimator contract asks for:

* **simulation** (``horizon=None``): ``x(t+1) = A x + B u`` from the state at
  the end of the initial window, no measured output read after it;
* **one-step prediction** (``horizon=1``): the Kalman predictor
  ``x̂(t+1) = A x̂ + B u + K (y - C x̂ - D u)``;
* **k-step prediction** ``ŷ(t | t-k)``: the predictor's state at ``t-k+1``
  propagated ``k-1`` steps without measurements — the noise model enters
  through K.

The state at the end of the initial window (``n_initial`` samples, whose
measured outputs any prediction may read) is estimated from that window
(:func:`~sysid.models.innovations.window_state`), weighted by what the fit
learned of the states and of the residuals (``state_covariance``,
``residual_variance``) when the fit kept them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np
from numpy.typing import ArrayLike

from sysid.data import IOData
from sysid.models.base import DERIVED, ControlSystems, LinearModel, derived_window
from sysid.models.innovations import innovations_run, window_state

__all__ = ["StateSpaceModel"]


def _frozen(value: ArrayLike | None) -> np.ndarray | None:
    """A read-only float64 copy (None stays None)."""
    if value is None:
        return None
    out = np.array(value, dtype=np.float64)
    out.flags.writeable = False
    return out


@dataclass(frozen=True, eq=False)
class StateSpaceModel(LinearModel):
    """A discrete-time linear model in innovations form (module docstring).

    Parameters
    ----------
    A, B, C, D, K : array_like
        The system matrices, shapes (n, n), (n, nu), (ny, n), (ny, nu), (n, ny).
    dt : float
        The sample time in seconds.
    noise_covariance : array_like, optional
        Covariance of the innovations e(t), (ny, ny); zeros when not given.
    input_names, output_names : tuple of str, optional
        The channels' names (``u1, u2, ...`` and ``y1, y2, ...`` by default).
    n_initial : int, optional
        The initial window: the samples whose measured outputs set the state
        a prediction starts from (by default ``max(10, 2 ⌈n / ny⌉)``, 0 without
        states: :func:`~sysid.models.base.derived_window`).
    state_covariance : array_like, optional
        Covariance of the states along the training data (n, n): the prior
        of the initial-state estimate.
    residual_variance : array_like, optional
        Variance per output of what the simulation left unexplained in
        training (ny,): the weight of the window's samples in that estimate.
    x0 : array_like, optional
        The initial state of the first training experiment (n,).
    parameter_covariance : array_like, optional
        Asymptotic covariance of the estimated parameters, when the fit kept it:
        θ = (A, B, C, D, K, initial states), each row by row, A's n² entries
        first (the layout of :mod:`estimators.ss_pem`); :func:`sysid.modal.modes`
        reads A's block for the modes' intervals.

    Examples
    --------
    >>> import numpy as np
    >>> m = StateSpaceModel(A=[[0.5]], B=[[1.0]], C=[[1.0]], D=[[0.0]], K=[[0.0]], dt=0.01)
    >>> m.simulate(np.ones((3, 1)), initial="zero").ravel().tolist()
    [0.0, 1.0, 1.5]
    """

    KIND: ClassVar[str] = "state space"

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    K: np.ndarray
    dt: float
    noise_covariance: np.ndarray | None = None
    input_names: tuple[str, ...] = ()
    output_names: tuple[str, ...] = ()
    n_initial: int = DERIVED
    state_covariance: np.ndarray | None = None
    residual_variance: np.ndarray | None = None
    x0: np.ndarray | None = None
    parameter_covariance: np.ndarray | None = None

    def __post_init__(self) -> None:
        for name in ("A", "B", "C", "D", "K"):
            value = np.atleast_2d(np.array(getattr(self, name), dtype=np.float64))
            value.flags.writeable = False
            object.__setattr__(self, name, value)
        n, ny, nu = self.A.shape[0], self.C.shape[0], self.B.shape[1]
        if self.K.size == 0:
            object.__setattr__(self, "K", _frozen(np.zeros((n, ny))))
        self._check_shapes(n, ny, nu)
        for name in ("state_covariance", "residual_variance", "x0", "parameter_covariance"):
            object.__setattr__(self, name, _frozen(getattr(self, name)))
        cov = self.noise_covariance
        object.__setattr__(
            self, "noise_covariance", _frozen(np.zeros((ny, ny)) if cov is None else cov)
        )
        self._set_names(nu, ny)
        object.__setattr__(self, "dt", float(self.dt))
        window = derived_window(n, ny) if self.n_initial == DERIVED else int(self.n_initial)
        if window < 0:
            raise ValueError(f"StateSpaceModel: n_initial must be >= 0; got {self.n_initial}")
        object.__setattr__(self, "n_initial", window)

    def _check_shapes(self, n: int, ny: int, nu: int) -> None:
        expected = {"A": (n, n), "B": (n, nu), "C": (ny, n), "D": (ny, nu), "K": (n, ny)}
        for name, shape in expected.items():
            got = getattr(self, name).shape
            if n == 0 and name in ("A", "B", "C", "K"):
                continue  # a static model: matrices with no states
            if got != shape:
                raise ValueError(
                    f"StateSpaceModel: {name} has shape {got}; with n = {n} states, ny = {ny} "
                    f"outputs and nu = {nu} inputs it must be {shape}"
                )

    # ------------------------------------------------------------ sizes
    @property
    def innovations_covariance(self) -> np.ndarray:
        """The covariance of the innovations e(t), (ny, ny) (zeros when none was given)."""
        cov = self.noise_covariance
        return cov if cov is not None else np.zeros((self.n_outputs, self.n_outputs))

    @property
    def n_states(self) -> int:
        """The number of states n."""
        return int(self.A.shape[0])

    @property
    def n_inputs(self) -> int:
        """The number of inputs nu."""
        return int(self.D.shape[1])

    @property
    def n_outputs(self) -> int:
        """The number of outputs ny."""
        return int(self.D.shape[0])

    @property
    def input_memory(self) -> int:
        """How many samples of each input the output depends on, at least (``n / ny + 1``)."""
        return max(1, self.n_states // max(1, self.n_outputs) + 1)

    # ------------------------------------------------------- prediction
    def window_state(self, data: IOData, predictor: bool = False) -> np.ndarray:
        """x(k0), ``k0 = n_initial``, from the initial window of ``data``.

        Parameters
        ----------
        data : IOData
            The record; only its first ``n_initial`` samples are read.
        predictor : bool
            The state of the one-step (Kalman) predictor instead of the
            simulation model's (the same without a noise model, K = 0).

        Returns
        -------
        ndarray, shape (n,)
        """
        k0 = self.n_initial
        prior = self.state_covariance
        if not np.any(self.K):  # no noise model: the predictor is the simulation
            predictor = False
        if not predictor:
            return window_state(
                self.A, self.B, self.C, self.D, data.u, data.y, k0, prior, self.residual_variance
            )
        A, B = self.predictor_matrices()
        D = np.hstack([self.D, np.zeros((self.n_outputs,) * 2)])
        noise = np.diag(self.innovations_covariance) if prior is not None else None
        if noise is not None:
            floor = self.residual_variance if self.residual_variance is not None else noise
            noise = np.maximum(noise, floor * 1e-12)
        uy = np.hstack([data.u, data.y])
        return window_state(A, B, self.C, D, uy, data.y, k0, prior, noise)

    def _derived_window(self) -> int:
        return derived_window(self.n_states, self.n_outputs)

    def predictor_matrices(self) -> tuple[np.ndarray, np.ndarray]:
        """``(A - K C, [B - K D, K])``: the one-step predictor with inputs ``[u, y]``.

        Returns
        -------
        A_pred : ndarray, shape (n, n)
            ``A - K C``.
        B_pred : ndarray, shape (n, nu + ny)
            ``[B - K D, K]``.
        """
        K = self.K
        return self.A - K @ self.C, np.hstack([self.B - K @ self.D, K])

    def _predict(self, data: IOData, horizon: int | None) -> np.ndarray:
        k0 = self.n_initial
        u, y = np.asarray(data.u, dtype=np.float64), np.asarray(data.y, dtype=np.float64)
        if horizon is None or horizon >= u.shape[0] - k0:
            x0 = self.window_state(data, predictor=False)
            yhat, _, _ = innovations_run(self.A, self.B, self.C, self.D, None, u, None, x0, k0)
        else:
            x0 = self.window_state(data, predictor=True)
            yhat, states, _ = innovations_run(self.A, self.B, self.C, self.D, self.K, u, y, x0, k0)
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
        bu = u[k0:-1] @ self.B.T
        for _ in range(horizon - 1):
            nxt = np.empty_like(z)
            nxt[0] = x0
            nxt[1:] = z[:-1] @ self.A.T + bu
            z = nxt
        out = np.zeros((u.shape[0], self.n_outputs))
        out[k0:] = z @ self.C.T + u[k0:] @ self.D.T
        return out

    def _simulate_from(self, u: np.ndarray, x0: np.ndarray) -> np.ndarray:
        yhat, _, _ = innovations_run(self.A, self.B, self.C, self.D, None, u, None, x0)
        return yhat

    # ------------------------------------------------------ the systems
    def poles(self) -> np.ndarray:
        """The eigenvalues of A (discrete time: |z| < 1 is stable).

        Returns
        -------
        ndarray of complex, shape (n,)
            The poles.
        """
        return np.linalg.eigvals(self.A) if self.A.size else np.zeros(0, dtype=complex)

    def frequency_response(self, freqs_hz: ArrayLike) -> np.ndarray:
        """``G(e^{jωdt}) = C (zI - A)⁻¹ B + D`` at ``freqs_hz`` (Hz), shape (len, ny, nu).

        Parameters
        ----------
        freqs_hz : array_like, shape (F,)
            Frequencies, Hz.

        Returns
        -------
        ndarray of complex, shape (F, ny, nu)
            The plant's response from the inputs to the outputs.
        """
        return self._response(freqs_hz, self.B, self.D)

    def noise_frequency_response(self, freqs_hz: ArrayLike) -> np.ndarray:
        """``H(e^{jωdt}) = C (zI - A)⁻¹ K + I`` at ``freqs_hz`` (Hz), shape (len, ny, ny).

        Parameters
        ----------
        freqs_hz : array_like, shape (F,)
            Frequencies, Hz.

        Returns
        -------
        ndarray of complex, shape (F, ny, ny)
            The noise model's response from the innovations to the outputs.
        """
        return self._response(freqs_hz, self.K, np.eye(self.n_outputs))

    def _response(self, freqs_hz: ArrayLike, B: np.ndarray, D: np.ndarray) -> np.ndarray:
        z = np.exp(2j * np.pi * np.atleast_1d(np.asarray(freqs_hz, dtype=float)) * self.dt)
        n = self.n_states
        if n == 0:
            return np.broadcast_to(D, (z.size, *D.shape)).astype(complex)
        resolvent = np.linalg.solve(z[:, None, None] * np.eye(n) - self.A, B)
        return self.C @ resolvent + D

    def to_control(self) -> ControlSystems:
        """The plant G and the noise model H as python-control discrete-time state-space systems.

        Returns
        -------
        ControlSystems
            ``plant``: ``(A, B, C, D)`` from the inputs to the outputs;
            ``noise``: ``(A, K, C, I)`` from the innovations ``e1, e2, ...``
            (covariance ``noise_covariance``) to the outputs. Both are
            ``control.StateSpace`` with ``dt`` set, which python-control
            simulates with or without slycot.
        """
        import control

        outputs = list(self.output_names)
        plant = control.ss(self.A, self.B, self.C, self.D, self.dt,
                           inputs=list(self.input_names), outputs=outputs)  # fmt: skip
        noise = control.ss(self.A, self.K, self.C, np.eye(self.n_outputs), self.dt,
                           inputs=self.noise_names(), outputs=outputs)  # fmt: skip
        return ControlSystems(plant, noise, self.innovations_covariance)

    def to_state_space(self) -> StateSpaceModel:
        """This model (the form every linear model of the toolkit can be realised in).

        Returns
        -------
        StateSpaceModel
            ``self``.
        """
        return self

    def _arrays(self) -> dict[str, np.ndarray]:
        out = {name: getattr(self, name) for name in ("A", "B", "C", "D", "K")}
        for name in ("noise_covariance", "state_covariance", "residual_variance", "x0",
                     "parameter_covariance"):  # fmt: skip
            value = getattr(self, name)
            if value is not None:
                out[name] = value
        return out

    @classmethod
    def _from_arrays(cls, arrays: dict[str, np.ndarray], meta: dict[str, Any]) -> StateSpaceModel:
        fields: dict[str, Any] = {**arrays, **meta}
        return cls(**fields)
