"""SSEST: the state-space prediction-error engine's gradient and coordinates, exact recovery,
identities with the polynomial prediction-error models, options and errors."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from estimators import ARMAX, N4SID, OE, SSEST, ss_pem
from sysid import IOData
from sysid.exceptions import ConvergenceWarning
from sysid.models.innovations import innovations_run
from tests.test_n4sid import _data, _sorted_poles, _system


def _layout_and_theta(seed: int = 0):
    rng = np.random.default_rng(seed)
    n, nu, ny = 4, 2, 2
    layout = ss_pem.Parameters(n, nu, ny, True, True, 2, True)
    A = np.array([[0.9, 0.2, 0, 0], [-0.2, 0.9, 0, 0], [0, 0, 0.5, 0.1], [0, 0, 0, -0.3]])
    theta = layout.pack(
        A,
        rng.standard_normal((n, nu)),
        rng.standard_normal((ny, n)),
        0.1 * rng.standard_normal((ny, nu)),
        0.1 * rng.standard_normal((n, ny)),
        [rng.standard_normal(n) for _ in range(2)],
    )
    data = [(rng.standard_normal((60, ny)), rng.standard_normal((60, nu))) for _ in range(2)]
    return layout, theta, data


def test_the_jacobian_is_the_derivative_of_the_prediction_errors():
    layout, theta, data = _layout_and_theta()
    _, J = ss_pem.errors_and_jacobian(layout, theta, data)
    h = 1e-6
    numeric = np.empty_like(J)
    for k in range(theta.size):
        up, down = theta.copy(), theta.copy()
        up[k] += h
        down[k] -= h
        e_up, _ = ss_pem.errors_and_jacobian(layout, up, data, jacobian=False)
        e_down, _ = ss_pem.errors_and_jacobian(layout, down, data, jacobian=False)
        numeric[:, k] = (e_up - e_down) / (2 * h)
    np.testing.assert_allclose(J, numeric, atol=1e-7 * np.abs(J).max())


def test_the_errors_alone_are_the_one_step_predictor_of_the_jacobian_run():
    """One predictor: the errors without the Jacobian are those of the sensitivity run, to the
    bit, and the one-step prediction errors ``y - ŷ`` of :func:`innovations_run`."""
    layout, theta, data = _layout_and_theta()
    alone, none = ss_pem.errors_and_jacobian(layout, theta, data, jacobian=False)
    with_jacobian, _ = ss_pem.errors_and_jacobian(layout, theta, data)
    assert none is None
    np.testing.assert_array_equal(alone, with_jacobian)
    A, B, C, D, K, x0 = layout.unpack(theta)
    predicted = [
        y - innovations_run(A, B, C, D, K, u, y, x)[0] for (y, u), x in zip(data, x0, strict=True)
    ]
    np.testing.assert_allclose(alone, np.concatenate([e.ravel() for e in predicted]), atol=1e-12)


def test_the_coordinate_free_basis_removes_exactly_the_similarity_transforms():
    layout, theta, data = _layout_and_theta()
    P = ss_pem.coordinate_free_basis(layout, theta)
    n = layout.n
    assert P.shape == (layout.n_parameters, layout.n_parameters - n * n)
    np.testing.assert_allclose(P.T @ P, np.eye(P.shape[1]), atol=1e-12)
    _, J = ss_pem.errors_and_jacobian(layout, theta, data)
    _, JP = ss_pem.errors_and_jacobian(layout, theta, data, basis=P)
    np.testing.assert_allclose(JP, J @ P, atol=1e-12 * np.abs(J).max())
    # a similarity transform changes no prediction error: J is zero along the orbit
    A, B, C, D, K, x0 = layout.unpack(theta)
    rng = np.random.default_rng(1)
    T = np.eye(n) + 0.3 * rng.standard_normal((n, n))
    Ti = np.linalg.inv(T)
    moved = layout.pack(T @ A @ Ti, T @ B, C @ Ti, D, T @ K, [T @ x for x in x0])
    e0, _ = ss_pem.errors_and_jacobian(layout, theta, data, jacobian=False)
    e1, _ = ss_pem.errors_and_jacobian(layout, moved, data, jacobian=False)
    np.testing.assert_allclose(e1, e0, atol=1e-10)
    orbit = np.column_stack(
        [
            layout.pack(E @ A - A @ E, E @ B, -C @ E, 0 * D, E @ K, [E @ x for x in x0])
            for E in np.eye(n * n).reshape(n * n, n, n)
        ]
    )
    np.testing.assert_allclose(J @ orbit, 0.0, atol=1e-9 * np.abs(J).max())
    np.testing.assert_allclose(P.T @ orbit, 0.0, atol=1e-10)


def test_a_noise_free_system_is_recovered_exactly():
    A, B, C, D = _system()
    data = _data(A, B, C, D)
    model = SSEST(order=6, horizon=10, feedthrough=True).fit(data)
    np.testing.assert_allclose(
        _sorted_poles(model.poles_), _sorted_poles(np.linalg.eigvals(A)), atol=1e-8
    )
    freqs = np.linspace(0.1, 49.0, 30)
    z = np.exp(2j * np.pi * freqs * 0.01)
    G = np.stack([C @ np.linalg.solve(zf * np.eye(6) - A, B) + D for zf in z])
    np.testing.assert_allclose(model.frequency_response(freqs), G, rtol=1e-7, atol=1e-8)
    assert model.converged_


def test_the_minimisation_returns_from_a_perturbed_model_to_the_truth():
    A, B, C, D = _system(feedthrough=False)
    data = _data(A, B, C, D, n=1500)
    start = N4SID(order=6, horizon=10, weighting="moesp").fit(data)
    layout = ss_pem.Parameters(6, 2, 2, False, True, 1, True)
    theta = layout.pack(start.A_, start.B_, start.C_, start.D_, start.K_, start.initial_states_)
    rng = np.random.default_rng(0)
    theta = theta * (1 + 0.02 * rng.standard_normal(theta.size))
    y, u = np.asarray(data.y), np.asarray(data.u)
    result = ss_pem.minimise(layout, theta, [(y, u)], np.eye(2), tol=1e-12, max_iter=200)
    assert result.initial_loss > 1e-4 and result.loss < 1e-16 * result.initial_loss, (
        result.stop_reason
    )
    Ah, Bh, Ch, _, _, _ = layout.unpack(result.theta)
    z = np.exp(2j * np.pi * np.array([0.7, 3.0, 11.0]) * 0.01)
    for zf in z:
        G = C @ np.linalg.solve(zf * np.eye(6) - A, B)
        Gh = Ch @ np.linalg.solve(zf * np.eye(6) - Ah, Bh)
        np.testing.assert_allclose(Gh, G, rtol=1e-7, atol=1e-9)


def _siso_armax(n: int = 3000, seed: int = 0) -> IOData:
    """y = B/A u + C/A e with A = 1 - 1.5q⁻¹ + 0.7q⁻², B = q⁻¹ + 0.5q⁻², C = 1 + 0.6q⁻¹."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    e = 0.3 * rng.standard_normal(n)
    y = np.zeros(n)
    for t in range(2, n):
        y[t] = 1.5 * y[t - 1] - 0.7 * y[t - 2] + u[t - 1] + 0.5 * u[t - 2] + e[t] + 0.6 * e[t - 1]
    return IOData(u=u[:, None], y=y[:, None], dt=0.01)


def test_single_output_ssest_is_armax_in_another_parameterisation():
    """Order 2 innovations form = ARMAX(2, 2, 2, nk=1): one criterion, one minimum."""
    data = _siso_armax()
    ss = SSEST(order=2, horizon=10, tol=1e-10).fit(data)
    armax = ARMAX(na=2, nb=2, nc=2, nk=1, tol=1e-12).fit(data)
    one_ss = ss.predict(data, horizon=1)[50:]
    one_armax = armax.predict(data, horizon=1)[50:]
    assert np.max(np.abs(one_ss - one_armax)) < 1e-4 * np.std(data.y)
    np.testing.assert_allclose(np.sort_complex(ss.poles_), np.sort_complex(armax.poles_), atol=1e-5)


def test_ssest_without_a_noise_model_is_the_output_error_model():
    data = _siso_armax(seed=1)
    ss = SSEST(order=2, horizon=10, noise_model=False, tol=1e-10).fit(data)
    oe = OE(nb=2, nf=2, nk=1, tol=1e-12).fit(data)
    assert not np.any(ss.K_)
    np.testing.assert_array_equal(ss.predict(data, horizon=1), ss.predict(data))
    sim_ss, sim_oe = ss.predict(data)[50:], oe.predict(data)[50:]
    assert np.max(np.abs(sim_ss - sim_oe)) < 1e-4 * np.std(data.y)


def test_the_prediction_error_fit_is_at_least_as_good_as_its_subspace_start():
    A, B, C, D = _system(feedthrough=False)
    rng = np.random.default_rng(3)
    u = rng.standard_normal((2000, 2))
    K = 0.3 * rng.standard_normal((6, 2))
    e = 0.2 * rng.standard_normal((2000, 2))
    y, _, _ = innovations_run(A, np.hstack([B, K]), C, np.hstack([D, np.eye(2)]), None,
                              np.hstack([u, e]), None, np.zeros(6))  # fmt: skip
    data = IOData(u=u, y=y, dt=0.01)
    model = SSEST(order=6, horizon=10).fit(data)
    one = model.score_table(data, horizon=1)["rmse_db"]
    start = model.start_.score_table(data, horizon=1)["rmse_db"]
    assert np.all(one <= start + 1e-9)
    assert model.loss_ <= model.initial_loss_ * (1 + 1e-12)
    assert model.n_identifiable_ == model.n_free_ - 36  # n² directions only change coordinates


def test_backcast_initial_states_reach_the_same_estimate():
    """Holding the initial states fixed in each step changes the search, not the minimum: on a
    record that does not start at rest the backcast fit has the loss and the frequency response
    of the one that projects them out, to the tolerance's resolution — a hundred times closer
    to it than the fit that assumes rest."""
    A, B, C, D = _system(feedthrough=False)
    rng = np.random.default_rng(5)
    data = _data(A, B, C, D, n=1500, noise=0.05, x0=rng.standard_normal(6))
    freqs = np.array([0.5, 2.0, 8.0])
    fits = {ic: SSEST(order=6, horizon=10, initial_condition=ic).fit(data)
            for ic in ("estimate", "backcast", "zero")}  # fmt: skip
    G = {ic: m.frequency_response(freqs) for ic, m in fits.items()}
    np.testing.assert_allclose(fits["backcast"].loss_, fits["estimate"].loss_, rtol=1e-5)
    gap = np.max(np.abs(G["backcast"] - G["estimate"]))
    assert gap < 0.01 * np.max(np.abs(G["zero"] - G["estimate"]))
    assert "initial states: backcast" in fits["backcast"].summary()


@pytest.mark.slow
def test_ssest_is_an_efficient_predictor_where_the_subspace_estimate_is_not():
    """Process noise through K and an ill-conditioned innovations covariance (eigenvalues about
    1.2 and 1700): on a fresh record SSEST's one-step error covariance has the determinant of the
    true innovations' (det^½ within 5 %), in every draw, where its N4SID start's is several times
    larger — the subspace estimate is consistent, not efficient."""
    import scipy.linalg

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

    def det_ratio(model, test):
        errors = (test.y - model.predict(test, horizon=1))[200:]
        return np.sqrt(np.linalg.det(np.cov(errors.T)) / np.linalg.det(cov))

    test = record(8000, 99)
    for seed in range(2):
        model = SSEST(order=6, horizon=10, weighting="moesp").fit(record(8000, seed))
        assert det_ratio(model, test) < 1.05
        assert det_ratio(model.start_, test) > 2.0


def test_summary_states_the_order_the_criterion_and_the_convergence():
    A, B, C, D = _system()
    model = SSEST(horizon=10).fit(_data(A, B, C, D, noise=0.01))
    text = model.summary()
    assert f"order: {model.order_} (chosen by N4SID: validation" in text
    assert "iterations" in text and model.stop_reason_ in text
    assert f"free entries: {model.n_free_}" in text


@pytest.mark.parametrize(
    ("params", "message"),
    [
        ({"initial_condition": "backward"}, "initial_condition must be one of"),
        ({"tol": -1.0}, "tol must be a positive number"),
        ({"max_iter": 2.5}, "max_iter must be an integer"),
        ({"weighting": "pca"}, "weighting must be one of"),
    ],
)
def test_bad_options_are_refused_by_name(params, message):
    A, B, C, D = _system()
    with pytest.raises(ValueError, match=message):
        SSEST(order=2, horizon=6, **params).fit(_data(A, B, C, D, n=200))


def test_more_parameters_than_prediction_errors_is_refused():
    A, B, C, D = _system()
    with pytest.raises(ValueError, match="free entries; the data give only"):
        SSEST(order=6, horizon=4, feedthrough=True).fit(_data(A, B, C, D, n=40))


@pytest.mark.slow
def test_ssest_improves_on_its_subspace_start_where_the_noise_is_coloured():
    """An innovations model with a Kalman gain (stable predictor), 1500 samples, four draws:
    the prediction-error estimate's frequency response is closer to the truth than the N4SID
    start's in every draw, and by a third or more on average."""
    import scipy.linalg

    A, B, C, D = _system(feedthrough=False)
    P = scipy.linalg.solve_discrete_are(A.T, C.T, 0.05 * np.eye(6), np.eye(2))
    K = A @ P @ C.T @ np.linalg.inv(C @ P @ C.T + np.eye(2))
    freqs = np.array([0.5, 2.0, 4.8, 10.0, 15.0, 30.0])
    z = np.exp(2j * np.pi * freqs * 0.01)
    G = np.stack([C @ np.linalg.solve(zf * np.eye(6) - A, B) for zf in z])

    def error(model):
        return np.linalg.norm(model.frequency_response(freqs) - G) / np.linalg.norm(G)

    ratios = []
    for seed in range(4):
        rng = np.random.default_rng(seed)
        u = rng.standard_normal((1500, 2))
        e = 0.5 * rng.standard_normal((1500, 2))
        y, _, _ = innovations_run(A, np.hstack([B, K]), C, np.hstack([D, np.eye(2)]), None,
                                  np.hstack([u, e]), None, np.zeros(6))  # fmt: skip
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", ConvergenceWarning)  # the stop is stated; see below
            model = SSEST(order=6, horizon=10, weighting="moesp").fit(IOData(u=u, y=y, dt=0.01))
        ratios.append(error(model) / error(model.start_))
    assert max(ratios) < 1.0 and np.mean(ratios) < 2 / 3, ratios
