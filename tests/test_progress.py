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


def _tiny_lstm_study(mini_study, name):
    extra = (
        '[estimators.lstm]\ntype = "lstm"\nepochs = 3\nwindow = 40\nstride = 20\nhidden_size = 4\n'
    )
    return mini_study(name, extra=extra)


@pytest.mark.slow
@pytest.mark.parametrize("n_jobs", [1, 2])
def test_the_study_progress_reports_every_lstm_epoch(mini_study, n_jobs):
    """Serially and from the workers, the study receives each LSTM epoch while the run trains
    (before it is stored), with the run's label and the training loss."""
    pytest.importorskip("torch")
    path = _tiny_lstm_study(mini_study, f"epochs{n_jobs}")
    seen = []
    run_study(
        load_config(path),
        path.with_suffix(".sqlite"),
        n_jobs=n_jobs,
        progress=False,
        collect=False,
        on_progress=lambda label, event: seen.append((label, event)),
    )
    lstm = [(label, e) for label, e in seen if e.what == "LSTM epoch"]
    assert [e.done for _, e in lstm] == [1, 2, 3]
    assert all(e.total == 3 and label.startswith("lstm on linear/seed") for label, e in lstm)
    assert all(dict(e.values)["loss"] > 0 for _, e in lstm)
    assert "LSTM epoch 3/3, loss" in lstm[-1][1].text()


def test_progress_events_reach_only_the_listeners_of_their_block():
    from sysid import progress

    inside, outside = [], []
    event = progress.ProgressEvent("step", 1, 2, (("loss", 0.25), ("val", float("nan"))))
    with progress.listening(inside.append):
        progress.report(event)
    progress.report(event)
    assert inside == [event] and outside == []
    assert event.text() == "step 1/2, loss 0.25"  # NaN values are not shown
