"""Measurement noise: white Gaussian noise on the outputs at a stated SNR, seeded one way.

Every noisy dataset of the toolkit gets its noise here — the wave datasets,
the designed identification experiments and every dataset of a study — and
nowhere else. The noise added to output channel i has the standard deviation
rms(y_i) · 10^(-snr_db/20): the signal-to-noise ratio holds per channel on the
record it is added to (a study adds it to the training part and to the test
part separately, each from its own rms, so a quiet coda is not scored at a
lower SNR than stated).

**The seeding convention.** The noise of one record is drawn from numpy's
``default_rng([seed, *stream])``, where ``seed`` is the experiment's seed and
``stream`` names the record, so that no two records of one seed share their
noise and the same settings always give the same noise:

=============================================  ==================================
record                                         ``stream``
=============================================  ==================================
a wave's whole record                          ``(wave_index, WAVE)``
a wave's training (0) or test (1) part         ``(wave_index, WAVE, part)``
a designed input                               ``(DESIGNED,)``
a drive iteration's measurement k              ``(ITERATION, k)``
=============================================  ==================================

``wave_index`` is the wave's position among the paper waves
(:data:`~sysid.waves.PAPER_WAVES`) and, for any other wave, a number made from
a digest of its name (:func:`wave_index`). A designed test input is told apart
from the training input by its own seed (the study's held-out seed), not by
its stream.
"""

from __future__ import annotations

import hashlib
import math

import numpy as np
from numpy.typing import ArrayLike

from sysid.data import IOData
from sysid.waves.paper import PAPER_WAVES

__all__ = [
    "DESIGNED",
    "ITERATION",
    "WAVE",
    "add_measurement_noise",
    "check_snr",
    "designed_stream",
    "iteration_stream",
    "noisy",
    "noisy_split",
    "wave_index",
    "wave_stream",
]

#: Stream constant of the noise of wave records.
WAVE = 7919
#: Stream constant of the noise of designed identification inputs.
DESIGNED = 104729
#: Stream constant of the noise of the measurements of a drive iteration.
ITERATION = 1299709


def wave_index(wave: str) -> int:
    """The wave's position among the paper waves; other waves a number from a digest of the name."""
    if wave in PAPER_WAVES:
        return list(PAPER_WAVES).index(wave)
    return int(hashlib.sha256(wave.encode()).hexdigest()[:7], 16)


def wave_stream(wave: str, part: int | None = None) -> tuple[int, ...]:
    """The stream of a wave's whole record (``part=None``) or of its part 0 (train) or 1 (test)."""
    base = (wave_index(wave), WAVE)
    return base if part is None else (*base, int(part))


def designed_stream() -> tuple[int, ...]:
    """The stream of a designed identification input."""
    return (DESIGNED,)


def iteration_stream(k: int) -> tuple[int, ...]:
    """The stream of the measurement of iteration ``k`` of a drive iteration."""
    return (ITERATION, int(k))


def check_snr(
    snr_db: object, name: str = "snr_db", *, none: str | None = "None (noise-free)"
) -> None:
    """Refuse an SNR that is not None or a finite number of dB, naming it as ``name``.

    NaN or an infinite SNR would make every noisy sample NaN (or the noise zero under a
    name that says there is some): it is refused where it is given, not found in ``y`` later.
    ``none`` is how the message calls the no-noise choice (None: where there is none, such
    as a command-line option that takes a number).
    """
    if snr_db is None:
        return
    if (
        isinstance(snr_db, bool)
        or not isinstance(snr_db, (int, float, np.integer, np.floating))
        or not math.isfinite(float(snr_db))
    ):
        choice = f"{none} or " if none else ""
        raise ValueError(f"{name} must be {choice}a finite number of dB; got {snr_db!r}")


def add_measurement_noise(
    y: ArrayLike, snr_db: float | None, rng: np.random.Generator
) -> np.ndarray:
    """``y`` plus white noise of std rms(y) · 10^(-snr_db/20) per output (None: unchanged)."""
    y = np.array(y)
    if snr_db is None:
        return y
    check_snr(snr_db)
    rms = np.sqrt(np.mean(y**2, axis=0))
    return np.asarray(y + rng.standard_normal(y.shape) * rms * 10 ** (-snr_db / 20))


def noisy(data: IOData, snr_db: float | None, seed: int, stream: tuple[int, ...]) -> IOData:
    """``data`` with measurement noise at ``snr_db`` on its outputs (module docstring's seeding).

    ``snr_db=None`` returns ``data`` unchanged; otherwise the metadata record the SNR.
    """
    if snr_db is None:
        return data
    rng = np.random.default_rng([seed, *stream])
    y = add_measurement_noise(data.y, snr_db, rng)
    return data.replace(y=y, meta={**data.meta, "snr_db": snr_db})


def noisy_split(
    pair: tuple[IOData, IOData], snr_db: float | None, seed: int, wave: str
) -> tuple[IOData, IOData]:
    """A clean (train, test) pair of a wave with noise at ``snr_db`` on each part's own rms.

    ``snr_db=None`` returns the pair.
    """
    if snr_db is None:
        return pair
    train, test = (noisy(d, snr_db, seed, wave_stream(wave, part)) for part, d in enumerate(pair))
    return train, test
