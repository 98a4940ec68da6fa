"""The measured frequency response: exact on periodic data, honest bounds, singular inputs said."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.signal

from sysid import IOData
from sysid.exceptions import IdentifiabilityWarning
from sysid.frequency import frequency_response_estimate, frequency_response_plot

# a 2x2 FIR system: G_ij(q) = Σ_l h_ij[l] q^-l
H = np.array(
    [[[1.0, 0.5, -0.2, 0.1], [0.0, 0.3, 0.2, 0.0]], [[0.0, -0.4, 0.1, 0.05], [0.8, 0.0, 0.3, -0.1]]]
)


def _true(freqs, dt):
    z = np.exp(-2j * np.pi * np.asarray(freqs) * dt)
    powers = z[:, None] ** np.arange(H.shape[2])
    return np.einsum("fl,ijl->fij", powers, H)


def _respond(u):
    y = np.zeros((u.shape[0], 2))
    for i in range(2):
        for j in range(2):
            y[:, i] += scipy.signal.lfilter(H[i, j], [1.0], u[:, j])
    return y


def _periodic_experiments(period=128, count=4, seed=0):
    """Steady-state periods: one segment each, so the DFT relation Y = G U holds exactly."""
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(count):
        one = rng.standard_normal((period, 2))
        u = np.vstack([one, one])
        y = _respond(u)
        out.append(IOData(u=u[period:], y=y[period:], dt=0.01))
    return out


def test_periodic_noise_free_data_give_the_system_exactly():
    exps = _periodic_experiments()
    for method in ("H1", "H2"):
        est = frequency_response_estimate(exps, nperseg=128, window="boxcar", overlap=0.0,
                                          method=method)  # fmt: skip
        f = est.freqs[1:]
        np.testing.assert_allclose(est.G[1:], _true(f, 0.01), atol=1e-10)
        np.testing.assert_allclose(est.multiple_coherence[1:], 1.0, atol=1e-10)
        assert est.n_segments == 4 and not est.singular[1:].any()


def test_confidence_circles_cover_at_their_level():
    """White inputs, output noise: the 95 % circles hold the true G at about 95 % of bins."""
    hits, total = 0, 0
    for seed in range(4):
        rng = np.random.default_rng(seed)
        u = rng.standard_normal((8192, 2))
        y = _respond(u) + 0.3 * rng.standard_normal((8192, 2))
        est = frequency_response_estimate(IOData(u=u, y=y, dt=0.01), nperseg=256, level=0.95)
        inside = np.abs(est.G - _true(est.freqs, 0.01)) <= est.radius
        hits += int(inside[1:-1].sum())
        total += inside[1:-1].size
    assert 0.92 <= hits / total <= 0.98


def test_multiple_coherence_is_the_explained_share():
    rng = np.random.default_rng(3)
    u = rng.standard_normal((16384, 1))
    y = 2.0 * np.concatenate([[0.0], u[:-1, 0]])[:, None] + rng.standard_normal((16384, 1))
    est = frequency_response_estimate(IOData(u=u, y=y, dt=1.0), nperseg=256)
    assert abs(np.mean(est.multiple_coherence[1:-1]) - 4.0 / 5.0) < 0.02
    np.testing.assert_allclose(est.coherence[:, 0, 0], est.multiple_coherence[:, 0], atol=1e-12)


def test_delayed_copy_inputs_are_singular_and_said():
    rng = np.random.default_rng(4)
    u1 = scipy.signal.lfilter(*scipy.signal.butter(4, 0.3), rng.standard_normal(4000))
    u = np.column_stack([u1, np.concatenate([np.zeros(5), u1[:-5]])])
    data = IOData(u=u, y=_respond(u), dt=0.01)
    with pytest.warns(IdentifiabilityWarning, match="input spectral matrix is singular"):
        est = frequency_response_estimate(data)
    passband = (est.freqs > 0) & (est.freqs < 0.2 * 50)
    assert est.singular[passband].mean() > 0.9
    assert np.isnan(est.G[est.singular]).all()
    assert est.input_coherence[passband].min() > 0.98


def test_bad_arguments_raise():
    exps = _periodic_experiments()
    with pytest.raises(ValueError, match="H2' needs as many outputs"):
        frequency_response_estimate(
            IOData(u=exps[0].u, y=exps[0].y[:, :1], dt=0.01), nperseg=32, method="H2"
        )
    with pytest.raises(ValueError, match="longer than the shortest"):
        frequency_response_estimate(exps, nperseg=512)
    with pytest.raises(ValueError, match="method must be one of"):
        frequency_response_estimate(exps, method="H3")
    with pytest.raises(ValueError, match="overlap must lie"):
        frequency_response_estimate(exps, overlap=1.0)
    with pytest.raises(ValueError, match=r"data\[1\] has dt"):
        frequency_response_estimate([exps[0], exps[1].replace(dt=0.02)])
    with pytest.raises(ValueError, match="equivalent averages"):
        frequency_response_estimate(exps[0], nperseg=128)


def test_plot_draws_every_path_with_phase():
    rng = np.random.default_rng(0)
    u = rng.standard_normal((2048, 2))
    est = frequency_response_estimate(IOData(u=u, y=_respond(u), dt=0.01))
    fig = frequency_response_plot(est, {"true": (est.freqs[1:], _true(est.freqs[1:], 0.01))})
    assert len(fig.axes) == 8


def test_frequencies_without_input_power_are_not_estimated():
    rng = np.random.default_rng(5)
    sos = scipy.signal.butter(8, 0.2, output="sos")  # nothing above 0.2 of Nyquist
    u = scipy.signal.sosfiltfilt(sos, rng.standard_normal((8192, 2)), axis=0)
    y = _respond(u) + 1e-3 * rng.standard_normal((8192, 2))
    est = frequency_response_estimate(IOData(u=u, y=y, dt=0.01), nperseg=256)
    high = est.freqs > 0.4 * 50
    assert not est.excited[high].any() and np.isnan(est.G[high]).all()
    low = (est.freqs > 0) & (est.freqs < 0.15 * 50)
    assert est.excited[low].all()
    np.testing.assert_allclose(est.G[low], _true(est.freqs[low], 0.01), rtol=0.02, atol=0.02)
