"""Lightly damped poles where the training inputs did not excite the plant: found, said, kept.

The rule (:func:`sysid.models.stability.out_of_band_poles`) on poles placed by
hand, the dual table's own poles never flagged, a model of the noisy
nonlinear table with spurious modes above the band warned about by name,
and correct models of the linear table not warned about.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from estimators import N4SID, OE
from sysid import registry, replication
from sysid.exceptions import OutOfBandPoleWarning
from sysid.excitation import EXCITED_POWER, excited, excited_band
from sysid.experiments import identification_experiment
from sysid.models.stability import LIGHT_DAMPING, OutOfBandPole, out_of_band_poles

IDENT = {"duration": 20.0, "amplitude": 0.5, "band": (0.1, 15.0), "levels": (0.01, 1.0)}
DT = 0.01


@pytest.fixture(scope="module")
def linear():
    return registry.create_plant("linear")


@pytest.fixture(scope="module")
def designed(linear):
    """The linear table's designed identification input, 0.1-15 Hz, noise-free."""
    return identification_experiment(linear, "noise", **IDENT)


def _pole(f_hz: float, damping: float) -> complex:
    """The discrete pole ``exp(s dt)`` of a mode of natural frequency f_hz and this damping."""
    w = 2 * np.pi * f_hz
    return complex(np.exp(DT * (-damping * w + 1j * w * np.sqrt(1 - damping**2))))


def test_the_excited_band_is_where_every_input_holds_its_share_of_the_peak(designed):
    assert replication.excited is excited and replication.EXCITED_POWER == EXCITED_POWER
    (band,) = excited_band(designed).bands()
    assert band[0] <= 0.1 and 15.0 <= band[1] < 16.0
    assert excited(designed, np.array([1.0, 14.0])).all()
    assert not excited(designed, np.array([20.0, 30.0, 49.0])).any()


def test_a_lightly_damped_pole_is_flagged_only_outside_the_excited_band(designed):
    poles = [
        _pole(4.0, 0.01),  # in band, lightly damped: the data determined it
        _pole(25.0, 0.3),  # out of band, well damped
        _pole(30.0, 0.002),  # out of band, lightly damped: flagged
        np.exp(-0.001 * DT) * -1.0,  # a real negative pole: a mode at Nyquist, undamped nearly
        1.0 - 1e-9,  # marginal: its own warning
        1.02,  # unstable: its own warning
        0.5,  # a real pole: damping 1
    ]
    poles += [np.conj(p) for p in poles if np.imag(p)]  # conjugates: counted once
    found = out_of_band_poles(np.array(poles), DT, excited_band(designed))
    assert [round(p.frequency_hz, 6) for p in found] == [30.0, pytest.approx(50.0, abs=0.01)]
    assert found[0].damping == pytest.approx(0.002, rel=1e-9)
    assert found[0].magnitude == pytest.approx(abs(_pole(30.0, 0.002)), rel=1e-12)
    assert all(p.damping < LIGHT_DAMPING for p in found)
    assert found[0].describe() == "30 Hz (damping ratio 0.002, |z| = 0.996237)"


def test_the_tables_own_poles_are_never_flagged(linear, designed):
    """Its one lightly damped mode (the specimen, 3.96 Hz, damping 0.051) lies in the band."""
    z = np.exp(linear.poles() * DT)
    s = linear.poles()
    light = s[-s.real / np.abs(s) < 0.06]
    assert np.allclose(np.abs(light) / (2 * np.pi), 3.957, atol=0.01)
    assert out_of_band_poles(z, DT, excited_band(designed)) == ()


def test_correct_models_of_the_linear_table_do_not_warn(designed):
    for est in (OE(5, 5, 1), N4SID(order=18)):
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            model = est.fit(designed)
        assert not [w for w in caught if issubclass(w.category, OutOfBandPoleWarning)]
        assert model.out_of_band_poles_ == ()
        assert "OUT OF BAND" not in model.summary()


@pytest.mark.slow
def test_spurious_modes_above_the_band_are_named_with_frequency_and_damping():
    """OE(10, 10, 1) on the nonlinear table at 40 dB fits modes at 23-46 Hz, damping < 0.02."""
    plant = registry.create_plant("nonlinear")
    train = identification_experiment(plant, "noise", snr_db=40.0, seed=0, **IDENT)
    with pytest.warns(OutOfBandPoleWarning, match="outside the band") as caught:
        model = OE(nb=10, nf=10, nk=1).fit(train)
    found = model.out_of_band_poles_
    assert found and all(isinstance(p, OutOfBandPole) for p in found)
    assert all(p.damping < LIGHT_DAMPING and p.frequency_hz > 15.5 for p in found)
    assert not excited(train, np.array([p.frequency_hz for p in found])).any()
    message = str(next(w.message for w in caught if w.category is OutOfBandPoleWarning))
    for p in found:
        assert f"{p.frequency_hz:.4g} Hz (damping ratio {p.damping:.2g}" in message
    assert "OUT OF BAND" in model.summary() and found[0].describe() in model.summary()
