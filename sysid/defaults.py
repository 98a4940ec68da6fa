"""The toolkit's default settings, in one place.

Every default that more than one module needs is defined here and imported
from here: the sample interval, the record length, the train/test split, the
wave-passage delay and the band limits of the drive signals. The seed's own
sampling statements contradict each other (dt = 0.02 s and 40 s of
simulation, yet 4000 points per run split 2000 + 2000); 40 s at 0.01 s gives
the 4000 points, so those are the defaults, and every dataset records the
settings it was made with.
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
    "SPLIT",
]

#: Sample interval, s (100 Hz).
DT: float = 0.01
#: Length of one wave's record, s (4000 samples at :data:`DT`).
DURATION_S: float = 40.0
#: Train/test split: the first half trains, the second half tests (seed Section 4).
SPLIT: float = 0.5
#: Wave-passage delay of table 2 in the ``delayed`` excitation mode, s (5 samples).
DELAY_S: float = 0.05
#: High-pass corner of the drive signals, Hz (keeps the tables within their stroke).
HIGHPASS_HZ: float = 0.1
#: Low-pass corner of the drive signals: ``"auto"`` is min(:data:`LOWPASS_MAX_HZ`, 0.4/dt).
LOWPASS_HZ: str = "auto"
#: Top of the band the tables are tuned to reproduce, Hz.
LOWPASS_MAX_HZ: float = 15.0
#: Pass band of a designed identification input, Hz.
IDENTIFICATION_BAND_HZ: tuple[float, float] = (0.1, 15.0)

#: Excitation modes of the wave datasets (:mod:`sysid.experiments`).
MODES = ("delayed", "same", "components")
#: Kinds of designed identification input (:func:`sysid.experiments.identification_experiment`).
INPUTS = ("noise", "multisine", "prbs")
