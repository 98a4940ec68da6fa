"""What the poles of a fitted linear model say: stable, marginal, unstable, out of band.

Every estimator whose ``model_`` is linear (:class:`~sysid.models.LinearModel`)
gets, from the model's poles, ``poles_``, ``spectral_radius_`` and the
warnings every fit and every simulation of an unstable model gives
(:class:`~sysid.exceptions.UnstableModelWarning`): :func:`diagnose` after
the fit, :func:`stability_line` in its summary.

A pole within :data:`MARGINAL_TOLERANCE` of the unit circle (|z| ≥ 1 − 1e-6)
is **marginal**, not stable: an integrator or an undamped mode, whose
simulation never decays and whose gain there is of order 1/(1 − |z|) — a
DC gain of 10⁵ and more. The summary says so and the fit warns
(:class:`~sysid.exceptions.MarginalStabilityWarning`).

A stable pole whose damping ratio is below :data:`LIGHT_DAMPING` (0.05) at a
natural frequency its training inputs did not excite (:func:`sysid.excitation.excited`:
every input's power density at least 10⁻³ of its peak) is **out of band**:
the data determine nothing of the model there, the mode is the fit's own
(noise, or the harmonics of a nonlinear plant fitted from the little input
power outside the band), and the model's simulation rings at it wherever a
test input has power. The fit warns (:class:`~sysid.exceptions.OutOfBandPoleWarning`)
with each pole's frequency and damping ratio, keeps them as
``out_of_band_poles_`` (:class:`OutOfBandPole`) and the summary lists them.
For a discrete pole z the continuous-time equivalent is ``s = ln(z) / dt``:
natural frequency ``|s| / 2π`` (Hz), damping ratio ``-Re(s) / |s|`` (a real
negative z is a mode at the Nyquist frequency). Both sides of the band
count: above a band-limited input's upper edge, and below its lower one —
the data's 0.1 Hz high-pass leaves the lowest frequencies unexcited, and a
lightly damped mode there is a slow oscillation the data cannot have
determined (a real pole, an integrator or a slow drift, has damping 1 and is
never flagged). The dual table's own modes pass: its one lightly damped mode,
the specimen's at 3.96 Hz (damping 0.051), lies inside the designed input's
0.1-15 Hz band, and the modes outside it are damped 0.24 and more. Unstable
and marginal poles are left to their own warnings.
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from sysid.data import IOData
from sysid.exceptions import MarginalStabilityWarning, OutOfBandPoleWarning, UnstableModelWarning
from sysid.excitation import ExcitedBand, excited_band
from sysid.models.base import LinearModel

__all__ = [
    "LIGHT_DAMPING",
    "MARGINAL_TOLERANCE",
    "OutOfBandPole",
    "StabilityFinding",
    "diagnose",
    "out_of_band_poles",
    "stability_line",
]

#: A pole with 1 - |z| below this is on the unit circle: marginal, not stable.
MARGINAL_TOLERANCE = 1e-6
#: A stable pole with a damping ratio below this is lightly damped (module docstring).
LIGHT_DAMPING = 0.05


@dataclass(frozen=True)
class OutOfBandPole:
    """A lightly damped pole at a frequency the training inputs did not excite (module docstring).

    Parameters
    ----------
    frequency_hz : float
        Natural frequency ``|ln z| / (2π dt)``, Hz.
    damping : float
        Damping ratio ``-Re(ln z) / |ln z|`` (0 undamped, 1 critical).
    magnitude : float
        ``|z|`` of the discrete pole (one of a complex pair).
    """

    frequency_hz: float
    damping: float
    magnitude: float

    def describe(self) -> str:
        """``23.5 Hz (damping ratio 0.0004, |z| = 0.99939)``.

        Returns
        -------
        str
            The pole's frequency (Hz), damping ratio and magnitude, in words.
        """
        return (
            f"{self.frequency_hz:.4g} Hz (damping ratio {self.damping:.2g}, "
            f"|z| = {self.magnitude:.6g})"
        )


def _light_modes(poles: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The stable, lightly damped poles (one per pair): ``(z, frequency Hz, damping ratio)``."""
    z = np.asarray(poles, dtype=complex)
    z = z[(z.imag >= 0) & (np.abs(z) > 0) & (np.abs(z) < 1.0 - MARGINAL_TOLERANCE)]
    s = np.log(z) / dt
    wn = np.abs(s)
    damping = -s.real / np.where(wn > 0, wn, 1.0)
    light = damping < LIGHT_DAMPING
    return z[light], wn[light] / (2 * np.pi), damping[light]


def out_of_band_poles(poles: np.ndarray, dt: float, band: ExcitedBand) -> tuple[OutOfBandPole, ...]:
    """The stable, lightly damped poles at frequencies ``band`` says were left unexcited.

    One per complex pair, by frequency: ``|z| < 1 - MARGINAL_TOLERANCE``,
    damping ratio below :data:`LIGHT_DAMPING`, and the natural frequency
    outside the excited band of the training inputs
    (:func:`sysid.excitation.excited_band`; module docstring).

    Parameters
    ----------
    poles : array_like of complex
        The model's discrete-time poles.
    dt : float
        Sample interval, s (for ``s = ln(z) / dt``).
    band : ExcitedBand
        Where the training inputs excited the plant.

    Returns
    -------
    tuple of OutOfBandPole
        The poles found, by ascending frequency; empty when none.
    """
    z, freqs, damping = _light_modes(poles, dt)
    keep = np.flatnonzero(~band.at(freqs)) if z.size else np.zeros(0, dtype=int)
    found = [OutOfBandPole(float(freqs[k]), float(damping[k]), float(abs(z[k]))) for k in keep]
    return tuple(sorted(found, key=lambda p: p.frequency_hz))


def _out_of_band_sentence(found: Sequence[OutOfBandPole], excited_text: str) -> str:
    """``2 lightly damped poles (damping ratio below 0.05) outside ... (bands): f1, f2``."""
    n = len(found)
    return (
        f"{n} lightly damped pole{'s' * (n != 1)} (damping ratio below {LIGHT_DAMPING:g}) "
        f"outside the band the training inputs excited ({excited_text}): "
        + ", ".join(p.describe() for p in found)
    )


@dataclass(frozen=True)
class StabilityFinding:
    """What a fit's poles say beyond stability: the out-of-band poles and the excited band.

    Parameters
    ----------
    out_of_band : tuple of OutOfBandPole, optional
        The lightly damped poles outside the excited band (:func:`out_of_band_poles`).
    excited_text : str, optional
        The excited bands in words (``"0.1-15 Hz"``), for the summary.
    """

    out_of_band: tuple[OutOfBandPole, ...] = ()
    excited_text: str = ""


def _radius_text(radius: float) -> str:
    if radius < 1.0 - MARGINAL_TOLERANCE:
        digits = ".4g" if radius < 0.999 else ".7g"  # 0.99995 is not "1"
        return f"Stable: largest pole |z| = {radius:{digits}}."
    if radius < 1.0:
        return (
            f"MARGINAL: largest pole |z| = {radius:.10g}, within {MARGINAL_TOLERANCE:g} of the "
            "unit circle; its simulation does not decay."
        )
    return f"UNSTABLE: largest pole |z| = {radius:.4g}; simulation grows without bound."


def stability_line(model: LinearModel, finding: StabilityFinding) -> str:
    """The summary's line: the largest pole, and the out-of-band poles (``OUT OF BAND: ...``).

    Parameters
    ----------
    model : LinearModel
        The fitted model (its spectral radius is read).
    finding : StabilityFinding
        What :func:`diagnose` found after the fit.

    Returns
    -------
    str
        ``Stable: ...``, ``MARGINAL: ...`` or ``UNSTABLE: ...``, with the out-of-band
        poles appended when there are any.
    """
    text = _radius_text(model.spectral_radius)
    if finding.out_of_band:
        text += f" OUT OF BAND: {_out_of_band_sentence(finding.out_of_band, finding.excited_text)}."
    return text


def _warn_radius(name: str, radius: float) -> None:
    if 1.0 - MARGINAL_TOLERANCE <= radius < 1.0:
        warnings.warn(
            f"{name}: the identified model is marginally stable (largest pole "
            f"|z| = {radius:.10g}, within {MARGINAL_TOLERANCE:g} of the unit circle): an "
            "integrator or an undamped mode, whose simulation does not decay. An offset in "
            "the data (detrend) or a drifting output is a common cause",
            MarginalStabilityWarning,
            stacklevel=5,
        )
    elif radius >= 1.0:
        warnings.warn(
            f"{name}: the identified model is unstable (largest pole |z| = "
            f"{radius:.4g}): its simulation grows without bound; one-step prediction still "
            "works. Try other orders, more or richer data",
            UnstableModelWarning,
            stacklevel=5,
        )


def diagnose(name: str, model: LinearModel, experiments: list[IOData]) -> StabilityFinding:
    """After a fit: warn when the model is unstable or marginal, or rings out of band.

    Parameters
    ----------
    name : str
        The estimator's name, for the warnings.
    model : LinearModel
        The fitted model.
    experiments : list of IOData
        The training data (their inputs' spectra decide the excited band).

    Returns
    -------
    StabilityFinding
        The lightly damped poles outside the excited band (module docstring).
    """
    poles = model.poles()
    _warn_radius(name, float(np.max(np.abs(poles))) if poles.size else 0.0)
    if not _light_modes(poles, model.dt)[0].size:  # the input spectra only when they matter
        return StabilityFinding()
    band = excited_band(experiments)
    found = out_of_band_poles(poles, model.dt, band)
    excited = ", ".join(f"{a:.3g}-{b:.3g} Hz" for a, b in band.bands()) or "none"
    if found:
        warnings.warn(
            f"{name}: "
            + _out_of_band_sentence(found, excited)
            + ". The data determine nothing of the model there; its simulation rings at "
            "these frequencies wherever a test input has power (lower the orders, or excite "
            "that band)",
            OutOfBandPoleWarning,
            stacklevel=5,
        )
    return StabilityFinding(found, excited)
