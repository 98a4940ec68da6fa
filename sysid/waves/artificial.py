"""Artificial ground motions compatible with the GB 50011-2010 design spectrum.

The seed paper's fourth wave is an artificial one. :func:`artificial_wave`
makes one the classical way:

1. seeded Gaussian white noise, shaped in the frequency domain to the target
   spectrum's level, times a trapezoidal-exponential time envelope (quadratic
   rise to ``t1``, strong phase to ``t2``, exponential decay ``exp(-c (t - t2))``);
2. iterative matching: the pseudo-acceleration response spectrum is computed,
   every Fourier amplitude is multiplied by the target/actual ratio at its
   frequency (``T = 1/f``), the envelope is reapplied and the baseline
   corrected; repeated until the mean absolute deviation over 0.1-6 s falls
   below ``tolerance`` or ``iterations`` is reached.

The result records the achieved match in its metadata.
"""

from __future__ import annotations

import numpy as np

from sysid import defaults
from sysid.waves.records import G, GroundMotion
from sysid.waves.spectrum import gb50011_parameters, gb50011_spectrum, response_spectrum

__all__ = ["artificial_wave", "envelope"]

MATCH_RANGE = (0.1, 6.0)


def envelope(t: np.ndarray, t1: float, t2: float, c: float) -> np.ndarray:
    """Time envelope: ``(t/t1)²`` up to ``t1``, 1 up to ``t2``, then ``exp(-c (t - t2))``."""
    if not 0 < t1 < t2:
        raise ValueError(f"envelope needs 0 < t1 < t2; got t1 = {t1}, t2 = {t2}")
    e = np.ones_like(t)
    e[t < t1] = (t[t < t1] / t1) ** 2
    e[t > t2] = np.exp(-c * (t[t > t2] - t2))
    return e


def artificial_wave(
    duration: float = defaults.DURATION_S,
    dt: float = defaults.DT,
    *,
    intensity: str | float = 8,
    level: str = "frequent",
    site_class: str = "II",
    group: int = 1,
    damping: float = 0.05,
    seed: int = 0,
    rise: float = 0.1,
    strong: float = 0.45,
    decay: float | None = None,
    iterations: int = 30,
    tolerance: float = 0.03,
    n_periods: int = 80,
) -> GroundMotion:
    """A spectrum-compatible artificial accelerogram (see module docstring).

    Parameters
    ----------
    duration, dt : float
        Length and sample interval, s.
    intensity, level, site_class, group, damping :
        The GB 50011-2010 target spectrum (:func:`~sysid.waves.spectrum.gb50011_spectrum`).
    seed : int
        Seed of the random phases; the same seed gives the same wave.
    rise, strong : float
        End of the rise and of the strong phase as fractions of ``duration``.
    decay : float, optional
        Decay rate c of the envelope tail, 1/s (default: to 5 % at the end).
    iterations, tolerance :
        Matching stops after ``iterations`` or when the mean absolute relative
        deviation over 0.1-6 s is below ``tolerance``.
    n_periods : int
        Number of log-spaced periods at which the spectrum is matched.
    """
    n = round(duration / dt)
    if n < 64:
        raise ValueError(f"artificial_wave: duration / dt = {n} samples is too short")
    if not 0 < rise < strong < 1:
        raise ValueError(f"artificial_wave: need 0 < rise < strong < 1; got {rise}, {strong}")
    t = np.arange(n) * dt
    t1, t2 = rise * duration, strong * duration
    c = decay if decay is not None else -np.log(0.05) / (duration - t2)
    env = envelope(t, t1, t2, c)
    periods = np.logspace(np.log10(max(2.5 * dt, 0.02)), np.log10(MATCH_RANGE[1]), n_periods)
    target = gb50011_spectrum(periods, intensity, level, site_class, group, damping) * G
    rng = np.random.default_rng(seed)
    acc, history = _match(
        rng.standard_normal(n) * env, dt, t, env, periods, target, damping, iterations, tolerance
    )
    params = gb50011_parameters(intensity, level, site_class, group, damping)
    meta = {
        "kind": "artificial, spectrum-compatible",
        "target": "GB 50011-2010 design spectrum",
        "intensity": str(intensity), "level": level, "site_class": site_class, "group": group,
        "damping": damping, "seed": seed, "alpha_max": params["alpha_max"], "tg_s": params["tg"],
        "envelope": {"t1_s": t1, "t2_s": t2, "decay_per_s": float(c)},
        "match_mean_abs_deviation": history[-1], "iterations": len(history) - 1,
    }  # fmt: skip
    name = f"artificial-gb50011-{intensity}-{level}-{site_class}-g{group}-seed{seed}"
    return GroundMotion(name=name, dt=dt, acc=acc, meta=meta)


def _match(
    acc: np.ndarray,
    dt: float,
    t: np.ndarray,
    env: np.ndarray,
    periods: np.ndarray,
    target: np.ndarray,
    damping: float,
    iterations: int,
    tolerance: float,
) -> tuple[np.ndarray, list[float]]:
    """``acc`` matched iteratively to the ``target`` pseudo-acceleration spectrum, and the
    mean absolute relative deviation over :data:`MATCH_RANGE` before each correction and
    after the last."""
    in_range = (periods >= MATCH_RANGE[0]) & (periods <= MATCH_RANGE[1])
    freqs = np.fft.rfftfreq(acc.size, dt)
    f_match = 1.0 / periods[::-1]  # increasing frequency
    history = []
    for _ in range(iterations):
        psa = response_spectrum(acc, dt, periods, damping).psa
        ratio = target / np.maximum(psa, 1e-12)
        err = float(np.mean(np.abs(psa[in_range] / target[in_range] - 1.0)))
        history.append(err)
        if err < tolerance:
            break
        acc = _corrected(acc, ratio, freqs, f_match, env, t, dt)
    else:
        psa = response_spectrum(acc, dt, periods, damping).psa
        history.append(float(np.mean(np.abs(psa[in_range] / target[in_range] - 1.0))))
    return acc, history


def _corrected(
    a: np.ndarray,
    ratio: np.ndarray,
    freqs: np.ndarray,
    f_match: np.ndarray,
    env: np.ndarray,
    t: np.ndarray,
    dt: float,
) -> np.ndarray:
    """``a`` with every Fourier amplitude times the target/actual spectrum ratio at its
    frequency (``ratio`` per period, ``f_match`` its frequencies increasing), the envelope
    reapplied and the baseline corrected."""
    spec = np.fft.rfft(a)
    r = np.interp(freqs, f_match, ratio[::-1], left=ratio[-1], right=ratio[0])
    out = np.fft.irfft(spec * r, a.size) * env
    # baseline: remove the least-squares line of the velocity
    v = np.cumsum(out) * dt
    slope = np.polyfit(t, v, 1)[0]
    return out - slope
