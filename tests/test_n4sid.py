"""N4SID: exact recovery of a known state-space system, agreement with nfoursid, options, errors."""

from __future__ import annotations

import warnings

import control
import numpy as np
import pandas as pd
import pytest
import scipy.linalg

from estimators import N4SID, SSEST
from estimators import n4sid as n4sid_module
from estimators.n4sid import (
    ORDER_TOLERANCE_DB,
    SHIFT_BRACKET,
    SHIFT_TOLERANCE,
    STABLE_RADIUS,
    gap_order,
    singular_value_plot,
)
from sysid import IOData
from sysid.exceptions import OrderSelectionWarning, RankDeficientWarning, UnstableModelWarning
from sysid.models.innovations import innovations_run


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


def test_one_step_prediction_is_near_the_kalman_predictor_of_the_true_system():
    """K fitted to the long autoregression's impulse response predicts one step ahead within
    15 % of the optimal total error variance (the trace: the dominant direction) on a fresh
    record, in every draw. In the small direction it is not efficient (its determinant is
    several times the optimum's): SSEST's test holds that one."""
    A, B, C, D = _system(feedthrough=False)
    P = scipy.linalg.solve_discrete_are(A.T, C.T, 0.05 * np.eye(6), 0.01 * np.eye(2))
    cov = C @ P @ C.T + 0.01 * np.eye(2)
    K = A @ P @ C.T @ np.linalg.inv(cov)

    def record(n, seed):
        rng = np.random.default_rng(seed)
        u = rng.standard_normal((n, 2))
        e = rng.multivariate_normal(np.zeros(2), cov, size=n)
        y, _, _ = innovations_run(A, np.hstack([B, K]), C, np.hstack([D, np.eye(2)]), None,
                                  np.hstack([u, e]), None, np.zeros(6))  # fmt: skip
        return IOData(u=u, y=y, dt=0.01)

    test = record(8000, 99)
    for seed in range(3):
        model = N4SID(order=6, horizon=10, weighting="moesp").fit(record(8000, seed))
        errors = (test.y - model.predict(test, horizon=1))[200:]
        assert np.trace(np.cov(errors.T)) / np.trace(cov) < 1.15


def test_a_growing_residual_autoregression_gives_no_noise_model_and_says_so():
    """Residuals that grow (r(t) = 1.01ᵗ) have an unstable autoregression: its impulse response
    is no noise model, so K is zero and a warning says why."""
    from sysid.exceptions import UnstableModelWarning
    from sysid.models.innovations import impulse_matrices as _impulse

    A, B, C, D = _system(feedthrough=False)
    model = N4SID(order=6, horizon=10, weighting="moesp").fit(_data(A, B, C, D, noise=0.1))
    t = np.arange(1000)
    growing = np.column_stack([1.01**t, 0.5 * 1.01**t]) * (1 + 0.01 * np.sin(t))[:, None]
    with pytest.warns(UnstableModelWarning, match="autoregression of the simulation residuals"):
        K, _, note = model._kalman_gain([growing], [growing], [_impulse(model.A_, model.C_, 1000)])
    np.testing.assert_array_equal(K, 0.0)
    assert "unstable" in note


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
    sim = model.score_table(test)["rmse_db"].mean()
    one = model.score_table(test, horizon=1)["rmse_db"].mean()
    assert one < sim - 3.0
    # the predictor is stable and the innovations' covariance is near the true one
    assert np.max(np.abs(np.linalg.eigvals(model.A_ - model.K_ @ model.C_))) < 1.0
    np.testing.assert_allclose(model.noise_covariance_, cov, rtol=0.2, atol=0.05 * cov.max())
    # without a noise model it is an output-error model: one-step = simulation
    oe = N4SID(order=6, horizon=10, noise_model=False).fit(data)
    np.testing.assert_array_equal(oe.K_, 0.0)
    np.testing.assert_allclose(oe.predict(test, horizon=1), oe.predict(test), atol=1e-12)


def test_enforce_stability_gives_a_stable_model_and_says_so():
    """An integrator plus noise: the plain shift estimate sits beyond |z| = 1, the default not."""
    rng = np.random.default_rng(0)
    n = 300
    u = rng.standard_normal((n, 1))
    y = np.cumsum(u[:, 0])[:, None] + 0.5 * rng.standard_normal((n, 1))
    data = IOData(u=u, y=y, dt=1.0)
    stable = N4SID(order=2, horizon=5).fit(data)  # enforce_stability is the default
    assert stable.spectral_radius_ <= STABLE_RADIUS + 1e-12
    plain = N4SID(order=2, horizon=5, enforce_stability=False)
    with pytest.warns(UnstableModelWarning, match="unstable"):
        plain.fit(data)
    assert plain.spectral_radius_ >= 1.0  # the integrator, pushed outward by the noise
    assert stable.stabilized_ and "stability enforced" in stable.summary()
    assert not plain.stabilized_


def test_the_regularised_shift_moves_the_poles_no_further_than_stability_needs():
    """Van Gestel et al.'s Tikhonov shift: stable, within the tolerance of the radius, minimal.

    Over random shift problems whose least-squares A is unstable, the
    regularised A has its largest pole at most at the radius and (unless the
    largest pole jumps as c grows) within SHIFT_TOLERANCE of it; a smaller c
    (by more than SHIFT_BRACKET) leaves a pole outside; a stable problem is
    returned unchanged with c = 0.
    """
    rng = np.random.default_rng(5)
    radius = n4sid_module.STABLE_RADIUS
    solved = 0
    for _ in range(40):
        n = int(rng.integers(2, 25))
        upper = rng.standard_normal((3 * n, n))
        lower = upper @ (rng.standard_normal((n, n)) * rng.uniform(0.5, 1.3) / np.sqrt(n))
        lower += 0.1 * rng.standard_normal(lower.shape)
        A_ls = np.linalg.lstsq(upper, lower, rcond=None)[0]
        A, c = n4sid_module.regularised_shift(upper, lower)
        r = np.max(np.abs(np.linalg.eigvals(A)))
        if np.max(np.abs(np.linalg.eigvals(A_ls))) <= radius:
            assert c == 0.0
            np.testing.assert_allclose(A, A_ls, atol=1e-10)
            continue
        solved += 1
        assert c > 0 and r <= radius + 1e-12
        smaller = np.linalg.solve(upper.T @ upper + c / SHIFT_BRACKET * np.eye(n), upper.T @ lower)
        near = r >= radius * np.exp(-SHIFT_TOLERANCE)
        assert near or np.max(np.abs(np.linalg.eigvals(smaller))) > radius
        np.testing.assert_allclose(
            A, np.linalg.solve(upper.T @ upper + c * np.eye(n), upper.T @ lower), atol=1e-8
        )
        # a guess (another order's c) changes nothing but where the search starts
        A_g, c_g = n4sid_module.regularised_shift(upper, lower, guess=10 * c)
        assert np.max(np.abs(np.linalg.eigvals(A_g))) <= radius + 1e-12
        assert c_g / c < SHIFT_BRACKET**2 or np.max(np.abs(np.linalg.eigvals(A_g))) >= (
            radius * np.exp(-SHIFT_TOLERANCE)
        )
    assert solved >= 10


def test_the_coarse_to_fine_order_search_finds_what_the_full_search_finds():
    """On loss curves that fall to a plateau (with noise): the full search's pick, or one as good.

    Over 200 random curves the pick is that of a visit of every order on most,
    and elsewhere within 0.6 dB of the lowest loss; the search visits about
    half the orders; step 1 visits all.
    """
    rng = np.random.default_rng(2)
    top = 38
    visits, same = [], 0
    for _ in range(200):
        knee = int(rng.integers(3, 30))
        n = np.arange(1, top + 1)
        curve = -30 * np.minimum(n, knee) / knee + rng.normal(0, rng.uniform(0.01, 0.3), top)
        curve[knee:] -= rng.uniform(0, 0.02) * (n[knee:] - knee)  # a slow slope after the knee
        full = n4sid_module._parsimonious(curve, list(n))
        seen = n4sid_module.searched_orders(lambda k, c=curve: float(c[k - 1]), top)
        orders = sorted(seen)
        assert all(seen[k] == curve[k - 1] for k in orders)
        pick = n4sid_module._parsimonious(np.array([seen[k] for k in orders]), orders)
        visits.append(len(seen))
        same += pick == full
        assert curve[pick - 1] <= curve.min() + 0.6, (pick, full)
    assert same >= 0.6 * 200
    assert np.mean(visits) < 0.7 * top
    assert sorted(n4sid_module.searched_orders(lambda k: -float(k), top, step=1)) == list(
        range(1, top + 1)
    )


def test_modal_regressors_span_the_state_space_regressors():
    """The output-error least squares for x0, B, D gives the same fit in either basis."""
    A, B, C, D = _system()
    data = _data(A, B, C, D, noise=0.05)
    u, y = np.asarray(data.u, float), np.asarray(data.y, float)
    from sysid.models.innovations import impulse_matrices as _impulse

    for feedthrough in (False, True):
        state = n4sid_module._regressors(A, C, [u], [_impulse(A, C, len(u))], feedthrough)[0]
        modal = n4sid_module._modal_regressors(A, C, [u], feedthrough)
        assert modal is not None
        fits = []
        for phi in (state, modal[0]):
            X = phi.reshape(len(u) * 2, -1)
            theta = np.linalg.lstsq(X, y.reshape(-1), rcond=None)[0]
            fits.append(X @ theta)
        np.testing.assert_allclose(fits[0], fits[1], atol=1e-9 * np.abs(y).max())
    # nearly repeated poles: the modal basis is refused (the state-space one is used)
    J = np.array([[0.9, 1.0], [0.0, 0.9 + 1e-9]])
    assert n4sid_module._modal_regressors(J, np.ones((1, 2)), [u[:, :1]], False) is None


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
    model = N4SID(horizon=10, feedthrough=True, order_selection="gap").fit(_data(A, B, C, D))
    text = model.summary()
    assert "<- order" in text and "largest singular-value gap" in text
    fig = singular_value_plot(model)
    assert fig.axes[0].get_legend_handles_labels()[1] == ["order 6"]


def test_summary_shows_how_validation_chose_the_order_and_the_weighting():
    A, B, C, D = _system()
    model = N4SID(horizon=10, feedthrough=True, weighting="auto")
    model.fit(_data(A, B, C, D, noise=0.05))
    text = model.summary()
    assert "held-out simulation" in text and "weighting" in model.order_note_
    assert set(model.validation_losses_) == {"moesp", "cva", "n4sid"}
    losses = model.validation_losses_[model.weighting_]
    assert losses.shape == (9 * 2,)  # orders 1 .. (horizon - 1) * ny; NaN: not visited
    visited = ~np.isnan(losses)
    assert visited[0] and visited[-1] and visited[model.order_ - 1]
    # the chosen order is the smallest visited within the stated tolerance of the best
    best = np.nanmin(losses)
    assert losses[model.order_ - 1] <= best + ORDER_TOLERANCE_DB
    below = losses[: model.order_ - 1]
    assert np.all(below[~np.isnan(below)] > best + ORDER_TOLERANCE_DB)
    assert "     ·" in text or visited.all()
    for w, row in model.validation_losses_.items():
        assert w in text and f"{row[0]:6.1f}" in text


def test_too_little_data_to_validate_warns_and_says_which_rule_was_used():
    A, B, C, D = _system()
    data = _data(A, B, C, D, n=120)  # enough for one fit, not for one on 70 % of it
    with pytest.warns(OrderSelectionWarning, match="cannot be validated"):
        model = N4SID(horizon=10).fit(data)
    assert "too little data to validate" in model.summary()


def test_no_numpy_warning_leaks_from_a_fit_at_a_too_high_order():
    A, B, C, D = _system()
    data = _data(A, B, C, D, n=600, noise=0.01)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for w in ("moesp", "cva", "n4sid"):
            N4SID(horizon=10, weighting=w).fit(data)
        try:
            N4SID(order=18, horizon=10).fit(data)
        except ValueError as exc:  # an order so high that C A^t overflows: said, not leaked
            assert "overflows" in str(exc)
        # an unstable plant (a real pole at 1.02) over 12 500 samples: the identified A's
        # response grows past 1e100, named as the cause (not as missing excitation)
        A2 = scipy.linalg.block_diag(A, [[1.02]])
        B2, C2 = np.vstack([B, [[1.0, 0.5]]]), np.hstack([C, [[1.0], [0.3]]])
        with pytest.raises(ValueError, match=r"unstable enough that C Aᵗ overflows"):
            N4SID(order=7, horizon=10).fit(_data(A2, B2, C2, D, n=12500))
    # numpy's floating-point warnings are plain RuntimeWarnings; the toolkit's are subclasses
    leaked = [str(w.message) for w in caught if w.category is RuntimeWarning]
    assert not leaked, leaked
    assert not any(issubclass(w.category, RankDeficientWarning) for w in caught)


@pytest.mark.slow
def test_frequency_response_uncertainty_matches_the_spread_over_noise_draws():
    """SSEST's delta-method std is within 1.5x of Monte Carlo's; N4SID's is a lower bound.

    ``N4SID(covariance=True)`` keeps the prediction-error covariance at its
    estimate: what an efficient estimate would scatter. The subspace estimate
    scatters more, never less (up to the Monte Carlo error).
    """
    A, B, C, D = _system(feedthrough=False)
    freqs = np.array([0.5, 4.8, 15.0])
    z = np.exp(2j * np.pi * freqs * 0.01)
    G = np.stack([C @ np.linalg.solve(zf * np.eye(6) - A, B) for zf in z])
    ratios = {}
    for name, make in (
        ("N4SID", lambda: N4SID(order=6, horizon=10, weighting="moesp", covariance=True)),
        ("SSEST", lambda: SSEST(order=6, horizon=10, weighting="moesp")),
    ):
        errors, predicted = [], []
        for seed in range(24):
            m = make().fit(_data(A, B, C, D, n=1500, seed=seed, noise=0.3))
            errors.append(np.abs(m.frequency_response(freqs) - G) ** 2)
            predicted.append(m.frequency_response_std(freqs))
        ratios[name] = np.median(predicted, axis=0) / np.sqrt(np.mean(errors, axis=0))
    assert np.all((ratios["SSEST"] > 1 / 1.5) & (ratios["SSEST"] < 1.5)), ratios["SSEST"]
    # a lower bound: never above the spread by more than the Monte Carlo error of 24 draws
    assert np.all(ratios["N4SID"] < 1.3) and np.median(ratios["N4SID"]) < 1.0, ratios["N4SID"]


def test_without_a_covariance_the_uncertainty_is_refused_by_name():
    A, B, C, D = _system()
    model = N4SID(order=6, horizon=10).fit(_data(A, B, C, D))
    with pytest.raises(AttributeError, match="covariance=True"):
        model.frequency_response_std([1.0])


def test_control_export_matches_the_model():
    A, B, C, D = _system()
    model = N4SID(horizon=10, feedthrough=True).fit(_data(A, B, C, D))
    sys_, H, cov = model.to_control()
    assert isinstance(sys_, control.StateSpace) and sys_.dt == 0.01
    freqs = np.array([1.0, 7.0])
    G = np.moveaxis(sys_.frequency_response(2 * np.pi * freqs).complex, -1, 0)
    np.testing.assert_allclose(G, model.frequency_response(freqs), rtol=1e-10)
    assert isinstance(H, control.StateSpace) and H.ninputs == 2 and np.allclose(H.D, np.eye(2))
    np.testing.assert_array_equal(H.B, model.K_)
    np.testing.assert_array_equal(cov, model.noise_covariance_)


def _bench_module():
    """``bench/bench_classical.py``, which makes the task the SLICOT fixture was computed on."""
    import importlib.util
    import sys
    from pathlib import Path

    bench = Path(__file__).resolve().parents[1] / "bench"
    sys.path.insert(0, str(bench))
    try:
        spec = importlib.util.spec_from_file_location(
            "bench_classical", bench / "bench_classical.py"
        )
        module = importlib.util.module_from_spec(spec)
        spec.loader.exec_module(module)
    finally:
        sys.path.remove(str(bench))
    return module


def test_agrees_with_slicot_on_the_benchmark_task():
    """SLICOT's n4sid and moesp (Octave control, committed fixture) and ours: one model.

    On the 20-state task with 1 % output noise the MOESP weighting gives the
    same A and C as SLICOT's routines (poles to 1e-8); B and D, which ours
    fits by simulation least squares and SLICOT from the R factor, agree to
    the noise's 1e-2 level in the frequency response.
    """
    import json

    bench = _bench_module()
    fixture = json.loads(bench.SLICOT_FIXTURE.read_text())
    model = N4SID(order=20, horizon=21, weighting="moesp").fit(bench.n4sid_data())
    ours = _sorted_poles(model.poles_)
    G = model.frequency_response(bench.FIXTURE_FREQS)
    for method in ("n4sid", "moesp"):
        r = fixture[method]
        theirs = _sorted_poles(np.array(r["poles_real"]) + 1j * np.array(r["poles_imag"]))
        np.testing.assert_allclose(ours, theirs, atol=1e-8)
        G_slicot = (np.array(r["frf_real"]) + 1j * np.array(r["frf_imag"])).reshape(
            (bench.FIXTURE_FREQS.size, 2, 2), order="F"
        )
        assert np.linalg.norm(G - G_slicot) / np.linalg.norm(G_slicot) < 1e-2


def test_the_projection_on_the_past_does_not_depend_on_round_off_when_inputs_are_copies():
    """Delayed copies of one input make Hankel rows dependent; their round-off adds no direction.

    Summing the data in another order (a permutation of the Hankel columns, as
    another BLAS kernel would) changes only round-off. A plain QR turns each
    dependent row's round-off residual into a direction of its own and moves
    the future outputs' share along it into the past: their projection on the
    past changes by 1e-3 of its size. Left out, the rows change nothing, and
    ``L Lᵀ = H Hᵀ`` still holds.
    """
    rng = np.random.default_rng(0)
    n, i = 3000, 6
    u1 = rng.standard_normal(n + 3)
    u = np.column_stack([u1[3:], u1[:-3]])  # the second input: the first 3 samples later
    y = np.column_stack(
        [np.convolve(u[:, 0], [1, 0.5, 0.2])[:n] + np.convolve(u[:, 1], [0.3, -0.4])[:n],
         np.convolve(u[:, 1], [1, 0.7])[:n]]
    ) + 0.05 * rng.standard_normal((n, 2))  # fmt: skip
    j = n - 2 * i + 1
    U, Y = n4sid_module._hankel(u, 2 * i, j), n4sid_module._hankel(y, 2 * i, j)
    mi = li = 2 * i
    H = np.vstack([U[mi:], U[:mi], Y[:li], Y[li:]]) / np.sqrt(j)
    past = slice(mi, 2 * mi + li)

    def projection(L):
        L32 = L[2 * mi + li :, past]
        return L32 @ L32.T

    one = n4sid_module._lq_of_rows(H, checked=2 * mi)
    other = n4sid_module._lq_of_rows(H[:, rng.permutation(j)], checked=2 * mi)
    assert np.count_nonzero(~one.any(axis=0)) >= 3  # the copied rows: zero columns
    np.testing.assert_allclose(one @ one.T, H @ H.T, atol=1e-12)
    scale = np.abs(projection(one)).max()
    assert np.abs(projection(one) - projection(other)).max() < 1e-12 * scale
