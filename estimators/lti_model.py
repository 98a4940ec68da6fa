"""What every linear time-invariant model shares: poles, stability warnings, tags.

ARX and its recursive relatives (:mod:`estimators.polynomial`), the
prediction-error polynomial models and the subspace state-space model
(:mod:`estimators.statespace`) all identify an LTI model. A subclass says how
its poles are computed (:meth:`LTIModel._poles`); from them follow
``poles_``, ``spectral_radius_`` and the warnings every fit and every
simulation of an unstable model gives (:class:`~sysid.exceptions.UnstableModelWarning`).

A pole within :data:`MARGINAL_TOLERANCE` of the unit circle (|z| ≥ 1 − 1e-6)
is **marginal**, not stable: an integrator or an undamped mode, whose
simulation never decays and whose gain there is of order 1/(1 − |z|) — a
DC gain of 10⁵ and more. The summary says so and the fit warns
(:class:`~sysid.exceptions.MarginalStabilityWarning`).
"""

from __future__ import annotations

import dataclasses
import warnings

import numpy as np

from sysid.data import IOData
from sysid.estimator import Estimator
from sysid.exceptions import MarginalStabilityWarning, UnstableModelWarning
from sysid.tags import EstimatorTags

__all__ = ["MARGINAL_TOLERANCE", "LTIModel"]

#: A pole with 1 - |z| below this is on the unit circle: marginal, not stable.
MARGINAL_TOLERANCE = 1e-6


class LTIModel(Estimator):
    """Base of estimators whose fitted model is linear time-invariant.

    Tagged ``linear`` and ``lti_model``; subclasses implement
    ``frequency_response(freqs_hz)`` and :meth:`_poles` and set the
    ``error_criterion`` tag to what their fit minimises.
    """

    compiled_kernels = True  # numba loops: warmed before a timed fit (Estimator.warm_up)

    def __sysid_tags__(self) -> EstimatorTags:
        """Linear, with an LTI model (:meth:`frequency_response`)."""
        return dataclasses.replace(super().__sysid_tags__(), linear=True, lti_model=True)

    def _poles(self) -> np.ndarray:
        raise NotImplementedError

    @property
    def poles_(self) -> np.ndarray:
        """Poles of the fitted model (discrete time: |z| < 1 is stable)."""
        self._check_fitted()
        return np.asarray(self._poles())

    @property
    def spectral_radius_(self) -> float:
        """The largest pole magnitude |z|; the model is stable when it is below 1."""
        poles = self.poles_
        return float(np.max(np.abs(poles))) if poles.size else 0.0

    def _stability_line(self) -> str:
        radius = self.spectral_radius_
        if radius < 1.0 - MARGINAL_TOLERANCE:
            return f"Stable: largest pole |z| = {radius:.4g}."
        if radius < 1.0:
            return (
                f"MARGINAL: largest pole |z| = {radius:.10g}, within {MARGINAL_TOLERANCE:g} of the "
                "unit circle; its simulation does not decay."
            )
        return f"UNSTABLE: largest pole |z| = {radius:.4g}; simulation grows without bound."

    def _diagnose(self, experiments: list[IOData]) -> None:
        """The excitation check, and a warning when the identified model is unstable or marginal."""
        super()._diagnose(experiments)
        radius = self.spectral_radius_
        if 1.0 - MARGINAL_TOLERANCE <= radius < 1.0:
            warnings.warn(
                f"{type(self).__name__}: the identified model is marginally stable (largest pole "
                f"|z| = {radius:.10g}, within {MARGINAL_TOLERANCE:g} of the unit circle): an "
                "integrator or an undamped mode, whose simulation does not decay. An offset in "
                "the data (detrend) or a drifting output is a common cause",
                MarginalStabilityWarning,
                stacklevel=4,
            )
        elif radius >= 1.0:
            warnings.warn(
                f"{type(self).__name__}: the identified model is unstable (largest pole |z| = "
                f"{radius:.4g}): its simulation grows without bound; one-step prediction still "
                "works. Try other orders, more or richer data",
                UnstableModelWarning,
                stacklevel=4,
            )

    def _check_prediction(self, yhat: np.ndarray, horizon: int | None) -> None:
        """Warn once per call when simulating an unstable model (or when a prediction diverged)."""
        if horizon is None and self.spectral_radius_ >= 1.0:
            warnings.warn(
                f"{type(self).__name__}: simulating an unstable model (largest pole |z| = "
                f"{self.spectral_radius_:.4g}); the result grows without bound and is returned "
                "as computed",
                UnstableModelWarning,
                stacklevel=3,
            )
        else:
            super()._check_prediction(yhat, horizon)
