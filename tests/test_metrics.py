"""Metrics against hand computations (seed Eq. 18, RMSE in dB, fit %)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from sysid import metrics
from sysid.exceptions import ConstantSignalWarning

Y = np.array([1.0, 2.0, 3.0, 4.0])
YHAT = np.array([1.0, 2.0, 2.0, 5.0])
# errors 0, 0, 1, -1 -> mean square 0.5; rms(y) = sqrt(30/4)


def test_rmse_by_hand():
    assert metrics.rmse(Y, YHAT) == pytest.approx(math.sqrt(0.5))


def test_rmse_db_relative_and_absolute_by_hand():
    rel = 20 * math.log10(math.sqrt(0.5) / math.sqrt(7.5))
    assert metrics.rmse_db(Y, YHAT) == pytest.approx(rel)
    assert metrics.rmse_db(Y, YHAT, ref=1.0) == pytest.approx(20 * math.log10(math.sqrt(0.5)))
    assert metrics.rmse_db(Y, YHAT, ref=2.0) == pytest.approx(20 * math.log10(math.sqrt(0.5) / 2))
    assert metrics.rmse_db(Y, Y) == -math.inf
    with pytest.raises(ValueError, match="ref must be"):
        metrics.rmse_db(Y, YHAT, ref="absolute")
    with pytest.raises(ValueError, match="positive"):
        metrics.rmse_db(Y, YHAT, ref=0.0)


def test_correlation_is_eq18_by_hand():
    dy, dh = Y - 2.5, YHAT - 2.5
    expected = np.sum(dy * dh) / math.sqrt(np.sum(dy**2) * np.sum(dh**2))
    assert metrics.correlation(Y, YHAT) == pytest.approx(expected)
    assert metrics.correlation(Y, 3 * Y + 7) == pytest.approx(1.0)
    assert metrics.correlation(Y, -Y) == pytest.approx(-1.0)


def test_fit_percent_by_hand():
    expected = 100 * (1 - math.sqrt(2.0) / math.sqrt(5.0))
    assert metrics.fit_percent(Y, YHAT) == pytest.approx(expected)
    assert metrics.fit_percent(Y, Y) == 100.0
    assert metrics.fit_percent(Y, np.full(4, 2.5)) == pytest.approx(0.0)


def test_spectral_correlation_by_hand():
    y = np.array([0.0, 1.0, 0.0, -1.0, 0.5, 0.2])
    yh = np.array([0.1, 0.8, 0.1, -0.9, 0.4, 0.1])
    a = np.abs(np.fft.rfft(y))[1:]
    b = np.abs(np.fft.rfft(yh))[1:]
    expected = np.corrcoef(a, b)[0, 1]
    assert metrics.spectral_correlation(y, yh) == pytest.approx(expected)
    # a pure time shift keeps the amplitude spectrum: circular shift gives exactly 1
    sig = np.sin(2 * np.pi * 5 * np.arange(64) / 64) + 0.3 * np.cos(
        2 * np.pi * 9 * np.arange(64) / 64
    )
    assert metrics.spectral_correlation(sig, np.roll(sig, 7)) == pytest.approx(1.0)


def test_vectorised_per_channel():
    y = np.column_stack([Y, 2 * Y])
    yh = np.column_stack([YHAT, 2 * Y + 0.1])
    for fn in (metrics.rmse, metrics.correlation, metrics.fit_percent):
        out = fn(y, yh)
        assert out.shape == (2,)
        assert out[0] == pytest.approx(fn(Y, YHAT))
    assert metrics.rmse(y, yh)[1] == pytest.approx(0.1)


def test_constant_signal_gives_nan_with_warning():
    const = np.ones(5)
    with pytest.warns(ConstantSignalWarning, match="constant signal"):
        assert math.isnan(metrics.correlation(const, np.arange(5.0)))
    with pytest.warns(ConstantSignalWarning):
        assert math.isnan(metrics.fit_percent(const, np.arange(5.0)))
    with pytest.warns(ConstantSignalWarning):
        assert math.isnan(metrics.rmse_db(np.zeros(5), np.arange(5.0)))
    with pytest.warns(ConstantSignalWarning, match=r"channels \[1\]"):
        out = metrics.correlation(np.column_stack([Y, np.ones(4)]), np.column_stack([YHAT, Y]))
    assert not math.isnan(out[0]) and math.isnan(out[1])


def test_bad_shapes_and_values():
    with pytest.raises(ValueError, match=r"y has shape \(4,\) but yhat has shape \(3,\)"):
        metrics.rmse(Y, YHAT[:3])
    with pytest.raises(ValueError, match="non-finite value at index \\(2,\\)"):
        metrics.rmse(Y, np.array([1, 2, np.nan, 4]))
