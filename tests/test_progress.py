"""Progress a user can read: the study's bar names the run, the LSTM's bar its losses."""

from __future__ import annotations

import pytest

from sysid.study import load_config, run_study


def test_the_study_bar_names_the_run_being_fitted(mini_study, capsys):
    path = mini_study("bar")
    run_study(load_config(path), path.with_suffix(".sqlite"), progress=True, collect=False)
    err = capsys.readouterr().err
    assert "fitting arx on linear/seed, delayed, clean, seed 0" in err


def test_the_lstm_bar_shows_no_val_without_a_validation_split(capsys):
    pytest.importorskip("torch")
    import numpy as np

    from estimators.lstm import LSTM
    from sysid.data import IOData

    rng = np.random.default_rng(0)
    data = IOData(u=rng.standard_normal((300, 2)), y=rng.standard_normal((300, 2)), dt=0.01)
    LSTM(epochs=2, window=50, stride=25, hidden_size=4, verbose=True).fit(data)
    err = capsys.readouterr().err
    assert "train=" in err and "val=" not in err
