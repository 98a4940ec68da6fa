"""The LSTM estimator: the seed protocol's accuracy, reproducibility, persistence, errors."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from estimators import LSTM
from estimators.lstm import TrainingDivergedError
from plants import paper_datasets
from sysid import IOData, NotFittedError, metrics
from sysid.exceptions import DataFormatError
from sysid.testing import check_estimator, conformance_data

QUICK = {
    "epochs": 3,
    "hidden_size": 6,
    "window": 40,
    "stride": 10,
    "init_window": 5,
    "verbose": False,
}


@pytest.fixture(scope="module")
def datasets():
    return paper_datasets()


@pytest.fixture(scope="module")
def seed_protocol(datasets):
    """The default LSTM trained on El Centro's training split, as in the seed."""
    return LSTM(verbose=False).fit(datasets["elcentro"][0])


@pytest.mark.slow
def test_seed_protocol_accuracy_with_default_settings(seed_protocol, datasets):
    est = seed_protocol
    k0 = est.n_initial_
    for wave, (_, test) in datasets.items():
        score = est.score_table(test)
        floor = 0.999 if wave == "elcentro" else 0.99
        assert (score["correlation"] >= floor).all(), (wave, score["correlation"].tolist())
        identity = metrics.rmse_db(test.y[k0:], test.u[k0:])
        assert np.all(score["rmse_db"].to_numpy() <= identity - 10.0), (
            wave,
            score["rmse_db"].tolist(),
        )
    lstm = 4 * (15 * 2 + 15 * 15 + 2 * 15)  # one layer of 15 units, as in the seed
    assert est.n_parameters_ == lstm + (15 * 2 + 2) + (10 * 4 * 30 + 30)  # + read-out + encoder
    assert len(est.history_) == LSTM().epochs and est.history_["train_loss"].iloc[-1] < 1e-3
    assert est.n_steps_ >= 20_000  # the seed's 20,000 iterations


def test_predictions_are_reproducible():
    d = conformance_data()
    a = LSTM(**QUICK, random_state=3).fit(d).predict(d)
    b = LSTM(**QUICK, random_state=3).fit(d).predict(d)
    c = LSTM(**QUICK, random_state=4).fit(d).predict(d)
    np.testing.assert_array_equal(a, b)
    assert not np.array_equal(a, c)


def test_global_torch_state_is_left_alone():
    torch.manual_seed(123)
    expected = torch.rand(3)
    torch.manual_seed(123)
    threads = torch.get_num_threads()
    LSTM(**QUICK).fit(conformance_data())
    np.testing.assert_array_equal(torch.rand(3), expected)
    assert torch.get_num_threads() == threads


@pytest.mark.slow
def test_check_estimator_passes():
    check_estimator(LSTM(**QUICK))
    check_estimator(LSTM(**{**QUICK, "autoregressive": True}))
    check_estimator(LSTM(**{**QUICK, "init_window": 0}))


def test_scalers_come_from_the_training_data_only(datasets):
    train, _ = datasets["kobe"]
    est = LSTM(**QUICK).fit(train)
    np.testing.assert_allclose(est.input_scaler_.mean_, train.u.mean(axis=0))
    np.testing.assert_allclose(est.output_scaler_.scale_, train.y.std(axis=0))


@pytest.mark.slow
def test_autoregressive_one_step_beats_its_simulation(datasets):
    train, test = datasets["elcentro"]
    est = LSTM(epochs=30, stride=10, autoregressive=True, verbose=False).fit(train)
    assert (est.score_table(test, horizon=1)["rmse_db"] < est.score_table(test)["rmse_db"]).all()
    assert est.uses_measured_outputs and not LSTM().uses_measured_outputs


def test_validation_and_early_stopping_restore_the_best_weights():
    d = conformance_data(n=600)
    est = LSTM(
        **{**QUICK, "epochs": 40, "validation_fraction": 0.2, "patience": 3, "lr": 0.05}
    ).fit(d)
    hist = est.history_
    assert hist["val_loss"].notna().all() and len(hist) <= 40
    assert est.best_epoch_ == int(hist["val_loss"].idxmin())


def test_progress_bar_and_verbose(capsys):
    LSTM(**{**QUICK, "verbose": True}).fit(conformance_data())
    assert "LSTM" in capsys.readouterr().err
    LSTM(**QUICK).fit(conformance_data())
    assert capsys.readouterr().err == ""


def test_save_and_load_round_trip(tmp_path, datasets):
    # a quick model on the seed's training data (the full seed protocol trains for a minute)
    model = LSTM(**QUICK, random_state=1).fit(datasets["elcentro"][0])
    path = model.save(tmp_path / "model.pt")
    back = LSTM.load(path)
    test = datasets["chichi"][1]
    np.testing.assert_array_equal(back.predict(test), model.predict(test))
    assert back.get_params() == model.get_params()
    payload = torch.load(path, weights_only=True)
    assert '"package_version"' in payload["config"] and '"input_scaler"' in payload["config"]


def test_loading_other_files_fails_clearly(tmp_path):
    junk = tmp_path / "junk.pt"
    junk.write_bytes(b"not a model")
    with pytest.raises(DataFormatError, match="is not an LSTM model saved by shaketable-sysid"):
        LSTM.load(junk)
    other = tmp_path / "other.pt"
    torch.save({"config": '{"format": "something else"}', "state_dict": {}}, other)
    with pytest.raises(DataFormatError, match="holds 'something else'"):
        LSTM.load(other)
    est = LSTM(**QUICK).fit(conformance_data())
    good = est.save(tmp_path / "good.pt")
    payload = torch.load(good, weights_only=True)
    payload["config"] = payload["config"].replace('"format_version": 2', '"format_version": 99')
    torch.save(payload, tmp_path / "future.pt")
    with pytest.raises(DataFormatError, match=r"format version 99 .* reads format version 2"):
        LSTM.load(tmp_path / "future.pt")

    class Evil:
        def __reduce__(self):
            return (print, ("pwned",))

    torch.save({"config": Evil()}, tmp_path / "evil.pt")
    with pytest.raises(DataFormatError, match="is not an LSTM model"):
        LSTM.load(tmp_path / "evil.pt")
    with pytest.raises(FileNotFoundError):
        LSTM.load(tmp_path / "none.pt")


def test_diverging_loss_names_the_epoch():
    d = conformance_data()
    with pytest.raises(TrainingDivergedError, match=r"at epoch \d+ .*lower the learning rate"):
        LSTM(**{**QUICK, "lr": 1e30, "grad_clip": None, "epochs": 20}).fit(d)


def test_bad_input():
    d = conformance_data()
    with pytest.raises(NotFittedError):
        LSTM().predict(d)
    with pytest.raises(
        ValueError,
        match=r"training experiment 1 has 30 samples, fewer than init_window \+ window = 45",
    ):
        LSTM(**QUICK).fit([d, d[:30]])
    est = LSTM(**QUICK).fit(d)
    wrong = IOData(u=np.zeros((100, 3)), y=np.zeros((100, 2)), dt=d.dt)
    with pytest.raises(
        ValueError, match="3 inputs and 2 outputs but the model was fitted on 2 inputs"
    ):
        est.predict(wrong)
    with pytest.raises(ValueError, match="not more than the initial window of 5"):
        est.predict(d[:5])
    with pytest.raises(
        ValueError, match=r"lr_schedule must be one of \['cosine', 'step', 'constant'\]"
    ):
        LSTM(lr_schedule="warm").fit(d)
    with pytest.raises(ValueError, match=r"hidden_size must be an integer >= 1"):
        LSTM(hidden_size=0).fit(d)
    with pytest.raises(ValueError, match="burn_in = 50 leaves nothing"):
        LSTM(window=50, burn_in=50).fit(d)
    if not torch.cuda.is_available():
        with pytest.raises(ValueError, match="no CUDA device"):
            LSTM(device="cuda").fit(d)


def _curve(train, val=None):
    import pandas as pd

    n = len(train)
    return pd.DataFrame({
        "train_loss": train,
        "val_loss": np.full(n, np.nan) if val is None else val,
        "lr": np.full(n, 1e-3),
        "steps": 10 * np.arange(1, n + 1),
    })  # fmt: skip


def test_convergence_rule_reads_the_gain_of_the_last_doubling():
    """A loss falling as 1/t gains 3 dB from every doubling: not converged, by 3.01 dB; one that
    has flattened gains nothing: converged; an early stop on validation has converged by its own
    rule; fewer than four epochs allow no judgement."""
    from estimators.lstm import training_convergence

    t = np.arange(1.0, 401.0)
    power = training_convergence(_curve(1.0 / t), 400)
    assert not power.converged and 2.5 < power.gain_db < 3.5 and power.steps == 4000
    assert "not converged" in power.summary() and "3." in power.summary()
    flat = training_convergence(_curve(1e-3 * (1 + 100 * np.exp(-t / 10))), 400)
    assert flat.converged and flat.gain_db < 0.01
    plateau = training_convergence(_curve(1.0 - 1e-4 * t), 400)  # barely moved from the start
    assert not plateau.converged and plateau.gain_db < 1.0 and "fell only" in plateau.summary()
    val = 1.0 / t[:50]
    early = training_convergence(_curve(val, val), 400)  # stopped at 50 of 400 epochs
    assert early.converged and early.stopped_early and early.curve == "validation"
    assert not training_convergence(_curve(1.0 / t[:3]), 3).converged


def test_a_short_budget_warns_that_the_fit_has_not_converged():
    from sysid.exceptions import ConvergenceWarning

    rng = np.random.default_rng(0)
    u = rng.standard_normal((400, 2))
    y = np.column_stack([np.convolve(u[:, 0], [0.5, 0.3], "same"), u[:, 1]])
    data = IOData(u=u, y=y, dt=0.01)
    with pytest.warns(ConvergenceWarning, match="not converged"):
        est = LSTM(epochs=8, window=50, stride=25, hidden_size=4, verbose=False).fit(data)
    assert not est.converged_ and est.n_steps_ == est.history_["steps"].iloc[-1] > 0
    record = est.convergence_
    assert record.gain_db > 1.0 or record.total_db < 3.0
    arrays = est.artifacts()
    assert arrays["train_steps"][-1] == est.n_steps_
    assert arrays["train_gain_db"][0] == pytest.approx(record.gain_db)
    assert arrays["train_converged"][0] == 0
