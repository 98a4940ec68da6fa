"""The toolkit's default settings, in one place.

Every default that more than one module needs is defined here and imported
from here: the sample interval, the record length, the train/test split, the
delay between the inputs of the ``delayed`` relation and the band limits of
the drive signals. Every dataset records the settings it was made with (why
the paper study uses these, :mod:`plants.paper` says).
"""

from __future__ import annotations

__all__ = [
    "DELAY_S",
    "DT",
    "DURATION_S",
    "HIGHPASS_HZ",
    "IDENTIFICATION_BAND_HZ",
    "LOWPASS_HZ",
    "LOWPASS_MAX_HZ",
    "MIN_SAMPLES",
    "SPLIT",
]

#: Sample interval, s (100 Hz).
DT: float = 0.01
#: Length of one wave's record, s (4000 samples at :data:`DT`).
DURATION_S: float = 40.0
#: Train/test split: the first half trains, the second half tests (seed Section 4).
SPLIT: float = 0.5
#: Delay between successive inputs in the ``delayed`` relation, s (5 samples): an assumption.
DELAY_S: float = 0.05
#: High-pass corner of the drive signals, Hz (keeps the tables within their stroke).
HIGHPASS_HZ: float = 0.1
#: Low-pass corner of the drive signals: ``"auto"`` is min(:data:`LOWPASS_MAX_HZ`, 0.4/dt).
LOWPASS_HZ: str = "auto"
#: Top of the band the tables are tuned to reproduce, Hz.
LOWPASS_MAX_HZ: float = 15.0
#: Pass band of a designed identification input, Hz.
IDENTIFICATION_BAND_HZ: tuple[float, float] = (0.1, 15.0)
#: The fewest samples a record (a wave dataset, a designed input) may hold: the band filters of
#: the drive signals (4th-order Butterworth, run forwards and backwards) pad 15 samples at each
#: end and need more than that, and the spectral estimate of the training data
#: (:func:`sysid.frequency.frequency_response_estimate`) takes four segments of four.
MIN_SAMPLES: int = 16

#: Excitation modes of the wave datasets (:mod:`sysid.experiments`).
MODES = ("delayed", "same", "components")
#: Kinds of designed identification input (:func:`sysid.experiments.identification_experiment`).
INPUTS = ("noise", "multisine", "prbs")
