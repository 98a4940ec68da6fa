"""IV4: consistent where least squares is biased, exact on noise-free data, honest about rank."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from estimators import ARX, IV
from sysid import IOData, lti
from sysid.exceptions import RankDeficientWarning
from sysid.testing.data import conformance_system

A, B = [1.0, -1.5, 0.7], [0.0, 1.0, 0.5]
TRUE = np.array([-1.5, 0.7, 1.0, 0.5])


def _coloured(n: int, seed: int) -> IOData:
    """An ARX(2, 2, 1) system whose equation error is a moving average (not white)."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    v = 0.5 * scipy.signal.lfilter([1.0, 0.9, 0.5], [1.0], rng.standard_normal(n))
    y = scipy.signal.lfilter(B, A, u) + scipy.signal.lfilter([1.0], A, v)
    return IOData(u=u[:, None], y=y[:, None], dt=1.0)


def _bias(est, n: int, seeds: range) -> np.ndarray:
    return np.mean([type(est)(2, 2, 1).fit(_coloured(n, s)).theta_[:, 0] for s in seeds], 0) - TRUE


@pytest.mark.slow
def test_iv_bias_shrinks_with_n_where_least_squares_does_not():
    seeds = range(12)
    arx_small, arx_large = _bias(ARX(), 1000, seeds), _bias(ARX(), 30000, seeds)
    iv_small, iv_large = _bias(IV(), 1000, seeds), _bias(IV(), 30000, seeds)
    # least squares: the same bias at every N (well beyond its standard error)
    assert np.abs(arx_large[:2]).min() > 0.05
    np.testing.assert_allclose(arx_large, arx_small, atol=0.02)
    # IV: the bias is within the shrinking sampling error, and shrinks with N
    assert np.abs(iv_small).max() < 0.02
    assert np.abs(iv_large).max() < 0.004
    assert np.abs(iv_large).max() < np.abs(iv_small).max()


def test_noise_free_data_give_the_system_exactly():
    """SISO and a MIMO system with a full matrix A (cross-output terms): θ to round-off."""
    rng = np.random.default_rng(0)
    u = rng.standard_normal((600, 2))
    y = scipy.signal.lfilter(B, A, u[:, 0])[:, None]
    exact = IV(2, 2, 1).fit(IOData(u=u[:, :1], y=y, dt=1.0))
    np.testing.assert_allclose(exact.theta_[:, 0], TRUE, atol=1e-10)
    Am, Bm = conformance_system()
    data = IOData(u=u, y=lti.simulate(Am, Bm, u), dt=0.01)
    mimo = IV(2, 2, 1).fit(data)
    np.testing.assert_allclose(mimo.A_, Am, atol=1e-10)
    np.testing.assert_allclose(mimo.B_, Bm, atol=1e-10)


@pytest.mark.filterwarnings("ignore::sysid.exceptions.IdentifiabilityWarning")
def test_delayed_copy_inputs_are_reported_rank_deficient():
    rng = np.random.default_rng(1)
    u1 = rng.standard_normal(800)
    u = np.column_stack([u1, np.concatenate([np.zeros(3), u1[:-3]])])
    y = scipy.signal.lfilter(B, A, u[:, 0]) + scipy.signal.lfilter([0, 0.3], [1, -0.5], u[:, 1])
    with pytest.warns(RankDeficientWarning, match="instrument matrix"):
        IV(2, 5, 1).fit(IOData(u=u, y=y[:, None], dt=1.0))


def test_summary_has_standard_errors_that_match_the_scatter():
    fits = [IV(2, 2, 1).fit(_coloured(2000, s)) for s in range(40)]
    scatter = np.std([f.theta_[:, 0] for f in fits], axis=0)
    reported = np.mean([f.std_errors_[:, 0] for f in fits], axis=0)
    np.testing.assert_allclose(reported, scatter, rtol=0.35)
    text = fits[0].summary()
    assert "IV4" in text and "std err" in text and "-y1(k-1)" in text
    assert fits[0].__sysid_tags__().error_criterion == "instrumental variables"
