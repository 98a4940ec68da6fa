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

from estimators import ARMAX, ARX, BJ, N4SID, OE, SSEST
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
        scores = model.score_table(test)["rmse_db"]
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


@pytest.mark.parametrize(
    ("protocol", "seed"), [("identification", 0), ("identification", 1), ("identification", 2),
                           ("seed", 0)]
)  # fmt: skip
def test_output_error_and_subspace_beat_arx_under_sensor_noise(plant, clean, noisy, protocol, seed):
    """40 dB SNR: OE(5, 5) and N4SID with its own order simulate >= 6 dB better than ARX(5, 5).

    On three draws of the designed input, and on the seed protocol's El Centro.
    N4SID with ARX(5, 5)'s ten states (of the plant's 18) does not, on most
    draws of the designed input (-13 to -25 dB against ARX's -15 to -19 over
    seeds 0-5): a reduced order is a choice, not a fact.
    """
    if protocol == "seed":
        train = noisy["elcentro"][0]
    else:
        train = identification_experiment(plant, "noise", snr_db=40.0, seed=seed, **IDENT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the seed protocol's inputs are delayed copies (said)
        arx = _clean_simulation_error(ARX(5, 5, 1).fit(train), noisy, clean)
        oe = _clean_simulation_error(OE(5, 5, 1).fit(train), noisy, clean)
        n4 = _clean_simulation_error(N4SID().fit(train), noisy, clean)
    assert oe <= arx - 6.0, (oe, arx)
    assert n4 <= arx - 6.0, (n4, arx)


def _every_wave_below(model, clean, limit_db: float) -> None:
    for wave, (_, test) in clean.items():
        scores = model.score_table(test)["rmse_db"]
        assert (scores < limit_db).all(), (type(model).__name__, wave, scores.tolist())


@pytest.mark.slow
@pytest.mark.parametrize("order", [10, 11, 12])
def test_prediction_error_models_reach_the_truth_at_orders_10_to_12(plant, clean, order):
    """Noise-free designed input: OE, BJ and ARMAX simulate every wave's test half < -60 dB."""
    train = identification_experiment(plant, "noise", **IDENT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # noise-free: some parameters are not determined (said)
        models = [
            OE(nb=order, nf=order, nk=1).fit(train),
            BJ(nb=order, nc=2, nd=2, nf=order, nk=1).fit(train),
            ARMAX(na=order, nb=order, nc=order, nk=1).fit(train),
        ]
    for model in models:
        _every_wave_below(model, clean, -60.0)


@pytest.mark.slow
@pytest.mark.parametrize("order", [18, 20, 24])
def test_state_space_prediction_error_reaches_the_truth_from_the_plants_order_up(
    plant, clean, order
):
    """SSEST with as many states as the sampled plant (18) or more: every wave < -60 dB.

    The polynomial models' orders 10-12 are per output; the state-space order
    counts the states of the whole 2x2 system, and the plant has 18.
    """
    train = identification_experiment(plant, "noise", **IDENT)
    model = SSEST(order=order).fit(train)
    assert model.converged_, model.stop_reason_
    _every_wave_below(model, clean, -60.0)


@pytest.mark.slow
@pytest.mark.parametrize("snr_db", [40.0, 30.0])
def test_subspace_and_state_space_models_with_their_own_orders_beat_arx_under_noise(
    plant, clean, snr_db
):
    """N4SID() and SSEST() choose their own orders and simulate >= 6 dB better than ARX(5, 5)."""
    train = identification_experiment(plant, "noise", snr_db=snr_db, **IDENT)
    noisy_tests = wave_datasets(plant, DatasetConfig(snr_db=snr_db))
    arx = _clean_simulation_error(ARX(5, 5, 1).fit(train), noisy_tests, clean)
    n4 = N4SID().fit(train)
    ss = SSEST().fit(train)
    gap = N4SID(order_selection="gap").fit(train)
    for model in (n4, ss):
        error = _clean_simulation_error(model, noisy_tests, clean)
        assert error <= arx - 6.0, (type(model).__name__, model.order_, error, arx)
    # the singular values alone (their largest gap) choose too low an order under noise
    assert gap.order_ < n4.order_
    assert _clean_simulation_error(gap, noisy_tests, clean) > _clean_simulation_error(
        n4, noisy_tests, clean
    )


@pytest.mark.slow
def test_the_subspace_weighting_is_chosen_by_evidence_on_the_nonlinear_table():
    """Order 12 on the nonlinear table: MOESP's model fits its own data to about -6 dB (worse
    than ŷ = u); the held-out loss picks the weighting that fits, and keeps the evidence."""
    nonlinear = registry.create_plant("nonlinear")
    train = identification_experiment(nonlinear, "noise", **IDENT)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the nonlinear plant: no linear model is exact (said)
        moesp = N4SID(order=12, weighting="moesp").fit(train)
        chosen = N4SID(order=12, weighting="auto").fit(train)
    assert chosen.weighting_ != "moesp"
    losses = {w: float(v[0]) for w, v in chosen.validation_losses_.items()}
    assert losses[chosen.weighting_] == min(losses.values())
    assert chosen.weighting_ in chosen.summary()
    own, theirs = (
        chosen.score_table(train)["rmse_db"].max(),
        moesp.score_table(train)["rmse_db"].max(),
    )
    assert own <= theirs - 15.0, (own, theirs)
