"""The nonlinear plant with a multi-storey specimen: its small-amplitude limit is the linear frame.

The reference is the linear :class:`~plants.dual_table.DualTable` with the same
frame, simulated exactly (zero-order hold). At small amplitude what separates
the two is (i) the orifice law, whose relative effect grows with the
amplitude (``|p_L| / P_s``: about 1e-5 of the peak at 1e-4 g), and (ii) the
fourth-order Runge-Kutta scheme at 4 kHz, a floor independent of the
amplitude: about 7e-7 of the peak in the recorded table accelerations (fast
sensor and valve dynamics), 6e-8 in the storeys' accelerations. The
tolerances below (1e-6 g drive) sit a factor of about three above what is
measured, and far below any wiring error (a wrong storey, sign or stiffness
factor changes the response by percent).
"""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from plants import DualTable, NonlinearDualTable, SpecimenParameters
from plants.frame import FrameSpecimen, frame_table

DT = 0.01
G = 9.80665
RECORDED = ("acc1", "acc2", "as1", "as2", "as3")


def band_random(pga_g: float, n: int = 1000, seed: int = 1) -> np.ndarray:
    """10 s of 0.5-20 Hz random references of both tables, peak ``pga_g``."""
    w = np.random.default_rng(seed).standard_normal((n, 2))
    b, a = scipy.signal.butter(4, [0.5, 20.0], btype="band", fs=1 / DT)
    u = scipy.signal.lfilter(b, a, w, axis=0)
    return u * (pga_g * G / np.abs(u).max())


def relative_error(y: np.ndarray, ref: np.ndarray) -> np.ndarray:
    """Each column's largest deviation from ``ref`` as a share of ``ref``'s peak."""
    return np.abs(y - ref).max(axis=0) / np.abs(ref).max(axis=0)


@pytest.fixture(scope="module")
def frame_pair() -> tuple[NonlinearDualTable, DualTable]:
    return NonlinearDualTable.frame_from_config(), DualTable(specimen=FrameSpecimen.three_storey())


@pytest.fixture(scope="module")
def small() -> np.ndarray:
    return band_random(1e-6)


def test_small_amplitude_frame_equals_the_linear_frame(frame_pair, small):
    nl, lin = frame_pair
    err = relative_error(nl.response(small, DT, RECORDED), lin.response(small, DT, RECORDED))
    assert np.all(err[:2] < 2e-6), err  # measured about 7e-7: RK4's floor at 4 kHz
    assert np.all(err[2:] < 2e-7), err  # measured about 6e-8
    # every signal, in the linear plant's order (a signal in the wrong slot is off by ~100 %)
    assert list(nl.signals) == list(lin.signals)
    every = list(lin.signals)
    err = relative_error(nl.response(small, DT, every), lin.response(small, DT, every))
    assert np.all(err < 2e-6), dict(zip(every, err, strict=True))


def test_what_is_left_is_the_integrators_fourth_order_error(small):
    """With the orifice law switched off (P_s -> oo), doubling the rate divides it by ~16."""
    lin = frame_table(table={"P_s": 1e15})
    errs = [
        relative_error(
            NonlinearDualTable.frame_from_config(table={"P_s": 1e15}, rate=rate).response(
                small, DT, ("acc1", "acc2")
            ),
            lin.response(small, DT, ("acc1", "acc2")),
        )
        for rate in (4000.0, 8000.0)
    ]
    assert np.all(errs[0] > 8.0 * errs[1]), errs  # measured 6.5e-7 -> 4e-8


def test_damage_schedule_scales_every_storey_as_the_linear_plant_does(frame_pair, small):
    nl, lin = frame_pair
    schedule = [(3.0, 0.6)]
    y = nl.response(small, DT, RECORDED, stiffness=schedule)
    err = relative_error(y, lin.response(small, DT, RECORDED, stiffness=schedule))
    assert np.all(err[:2] < 2e-6) and np.all(err[2:] < 2e-7), err
    intact = nl.response(small, DT, RECORDED)
    np.testing.assert_array_equal(y[:300], intact[:300])  # nothing changes before t = 3 s
    assert np.all(relative_error(y, intact)[2:] > 1e-2)  # and the damage shows in every storey


def test_frame_from_config_changes_the_frame_and_names_a_bad_field():
    two = {"masses": [1500.0, 80.0], "stiffnesses": [6.4e5, 4.0e4], "dampings": [600.0, 40.0]}
    nl = NonlinearDualTable.frame_from_config(specimen=two, clip=True)
    assert isinstance(nl, NonlinearDualTable) and nl.clip
    assert nl.linear.specimen == FrameSpecimen((1500.0, 80.0), (6.4e5, 4.0e4), (600.0, 40.0))
    assert list(nl.signals)[-6:] == ["xs1", "vs1", "as1", "xs2", "vs2", "as2"]
    u = band_random(1e-6)
    outs = ("acc1", "acc2", "as1", "as2")
    err = relative_error(nl.response(u, DT, outs), frame_table(specimen=two).response(u, DT, outs))
    assert np.all(err < 2e-6), err
    d = nl.simulate(u, DT, outputs=("as2", "xs1"))
    assert d.units["as2"] == "m/s^2" and d.units["xs1"] == "m"
    assert nl.describe()["specimen"]["masses"] == (1500.0, 80.0)
    default = NonlinearDualTable.frame_from_config(specimen={"masses": [1000.0, 900.0, 50.0]})
    assert default.linear.specimen.masses == (1000.0, 900.0, 50.0)
    assert default.linear.specimen.stiffnesses == FrameSpecimen.three_storey().stiffnesses
    with pytest.raises(TypeError, match=r"specimen: unknown parameters \['mass'\]"):
        NonlinearDualTable.frame_from_config(specimen={"mass": [1000.0, 900.0, 50.0]})
    with pytest.raises(ValueError, match=r"unknown signals \['as'\]"):
        nl.response(u, DT, ("as",))


def test_a_one_storey_frame_is_the_seeds_specimen_bit_for_bit():
    seed = SpecimenParameters()
    one = FrameSpecimen((seed.M_s,), (seed.k,), (seed.c,))
    u = band_random(0.3, n=300)
    outs = ("acc1", "acc2", "as", "x1")
    a = NonlinearDualTable(specimen=one).response(u, DT, outs, stiffness=[(1.0, 0.7)])
    b = NonlinearDualTable().response(u, DT, outs, stiffness=[(1.0, 0.7)])
    np.testing.assert_array_equal(a, b)


def test_true_modes_are_the_linear_frames(frame_pair):
    nl, _ = frame_pair
    outs = list(RECORDED)
    fresh = DualTable(specimen=FrameSpecimen.three_storey())
    for band, count in (((0.0, 20.0), 3), ((0.0, 5.0), 2)):
        got, want = nl.true_modes(DT, outs, band), fresh.true_modes(DT, outs, band)
        assert len(got) == len(want) == count
        for m, w in zip(got, want, strict=True):
            np.testing.assert_allclose(
                [m.frequency_hz, m.damping], [w.frequency_hz, w.damping], rtol=1e-12
            )
            np.testing.assert_allclose(m.shape, w.shape, rtol=1e-10, atol=1e-12)
