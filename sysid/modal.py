"""The modes of an identified linear model: natural frequencies, damping ratios, mode shapes.

What a structural lab reads from a table test with a specimen on it. A fitted
model's realisation ``x(t+1) = A x(t) + ...``, ``y = C x + ...``
(:meth:`sysid.models.LinearModel.to_state_space`) has eigenvalues z (the
discrete poles) and right eigenvectors v. Each complex pair is one mode: its
continuous-time equivalent ``s = ln(z) / dt`` gives the natural frequency
``|s| / 2π`` (Hz) and the damping ratio ``-Re(s) / |s|``; its shape at the
measured outputs is ``C v``, scaled so that its largest entry is 1 (real and
positive). Real poles (a first-order lag, an integrator, the delays'
poles at the origin) and poles on the negative real axis have no oscillation
and are not modes. The modal assurance criterion
``MAC(a, b) = |aᴴb|² / ((aᴴa)(bᴴb))`` compares two shapes (1: the same
shape, 0: orthogonal).

Which of a model's modes are the structure's, and which the fit's own, is a
rule of its own (a stabilisation diagram over orders, the excited band:
:mod:`sysid.models.stability`); :func:`modes` gives them all, by frequency,
and :func:`structural_modes` those within a band and below a damping limit.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sysid.models.base import LinearModel

__all__ = ["Mode", "mac", "mac_matrix", "modes", "structural_modes"]


@dataclass(frozen=True)
class Mode:
    """One mode of a model (module docstring).

    Parameters
    ----------
    frequency_hz : float
        Natural frequency ``|ln z| / (2π dt)``, Hz.
    damping : float
        Damping ratio ``-Re(ln z) / |ln z|`` (0 undamped, 1 critical).
    pole : complex
        The discrete pole z (the one of the pair with Im z > 0).
    shape : ndarray of complex, shape (ny,)
        The mode shape at the outputs, largest entry 1.
    """

    frequency_hz: float
    damping: float
    pole: complex
    shape: np.ndarray

    def describe(self) -> str:
        """The mode in words.

        Returns
        -------
        str
            ``3.96 Hz, damping ratio 0.051``.
        """
        return f"{self.frequency_hz:.4g} Hz, damping ratio {self.damping:.3g}"


def _normalised(shape: np.ndarray) -> np.ndarray:
    """``shape`` scaled so that its entry of largest magnitude is 1 (real, positive)."""
    k = int(np.argmax(np.abs(shape)))
    if shape[k] == 0:
        return shape.astype(complex)
    return np.asarray(shape / shape[k], dtype=complex)


def modes(model: LinearModel) -> tuple[Mode, ...]:
    """Every oscillatory mode of ``model``'s realisation, by frequency (module docstring).

    Parameters
    ----------
    model : LinearModel
        A fitted model (``estimator.model_``), or any :mod:`sysid.models` model.

    Returns
    -------
    tuple of Mode
        One per complex pole pair, ascending in frequency.
    """
    ss = model.to_state_space()
    if ss.n_states == 0:
        return ()
    z, V = np.linalg.eig(ss.A)
    found = []
    for k in np.flatnonzero((z.imag > 0) & (np.abs(z) > 0)):
        s = np.log(complex(z[k])) / ss.dt
        wn = abs(s)
        found.append(Mode(
            frequency_hz=float(wn / (2 * np.pi)), damping=float(-s.real / wn),
            pole=complex(z[k]), shape=_normalised(ss.C @ V[:, k]),
        ))  # fmt: skip
    return tuple(sorted(found, key=lambda m: m.frequency_hz))


def structural_modes(
    model: LinearModel, band_hz: tuple[float, float], max_damping: float = 0.2
) -> tuple[Mode, ...]:
    """The modes of ``model`` a lab reads as the structure's: in a band, lightly damped.

    Parameters
    ----------
    model : LinearModel
        The fitted model.
    band_hz : (float, float)
        The band (Hz) the test excited: a mode outside it is not determined by the data.
    max_damping : float
        Modes damped more than this are left out (the fit's own, or the table's).

    Returns
    -------
    tuple of Mode
        By frequency.
    """
    lo, hi = (float(f) for f in band_hz)
    if not 0 <= lo < hi:
        raise ValueError(f"structural_modes: band_hz must be (low, high) with 0 <= low < high; "
                         f"got {band_hz}")  # fmt: skip
    return tuple(m for m in modes(model) if lo <= m.frequency_hz <= hi and m.damping <= max_damping)


def mac(a: ArrayLike, b: ArrayLike) -> float:
    """The modal assurance criterion ``|aᴴb|² / ((aᴴa)(bᴴb))`` of two shapes.

    Parameters
    ----------
    a, b : array_like of complex, shape (ny,)
        Two mode shapes at the same outputs.

    Returns
    -------
    float
        In [0, 1]: 1 for shapes equal up to a complex scale, 0 for orthogonal ones.
    """
    a = np.asarray(a, dtype=complex).ravel()
    b = np.asarray(b, dtype=complex).ravel()
    if a.shape != b.shape:
        raise ValueError(f"mac: the shapes have {a.size} and {b.size} entries")
    den = float(np.real(np.vdot(a, a)) * np.real(np.vdot(b, b)))
    if den == 0:
        raise ValueError("mac: a shape of zeros has no direction")
    return float(abs(np.vdot(a, b)) ** 2 / den)


def mac_matrix(shapes: Sequence[ArrayLike], reference: Sequence[ArrayLike]) -> np.ndarray:
    """The MAC of every shape against every reference shape, (len(shapes), len(reference)).

    Parameters
    ----------
    shapes, reference : sequence of array_like
        Mode shapes at the same outputs.

    Returns
    -------
    ndarray
    """
    return np.array([[mac(a, b) for b in reference] for a in shapes])
