"""What the estimators of a model in innovations state-space form share: its model, its prior.

N4SID and SSEST identify the innovations form (:mod:`sysid.models.statespace`)
directly, and the prediction-error polynomial models (:mod:`estimators.pem_model`)
are realised in it. Their fits set ``A_``, ``B_``, ``C_``, ``D_``, ``K_`` and
``noise_covariance_``; :class:`InnovationsFitMixin` gives, from them, what
the initial-state estimate of every prediction weighs (:func:`calibrate_window`)
and the fitted model ``model_``, a :class:`sysid.models.StateSpaceModel`, through
which they predict and export.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from estimators import ss_pem
from sysid.data import IOData
from sysid.models import StateSpaceModel
from sysid.models.innovations import impulse_matrices, innovations_run, least_squares
from sysid.tags import EstimatorTags

__all__ = ["InnovationsFitMixin", "calibrate_window", "state_space_tags"]


def state_space_tags(tags: EstimatorTags) -> EstimatorTags:
    """Linear, with an LTI model; a prediction-error criterion (a caller may say otherwise)."""
    return dataclasses.replace(
        tags, linear=True, lti_model=True, error_criterion="prediction error"
    )


def calibrate_window(
    matrices: tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray],
    experiments: list[IOData],
    initial_states: list[np.ndarray] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """What the initial-state estimate weighs: ``(state_covariance, residual_variance)``.

    ``state_covariance``: covariance of the states along the training
    experiments, simulated from their initial states (least squares over
    each whole experiment, unless the fit already estimated them);
    ``residual_variance``: the variance per output of what that
    simulation leaves unexplained (noise and model error).
    """
    A, B, C, D = matrices
    n, ny = A.shape[0], C.shape[0]
    scatter = np.zeros((n, n))
    sq = np.zeros(ny)
    power = np.zeros(ny)
    rows = 0
    for k, e in enumerate(experiments):
        u, y = np.asarray(e.u, dtype=np.float64), np.asarray(e.y, dtype=np.float64)
        if initial_states is not None:
            x0 = initial_states[k]
        else:
            forced, _, _ = innovations_run(A, B, C, D, None, u, None, np.zeros(n))
            impulse = impulse_matrices(A, C, u.shape[0])
            x0 = np.zeros(n)  # an unstable model's impulse response overflows: from rest
            if np.all(np.isfinite(impulse)) and np.all(np.isfinite(forced)):
                x0 = least_squares(impulse.reshape(-1, n), (y - forced).reshape(-1))[0]
        sim, states, _ = innovations_run(A, B, C, D, None, u, None, x0)
        resid = y - sim
        if not np.all(np.isfinite(resid)):
            resid = y
        sq += np.sum(resid**2, axis=0)
        power += np.sum(y**2, axis=0)
        states = np.where(np.isfinite(states), states, 0.0)
        scatter += states.T @ states
        rows += u.shape[0]
    floor = 1e-24 * np.maximum(power / rows, 1e-300)
    return scatter / rows, np.maximum(sq / rows, floor)


class InnovationsFitMixin:
    """The innovations-form estimators' shared parts (module docstring).

    A mixin placed after :class:`~sysid.estimator.Estimator` in the bases: it
    adds names and overrides none.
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
    dt_: float
    input_names_: tuple[str, ...]
    output_names_: tuple[str, ...]

    _check_fitted: Callable[[], None]  # the Estimator's (first in the bases)
    _initial_window: Callable[[], int]  # the estimator's own

    @property
    def n_states_(self) -> int:
        """The number of states of the fitted model."""
        self._check_fitted()
        return int(self.A_.shape[0])

    @property
    def model_(self) -> StateSpaceModel:
        """The fitted model: a :class:`~sysid.models.StateSpaceModel` of ``A_`` ... ``K_``."""
        self._check_fitted()
        own = vars(self)
        parts = [own.get(name) for name in ("A_", "B_", "C_", "D_", "K_", "noise_covariance_",
                 "state_covariance_", "residual_variance_", "parameter_covariance_")]  # fmt: skip
        # by content: an array edited in place is another model
        states = b"".join(np.asarray(x).tobytes() for x in own.get("initial_states_") or ())
        key = (*(b"" if p is None else np.asarray(p).tobytes() for p in parts), states,
               self.dt_, self._initial_window())  # fmt: skip
        cached = own.get("_model_cache")
        if cached is not None and cached[0] == key:
            return cached[1]
        x0 = own.get("initial_states_")
        model = StateSpaceModel(
            A=self.A_, B=self.B_, C=self.C_, D=self.D_, K=self.K_, dt=self.dt_,
            noise_covariance=self.noise_covariance_, input_names=self.input_names_,
            output_names=self.output_names_, n_initial=self._initial_window(),
            state_covariance=parts[6], residual_variance=parts[7],
            x0=np.asarray(x0[0]) if x0 else None, parameter_covariance=parts[8],
        )  # fmt: skip
        self._model_cache: tuple[Any, StateSpaceModel] = (key, model)
        return model

    def _calibrate_window(
        self, experiments: list[IOData], initial_states: list[np.ndarray] | None = None
    ) -> None:
        """``state_covariance_`` and ``residual_variance_`` (:func:`calibrate_window`)."""
        matrices = (self.A_, self.B_, self.C_, self.D_)
        self.state_covariance_, self.residual_variance_ = calibrate_window(
            matrices, experiments, initial_states
        )

    def frequency_response_std(self, freqs_hz: ArrayLike) -> np.ndarray:
        """Standard deviation ``sqrt(E|Ĝ - G|²)`` of the frequency response, (len, ny, nu).

        From ``parameter_covariance_`` (the prediction-error covariance of the
        fully parameterised innovations form, :mod:`estimators.ss_pem`) by the
        delta method; first-order asymptotics, valid when the model's
        structure contains the system. Kept by :class:`~estimators.ssest.SSEST`
        and by ``N4SID(covariance=True)``.

        Parameters
        ----------
        freqs_hz : array_like, shape (F,)
            Frequencies, Hz.

        Returns
        -------
        ndarray, shape (F, ny, nu)
            The standard deviation of each path's complex response.

        Raises
        ------
        AttributeError
            The fit kept no parameter covariance.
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
