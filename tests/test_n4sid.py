"""N4SID: exact recovery of a known state-space system, agreement with nfoursid, options, errors."""

from __future__ import annotations

import warnings

import control
import numpy as np
import pandas as pd
import pytest
import scipy.linalg

from estimators import N4SID
from estimators.n4sid import gap_order, singular_value_plot
from estimators.statespace import innovations_run
from sysid import IOData
from sysid.exceptions import UnstableModelWarning


def _system(seed: int = 3, feedthrough: bool = True):
    """A random stable 2x2 system of 6 states (three damped oscillations) in random coordinates."""
    rng = np.random.default_rng(seed)
    poles = [0.9 * np.exp(1j * 0.3), 0.8 * np.exp(1j * 1.1), 0.95 * np.exp(1j * 0.05)]
    blocks = [np.array([[p.real, p.imag], [-p.imag, p.real]]) for p in poles]
    T = rng.standard_normal((6, 6))
    A = T @ scipy.linalg.block_diag(*blocks) @ np.linalg.inv(T)
    B = rng.standard_normal((6, 2))
    C = rng.standard_normal((2, 6))
    D = rng.standard_normal((2, 2)) if feedthrough else np.zeros((2, 2))
    return A, B, C, D


def _data(A, B, C, D, n=2000, seed=0, noise=0.0, x0=None):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, B.shape[1]))
    x0 = np.zeros(A.shape[0]) if x0 is None else x0
    y, _, _ = innovations_run(A, B, C, D, None, u, None, x0)
    y = y + noise * rng.standard_normal(y.shape)
    return IOData(u=u, y=y, dt=0.01)


def _sorted_poles(z):
    z = np.asarray(z, dtype=complex)
    return z[np.lexsort((np.round(z.imag, 6), np.round(z.real, 6)))]


def test_noise_free_system_is_recovered_exactly():
    A, B, C, D = _system()
    data = _data(A, B, C, D)
    for weighting in ("moesp", "n4sid", "cva"):
        model = N4SID(horizon=10, feedthrough=True, weighting=weighting).fit(data)
        assert model.order_ == 6, weighting
        np.testing.assert_allclose(
            _sorted_poles(model.poles_), _sorted_poles(np.linalg.eigvals(A)), atol=1e-9
        )
        freqs = np.linspace(0.1, 49.0, 50)
        true = control.ss(A, B, C, D, 0.01)
        G_true = np.moveaxis(true.frequency_response(2 * np.pi * freqs).complex, -1, 0)
        np.testing.assert_allclose(model.frequency_response(freqs), G_true, rtol=1e-8, atol=1e-9)
        # and its simulation from an estimated initial state reproduces the data
        np.testing.assert_allclose(model.predict(data), data.y, atol=1e-8)


def test_agrees_with_nfoursid_on_noise_free_data():
    """Same singular values (MOESP = nfoursid's PO-MOESP), same order, poles equal to 1e-6."""
    nfoursid = pytest.importorskip("nfoursid.nfoursid")
    A, B, C, D = _system(seed=5)
    data = _data(A, B, C, D, seed=1)
    model = N4SID(horizon=10, feedthrough=True, weighting="moesp").fit(data)
    frame = pd.DataFrame(np.hstack([data.u, data.y]), columns=["u1", "u2", "y1", "y2"])
    peer = nfoursid.NFourSID(frame, output_columns=["y1", "y2"], input_columns=["u1", "u2"],
                             num_block_rows=10)  # fmt: skip
    peer.subspace_identification()
    sv = np.diagonal(peer.R32_decomposition.eigenvalues)
    np.testing.assert_allclose(sv / sv[0], model.singular_values_ / model.singular_values_[0],
                               atol=1e-12)  # fmt: skip
    assert gap_order(sv, sv.size - 1) == model.order_ == 6
    ss, _ = peer.system_identification(rank=model.order_)
    np.testing.assert_allclose(
        _sorted_poles(model.poles_), _sorted_poles(np.linalg.eigvals(ss.a)), atol=1e-6
    )
    np.testing.assert_allclose(model.D_, ss.d, atol=1e-6)


def test_several_experiments_with_their_own_initial_states():
    A, B, C, D = _system(feedthrough=False)
    rng = np.random.default_rng(7)
    exps = [_data(A, B, C, D, n=600, seed=s, x0=rng.standard_normal(6)) for s in range(3)]
    model = N4SID(horizon=8).fit(exps)
    assert model.order_ == 6
    np.testing.assert_allclose(
        _sorted_poles(model.poles_), _sorted_poles(np.linalg.eigvals(A)), atol=1e-8
    )
    # every experiment starts away from rest; its simulation still matches after the window
    for e in exps:
        k0 = model.n_initial_
        np.testing.assert_allclose(model.predict(e)[k0:], e.y[k0:], atol=1e-7)


def test_gap_order_picks_the_largest_ratio_and_ignores_round_off():
    s = np.array([1.0, 0.5, 0.2, 1e-15, 1e-16, 1e-17])
    assert gap_order(s, 5) == 3
    assert gap_order(s, 2) == 2  # within the allowed orders only: 0.5 / 0.2 > 1 / 0.5
    assert gap_order(np.array([1.0, 0.5, 0.4, 0.01]), 3) == 3


def test_noise_model_predicts_coloured_noise_better_than_simulation():
    """With process noise entering through K, one-step prediction beats simulation."""
    A, B, C, D = _system(feedthrough=False)
    rng = np.random.default_rng(2)
    # the Kalman gain of process noise Q and measurement noise R: a true innovations form
    Q, R = 0.05 * np.eye(6), 0.01 * np.eye(2)
    P = scipy.linalg.solve_discrete_are(A.T, C.T, Q, R)
    cov = C @ P @ C.T + R
    K = A @ P @ C.T @ np.linalg.inv(cov)
    n = 4000
    u = rng.standard_normal((n, 2))
    e = rng.multivariate_normal(np.zeros(2), cov, size=n)
    y, _, _ = innovations_run(A, np.hstack([B, K]), C, np.hstack([D, np.eye(2)]), None,
                              np.hstack([u, e]), None, np.zeros(6))  # fmt: skip
    data = IOData(u=u, y=y, dt=0.01)
    model = N4SID(order=6, horizon=10).fit(data)
    test = IOData(u=u[:2000], y=y[:2000], dt=0.01)
    sim = model.score(test)["rmse_db"].mean()
    one = model.score(test, horizon=1)["rmse_db"].mean()
    assert one < sim - 3.0
    # the predictor is stable and the innovations' covariance is near the true one
    assert np.max(np.abs(np.linalg.eigvals(model.A_ - model.K_ @ model.C_))) < 1.0
    np.testing.assert_allclose(model.noise_covariance_, cov, rtol=0.2, atol=0.05 * cov.max())
    # without a noise model it is an output-error model: one-step = simulation
    oe = N4SID(order=6, horizon=10, noise_model=False).fit(data)
    np.testing.assert_array_equal(oe.K_, 0.0)
    np.testing.assert_allclose(oe.predict(test, horizon=1), oe.predict(test), atol=1e-12)


def test_enforce_stability_gives_a_stable_model_and_says_so():
    """Maciejowski's padded shift: a stable A even on data from a marginal system."""
    rng = np.random.default_rng(0)
    n = 300
    u = rng.standard_normal((n, 1))
    # an integrator plus noise: the plain shift estimate sits on or beyond |z| = 1
    y = np.cumsum(u[:, 0])[:, None] + 0.5 * rng.standard_normal((n, 1))
    data = IOData(u=u, y=y, dt=1.0)
    stable = N4SID(order=2, horizon=5, enforce_stability=True).fit(data)
    assert stable.spectral_radius_ < 1.0
    plain = N4SID(order=2, horizon=5)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        plain.fit(data)
    if plain.spectral_radius_ >= 1.0:
        assert any(issubclass(w.category, UnstableModelWarning) for w in caught)
        assert stable.stabilized_
        assert "stability enforced" in stable.summary()


def test_bad_settings_raise_clear_errors():
    A, B, C, D = _system()
    data = _data(A, B, C, D, n=200)
    with pytest.raises(ValueError, match="order can be at most"):
        N4SID(order=30, horizon=5).fit(data)
    with pytest.raises(ValueError, match="weighting must be one of"):
        N4SID(weighting="pca").fit(data)
    with pytest.raises(ValueError, match="more than 80 samples per experiment"):
        N4SID(horizon=40).fit(data[:60])
    with pytest.raises(ValueError, match="horizon must be an integer >= 2"):
        N4SID(horizon=1).fit(data)
    with pytest.raises(TypeError, match="feedthrough must be True or False"):
        N4SID(feedthrough="yes").fit(data)


def test_summary_and_plot_show_the_singular_value_gap():
    A, B, C, D = _system()
    model = N4SID(horizon=10, feedthrough=True).fit(_data(A, B, C, D))
    text = model.summary()
    assert "<- order" in text and "largest singular-value gap" in text
    fig = singular_value_plot(model)
    assert fig.axes[0].get_legend_handles_labels()[1] == ["order 6"]


def test_control_export_matches_the_model():
    A, B, C, D = _system()
    model = N4SID(horizon=10, feedthrough=True).fit(_data(A, B, C, D))
    sys_ = model.to_control()
    assert isinstance(sys_, control.StateSpace) and sys_.dt == 0.01
    freqs = np.array([1.0, 7.0])
    G = np.moveaxis(sys_.frequency_response(2 * np.pi * freqs).complex, -1, 0)
    np.testing.assert_allclose(G, model.frequency_response(freqs), rtol=1e-10)
    H = model.noise_state_space()
    assert H.ninputs == 2 and np.allclose(H.D, np.eye(2))
