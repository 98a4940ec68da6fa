"""Elastic response spectra and the GB 50011-2010 design spectrum.

:func:`response_spectrum` integrates a damped single-degree-of-freedom
oscillator ``ü + 2ζωu̇ + ω²u = -a_g`` for every period with the exact
recurrence for piecewise-linear excitation (Nigam and Jennings, 1969), padded
with one longest period of zeros so that late peaks of long-period
oscillators are not cut off.

:func:`gb50011_spectrum` is the seismic influence coefficient curve of the
Chinese Code for Seismic Design of Buildings GB 50011-2010, clause 5.1.5,
with the maximum values of Table 5.1.4-1 and the characteristic periods of
Table 5.1.4-2.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import numba
import numpy as np
import pandas as pd
import scipy.linalg
from numpy.typing import ArrayLike

__all__ = ["ALPHA_MAX", "TG", "ResponseSpectrum", "gb50011_spectrum", "response_spectrum"]

G = 9.80665


@numba.njit(cache=True)
def _sdof_peaks(acc, coeffs):  # pragma: no cover - compiled
    """Peak |u|, |u̇| and |ü_abs| per period; coeffs[p] = (A 2x2, B0 2, B1 2, w, zeta)."""
    npd = coeffs.shape[0]
    out = np.zeros((npd, 3))
    n = acc.shape[0]
    for p in range(npd):
        a11, a12, a21, a22 = coeffs[p, 0], coeffs[p, 1], coeffs[p, 2], coeffs[p, 3]
        b0u, b0v, b1u, b1v = coeffs[p, 4], coeffs[p, 5], coeffs[p, 6], coeffs[p, 7]
        w, z = coeffs[p, 8], coeffs[p, 9]
        u = 0.0
        v = 0.0
        mu, mv, ma = 0.0, 0.0, 0.0
        for k in range(n - 1):
            un = a11 * u + a12 * v + b0u * acc[k] + b1u * acc[k + 1]
            vn = a21 * u + a22 * v + b0v * acc[k] + b1v * acc[k + 1]
            u, v = un, vn
            aa = abs(w * w * u + 2.0 * z * w * v)
            if abs(u) > mu:
                mu = abs(u)
            if abs(v) > mv:
                mv = abs(v)
            if aa > ma:
                ma = aa
        out[p, 0] = mu
        out[p, 1] = mv
        out[p, 2] = ma
    return out


def _coefficients(periods: np.ndarray, damping: float, dt: float) -> np.ndarray:
    """Exact first-order-hold recurrence coefficients of the SDOF oscillator per period."""
    return _coefficients_cached(tuple(float(T) for T in periods), float(damping), float(dt))


@functools.lru_cache(maxsize=64)
def _coefficients_cached(periods: tuple[float, ...], damping: float, dt: float) -> np.ndarray:
    rows = []
    for T in periods:
        w = 2 * np.pi / T
        A = np.array([[0.0, 1.0], [-(w**2), -2 * damping * w]])
        b = np.array([0.0, -1.0])
        # x(k+1) = Φ x(k) + Γ0 a(k) + Γ1 a(k+1) for a(t) linear over the step
        M = np.zeros((4, 4))
        M[:2, :2] = A * dt
        M[:2, 2] = b * dt
        M[2, 3] = 1.0
        E = scipy.linalg.expm(M)
        phi, g1, g2 = E[:2, :2], E[:2, 2], E[:2, 3]
        # with a(t) = a_k + (a_{k+1} - a_k) τ/dt: Γ0 = g1 - g2, Γ1 = g2
        gam0, gam1 = g1 - g2, g2
        rows.append(
            [
                phi[0, 0],
                phi[0, 1],
                phi[1, 0],
                phi[1, 1],
                gam0[0],
                gam0[1],
                gam1[0],
                gam1[1],
                w,
                damping,
            ]
        )
    out = np.array(rows)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class ResponseSpectrum:
    """Peak responses of damped oscillators per period.

    Attributes
    ----------
    periods : ndarray, s
    damping : float
    sd : ndarray
        Spectral displacement (peak relative displacement), m.
    sv : ndarray
        Peak relative velocity, m/s.
    sa : ndarray
        Peak absolute acceleration, m/s².
    """

    periods: np.ndarray
    damping: float
    sd: np.ndarray
    sv: np.ndarray
    sa: np.ndarray

    @property
    def psa(self) -> np.ndarray:
        """Pseudo-spectral acceleration ``ω² S_d``, m/s²."""
        return (2 * np.pi / self.periods) ** 2 * self.sd

    @property
    def psa_g(self) -> np.ndarray:
        """Pseudo-spectral acceleration in units of g."""
        return self.psa / G

    def to_frame(self) -> pd.DataFrame:
        """The spectrum as a table: one row per period."""
        return pd.DataFrame(
            {
                "period_s": self.periods,
                "sd_m": self.sd,
                "sv_m_s": self.sv,
                "sa_m_s2": self.sa,
                "psa_g": self.psa_g,
            }
        )


def response_spectrum(
    acc: ArrayLike, dt: float, periods: ArrayLike, damping: float = 0.05
) -> ResponseSpectrum:
    """Elastic response spectrum of the ground acceleration ``acc`` (m/s²) sampled at ``dt``."""
    acc = np.asarray(acc, dtype=float)
    periods = np.atleast_1d(np.asarray(periods, dtype=float))
    if np.any(periods <= 0) or not np.all(np.isfinite(periods)):
        raise ValueError("response_spectrum: periods must be positive and finite (s)")
    if not 0 <= damping < 1:
        raise ValueError(f"response_spectrum: damping ratio must lie in [0, 1); got {damping}")
    pad = np.zeros(int(np.ceil(periods.max() / dt)) + 1)
    peaks = _sdof_peaks(np.concatenate([acc, pad]), _coefficients(periods, damping, dt))
    return ResponseSpectrum(periods, float(damping), peaks[:, 0], peaks[:, 1], peaks[:, 2])


# ------------------------------------------------------------- GB 50011-2010
#: Table 5.1.4-1: maximum horizontal seismic influence coefficient α_max.
#: Keys: intensity "6", "7", "7.5" (7 degrees, 0.15 g), "8", "8.5" (8 degrees, 0.30 g), "9".
ALPHA_MAX: dict[str, dict[str, float]] = {
    "frequent": {"6": 0.04, "7": 0.08, "7.5": 0.12, "8": 0.16, "8.5": 0.24, "9": 0.32},
    "basic": {"6": 0.12, "7": 0.23, "7.5": 0.34, "8": 0.45, "8.5": 0.68, "9": 0.90},
    "rare": {"6": 0.28, "7": 0.50, "7.5": 0.72, "8": 0.90, "8.5": 1.20, "9": 1.40},
}

#: Table 5.1.4-2: characteristic period T_g (s) by design group and site class.
TG: dict[int, dict[str, float]] = {
    1: {"I0": 0.20, "I1": 0.25, "II": 0.35, "III": 0.45, "IV": 0.65},
    2: {"I0": 0.25, "I1": 0.30, "II": 0.40, "III": 0.55, "IV": 0.75},
    3: {"I0": 0.30, "I1": 0.35, "II": 0.45, "III": 0.65, "IV": 0.90},
}


def gb50011_parameters(
    intensity: str | float = 8,
    level: str = "frequent",
    site_class: str = "II",
    group: int = 1,
    damping: float = 0.05,
) -> dict[str, float]:
    """α_max, T_g and the damping factors γ, η1, η2 of GB 50011-2010 (clauses 5.1.4-5.1.5)."""
    key = str(intensity).rstrip("0").rstrip(".") if isinstance(intensity, float) else str(intensity)
    if level not in ALPHA_MAX:
        raise ValueError(f"level must be one of {list(ALPHA_MAX)}; got {level!r}")
    if key not in ALPHA_MAX[level]:
        raise ValueError(
            f"intensity must be one of {list(ALPHA_MAX[level])} ('7.5' = 7 degrees at "
            f"0.15 g, '8.5' = 8 degrees at 0.30 g); got {intensity!r}"
        )
    if group not in TG:
        raise ValueError(f"design group must be 1, 2 or 3; got {group!r}")
    if site_class not in TG[group]:
        raise ValueError(f"site_class must be one of {list(TG[group])}; got {site_class!r}")
    if not 0 < damping < 1:
        raise ValueError(f"damping ratio must lie in (0, 1); got {damping}")
    tg = TG[group][site_class] + (0.05 if level == "rare" else 0.0)
    gamma = 0.9 + (0.05 - damping) / (0.3 + 6 * damping)
    eta1 = max(0.0, 0.02 + (0.05 - damping) / (4 + 32 * damping))
    eta2 = max(0.55, 1 + (0.05 - damping) / (0.08 + 1.6 * damping))
    return {
        "alpha_max": ALPHA_MAX[level][key],
        "tg": tg,
        "gamma": gamma,
        "eta1": eta1,
        "eta2": eta2,
    }


def gb50011_spectrum(
    periods: Any,
    intensity: str | float = 8,
    level: str = "frequent",
    site_class: str = "II",
    group: int = 1,
    damping: float = 0.05,
) -> np.ndarray:
    """Seismic influence coefficient α(T) of GB 50011-2010, i.e. spectral acceleration in g.

    Parameters
    ----------
    periods : array_like
        Periods 0 <= T <= 6 s.
    intensity : {6, 7, "7.5", 8, "8.5", 9}
        Fortification intensity ("7.5": 7 degrees, 0.15 g; "8.5": 8 degrees, 0.30 g).
    level : {"frequent", "basic", "rare"}
        Frequent (多遇), basic/fortification (设防) or rare (罕遇) earthquake;
        for rare earthquakes T_g is increased by 0.05 s.
    site_class : {"I0", "I1", "II", "III", "IV"}
    group : {1, 2, 3}
        Design earthquake group.
    damping : float
        Damping ratio (0.05 for the standard curve).
    """
    T = np.atleast_1d(np.asarray(periods, dtype=float))
    if np.any(T < 0) or np.any(T > 6.0):
        raise ValueError("GB 50011-2010 defines the curve for 0 <= T <= 6 s")
    p = gb50011_parameters(intensity, level, site_class, group, damping)
    am, tg, gam, e1, e2 = p["alpha_max"], p["tg"], p["gamma"], p["eta1"], p["eta2"]
    alpha = np.empty_like(T)
    rise = T < 0.1
    plateau = (T >= 0.1) & (T <= tg)
    curve = (T > tg) & (T <= 5 * tg)
    line = T > 5 * tg
    alpha[rise] = (0.45 + 10 * (e2 - 0.45) * T[rise]) * am
    alpha[plateau] = e2 * am
    alpha[curve] = (tg / T[curve]) ** gam * e2 * am
    alpha[line] = (e2 * 0.2**gam - e1 * (T[line] - 5 * tg)) * am
    return alpha
