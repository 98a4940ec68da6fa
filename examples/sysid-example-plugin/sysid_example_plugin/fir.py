"""An FIR model written from scratch on the bare Estimator contract.

``y(k) = Σ_{i=nk}^{nk+nb-1} B_i u(k-i) + e(k)``: the impulse response of every
input-output pair, truncated after ``nb`` samples, fitted by least squares.
It is the CAR model of seed Eq. 14 with ``A(z⁻¹) = 1``; without an A
polynomial it never feeds back outputs, so its one-step prediction *is* its
simulation (an output-error model).

Its tags (``__sysid_tags__``) say so, and that it is a linear time-invariant
model with a frequency response: a study then stores that response and the
report draws it next to the true plant, with no change to the toolkit.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from estimators.least_squares import solve_least_squares
from sysid.data import IOData
from sysid.estimator import Estimator
from sysid.tags import EstimatorTags

__all__ = ["FIR"]


class FIR(Estimator):
    """Finite-impulse-response model, fitted by least squares.

    Parameters
    ----------
    nb : int
        Impulse-response length in samples (>= 1), the same for every pair.
    nk : int
        Input delay in samples (>= 0).

    Attributes
    ----------
    coef_ : ndarray, shape (nb, ny, nu)
        ``coef_[i]`` is the matrix B_{nk+i}: output j's response to input m,
        ``i + nk`` samples after a unit sample of input m.
    """

    uses_measured_outputs = False

    def __init__(self, nb: int = 30, nk: int = 1) -> None:
        self.nb = nb
        self.nk = nk

    def __sysid_tags__(self) -> EstimatorTags:
        # linear, LTI (see frequency_response), fitted on the output error
        return dataclasses.replace(
            super().__sysid_tags__(),
            linear=True,
            lti_model=True,
            error_criterion="output error",
            order_params=("nb", "nk"),  # hyperparameters that count samples
        )

    def _validate_params(self) -> None:
        for name, low in (("nb", 1), ("nk", 0)):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < low:
                raise ValueError(f"{name} must be an integer >= {low}; got {value!r}")

    def _initial_window(self) -> int:
        return self.nk + self.nb - 1  # the first sample with a complete input history

    def _lagged_inputs(self, u: np.ndarray) -> np.ndarray:
        """Rows k = k0 .. N-1 of [u(k-nk), u(k-nk-1), ..., u(k-nk-nb+1)], inputs inner."""
        k0, n = self._initial_window(), u.shape[0]
        lags = range(self.nk, self.nk + self.nb)
        return np.hstack([u[k0 - lag : n - lag] for lag in lags])

    def _fit(self, experiments: list[IOData]) -> None:
        k0 = self._initial_window()
        for i, e in enumerate(experiments):
            if e.n_samples <= k0 + self.nb * e.n_inputs:
                raise ValueError(
                    f"experiment {i} has {e.n_samples} samples, too few for FIR(nb={self.nb}, "
                    f"nk={self.nk}) with {e.n_inputs} inputs"
                )
        # rows of one experiment never mix with another's: stack per experiment
        phi = np.vstack([self._lagged_inputs(e.u) for e in experiments])
        Y = np.vstack([e.y[k0:] for e in experiments])
        first = experiments[0]
        names = [
            f"{name}(k-{lag})" for lag in range(self.nk, self.nk + self.nb)
            for name in first.input_names
        ]  # fmt: skip
        # the toolkit's guarded solve; strict: a rank-deficient regressor (inputs that
        # are delayed copies of each other, say) raises an error naming the columns
        theta = solve_least_squares(phi, Y, names, strict=True).theta  # (nb * nu, ny)
        nu, ny = first.n_inputs, first.n_outputs
        self.coef_ = theta.reshape(self.nb, nu, ny).transpose(0, 2, 1)

    def _predict(self, data: IOData, horizon: Any) -> np.ndarray:
        # no output feedback: every horizon gives the same prediction
        k0 = self._initial_window()
        theta = self.coef_.transpose(0, 2, 1).reshape(-1, data.n_outputs)
        yhat = np.array(data.y, dtype=float)  # the initial window keeps the measured values
        yhat[k0:] = self._lagged_inputs(data.u) @ theta
        return yhat

    def frequency_response(self, freqs_hz: Any) -> np.ndarray:
        """``G(e^{jωdt}) = Σ_i B_{nk+i} e^{-jω(nk+i)dt}``, shape (len(freqs), ny, nu)."""
        self._check_fitted()
        lags = self.nk + np.arange(self.nb)
        w = 2 * np.pi * np.atleast_1d(np.asarray(freqs_hz, dtype=float)) * self.dt_
        phase = np.exp(-1j * np.outer(w, lags))  # (F, nb)
        return np.tensordot(phase, self.coef_, axes=(1, 0))
