"""The linear-bypass network: the best linear model, and an LSTM on its residual that must earn
its place on held-out data."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from estimators import LSTM, LinearBypassLSTM
from estimators.lstm_bypass import _ResidualLSTM
from plants import paper_datasets
from sysid import IOData


def _fit(train: IOData, **params) -> LinearBypassLSTM:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # identifiability of the travelling-wave relation
        return LinearBypassLSTM(device="cpu", **params).fit(train)


def _scores(est, waves) -> tuple[float, float]:
    """Median simulation RMSE (dB) and worst correlation over every wave's test half."""
    rmse, corr = [], []
    for _, test in waves.values():
        s = est.score_table(test)
        rmse += list(s["rmse_db"])
        corr += list(s["correlation"])
    return float(np.median(rmse)), float(np.min(corr))


def test_on_the_seed_protocol_an_exact_linear_branch_is_the_model_at_a_fraction_of_the_work():
    """Idealised plant, El Centro's training half: the linear branch reproduces the data to
    round-off, so no network is trained (at most a seventh of the plain LSTM's 20,160 steps:
    none), and the model meets the seed's target on every wave's test half."""
    waves = paper_datasets()
    est = _fit(waves["elcentro"][0])
    assert est.network_ is None and not est.network_kept_ and est.n_steps_ == 0
    assert est.n_steps_ <= LSTM().epochs * 28 / 7  # 28 steps per epoch on 2000 samples
    median, worst = _scores(est, waves)
    assert median <= -26.0 and worst >= 0.999
    test = waves["kobe"][1]
    assert np.array_equal(est.predict(test), est.linear_.predict(test))
    assert "no network trained" in est.summary()


def test_the_read_out_starts_at_zero_so_training_starts_from_the_linear_model():
    from sklearn.preprocessing import StandardScaler

    net = _ResidualLSTM(hidden_size=4, init_window=3)
    net.output_scaler_ = StandardScaler().fit(np.array([[1.0, -2.0], [3.0, 0.0], [2.0, 5.0]]))
    network = net._new_network(4, 2, 2)
    import torch

    out, _ = network(torch.randn(1, 20, 4), network.initial_state(
        torch.randn(1, 3, 2), torch.randn(1, 3, 2), 1, "cpu"))  # fmt: skip
    physical = net.output_scaler_.inverse_transform(out[0].detach().numpy().astype(float))
    assert np.allclose(physical, 0.0, atol=1e-6)


def test_bad_hyperparameters_are_refused():
    data = paper_datasets(include=["elcentro"])["elcentro"][0]
    with pytest.raises(ValueError, match="not tagged linear"):
        LinearBypassLSTM(linear="lstm").fit(data)
    with pytest.raises(ValueError, match="registered estimator name"):
        LinearBypassLSTM(linear="nope").fit(data)
    with pytest.raises(ValueError, match="margin_db must be a number >= 0"):
        LinearBypassLSTM(margin_db=-1.0).fit(data)
    with pytest.raises(ValueError, match=r"held_out must be a fraction in \(0, 0.5\]"):
        LinearBypassLSTM(held_out=0.7).fit(data)


@pytest.mark.slow
@pytest.mark.parametrize("snr_db", [None, 30.0])
def test_on_the_nonlinear_plant_it_is_never_worse_than_its_own_linear_branch(snr_db):
    """Over four draws (noise and start), on every wave's test half against the clean outputs:
    never more than 0.5 dB worse than its linear branch alone; a network kept says by how much
    it helped on the held-out part, at least the margin in each half."""
    clean = paper_datasets(plant="nonlinear")
    for seed in range(4):
        train = paper_datasets(plant="nonlinear", snr_db=snr_db, seed=seed)["elcentro"][0]
        est = _fit(train, random_state=seed)
        assert est.network_ is not None and est.n_steps_ <= LSTM().epochs * 28 / 7
        ours, _ = _scores(est, clean)
        linear, _ = _scores(est.linear_, clean)
        assert ours <= linear + 0.5, (seed, ours, linear)
        if est.network_kept_:
            assert min(est.held_out_gains_db_) >= est.margin_db
        else:
            assert ours == linear


@pytest.mark.slow
def test_a_network_that_earns_its_place_is_kept_and_helps_on_new_data():
    """A strongly nonlinear plant (a cubic term on two first-order paths): the network gains
    more than the margin on the held-out part, is kept, and lowers the error on fresh data."""
    from tests.test_distortion import _CubicPair

    plant = _CubicPair(cubic=0.5)
    rng = np.random.default_rng(0)
    train = plant.simulate(rng.standard_normal((2000, 2)), 0.01)
    test = plant.simulate(rng.standard_normal((2000, 2)), 0.01)
    est = _fit(train, linear="arx", linear_params={"na": 2, "nb": 2, "nk": 1}, patience=60)
    assert est.network_kept_ and min(est.held_out_gains_db_) >= est.margin_db
    ours = float(np.median(est.score_table(test)["rmse_db"]))
    linear = float(np.median(est.linear_.score_table(test)["rmse_db"]))
    assert ours < linear - 3.0, (ours, linear)
