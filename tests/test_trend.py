"""Offsets and trends: removed for identification, applied to validation data, put back."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.signal

from estimators import ARX, OE
from sysid import IOData
from sysid.exceptions import OffsetWarning, SaturationWarning
from sysid.trend import Trend


def _tank(n: int, seed: int, t0: float = 0.0) -> IOData:
    """A first-order tank-like system around an operating point: 2.8 V in, 5.6 V out."""
    rng = np.random.default_rng(seed)
    du = scipy.signal.lfilter([1.0], [1.0, -0.9], rng.standard_normal(n)) * 0.3
    dy = scipy.signal.lfilter([0.0, 0.2], [1.0, -0.95], du)
    dy += 0.002 * rng.standard_normal(n)
    return IOData(u=2.8 + du, y=5.6 + dy, dt=0.5, t0=t0, input_names=("pump",),
                  output_names=("level",))  # fmt: skip


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.asarray(e) ** 2)))


def test_a_record_with_an_operating_point_fitted_through_the_trend_route():
    train, test = _tank(1500, 1), _tank(1000, 2, t0=750.0)
    with pytest.warns(OffsetWarning, match=r"output 'level' has a mean of 5\.\d+ against"):
        raw = ARX(na=1, nb=1, nk=1).fit(train)
    k0 = raw.n_initial_
    raw_err = _rms(test.y[k0:] - raw.predict(test)[k0:])
    # the trend route: the estimation data's offsets, removed from the test data too
    detrended, trend = train.detrend(return_trend=True)
    with warnings.catch_warnings():
        warnings.simplefilter("error", OffsetWarning)  # no offset left to warn of
        model = ARX(na=1, nb=1, nk=1).fit(detrended)
    yhat = trend.retrend(model.predict(test.detrend(trend=trend)), test)
    route_err = _rms(test.y[k0:] - yhat[k0:])
    # by hand: the means of the estimation data removed, and added back
    mu, my = train.u.mean(axis=0), train.y.mean(axis=0)
    by_hand = ARX(na=1, nb=1, nk=1).fit(train.replace(u=train.u - mu, y=train.y - my))
    hand = by_hand.predict(test.replace(u=test.u - mu, y=test.y - my)) + my
    hand_err = _rms(test.y[k0:] - hand[k0:])
    assert route_err == pytest.approx(hand_err, rel=0.05)
    assert route_err < 0.5 * raw_err  # the raw fit spends its parameters on the offset


def test_a_linear_trend_is_estimated_applied_by_time_and_undone():
    n, dt = 400, 0.1
    t = np.arange(n) * dt
    rng = np.random.default_rng(0)
    u = rng.standard_normal((n, 1)) + 0.5 + 0.2 * t[:, None]
    y = rng.standard_normal((n, 1)) - 1.0 + 0.3 * t[:, None]
    data = IOData(u=u, y=y, dt=dt)
    detrended, trend = data.detrend("linear", return_trend=True)
    assert trend.kind == "linear"
    np.testing.assert_allclose(trend.output_slope, [0.3], atol=0.05)
    np.testing.assert_allclose(detrended.y, data.detrend("linear").y, atol=1e-10)
    later = IOData(u=u, y=y, dt=dt, t0=n * dt)  # the same samples, later: the line extrapolated
    shifted = later.detrend(trend=trend)
    np.testing.assert_allclose(shifted.y, detrended.y - trend.output_slope * n * dt, atol=1e-9)
    np.testing.assert_allclose(trend.retrend(shifted.y, later), later.y, atol=1e-12)
    assert isinstance(trend, Trend)


def test_a_trend_refuses_other_channels_and_shapes():
    data = _tank(200, 3)
    _, trend = data.detrend(return_trend=True)
    other = data.replace(output_names=("flow",))
    with pytest.raises(ValueError, match=r"not the trend's \['pump'\]"):
        other.detrend(trend=trend)
    with pytest.raises(ValueError, match=r"retrend: the prediction has shape \(3, 1\)"):
        trend.retrend(np.zeros((3, 1)), data)
    with pytest.raises(TypeError, match="takes a Trend"):
        data.detrend(trend="mean")  # type: ignore[arg-type]


def test_an_output_at_a_constant_bound_is_called_saturated():
    data = _tank(600, 4)
    clipped = data.replace(y=np.minimum(data.y, np.quantile(data.y, 0.9)))
    with pytest.warns(SaturationWarning, match=r"output 'level' sits at its largest value"):
        OE(nb=1, nf=1, nk=1).fit(clipped.detrend())
    with warnings.catch_warnings():
        warnings.simplefilter("error", SaturationWarning)
        ARX(na=1, nb=1, nk=1).fit(data.detrend())


def test_a_quantised_sensor_visiting_its_extremes_is_not_called_saturated():
    """A coarse quantiser reaches its extreme levels many times, never for long."""
    rng = np.random.default_rng(5)
    u = rng.standard_normal(2000)
    y = np.r_[0.0, 0.8 * u[:-1]] + 0.1 * rng.standard_normal(2000)
    step = (y.max() - y.min()) / 6
    q = np.round(y / step) * step
    data = IOData(u=u[:, None], y=q[:, None], dt=0.01)
    assert np.isclose(q, q.max()).sum() >= 5 and np.isclose(q, q.min()).sum() >= 5
    with warnings.catch_warnings():
        warnings.simplefilter("error", SaturationWarning)
        ARX(na=1, nb=1, nk=1).fit(data)  # visited often, no run of five: no warning
