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

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from sysid.models.base import LinearModel

__all__ = [
    "Mode",
    "ModeRecovery",
    "mac",
    "mac_matrix",
    "match_modes",
    "mode_recovery",
    "modes",
    "structural_modes",
]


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
    frequency_std: float = math.nan
    damping_std: float = math.nan

    def describe(self) -> str:
        """The mode in words.

        Returns
        -------
        str
            ``3.96 Hz, damping ratio 0.051`` (with ``± 2σ`` where known).
        """
        if math.isnan(self.frequency_std):
            return f"{self.frequency_hz:.4g} Hz, damping ratio {self.damping:.3g}"
        return (f"{self.frequency_hz:.4g} ± {2 * self.frequency_std:.2g} Hz, damping ratio "
                f"{self.damping:.3g} ± {2 * self.damping_std:.2g} (± 2σ)")  # fmt: skip

    def frequency_interval(self, level: float = 0.95) -> tuple[float, float]:
        """The normal interval of the natural frequency at ``level``, Hz.

        From ``frequency_std`` (first-order, :func:`modes`); NaN where the model
        kept no parameter covariance.

        Parameters
        ----------
        level : float, default 0.95
            Coverage, in (0, 1).

        Returns
        -------
        (float, float)
            Low and high end, Hz.
        """
        z = _normal_quantile(level)
        return (self.frequency_hz - z * self.frequency_std,
                self.frequency_hz + z * self.frequency_std)  # fmt: skip

    def damping_interval(self, level: float = 0.95) -> tuple[float, float]:
        """The normal interval of the damping ratio at ``level`` (as :meth:`frequency_interval`).

        Parameters
        ----------
        level : float, default 0.95
            Coverage, in (0, 1).

        Returns
        -------
        (float, float)
            Low and high end.
        """
        z = _normal_quantile(level)
        return self.damping - z * self.damping_std, self.damping + z * self.damping_std


def _normal_quantile(level: float) -> float:
    if not 0 < level < 1:
        raise ValueError(f"level must be a coverage in (0, 1); got {level!r}")
    from scipy.stats import norm

    return float(norm.ppf(0.5 + level / 2))


def _normalised(shape: np.ndarray) -> np.ndarray:
    """``shape`` scaled so that its entry of largest magnitude is 1 (real, positive)."""
    k = int(np.argmax(np.abs(shape)))
    if shape[k] == 0:
        return shape.astype(complex)
    return np.asarray(shape / shape[k], dtype=complex)


def modes(model: LinearModel) -> tuple[Mode, ...]:
    """Every oscillatory mode of ``model``'s realisation, by frequency (module docstring).

    Where the model carries the parameter covariance of its state-space
    matrices (a :class:`~sysid.models.StateSpaceModel` fitted by SSEST, or by
    ``N4SID(covariance=True)``), each mode has the standard deviations of its
    frequency and damping by the delta method: the eigenvalue's sensitivity
    ``∂z/∂A_ij = w̄_i v_j / (wᴴv)`` (w, v its left and right eigenvectors),
    carried through ``s = ln z / dt`` to ``f = |s| / 2π`` and
    ``ζ = -Re s / |s|``, and the covariance of A's entries.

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
    cov = _covariance_of_A(model, ss.A.shape[0])
    W = np.linalg.inv(V).conj().T if cov is not None else None  # left eigenvectors
    found = []
    for k in np.flatnonzero((z.imag > 0) & (np.abs(z) > 0)):
        s = np.log(complex(z[k])) / ss.dt
        wn = abs(s)
        f_std = d_std = math.nan
        if cov is not None and W is not None:
            f_std, d_std = _modal_std(complex(z[k]), V[:, k], W[:, k], cov, ss.dt)
        found.append(Mode(
            frequency_hz=float(wn / (2 * np.pi)), damping=float(-s.real / wn),
            pole=complex(z[k]), shape=_normalised(ss.C @ V[:, k]),
            frequency_std=f_std, damping_std=d_std,
        ))  # fmt: skip
    return tuple(sorted(found, key=lambda m: m.frequency_hz))


def _covariance_of_A(model: LinearModel, n: int) -> np.ndarray | None:
    """The covariance of vec(A) (row by row) a state-space model carries, or None."""
    cov = getattr(model, "parameter_covariance", None)
    if not isinstance(cov, np.ndarray) or cov.ndim != 2 or cov.shape[0] < n * n:
        return None
    block = np.asarray(cov[: n * n, : n * n], dtype=float)
    return block if np.all(np.isfinite(block)) else None


def _modal_std(
    z: complex, v: np.ndarray, w: np.ndarray, cov: np.ndarray, dt: float
) -> tuple[float, float]:
    """First-order standard deviations of (f, ζ) of the pole z (:func:`modes`)."""
    g = np.outer(w.conj(), v).ravel() / np.vdot(w, v)  # ∂z/∂A_ij, row by row
    gs = g / (z * dt)  # ∂s/∂A_ij, s = ln z / dt
    s = np.log(z) / dt
    sr, si, mag = s.real, s.imag, abs(s)
    jf = (sr * gs.real + si * gs.imag) / (2 * np.pi * mag)
    jz = (-(si**2) * gs.real + sr * si * gs.imag) / mag**3
    var_f = float(jf @ cov @ jf)
    var_z = float(jz @ cov @ jz)
    return math.sqrt(max(var_f, 0.0)), math.sqrt(max(var_z, 0.0))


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


def match_modes(
    identified: Sequence[Mode], reference: Sequence[Mode], *, max_frequency_error: float = 0.1
) -> tuple[Mode | None, ...]:
    """The identified mode that is each reference mode's, or None (a missed mode).

    Pairs are assigned once each, minimising the sum of ``|Δf| / f`` and
    ``1 - MAC`` (where the shapes have the same outputs) over the pairs
    (:func:`scipy.optimize.linear_sum_assignment`); a pair further apart in
    frequency than ``max_frequency_error`` (relative) is no pair.

    Parameters
    ----------
    identified : sequence of Mode
        The modes of a fitted model (:func:`structural_modes`).
    reference : sequence of Mode
        The true modes (``plant.true_modes``) or another model's.
    max_frequency_error : float, default 0.1
        The largest relative frequency difference of a pair.

    Returns
    -------
    tuple of (Mode or None)
        One per reference mode, in its order.
    """
    from scipy.optimize import linear_sum_assignment

    if not identified or not reference:
        return (None,) * len(reference)
    cost = np.empty((len(reference), len(identified)))
    for r, ref in enumerate(reference):
        for c, m in enumerate(identified):
            df = abs(m.frequency_hz - ref.frequency_hz) / ref.frequency_hz
            shape = 1 - mac(m.shape, ref.shape) if m.shape.shape == ref.shape.shape else 0.0
            cost[r, c] = df + shape if df <= max_frequency_error else 1e6
    rows, cols = linear_sum_assignment(cost)
    out: list[Mode | None] = [None] * len(reference)
    for r, c in zip(rows, cols, strict=True):
        if cost[r, c] < 1e6:
            out[r] = identified[c]
    return tuple(out)


@dataclass(frozen=True)
class ModeRecovery:
    """How one true mode was recovered over independent draws (each a fit to a new record).

    Parameters
    ----------
    reference : Mode
        The true mode.
    found : int
        Draws in which the mode was identified (:func:`match_modes`).
    draws : int
        Draws in all.
    frequency_hz, damping : ndarray
        The identified frequency and damping of each draw that found it.
    frequency_std : ndarray
        Each draw's own standard deviation of the frequency (NaN without covariance).
    macs : ndarray
        Each found draw's MAC against the true shape.
    """

    reference: Mode
    found: int
    draws: int
    frequency_hz: np.ndarray
    damping: np.ndarray
    frequency_std: np.ndarray
    macs: np.ndarray

    def interval(self, values: np.ndarray, level: float = 0.95) -> tuple[float, float]:
        """The t interval of a quantity over the draws (its spread, not its mean's).

        ``mean ± t_{level, n-1} · sd · sqrt(1 + 1/n)``: where a new draw's value
        falls (a prediction interval), the uncertainty of one test.

        Parameters
        ----------
        values : ndarray
            ``frequency_hz`` or ``damping``.
        level : float, default 0.95
            Coverage.

        Returns
        -------
        (float, float)
            NaN with fewer than two draws.
        """
        n = len(values)
        if n < 2:
            return math.nan, math.nan
        from scipy.stats import t

        half = float(t.ppf(0.5 + level / 2, n - 1) * np.std(values, ddof=1) * math.sqrt(1 + 1 / n))
        centre = float(np.mean(values))
        return centre - half, centre + half

    @property
    def coverage(self) -> float:
        """Share of the found draws whose own 95 % frequency interval holds the truth (NaN: none)."""
        known = np.isfinite(self.frequency_std)
        if not known.any():
            return math.nan
        half = _normal_quantile(0.95) * self.frequency_std[known]
        err = np.abs(self.frequency_hz[known] - self.reference.frequency_hz)
        return float(np.mean(err <= half))

    @property
    def frequency_error(self) -> np.ndarray:
        """Relative frequency error of each found draw, ``f / f_true - 1``."""
        return self.frequency_hz / self.reference.frequency_hz - 1

    @property
    def damping_error(self) -> np.ndarray:
        """Relative damping error of each found draw, ``ζ / ζ_true - 1``."""
        return self.damping / self.reference.damping - 1


def mode_recovery(
    draws: Sequence[Sequence[Mode]], reference: Sequence[Mode], *,
    max_frequency_error: float = 0.1,
) -> tuple[ModeRecovery, ...]:  # fmt: skip
    """Each true mode's recovery over draws: :func:`match_modes` per draw, gathered.

    Parameters
    ----------
    draws : sequence of sequence of Mode
        Each draw's identified modes.
    reference : sequence of Mode
        The true modes.
    max_frequency_error : float, default 0.1
        As for :func:`match_modes`.

    Returns
    -------
    tuple of ModeRecovery
        One per reference mode.
    """
    matched = [match_modes(d, reference, max_frequency_error=max_frequency_error) for d in draws]
    out = []
    for r, ref in enumerate(reference):
        hits = [hit for m in matched if (hit := m[r]) is not None]
        out.append(ModeRecovery(
            reference=ref, found=len(hits), draws=len(draws),
            frequency_hz=np.array([m.frequency_hz for m in hits]),
            damping=np.array([m.damping for m in hits]),
            frequency_std=np.array([m.frequency_std for m in hits]),
            macs=np.array([mac(m.shape, ref.shape) for m in hits]),
        ))  # fmt: skip
    return tuple(out)
