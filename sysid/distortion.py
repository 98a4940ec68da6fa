"""How nonlinear a plant is: its best linear approximation and its nonlinear distortion.

The field's measurement (Pintelon & Schoukens, *System Identification: A
Frequency Domain Approach*, 2nd ed., 2012, ch. 3-4, the "robust method";
Dobrowiecki et al. 2006 for several inputs): drive the plant with ``M``
**random-phase multisines** — the same flat amplitude spectrum over the
excited band, new random phases in every realisation — each repeated over
``P`` periods after the transient ones (discarded). With ``nu`` inputs
every realisation is ``nu`` experiments whose input spectra form an
invertible matrix at every line (here: independent phases per input, the
phases of the inputs turned by the DFT matrix in turn, :func:`_pattern`:
the signs of the second input flipped, for two). Per excited
line k and output:

* the period-to-period variation of the output spectrum is the **noise**
  (it is not periodic): its variance per period, ``σ²_n(k)``;
* a realisation's frequency response ``G_m(k) = Y_m(k) U_m(k)⁻¹`` (periods
  averaged) differs from the mean over realisations — the **best linear
  approximation** ``G_BLA`` — by the noise and by the **nonlinear
  distortion**, which is periodic (it does not average out over periods) but
  changes with the phases (it averages out over realisations);
* the distortion's power at the output is what remains of
  ``Y_m(k) - G_BLA(k) U_m(k)`` over the realisations once the noise of the
  averaged spectrum is taken off, with the factor ``M / (M - 1)`` for the
  BLA estimated from the same realisations.

:func:`nonlinear_distortion` returns each line's output, noise and
distortion power (:class:`NonlinearDistortion`); :meth:`NonlinearDistortion.levels`
sums them over bands and states them in dB relative to the output power
there. A linear plant without noise has no distortion: its level is at the
floor of round-off (:data:`FLOOR_DB`), printed as such, never ranked.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from sysid.metrics import EXACT_DB
from sysid.plant import Plant

__all__ = [
    "BAND_HZ",
    "FLOOR_DB",
    "PERIOD",
    "PERIODS",
    "REALISATIONS",
    "TRANSIENT",
    "MultisineRecord",
    "NonlinearDistortion",
    "estimate_distortion",
    "multisine_periods",
    "nonlinear_distortion",
    "record_multisines",
]

#: Levels at or below this (dB relative to the output) are round-off: a linear plant's distortion
#: (the toolkit's floor of "exact", :data:`sysid.metrics.EXACT_DB`).
FLOOR_DB = EXACT_DB
#: The default measurement: the excited band (Hz), samples per period, realisations, periods kept
#: and settling periods discarded (:func:`record_multisines`).
BAND_HZ = (0.5, 15.0)
PERIOD = 1024
REALISATIONS = 4
PERIODS = 2
TRANSIENT = 2


def _db(part: float, whole: float) -> float:
    """``10 log10(part / whole)``, at least :data:`FLOOR_DB` (round-off is not a level)."""
    if whole <= 0 or part <= 0:
        return FLOOR_DB
    return max(10 * math.log10(part / whole), FLOOR_DB)


@dataclass(frozen=True)
class NonlinearDistortion:
    """A plant's best linear approximation and its output's noise and nonlinear distortion.

    Attributes
    ----------
    freqs_hz : ndarray (K,)
        The excited lines.
    bla : ndarray (K, ny, nu)
        The best linear approximation at those lines.
    output_power, noise_power, distortion_power : ndarray (K, ny)
        Per line and output: the output's power (|Y|², averaged over the
        realisations and experiments), the noise's power in one period
        (σ²_n) and the nonlinear distortion's (σ²_s), in the units of y squared
        (a line's distortion estimate may be negative where it is below the
        noise: only sums over a band are stated, :meth:`level_db`).
    output_names : tuple of str
    realisations, periods : int
        M random-phase realisations, P periods of each after the transient one.
    rms : tuple of float
        Each input's RMS (the units of u).
    """

    freqs_hz: np.ndarray
    bla: np.ndarray
    output_power: np.ndarray
    noise_power: np.ndarray
    distortion_power: np.ndarray
    output_names: tuple[str, ...]
    realisations: int
    periods: int
    rms: tuple[float, ...]

    def level_db(self, output: int, band: tuple[float, float] | None = None) -> tuple[float, float]:
        """``(distortion dB, noise dB)`` of one output over ``band`` (None: every excited line),
        relative to the output's power there, at least :data:`FLOOR_DB`."""
        sel = np.ones(len(self.freqs_hz), bool) if band is None else (
            (self.freqs_hz >= band[0]) & (self.freqs_hz < band[1])
        )  # fmt: skip
        if not sel.any():
            raise ValueError(f"no excited line lies in the band {band} Hz")
        out = float(self.output_power[sel, output].sum())
        return (
            _db(float(self.distortion_power[sel, output].sum()), out),
            _db(float(self.noise_power[sel, output].sum()), out),
        )

    def levels(self, bands: Sequence[tuple[float, float]] | None = None) -> pd.DataFrame:
        """Per output and band: the distortion's and the noise's share of the output, dB.

        ``bands`` default to the whole excited band. Columns: ``output``,
        ``band`` ("low-high Hz"), ``distortion dB``, ``noise dB``.
        """
        if bands is None:
            bands = [(float(self.freqs_hz[0]), float(self.freqs_hz[-1]) + 1e-9)]
        rows = []
        for i, name in enumerate(self.output_names):
            for lo, hi in bands:
                d, n = self.level_db(i, (lo, hi))
                rows.append(
                    {"output": name, "band": f"{lo:g}-{hi:.3g} Hz", "distortion dB": d,
                     "noise dB": n}
                )  # fmt: skip
        return pd.DataFrame(rows)


def _pattern(nu: int) -> np.ndarray:
    """(nu experiments, nu inputs): the DFT matrix ``exp(2πi e j / nu)``, orthogonal for any
    number of inputs (Dobrowiecki et al. 2006); ±1 (a Hadamard pattern) for two."""
    e = np.arange(nu)
    return np.exp(2j * np.pi * np.outer(e, e) / nu)


def multisine_periods(
    n_inputs: int, period: int, dt: float, band: tuple[float, float], rms: Sequence[float],
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """One realisation: ``(excited line indices, one period of each experiment's inputs)``.

    Returns the lines ``k`` (frequency ``k / (period dt)``) and an array
    (n_inputs experiments, period, n_inputs): independent random phases per
    input, a flat amplitude over the band, each input scaled to its ``rms``;
    experiment ``e`` turns the phase of input ``j`` at every line by
    :func:`_pattern` ``[e, j]`` (its sign, for two inputs).
    """
    freqs = np.fft.rfftfreq(period, dt)
    lines = np.flatnonzero((freqs >= band[0]) & (freqs <= band[1]))
    if not len(lines):
        raise ValueError(f"a period of {period} samples at dt = {dt:g} s has no line in {band} Hz")
    pattern = _pattern(n_inputs)
    out = np.empty((n_inputs, period, n_inputs))
    for j in range(n_inputs):
        spec = np.zeros(len(freqs), complex)
        spec[lines] = np.exp(2j * np.pi * rng.random(len(lines)))
        scale = float(rms[j]) / float(np.sqrt(np.mean(np.fft.irfft(spec, n=period) ** 2)))
        for e in range(n_inputs):
            out[e, :, j] = np.fft.irfft(spec * pattern[e, j], n=period) * scale
    return lines, out


@dataclass(frozen=True)
class MultisineRecord:
    """What a plant did under random-phase multisines (:func:`record_multisines`).

    Attributes
    ----------
    lines : ndarray (K,)
        The excited lines' indices (frequency ``k / (period dt)``).
    U : ndarray (M, K, nu, nu)
        Per realisation and line: the input spectra, one column per experiment.
    Y : ndarray (M, P, period, ny, nu)
        Per realisation and kept period: each experiment's output samples.
    dt : float
    output_names : tuple of str
    rms : tuple of float
    """

    lines: np.ndarray
    U: np.ndarray
    Y: np.ndarray
    dt: float
    output_names: tuple[str, ...]
    rms: tuple[float, ...]


def record_multisines(
    plant: Plant,
    dt: float,
    rms: float | Sequence[float],
    *,
    band: tuple[float, float] = BAND_HZ,
    period: int = PERIOD,
    realisations: int = REALISATIONS,
    periods: int = PERIODS,
    transient: int = TRANSIENT,
    seed: int = 0,
) -> MultisineRecord:
    """Drive ``plant`` (from rest) with ``realisations`` random-phase multisines of ``periods``
    periods each after ``transient`` periods, ``nu`` experiments per realisation.

    Parameters
    ----------
    plant : Plant
        Simulated for every experiment (:meth:`~sysid.plant.Plant.simulate`).
    dt : float
        Sample interval, s.
    rms : float or sequence of float
        Each input's RMS (the units of the plant's inputs): the amplitude at
        which the distortion is measured (nonlinearity depends on it).
    band : (float, float)
        The excited band, Hz.
    period : int
        Samples per period (lines every ``1 / (period dt)`` Hz).
    realisations : int
        M >= 2 random-phase realisations (the distortion's variance over them).
    periods : int
        P >= 2 periods kept per experiment.
    transient : int
        Periods simulated first and discarded, for the plant to settle.
    seed : int
        Seed of the phases.
    """
    if realisations < 2 or periods < 2:
        raise ValueError(
            f"the distortion needs at least 2 realisations and 2 periods; got "
            f"realisations = {realisations}, periods = {periods}"
        )
    nu = len(plant.input_names)
    levels = [float(r) for r in np.broadcast_to(np.asarray(rms, dtype=float), (nu,))] if (
        np.ndim(rms) == 0 or np.size(rms) == nu
    ) else []  # fmt: skip
    if len(levels) != nu or not all(math.isfinite(r) and r > 0 for r in levels):
        raise ValueError(f"rms must be {nu} positive finite numbers (one per input); got {rms!r}")
    rng = np.random.default_rng(seed)
    Us, Ys = [], []
    lines = np.zeros(0, int)
    for _ in range(realisations):
        lines, experiments = multisine_periods(nu, period, dt, band, levels, rng)
        Us.append(np.stack([np.fft.rfft(u, axis=0)[lines] for u in experiments], axis=-1))
        outs = [
            plant.simulate(np.tile(u, (periods + transient, 1)), dt).y[transient * period :]
            for u in experiments
        ]
        Ys.append(np.stack([y.reshape(periods, period, -1) for y in outs], axis=-1))
    names = tuple(plant.output_names) or tuple(f"y{i + 1}" for i in range(Ys[0].shape[-2]))
    return MultisineRecord(lines, np.array(Us), np.array(Ys), dt, names, tuple(levels))


def estimate_distortion(
    record: MultisineRecord, snr_db: float | None = None, seed: int = 0
) -> NonlinearDistortion:
    """The best linear approximation and the noise and distortion powers of ``record``.

    ``snr_db``: white noise added to each output at this SNR first (the way
    a study adds sensor noise, seeded by ``seed``); None: the outputs as recorded.
    """
    Y = record.Y
    if snr_db is not None:
        rng = np.random.default_rng(seed)
        scale = np.sqrt(np.mean(Y**2, axis=(0, 1, 2, 4))) * 10 ** (-snr_db / 20)
        Y = Y + rng.standard_normal(Y.shape) * scale[None, None, None, :, None]
    M, P = Y.shape[0], Y.shape[1]
    spectra = np.fft.rfft(Y, axis=2)[:, :, record.lines]  # (M, P, K, ny, nu)
    mean = spectra.mean(axis=1)  # (M, K, ny, nu): periods averaged
    # one period's noise variance, per line and output (over experiments and realisations)
    noise = (np.abs(spectra - mean[:, None]) ** 2).sum(axis=1).mean(axis=(0, 3)) / (P - 1)
    G_m = mean @ np.linalg.inv(record.U)  # (M, K, ny, nu)
    G = G_m.mean(axis=0)
    resid = mean - G[None] @ record.U
    total = (np.abs(resid) ** 2).mean(axis=(0, 3))  # (K, ny)
    distortion = total * M / (M - 1) - noise / P  # unbiased, not clipped: sums are
    output = (np.abs(mean) ** 2).mean(axis=(0, 3))
    n_samples = Y.shape[2]
    return NonlinearDistortion(
        freqs_hz=np.fft.rfftfreq(n_samples, record.dt)[record.lines], bla=G,
        output_power=output, noise_power=noise, distortion_power=distortion,
        output_names=record.output_names, realisations=M, periods=P, rms=record.rms,
    )  # fmt: skip


def nonlinear_distortion(
    plant: Plant,
    dt: float,
    rms: float | Sequence[float],
    *,
    snr_db: float | None = None,
    seed: int = 0,
    **design: Any,
) -> NonlinearDistortion:
    """The best linear approximation of ``plant`` and its output noise and distortion levels.

    :func:`record_multisines` (``design``: ``band``, ``period``,
    ``realisations``, ``periods``) and :func:`estimate_distortion` in one call.
    """
    return estimate_distortion(record_multisines(plant, dt, rms, seed=seed, **design), snr_db, seed)
