"""The multi-storey specimen and the open loop: their physics and their registry entries."""

from __future__ import annotations

import math

import numpy as np
import pytest

from plants import DualTable, SpecimenParameters
from plants.frame import FrameSpecimen, frame_table
from plants.limits import StrokeLimitError
from plants.modes import SPECIMEN_SHARE, specimen_share
from plants.open_loop import OpenLoopTable
from sysid import registry

STOREYS = ("acc1", "acc2", "as1", "as2", "as3")


def test_a_one_storey_frame_is_the_seeds_specimen_exactly():
    seed = SpecimenParameters()
    frame = FrameSpecimen((seed.M_s,), (seed.k,), (seed.c,))
    a, b = DualTable(specimen=seed), DualTable(specimen=frame)
    for name in ("A", "B", "C", "D"):
        assert np.array_equal(getattr(a.system, name), getattr(b.system, name))
    assert list(a.signals) == list(b.signals)


def test_a_two_storey_frames_fixed_base_modes_are_the_textbook_ones():
    # equal masses m, interstorey k, base links k/2 each (2 x k/2 = k): w^2 = (3 -+ sqrt 5)/2 k/m
    m, k = 1000.0, 4.0e5
    modes = FrameSpecimen((m, m), (k / 2, k), (0.0, 0.0)).fixed_base_modes()
    expected = [math.sqrt((3 - s * math.sqrt(5)) / 2 * k / m) / (2 * math.pi) for s in (1, -1)]
    assert [x.frequency_hz for x in modes] == pytest.approx(expected, rel=1e-12)
    golden = (
        1 + math.sqrt(5)
    ) / 2  # the first mode's top storey moves golden-ratio times the first
    assert abs(modes[0].shape[0] / modes[0].shape[1]) == pytest.approx(1 / golden, rel=1e-10)


def test_a_uniform_frame_has_the_first_mode_asked_for():
    frame = FrameSpecimen.uniform(4, 500.0, 2.5, 0.02)
    first = frame.fixed_base_modes()[0]
    assert first.frequency_hz == pytest.approx(2.5, rel=1e-9)
    assert first.damping == pytest.approx(0.02, rel=1e-3)  # stiffness-proportional: ζ = βω/2


def test_the_default_frame_has_two_close_lightly_damped_modes_and_a_third_below_20_hz():
    true = frame_table().true_modes(0.01, STOREYS)
    assert len(true) == 3
    f = [m.frequency_hz for m in true]
    assert all(x < 20 for x in f)
    assert f[1] / f[0] < 1.25  # closely spaced
    assert true[0].damping < 0.02 and true[1].damping < 0.02  # lightly damped
    fixed = FrameSpecimen.three_storey().fixed_base_modes()
    # on the tables the modes move a little (the tables are not rigid), not much
    assert [m.frequency_hz for m in true] == pytest.approx(
        [m.frequency_hz for m in fixed], rel=0.01
    )


def test_the_specimens_modes_are_told_from_the_tables_by_their_energy():
    plant = frame_table()
    poles, share = specimen_share(plant)
    osc = (poles.imag > 0) & (np.abs(poles) < 2 * np.pi * 20)
    structural = osc & (share > SPECIMEN_SHARE)
    assert np.count_nonzero(structural) == 3
    # the oil column (near 19 Hz, damped over 20 %) moves the tables: not the specimen's
    oil = osc & (np.abs(poles) > 2 * np.pi * 15)
    assert oil.any() and np.all(share[oil] < 0.1)


def test_a_damage_schedule_lowers_every_storeys_stiffness():
    plant = frame_table()
    damaged = plant.replace(specimen=plant.specimen.scaled(0.7))
    f0 = [m.frequency_hz for m in plant.true_modes(0.01, STOREYS)]
    f1 = [m.frequency_hz for m in damaged.true_modes(0.01, STOREYS)]
    # every stiffness x 0.7 with the masses kept: every fixed-base frequency x sqrt(0.7)
    assert np.array(f1) / np.array(f0) == pytest.approx(math.sqrt(0.7), rel=0.01)
    u = np.zeros((500, 2))
    u[:, 0] = np.sin(2 * np.pi * 3.2 * np.arange(500) * 0.01)
    y = plant.response(u, 0.01, STOREYS, stiffness=[(2.5, 0.7)])
    assert np.array_equal(y[:250], plant.response(u[:250], 0.01, STOREYS))
    assert not np.allclose(y[250:], plant.response(u, 0.01, STOREYS)[250:])


def test_the_open_loop_has_one_rigid_body_pole_and_the_flow_gain_at_steady_state():
    plant = OpenLoopTable()
    poles = plant.poles()
    assert np.count_nonzero(np.abs(poles) < 1e-6) == 1
    assert np.all(poles[np.abs(poles) >= 1e-6].real < 0)
    # a steady command E on both valves: 0 = k_q E - (K_c + C_c) p - A_p v and A_p p = c_t v
    t = plant.table1
    v_ss = t.k_q / (t.A_p + (t.K_c + t.C_c) * t.c_t / t.A_p)
    # held for 60 s (the slowest stable pole decays in 1.5 s), without the limits
    v = plant.response(np.full((6000, 2), 0.1), 0.01, ["v1", "v2"], antialias=False)
    assert v[-1] / 0.1 == pytest.approx([v_ss, v_ss], rel=1e-9)
    assert plant.input_names == ("cmd1", "cmd2")


def test_the_open_loop_refuses_a_drive_that_leaves_the_stroke():
    plant = OpenLoopTable().with_limits()
    steady = np.full((2000, 2), 0.2)  # 0.2 V held: a steady speed, the table runs away
    with pytest.raises(StrokeLimitError, match="stroke"):
        plant.simulate(steady, 0.01)
    data = plant.simulate(np.zeros((100, 2)), 0.01)
    assert list(data.input_names) == ["cmd1", "cmd2"] and data.units["cmd1"] == "V"
    assert list(data.output_names) == list(STOREYS)


def test_the_registry_lists_the_multi_storey_and_open_loop_plants():
    names = registry.available_plants()
    for name in ("frame", "frame-realistic", "frame-nonlinear", "open-loop"):
        assert name in names
        plant = registry.create_plant(name)
        assert len(plant.true_modes(0.01, plant.output_names)) == 3
        linear = plant if plant.is_linear else plant.linearization()
        frf = linear.true_frequency_response(np.array([1.0, 3.0]), 0.01)
        assert frf.shape == (2, len(plant.output_names), 2)
    with pytest.raises(TypeError, match="masses"):
        registry.create_plant("frame", specimen={"mass": [1.0]})
    with pytest.raises(ValueError, match=r"masses\[1\]"):
        registry.create_plant("open-loop", specimen={"masses": [1000.0, -1.0, 60.0]})


def test_a_frames_default_record_measures_its_storeys():
    from plants.datasets import identification_data

    data = identification_data(plant="frame", duration=5.0, seed=0)
    assert list(data.output_names) == list(STOREYS)
    assert list(identification_data(plant="linear", duration=5.0).output_names) == ["acc1", "acc2"]


def test_bad_specimens_bands_and_orders_are_refused_where_they_enter():
    from estimators.n4sid import N4SID
    from sysid import IOData
    from sysid.stabilisation import stabilisation_diagram

    with pytest.raises(ValueError, match="one entry per storey"):
        FrameSpecimen((1.0, 2.0), (1.0,), (0.0, 0.0))
    with pytest.raises(ValueError, match=r"masses\[0\] must be positive"):
        FrameSpecimen((-1.0, 2.0), (1.0, 1.0), (0.0, 0.0))
    with pytest.raises(TypeError, match="sequence of numbers"):
        FrameSpecimen("12", (1.0, 1.0), (0.0, 0.0))
    with pytest.raises(ValueError, match="mass must be positive"):
        FrameSpecimen.uniform(3, -1.0, 2.0, 0.02)
    with pytest.raises(ValueError, match="damping_ratio"):
        FrameSpecimen.uniform(3, 100.0, 2.0, -0.1)
    overdamped = FrameSpecimen((100.0,), (1e3,), (1e5,))
    assert math.isnan(overdamped.mode_frequency)
    assert "nan Hz" in repr(DualTable(specimen=overdamped))
    plant = frame_table()
    with pytest.raises(ValueError, match="Nyquist"):
        plant.true_modes(0.1, STOREYS)  # a 20 Hz band at dt = 0.1 s: 5 Hz Nyquist
    with pytest.raises(ValueError, match="band_hz"):
        plant.true_modes(0.01, STOREYS, band_hz=(20.0, 0.0))
    data = IOData(u=np.zeros((30, 2)), y=np.zeros((30, 1)), dt=0.01)
    with pytest.raises(ValueError, match="no order could be fitted: order 2"):
        stabilisation_diagram(N4SID(horizon=20), data, [2, 4], (0.5, 15.0))
    with pytest.raises(ValueError, match="ascending positive integers"):
        stabilisation_diagram(N4SID(), data, [2, 2.7], (0.5, 15.0))
    with pytest.raises(ValueError, match="damping_tolerance"):
        stabilisation_diagram(N4SID(), data, [2, 4], (0.5, 15.0), damping_tolerance=-1.0)
