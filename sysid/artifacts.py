"""Artifacts: the arrays a run hands to the results store for the report to draw.

An estimator returns them from :meth:`~sysid.estimator.Estimator.artifacts`;
a study adds its own (the predictions of every wave, the measured data, the
sample interval) and stores everything with the run. The report reads these
keys only; it never asks which estimator made them.

=====================  ===========================================================
key                    meaning
=====================  ===========================================================
``freqs``              frequency grid, Hz, shape (F,)
``G_real``, ``G_imag`` frequency response on ``freqs``, shape (F, ny, nu)
``theta_history``      parameters θ(k) (seed Eq. 16 layout), (rows, n_columns, ny)
``time_history``       time of each θ(k), s, (rows,)
``regressor_names``    the name of each θ row, (n_columns,)
``train_loss``         training loss per epoch, (epochs,)
``dt``                 sample interval of the data, s, shape ()
``sim/<wave>``         free-run simulation of a wave's test half, (N, ny)
``y/<wave>``           measured outputs of a wave's test half, (N, ny)
``t/<wave>``           time of a wave's test half, s, (N,)
``input_names``        input channel names, (nu,)
``output_names``       output channel names, (ny,)
=====================  ===========================================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = [
    "DT",
    "FREQS",
    "G_IMAG",
    "G_REAL",
    "INPUT_NAMES",
    "OUTPUT_NAMES",
    "REGRESSOR_NAMES",
    "THETA_HISTORY",
    "TIME_HISTORY",
    "TRAIN_LOSS",
    "frequency_response",
    "read_frequency_response",
    "trajectory",
]

FREQS = "freqs"
G_REAL = "G_real"
G_IMAG = "G_imag"
THETA_HISTORY = "theta_history"
TIME_HISTORY = "time_history"
REGRESSOR_NAMES = "regressor_names"
TRAIN_LOSS = "train_loss"
DT = "dt"
INPUT_NAMES = "input_names"
OUTPUT_NAMES = "output_names"

#: Largest number of θ(k) rows kept for a report (the history is thinned to it).
MAX_TRAJECTORY_ROWS = 1000


def frequency_response(freqs_hz: np.ndarray, G: np.ndarray) -> dict[str, np.ndarray]:
    """The artifacts of a frequency response ``G`` (F, ny, nu) on ``freqs_hz``."""
    G = np.asarray(G)
    freqs_hz = np.asarray(freqs_hz, dtype=float)
    if G.ndim != 3 or G.shape[0] != freqs_hz.size:
        raise ValueError(
            f"a frequency response must have shape ({freqs_hz.size}, ny, nu); got {G.shape}"
        )
    return {FREQS: freqs_hz, G_REAL: np.real(G), G_IMAG: np.imag(G)}


def read_frequency_response(
    artifacts: Mapping[str, np.ndarray],
) -> tuple[np.ndarray, np.ndarray] | None:
    """``(freqs_hz, G)`` stored with a run, or None when it has none."""
    if G_REAL not in artifacts:
        return None
    return artifacts[FREQS], artifacts[G_REAL] + 1j * artifacts[G_IMAG]


def trajectory(time: np.ndarray, theta: np.ndarray, names: Sequence[str]) -> dict[str, np.ndarray]:
    """The artifacts of a parameter trajectory θ(k), thinned to at most 1000 rows."""
    step = max(1, len(theta) // MAX_TRAJECTORY_ROWS)
    return {
        THETA_HISTORY: np.asarray(theta)[::step],
        TIME_HISTORY: np.asarray(time)[::step],
        REGRESSOR_NAMES: np.array(list(names), dtype=str),
    }
