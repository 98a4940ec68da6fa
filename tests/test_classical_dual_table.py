"""The classical estimators on the dual table: the 2x2 plant recovered, and noise handled.

Data as in the paper study (``plants/configs/paper.toml``): the designed
identification input (band-limited noise, 20 s, 0.5 g peak, 0.1-15 Hz,
amplitude levels 1-100 %) for training, and the test halves of the four waves
(table 2 driven by table 1's reference delayed by 0.05 s) for testing.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from estimators import ARX, N4SID, OE
from sysid import metrics, registry
from sysid.experiments import DatasetConfig, identification_experiment, wave_datasets

IDENT = {"duration": 20.0, "amplitude": 0.5, "band": (0.1, 15.0), "levels": (0.01, 1.0)}


@pytest.fixture(scope="module")
def plant():
    return registry.create_plant("linear")


@pytest.fixture(scope="module")
def clean(plant):
    return wave_datasets(plant, DatasetConfig())


@pytest.fixture(scope="module")
def noisy(plant):
    return wave_datasets(plant, DatasetConfig(snr_db=40.0))


def test_n4sid_recovers_the_linear_table_from_a_designed_input(plant, clean):
    train = identification_experiment(plant, "noise", **IDENT)
    model = N4SID().fit(train)
    assert model.order_ == 18  # the sampled plant's states, at the singular-value gap
    for wave, (_, test) in clean.items():
        scores = model.score(test)["rmse_db"]
        assert (scores < -60.0).all(), (wave, scores.tolist())
    freqs = np.linspace(0.1, 15.0, 300)
    G_true = plant.true_frequency_response(freqs, train.dt)
    G = model.frequency_response(freqs)
    for i in range(2):
        for j in range(2):
            err = np.linalg.norm(G[:, i, j] - G_true[:, i, j]) / np.linalg.norm(G_true[:, i, j])
            assert 20 * np.log10(err) < -40.0, (i, j, 20 * np.log10(err))


def _clean_simulation_error(model, noisy, clean) -> float:
    """Mean over waves and tables of the simulation error against the noise-free outputs (dB)."""
    out = []
    for wave, (_, test) in noisy.items():
        k0 = model.n_initial_
        sim = model.predict(test)[k0:]
        out.append(np.mean(metrics.rmse_db(clean[wave][1].y[k0:], sim)))
    return float(np.mean(out))


@pytest.mark.parametrize("protocol", ["identification", "seed"])
def test_output_error_and_subspace_beat_arx_under_sensor_noise(plant, clean, noisy, protocol):
    """40 dB SNR: OE(5, 5) and N4SID with ARX(5, 5)'s ten states simulate >= 6 dB better."""
    if protocol == "seed":
        train = noisy["elcentro"][0]
    else:
        train = identification_experiment(plant, "noise", snr_db=40.0, **IDENT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the seed protocol's inputs are delayed copies (said)
        arx = _clean_simulation_error(ARX(5, 5, 1).fit(train), noisy, clean)
        oe = _clean_simulation_error(OE(5, 5, 1).fit(train), noisy, clean)
        n4 = _clean_simulation_error(N4SID(order=10).fit(train), noisy, clean)
    assert oe <= arx - 6.0, (oe, arx)
    assert n4 <= arx - 6.0, (n4, arx)
