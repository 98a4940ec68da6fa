"""Designed identification inputs, in the manner of MATLAB's ``idinput``.

Earthquake records are poor identification signals: their energy sits in a
narrow band and one half of a record rarely excites what the other needs
(seed Section 3.1, "Experimental design"). These generators make signals with
a chosen band and amplitude, one column per input channel, seeded:

* :func:`multisine` — a sum of sines on the FFT grid of the record, Schroeder
  phases (low crest factor) or random phases; with several channels the
  frequency grid is interleaved so that the channels share no frequency and
  the regressor stays well-conditioned;
* :func:`prbs` — a maximum-length pseudo-random binary sequence held over a
  clock period that sets its band;
* :func:`band_limited_noise` — Gaussian noise with an exact (FFT-mask) pass band.

Amplitudes are the peak value of each channel (m/s² when the signal is a
reference acceleration).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

__all__ = ["band_limited_noise", "multisine", "prbs"]

# taps of maximum-length LFSRs (Fibonacci form), order -> feedback bit positions (1-based)
_LFSR_TAPS = {
    3: (3, 2), 4: (4, 3), 5: (5, 3), 6: (6, 5), 7: (7, 6), 8: (8, 6, 5, 4), 9: (9, 5),
    10: (10, 7), 11: (11, 9), 12: (12, 6, 4, 1), 13: (13, 4, 3, 1), 14: (14, 5, 3, 1),
    15: (15, 14), 16: (16, 15, 13, 4), 17: (17, 14), 18: (18, 11), 19: (19, 6, 2, 1), 20: (20, 17),
}  # fmt: skip


def _check(
    n: Any, dt: Any, band: Any, channels: Any
) -> tuple[int, float, tuple[float, float], int]:
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 8:
        raise ValueError(f"n must be an integer number of samples >= 8; got {n!r}")
    if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not dt > 0:
        raise ValueError(f"dt must be a positive sample interval (s); got {dt!r}")
    nyq = 0.5 / dt
    try:
        lo, hi = (float(b) for b in band)
    except (TypeError, ValueError):
        raise TypeError(f"band must be a pair (f_low, f_high) in Hz; got {band!r}") from None
    if not 0 <= lo < hi <= nyq:
        raise ValueError(
            f"band must satisfy 0 <= f_low < f_high <= Nyquist ({nyq:g} Hz); got {band}"
        )
    if isinstance(channels, bool) or not isinstance(channels, (int, np.integer)) or channels < 1:
        raise ValueError(f"channels must be a positive integer; got {channels!r}")
    return int(n), float(dt), (lo, hi), int(channels)


def _peak(x: np.ndarray, amplitude: float) -> np.ndarray:
    if not amplitude > 0:
        raise ValueError(f"amplitude must be positive; got {amplitude}")
    return x * (amplitude / np.max(np.abs(x), axis=0))


def multisine(
    n: int,
    dt: float,
    band: tuple[float, float] = (0.2, 20.0),
    *,
    amplitude: float = 1.0,
    channels: int = 2,
    phases: str = "schroeder",
    seed: int = 0,
) -> np.ndarray:
    """Multisine of all FFT-grid frequencies ``k / (n dt)`` inside ``band``.

    Returns an (n, channels) array, each column scaled to peak ``amplitude``.
    The signal is periodic in n samples, so a record of whole periods has no
    leakage.
    """
    n, dt, (lo, hi), channels = _check(n, dt, band, channels)
    if phases not in ("schroeder", "random"):
        raise ValueError(f"phases must be 'schroeder' or 'random'; got {phases!r}")
    k = np.arange(1, n // 2)
    f = k / (n * dt)
    bins = k[(f >= lo) & (f <= hi)]
    if bins.size < channels:
        raise ValueError(
            f"band {band} Hz holds {bins.size} frequency lines for {channels} channels; "
            "widen the band or lengthen the record"
        )
    rng = np.random.default_rng(seed)
    t = np.arange(n)
    out = np.zeros((n, channels))
    for ch in range(channels):
        kk = bins[ch::channels]
        m = kk.size
        if phases == "schroeder":
            ph = -np.pi * np.arange(1, m + 1) * np.arange(m) / m
        else:
            ph = rng.uniform(0, 2 * np.pi, m)
        out[:, ch] = np.cos(2 * np.pi * np.outer(t, kk) / n + ph).sum(axis=1)
    return _peak(out, amplitude)


def prbs(
    n: int,
    dt: float,
    band: tuple[float, float] = (0.0, 20.0),
    *,
    amplitude: float = 1.0,
    channels: int = 2,
    order: int | None = None,
    seed: int = 0,
) -> np.ndarray:
    """Maximum-length pseudo-random binary sequence, values ± ``amplitude``.

    The sequence holds each bit for ``round(1 / (2 f_high dt))`` samples (the
    MATLAB ``idinput`` clock period for band ``[0, B]``), which puts most of
    its power below ``f_high``. ``order`` (3-20) sets the register length;
    default: the smallest whose period covers the record. Channels are
    shifted copies half a period apart, so they are uncorrelated. ``band[0]``
    must be 0: a PRBS has power down to DC.
    """
    n, dt, (lo, hi), channels = _check(n, dt, band, channels)
    if lo != 0:
        raise ValueError("prbs: the band of a PRBS starts at 0 Hz; use band=(0, f_high)")
    hold = max(1, round(1.0 / (2 * hi * dt)))
    bits_needed = math.ceil(n / hold)
    if order is None:
        order = next((m for m in sorted(_LFSR_TAPS) if 2**m - 1 >= bits_needed), max(_LFSR_TAPS))
    if order not in _LFSR_TAPS:
        raise ValueError(f"order must be one of {sorted(_LFSR_TAPS)}; got {order!r}")
    period = 2**order - 1
    rng = np.random.default_rng(seed)
    state = [int(b) for b in rng.integers(0, 2, order)]
    if not any(state):
        state[0] = 1
    taps = _LFSR_TAPS[order]
    seq = np.empty(period)
    for i in range(period):
        seq[i] = 1.0 if state[-1] else -1.0
        fb = 0
        for tap in taps:
            fb ^= state[tap - 1]
        state = [fb, *state[:-1]]
    out = np.empty((n, channels))
    for ch in range(channels):
        shifted = np.roll(seq, -(ch * period) // max(channels, 1))
        bits = np.resize(shifted, bits_needed)
        out[:, ch] = np.repeat(bits, hold)[:n]
    return out * amplitude


def band_limited_noise(
    n: int,
    dt: float,
    band: tuple[float, float] = (0.2, 20.0),
    *,
    amplitude: float = 1.0,
    channels: int = 2,
    seed: int = 0,
) -> np.ndarray:
    """Independent Gaussian noise per channel, band-limited by an FFT mask, peak ``amplitude``."""
    n, dt, (lo, hi), channels = _check(n, dt, band, channels)
    rng = np.random.default_rng(seed)
    spec = np.fft.rfft(rng.standard_normal((n, channels)), axis=0)
    f = np.fft.rfftfreq(n, dt)
    spec[(f < lo) | (f > hi)] = 0.0
    if not np.any(spec):
        raise ValueError(f"band {band} Hz holds no frequency line of a {n}-sample record")
    return _peak(np.fft.irfft(spec, n, axis=0), amplitude)
