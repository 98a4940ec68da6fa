"""The nonlinear plant: small-amplitude limit, limits, errors."""

from __future__ import annotations

import numpy as np
import pytest

from plants import DualTable, NonlinearDualTable, StrokeLimitError, TableParameters
from plants.datasets import wave_references
from sysid import metrics


@pytest.fixture(scope="module")
def refs():
    u, _ = wave_references("elcentro")
    return u


@pytest.fixture(scope="module")
def plants_pair():
    return DualTable(), NonlinearDualTable()


def test_one_percent_amplitude_matches_the_linear_plant_to_minus_40_db(refs, plants_pair):
    lin, nl = plants_pair
    small = refs * 0.01
    outputs = ("acc1", "acc2", "x1", "p2")
    y_lin = lin.response(small, 0.01, outputs)
    y_nl = nl.response(small, 0.01, outputs)
    err = metrics.rmse_db(y_lin, y_nl)
    assert np.all(err < -40.0), err


def test_full_amplitude_shows_the_nonlinearity(refs, plants_pair):
    lin, nl = plants_pair
    full = metrics.rmse_db(lin.response(refs, 0.01), nl.response(refs, 0.01))
    small = metrics.rmse_db(lin.response(refs * 0.01, 0.01), nl.response(refs * 0.01, 0.01))
    assert np.all(full > small + 10.0)  # the relative error grows with amplitude


def test_saturation_and_friction_act_at_large_commands():
    strong = NonlinearDualTable(
        table=TableParameters(coulomb_friction=110.0, spool_limit=2.0), clip=True
    )
    t = np.arange(1000) * 0.01
    u = np.column_stack([8.0 * np.sin(2 * np.pi * 2.0 * t)] * 2) * np.minimum(1, t)[:, None]
    y = strong.response(u, 0.01, outputs=("spool1", "a1"))
    lin = DualTable(table=strong.linear.table1).response(u, 0.01, outputs=("spool1", "a1"))
    assert np.abs(lin[:, 0]).max() > 2.0 >= np.abs(y[:, 0]).max() - 0.05  # spool clipped at 2 V
    assert metrics.rmse_db(lin[:, 1], y[:, 1]) > -20.0


def test_stroke_limit_raises_with_time_and_table(refs):
    nl = NonlinearDualTable()
    with pytest.raises(
        StrokeLimitError, match=r"table [12] left its stroke of ± 0.25 m at t = \d+\.\d+ s"
    ):
        nl.response(refs * 4.0, 0.01)
    clipped = NonlinearDualTable(clip=True).response(
        refs * 4.0, 0.01, outputs=("x1", "x2"), antialias=False
    )
    assert np.abs(clipped).max() <= 0.25 + 1e-9


def test_velocity_limit_raises(refs):
    slow = NonlinearDualTable(table=TableParameters(velocity_limit=0.1))
    with pytest.raises(StrokeLimitError, match=r"exceeded its velocity limit of 0\.1 m/s"):
        slow.response(refs, 0.01)


def test_damage_schedule_in_the_nonlinear_plant(refs):
    nl = NonlinearDualTable()
    a = nl.response(refs, 0.01)
    b = nl.response(refs, 0.01, stiffness=[(20.0, 0.7)])
    np.testing.assert_array_equal(a[:2000], b[:2000])
    assert not np.allclose(a[2100:], b[2100:])


def test_integration_rate_is_checked():
    with pytest.raises(ValueError, match="rate must be at least 1000 Hz"):
        NonlinearDualTable(rate=500.0)
    with pytest.raises(
        ValueError, match=r"too low for the fixed-step Runge-Kutta scheme.*use rate >= \d+ Hz"
    ):
        NonlinearDualTable(rate=1000.0)


def test_simulate_metadata(refs):
    d = NonlinearDualTable().simulate(refs[:500], 0.01)
    assert d.meta["plant"] == "nonlinear" and d.meta["rate_hz"] == 4000.0
    assert d.output_names == ("acc1", "acc2")
