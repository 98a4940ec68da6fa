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
``frf_freqs``          frequencies of the measured frequency response, Hz, (F,)
``frf_real``,          measured (nonparametric, :mod:`sysid.frequency`) response of
``frf_imag``           the training data, (F, ny, nu); NaN where not estimable
``frf_radius``         radius of its confidence circles, (F, ny, nu)
``frf_coherence``      multiple coherence of each output, (F, ny)
``dt``                 sample interval of the data, s, shape ()
``sim/<wave>``         free-run simulation of a wave's test half, (N, ny)
``y/<wave>``           measured outputs of a wave's test half, (N, ny)
``t/<wave>``           time of a wave's test half, s, (N,)
``input_names``        input channel names, (nu,)
``output_names``       output channel names, (ny,)
``output_units``       output channel units (empty where unknown), (ny,)
=====================  ===========================================================
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np

__all__ = [
    "DT",
    "FREQS",
    "FRF_COHERENCE",
    "FRF_FREQS",
    "FRF_IMAG",
    "FRF_RADIUS",
    "FRF_REAL",
    "G_IMAG",
    "G_REAL",
    "INPUT_NAMES",
    "ITERATIONS",
    "ITERATION_LIMIT",
    "OUTPUT_NAMES",
    "OUTPUT_UNITS",
    "REGRESSOR_NAMES",
    "THETA_HISTORY",
    "TIME_HISTORY",
    "TRAIN_CONVERGED",
    "TRAIN_GAIN_DB",
    "TRAIN_LOSS",
    "TRAIN_STEPS",
    "frequency_response",
    "measured_frequency_response",
    "read_frequency_response",
    "read_measured_frequency_response",
    "trajectory",
]

FREQS = "freqs"
G_REAL = "G_real"
G_IMAG = "G_imag"
THETA_HISTORY = "theta_history"
TIME_HISTORY = "time_history"
REGRESSOR_NAMES = "regressor_names"
TRAIN_LOSS = "train_loss"
#: Optimizer steps taken by the end of each epoch (the training budget, beside ``train_loss``).
TRAIN_STEPS = "train_steps"
#: The estimator's own convergence record, one value each: the loss lost over the last doubling of
#: the budget (dB; what doubling it again is expected to gain) and whether its rule calls that
#: converged (1) or not (0).
TRAIN_GAIN_DB = "train_gain_db"
TRAIN_CONVERGED = "train_converged"
#: An iterative fit's optimiser iterations (one per output, or one), and the limit it had.
ITERATIONS = "iterations"
ITERATION_LIMIT = "iteration_limit"
DT = "dt"
FRF_FREQS = "frf_freqs"
FRF_REAL = "frf_real"
FRF_IMAG = "frf_imag"
FRF_RADIUS = "frf_radius"
FRF_COHERENCE = "frf_coherence"
INPUT_NAMES = "input_names"
OUTPUT_NAMES = "output_names"
OUTPUT_UNITS = "output_units"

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


def measured_frequency_response(
    freqs_hz: np.ndarray, G: np.ndarray, radius: np.ndarray, coherence: np.ndarray
) -> dict[str, np.ndarray]:
    """The artifacts of a measured (nonparametric) frequency response and its confidence radii."""
    G = np.asarray(G)
    if G.ndim != 3 or G.shape[0] != np.asarray(freqs_hz).size:
        raise ValueError(f"a measured response must have shape (F, ny, nu); got {G.shape}")
    return {
        FRF_FREQS: np.asarray(freqs_hz, dtype=float),
        FRF_REAL: np.real(G),
        FRF_IMAG: np.imag(G),
        FRF_RADIUS: np.asarray(radius, dtype=float),
        FRF_COHERENCE: np.asarray(coherence, dtype=float),
    }


def read_measured_frequency_response(
    artifacts: Mapping[str, np.ndarray],
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """``(freqs_hz, G, radius)`` of the measured response stored with a run, or None."""
    if FRF_REAL not in artifacts:
        return None
    G = artifacts[FRF_REAL] + 1j * artifacts[FRF_IMAG]
    return artifacts[FRF_FREQS], G, artifacts[FRF_RADIUS]


def trajectory(time: np.ndarray, theta: np.ndarray, names: Sequence[str]) -> dict[str, np.ndarray]:
    """The artifacts of a parameter trajectory θ(k), thinned to at most 1000 rows."""
    step = max(1, len(theta) // MAX_TRAJECTORY_ROWS)
    return {
        THETA_HISTORY: np.asarray(theta)[::step],
        TIME_HISTORY: np.asarray(time)[::step],
        REGRESSOR_NAMES: np.array(list(names), dtype=str),
    }
