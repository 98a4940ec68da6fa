"""The nonlinear-distortion measurement: best linear approximation, noise and distortion levels."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import lfilter

from sysid import registry
from sysid.data import IOData
from sysid.distortion import (
    FLOOR_DB,
    estimate_distortion,
    nonlinear_distortion,
    record_multisines,
)
from sysid.plant import Plant


class _CubicPair(Plant):
    """Two first-order filters, one per input, with a cubic term on each output: y + c y³."""

    input_names = ("u1", "u2")
    output_names = ("y1", "y2")

    def __init__(self, cubic: float) -> None:
        self.cubic = cubic

    def simulate(self, u, dt, **options):
        u = np.asarray(u, dtype=float)
        lin = np.column_stack(
            [lfilter([0.3], [1.0, -0.7], u[:, 0]), lfilter([0.2, 0.1], [1.0, -0.5], u[:, 1])]
        )
        return IOData(u=u, y=lin + self.cubic * lin**3, dt=dt)

    def describe(self):
        return {"plant": "cubic pair", "cubic": self.cubic}


def test_a_linear_plant_has_no_distortion_and_its_bla_is_its_frequency_response():
    plant = registry.create_plant("linear")
    record = record_multisines(plant, 0.01, 0.6)
    result = estimate_distortion(record)
    for i in range(2):
        assert result.level_db(i)[0] == FLOOR_DB  # round-off: "none"
    G = plant.true_frequency_response(result.freqs_hz, 0.01)
    assert np.max(np.abs(result.bla - G)) < 1e-6 * np.max(np.abs(G))


def test_a_cubic_term_distorts_more_at_a_larger_amplitude():
    """For a small cubic term the distortion's share of the output grows as the amplitude to the
    fourth power in power: +12 dB per doubling of the RMS."""
    plant = _CubicPair(cubic=0.01)
    low = nonlinear_distortion(plant, 0.01, 0.5).level_db(0)[0]
    high = nonlinear_distortion(plant, 0.01, 1.0).level_db(0)[0]
    assert FLOOR_DB < low < -40.0
    assert high - low == pytest.approx(12.0, abs=1.5)


def test_the_noise_level_is_the_white_noise_added_and_is_not_taken_for_distortion():
    plant = registry.create_plant("linear")
    record = record_multisines(plant, 0.01, 0.6)
    result = estimate_distortion(record, snr_db=30.0, seed=1)
    lines, n = len(result.freqs_hz), record.Y.shape[2]
    # white noise of 1e-3 of the output's power over all N/2 lines; the output on the K excited
    expected = 10 * math.log10(2 * lines / (n * 1e3))
    for i in range(2):
        distortion, noise = result.level_db(i)
        assert noise == pytest.approx(expected, abs=1.0)
        assert distortion < noise - 10.0


def test_levels_per_band_sum_to_the_whole():
    result = nonlinear_distortion(_CubicPair(cubic=0.05), 0.01, 0.8)
    table = result.levels([(0.5, 5.0), (5.0, 15.01)])
    assert list(table["output"]) == ["y1", "y1", "y2", "y2"]
    power = result.distortion_power[:, 0]
    assert float(power.sum()) / float(result.output_power[:, 0].sum()) == pytest.approx(
        10 ** (result.level_db(0)[0] / 10)
    )
    with pytest.raises(ValueError, match="no excited line"):
        result.level_db(0, (20.0, 30.0))


def test_bad_designs_are_refused():
    plant = _CubicPair(cubic=0.0)
    with pytest.raises(ValueError, match="at least 2 realisations"):
        record_multisines(plant, 0.01, 0.5, realisations=1)
    with pytest.raises(ValueError, match="rms must be 2 positive"):
        record_multisines(plant, 0.01, [0.5, 0.5, 0.5])
    with pytest.raises(ValueError, match="rms must be 2 positive"):
        record_multisines(plant, 0.01, [0.5, -1.0])
    with pytest.raises(ValueError, match="no line in"):
        record_multisines(plant, 0.01, 0.5, band=(60.0, 70.0))
