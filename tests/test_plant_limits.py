"""The tables' limits: a drive past a table's stroke, velocity or servo-valve is refused, named."""

from __future__ import annotations

import numpy as np
import pytest

from plants import DualTable, NonlinearDualTable, StrokeLimitError, ValveLimitError
from sysid.exceptions import PlantLimitError
from sysid.plant import Plant

DT = 0.01
T = np.arange(0.0, 4.0, DT)


def _sine(peak: float, hz: float) -> np.ndarray:
    """A sine reference on table 1 (ramped in over 1 s), nothing on table 2."""
    u = peak * np.sin(2 * np.pi * hz * T) * np.minimum(1.0, T)
    return np.column_stack([u, np.zeros_like(u)])


def test_within_its_limits_a_table_answers_as_without_them():
    u = _sine(3.0, 1.0)  # 0.3 g at 1 Hz: 9 cm, 0.5 m/s, a third of the valve
    for plant in (DualTable(), NonlinearDualTable()):
        free, rig = plant.simulate(u, DT), plant.with_limits().simulate(u, DT)
        np.testing.assert_array_equal(rig.y, free.y)
        assert rig.meta["limits"].startswith("within the stroke")
        assert not plant.limits and "limits" not in free.meta  # the plant itself is unchanged


def test_a_saturated_valve_is_refused_where_the_stroke_is_far():
    """30 m/s² at 15 Hz: 4 mm of stroke, but twice the servo amplifier's 10 V."""
    u = _sine(30.0, 15.0)
    linear = DualTable()
    peaks = np.max(np.abs(linear.response(u, DT, ("x1", "cmd1"), antialias=False)), axis=0)
    assert peaks[0] < 0.1 * linear.table1.stroke and peaks[1] > 1.5 * linear.table1.command_limit
    NonlinearDualTable().simulate(u, DT)  # the plant saturates its valve, as a real one does
    linear.simulate(u, DT)  # the linear equations know no limit
    times = []
    for plant in (linear, NonlinearDualTable()):
        with pytest.raises(ValveLimitError) as info:
            plant.with_limits().simulate(u, DT)
        message = str(info.value)
        assert message.startswith("table 1 saturated its servo-valve: the command passed its "
                                  "limit of ± 10 V at t = ")  # fmt: skip
        times.append(float(message.split("t = ")[1].split(" s")[0]))
        assert isinstance(info.value, PlantLimitError)
    assert times[0] == times[1]  # the linear check and the integration see the same sample


def test_a_linear_table_refuses_a_drive_past_its_stroke_at_the_first_sample_past_it():
    u = _sine(20.0, 0.5)  # 2 g at 0.5 Hz: two metres of stroke asked
    wide = DualTable().table1.replace(command_limit=1e3, spool_limit=1e3, velocity_limit=1e3)
    table = DualTable(wide)  # only the stroke left to pass
    x = table.response(u, DT, ("x1",), antialias=False)[:, 0]
    first = int(np.flatnonzero(np.abs(x) > 0.25)[0])
    with pytest.raises(StrokeLimitError, match=rf"table 1 left its stroke of ± 0.25 m at t = "
                       rf"{first * DT:.3f} s \(sample {first}\)"):  # fmt: skip
        table.with_limits().simulate(u, DT)
    with pytest.raises(StrokeLimitError, match=r"table 1 exceeded its velocity limit of 1\.5 m/s"):
        DualTable(wide.replace(velocity_limit=1.5, stroke=10.0)).with_limits().simulate(u, DT)


def test_a_plant_that_states_no_limits_runs_every_drive():
    class Free(Plant):
        def simulate(self, u, dt):
            raise NotImplementedError

        def describe(self):
            return {}

    plant = Free()
    assert plant.with_limits() is plant
    rig = NonlinearDualTable(clip=True).with_limits()
    assert rig.limits and not rig.clip  # within the limits the end stops refuse, not clip
