"""The realistic table: nominal controller, hardware off its nominal values."""

from __future__ import annotations

import numpy as np
import pytest

from plants import ControllerGains, DualTable, TableParameters
from plants.realistic import DEVIATIONS, realistic_table
from plants.tuning import performance
from sysid import registry

BAND = np.logspace(np.log10(0.2), 1.0, 200)


def _gain_db(plant: DualTable, i: int) -> np.ndarray:
    return 20 * np.log10(np.abs(plant.frequency_response(BAND)[:, i, i]))


def test_the_figures_its_docstring_states():
    plant = realistic_table()
    db = _gain_db(plant, 0)
    assert db.min() == pytest.approx(-0.30, abs=0.02) and db.max() == pytest.approx(1.39, abs=0.02)
    phase = np.degrees(np.angle(plant.frequency_response([10.0])[0, 0, 0]))
    assert phase == pytest.approx(-9.7, abs=0.1)
    assert plant.table1.oil_column_frequency(plant.specimen.M_s / 2) == pytest.approx(16.2, abs=0.1)
    perf = performance(plant)
    assert perf.gain_margin_db > 6 and perf.phase_margin_deg > 45  # a loop a real table could run


def test_it_is_far_from_the_idealised_table_where_identification_matters():
    ideal, real = DualTable(), realistic_table()
    # the idealised feedforward inverts the plant: flat within 0.5 dB and +0.5 deg at 10 Hz
    assert np.abs(_gain_db(ideal, 0)).max() < 0.5
    assert np.degrees(np.angle(ideal.frequency_response([10.0])[0, 0, 0])) > 0
    assert _gain_db(real, 0).max() > 1.0
    # the two tables differ: an asymmetric pair
    assert not real.symmetric
    G = real.frequency_response([4.0])[0]
    assert abs(G[0, 0] - G[1, 1]) > 1e-3


def test_the_deviations_are_what_the_parameters_hold():
    plant = realistic_table()
    nominal, gains = TableParameters(), ControllerGains()
    assert plant.table1.M_t == pytest.approx(nominal.M_t * DEVIATIONS["mass_factor"][0])
    assert plant.table2.beta_e == pytest.approx(
        nominal.beta_e * DEVIATIONS["bulk_modulus_factor"][1]
    )
    assert plant.table1.valve.omega == pytest.approx(2 * np.pi * 60.0)
    assert plant.gains1.k_v == 2.0 and plant.gains1.f_a == pytest.approx(0.5 * gains.f_a)
    # everything else of the controller is the nominal design
    assert plant.gains1.k_d == gains.k_d and plant.gains1.f_j == gains.f_j
    # no deviation at all is the idealised table
    same = realistic_table(
        mass_factor=1.0, bulk_modulus_factor=1.0, valve_hz=100.0, specimen_stiffness_factor=1.0,
        velocity_feedback=0.0, acceleration_feedforward_factor=1.0,
    )  # fmt: skip
    np.testing.assert_allclose(
        same.frequency_response(BAND), DualTable().frequency_response(BAND), rtol=1e-9
    )


def test_registered_and_configurable_from_a_study():
    plant = registry.create_plant("realistic", velocity_feedback=1.0, table={"M_t": 2400.0})
    assert plant.gains1.k_v == 1.0 and plant.table1.M_t == 2400.0
    with pytest.raises(TypeError, match="no options"):
        registry.create_plant("realistic", stiffness_factor=0.5)
    with pytest.raises(ValueError, match="mass_factor must be positive"):
        realistic_table(mass_factor=(1.0, -1.0))
    with pytest.raises(TypeError, match="a number or a pair"):
        realistic_table(valve_hz="fast")
