"""The band a model is inverted in, the true model under the same mask, and the noise floor."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sysid import registry
from sysid.data import IOData
from sysid.excitation import excited
from sysid.experiments import DatasetConfig, wave_references
from sysid.replication import (
    TARGET_RESIDUAL_DB,
    ModelResponse,
    band_floor_db,
    noise_floor_db,
    replicate,
    target_band,
)
from sysid.report.replication_rows import (
    SAME_BAND_COLUMN,
    decided_by_band,
    tidy_rounded,
    undriven,
)

DT = 0.01


@pytest.fixture(scope="module")
def targets() -> np.ndarray:
    """El Centro's two horizontal components, 40 s: one target per table."""
    u, _ = wave_references("elcentro", DatasetConfig(mode="components", duration=40.0))
    return u


@pytest.fixture(scope="module")
def truth() -> ModelResponse:
    return ModelResponse.from_plant(registry.create_plant("linear"), DT)


def test_the_training_band_of_el_centro_leaves_out_a_tail_that_sets_the_error(targets, truth):
    """Inverted only where El Centro's own components had power, even the exact model misses
    the target's tail: the band, not the model, sets the error."""
    trained = IOData(u=targets, y=targets, dt=DT)
    masked = truth.within(excited(trained, truth.freqs), "where El Centro excited")
    floor = band_floor_db(masked, targets, DT)
    assert np.max(floor) > -30.0  # El Centro holds more than -30 dB outside that band
    plant = registry.create_plant("linear")
    result = replicate(plant, targets, DT, masked, iterations=3, stop_early=False)
    full = replicate(plant, targets, DT, truth, iterations=3, stop_early=False)
    assert np.max(result.clean_errors_db[-1]) > np.max(floor) - 3.0  # near the band's floor
    assert np.max(full.clean_errors_db[-1]) < np.max(result.clean_errors_db[-1]) - 15.0
    # with the target's own band added, the band leaves out at most TARGET_RESIDUAL_DB
    known = excited(trained, truth.freqs) | target_band(targets, DT, truth.freqs)
    widened = truth.within(known, "and where the target holds its energy")
    assert np.max(band_floor_db(widened, targets, DT)) <= TARGET_RESIDUAL_DB + 0.5
    assert np.all(np.isneginf(band_floor_db(truth, targets, DT)))  # known everywhere


def test_the_target_band_holds_all_of_the_target_but_the_residual(targets):
    f = np.fft.rfftfreq(2 * len(targets), DT)
    band = target_band(targets, DT, f, residual_db=-20.0)
    power = np.abs(np.fft.rfft(targets, n=2 * len(targets), axis=0)) ** 2
    left = 10 * np.log10(power[~band].sum(axis=0) / power.sum(axis=0))
    assert np.all(left <= -20.0)
    assert band.mean() < target_band(targets, DT, f, residual_db=-40.0).mean()  # narrower


def test_the_true_model_is_inverted_in_a_models_band(targets, truth):
    arx_band = truth.freqs < 10.0
    model = truth.within(arx_band, "below 10 Hz")
    same = truth.in_band_of(model)
    assert np.array_equal(same.known_at(truth.freqs), arx_band)
    assert "in the band of" in same.source


def test_the_noise_floor_of_a_gain_is_where_the_exact_inverse_settles(targets, truth):
    assert noise_floor_db(30.0, 1.0) == pytest.approx(-30.0)
    assert noise_floor_db(30.0, 0.5) == pytest.approx(-30.0 - 10 * np.log10(3.0))
    assert noise_floor_db(None, 0.5) == -np.inf
    plant = registry.create_plant("linear")
    result = replicate(plant, targets, DT, truth, iterations=5, gain=0.5, snr_db=30.0,
                       stop_early=False)  # fmt: skip
    settled = float(np.max(result.clean_errors_db[-1]))
    assert abs(settled - noise_floor_db(30.0, 0.5)) < 1.5


def test_a_lab_stops_at_the_tolerance_and_otherwise_runs_every_iteration(targets, truth):
    plant = registry.create_plant("linear")
    stopped = replicate(plant, targets, DT, truth, iterations=5, tolerance_db=-20.0,
                        snr_db=30.0, stop_on_growth=False)  # fmt: skip
    assert len(stopped.iterations) == 1 and stopped.converged  # within it at the first drive
    never = replicate(plant, targets, DT, truth, iterations=5, tolerance_db=-80.0, snr_db=30.0,
                      stop_on_growth=False)  # fmt: skip
    assert len(never.iterations) == 6 and not never.converged


def test_a_row_is_flagged_when_it_prints_as_the_true_model_in_its_band():
    table = pd.DataFrame({
        "estimator": ["arx", "oe", "true model"],
        "after 5": [-25.94, -31.0, -54.0],
        SAME_BAND_COLUMN: [-25.90, -25.9, -54.0],
    })  # fmt: skip
    assert decided_by_band(table, ["true model"]) == [True, False, False]
    off = table.assign(**{"after 5": [np.inf, -31.0, -54.0]})  # off scale: no number to match
    assert decided_by_band(off, ["true model"]) == [False, False, False]


def test_a_row_whose_drive_does_nothing_is_flagged():
    """An error as large as the target (0 dB) is what no drive at all gives: flag Z."""
    table = pd.DataFrame({"estimator": ["arx", "n4sid", "oe", "lstm"],
                          "after 5": [-0.0004, 0.08, -0.3, np.inf]})  # fmt: skip
    assert undriven(table) == [True, True, False, False]
    assert undriven(table.drop(columns="after 5")) == [False] * 4


def test_values_are_rounded_as_the_tidy_file_writes_them():
    v = tidy_rounded([-25.942612345, 0.99873456, np.inf, np.nan])
    assert v[0] == -25.9426 and v[1] == 0.998735 and np.isinf(v[2]) and np.isnan(v[3])
