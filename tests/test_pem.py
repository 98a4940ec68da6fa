"""OE, ARMAX and BJ: the engine's gradient, exact recovery, SIPPY at the same optimum, honest
confidence intervals, predictions that are the model's, stability and stopping."""

from __future__ import annotations

import warnings

import control
import numpy as np
import pytest
import scipy.signal

from estimators import ARMAX, BJ, OE, pem
from estimators.pem import PolynomialOrders, Polynomials
from sysid import IOData, lti
from sysid.exceptions import ConvergenceWarning

B1, F1 = [0.0, 0.5, 0.3], [1.0, -1.2, 0.5]  # B = q⁻¹ (0.5 + 0.3 q⁻¹), F poles |z| = 0.71
B2, F2 = [0.0, 0.0, -0.4], [1.0, -0.6]  # nk = 2
C1, D1 = [1.0, 0.4], [1.0, -0.7]


def _siso(kind: str, n: int, seed: int, sigma: float = 0.1, rest: int = 0) -> IOData:
    """Data from a known SISO OE, ARMAX or BJ system (``rest`` leading samples at rest)."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal(n)
    e = sigma * rng.standard_normal(n)
    u[:rest] = 0.0
    e[:rest] = 0.0
    if kind == "oe":
        y = scipy.signal.lfilter(B1, F1, u) + e
    elif kind == "armax":
        y = scipy.signal.lfilter(B1, F1, u) + scipy.signal.lfilter(C1, F1, e)
    else:
        y = scipy.signal.lfilter(B1, F1, u) + scipy.signal.lfilter(C1, D1, e)
    return IOData(u=u[:, None], y=y[:, None], dt=1.0)


TRUE = {
    "oe": (OE(2, 2, 1), [0.5, 0.3, -1.2, 0.5]),
    "armax": (ARMAX(2, 2, 1, 1), [-1.2, 0.5, 0.5, 0.3, 0.4]),
    "bj": (BJ(2, 1, 1, 2, 1), [0.5, 0.3, 0.4, -0.7, -1.2, 0.5]),
}


#: A 2x2 system with one denominator per output (poles |z| = 0.95 and 0.92): shared modes.
SHARED_F = [np.real(np.poly([0.95 * np.exp(0.3j), 0.95 * np.exp(-0.3j)])),
            np.real(np.poly([0.92 * np.exp(0.7j), 0.92 * np.exp(-0.7j)]))]  # fmt: skip
SHARED_B = [[[0, 0.5, 0.2], [0, -0.3, 0.4]], [[0, 0.2, -0.1], [0, 0.6, 0.25]]]


def _shared_pole_data(n: int, seed: int) -> IOData:
    """20 % output noise (of each output's standard deviation), white inputs."""
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, 2))
    y0 = np.column_stack([
        sum(scipy.signal.lfilter(SHARED_B[i][j], SHARED_F[i], u[:, j]) for j in range(2))
        for i in range(2)
    ])  # fmt: skip
    y = y0 + 0.2 * y0.std(axis=0) * rng.standard_normal(y0.shape)
    return IOData(u=u, y=y, dt=1.0)


def _shared_pole_output(n: int, seed: int):
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, 2))
    y0 = sum(scipy.signal.lfilter(SHARED_B[0][j], SHARED_F[0], u[:, j]) for j in range(2))
    sigma = 0.2 * y0.std()
    return (y0 + sigma * rng.standard_normal(n), u), sigma**2


def _shared_pole_error(G: np.ndarray, freqs: np.ndarray) -> float:
    """Relative frequency-response error against the truth, all four paths together."""
    z = np.exp(2j * np.pi * freqs)
    T = np.empty_like(G)
    for i in range(2):
        for j in range(2):
            T[:, i, j] = np.polyval(SHARED_B[i][j][::-1], 1 / z) / np.polyval(
                SHARED_F[i][::-1], 1 / z
            )
    return float(np.sqrt(np.sum(np.abs(G - T) ** 2) / np.sum(np.abs(T) ** 2)))


# ---------------------------------------------------------------- the engine
ORDERS = PolynomialOrders(na=2, nb=(2, 3), nc=2, nd=1, nf=(2, 1), nk=(1, 2))


def _engine_case():
    rng = np.random.default_rng(1)
    y, u = rng.standard_normal(300), rng.standard_normal((300, 2))
    theta = 0.1 * rng.standard_normal(ORDERS.n_params)
    return theta, [(y, u)]


def _numeric_jacobian(theta, data, initial):
    out = []
    for k in range(theta.size):
        d = np.zeros_like(theta)
        d[k] = 1e-6
        out.append(
            (pem.prediction_errors(ORDERS, theta + d, data, initial)
             - pem.prediction_errors(ORDERS, theta - d, data, initial)) / 2e-6
        )  # fmt: skip
    return np.column_stack(out)


def test_analytic_jacobian_equals_finite_differences_from_rest():
    """Every polynomial free, two inputs of different delays: ∂e/∂θ by filtered regressors."""
    theta, data = _engine_case()
    J = pem.jacobian(ORDERS, theta, data, "zero")
    np.testing.assert_allclose(
        J, _numeric_jacobian(theta, data, "zero"), atol=1e-7 * np.abs(J).max()
    )


def test_gradient_is_exact_with_estimated_initial_conditions():
    """Kaufman's projected Jacobian gives the exact gradient Jᵀe of the concentrated criterion."""
    theta, data = _engine_case()
    e = pem.prediction_errors(ORDERS, theta, data, "estimate")
    J = pem.jacobian(ORDERS, theta, data, "estimate")
    numeric = _numeric_jacobian(theta, data, "estimate").T @ e
    np.testing.assert_allclose(J.T @ e, numeric, rtol=1e-6, atol=1e-9 * np.abs(numeric).max())
    # the estimated free response is orthogonal to what is left: e ⟂ 1/(C Π F_j) δ_k, k < n
    p = ORDERS.unpack(theta)
    h = scipy.signal.lfilter([1.0], p.C, np.r_[1.0, np.zeros(299)])
    for Fj in p.F:
        h = scipy.signal.lfilter([1.0], Fj, h)
    for k in range(ORDERS.n_initial):
        assert abs(np.r_[np.zeros(k), h[: 300 - k]] @ e) < 1e-10 * np.linalg.norm(
            e
        ) * np.linalg.norm(h)


def test_a_record_that_does_not_start_at_rest_is_fitted_exactly():
    """Mid-motion, shared poles near the unit circle: only estimated initial conditions fit it."""
    rng = np.random.default_rng(2)
    n = 800
    u = rng.standard_normal((n + 300, 2))
    F = np.real(np.poly([0.97 * np.exp(0.2j), 0.97 * np.exp(-0.2j)]))
    y = scipy.signal.lfilter([0, 0.5, 0.2], F, u[:, 0]) + scipy.signal.lfilter(
        [0, -0.3, 0.4], F, u[:, 1]
    )
    data = [(y[300:], u[300:])]  # the first 300 samples are the unknown past
    orders = PolynomialOrders(0, (2, 2), 0, 0, (2, 2), (1, 1))
    truth = orders.pack(Polynomials(np.ones(1), (np.array([0, 0.5, 0.2]), np.array([0, -0.3, 0.4])),
                                    np.ones(1), np.ones(1), (F, F)))  # fmt: skip
    exact = pem.prediction_errors(orders, truth, data, "estimate")
    assert np.sqrt(np.mean(exact**2)) < 1e-10 * y.std()
    at_rest = pem.prediction_errors(orders, truth, data, "zero")
    assert np.sqrt(np.mean(at_rest**2)) > 1e-2 * y.std()


def test_shared_poles_do_not_inflate_the_criterion_at_the_truth():
    """At the true parameters the mean squared prediction error is the noise variance.

    Two inputs through one denominator per output (|z| = 0.95): the engine
    filters each path separately, so the noise of the first samples starts
    no transient (a multiplied-out Π F_j with its double roots did, at four
    times the noise variance).
    """
    data, noise_var = _shared_pole_output(4000, seed=0)
    orders = PolynomialOrders(0, (2, 2), 0, 0, (2, 2), (1, 1))
    p = Polynomials(np.ones(1), tuple(np.array(b, float) for b in SHARED_B[0]), np.ones(1),
                    np.ones(1), (SHARED_F[0], SHARED_F[0]))  # fmt: skip
    e = pem.prediction_errors(orders, orders.pack(p), [data])
    assert abs(np.mean(e**2) / noise_var - 1) < 0.05


def test_schur_cohn_step_down_agrees_with_the_roots():
    rng = np.random.default_rng(3)
    for _ in range(300):
        poly = np.r_[1.0, rng.uniform(-2, 2, rng.integers(1, 8))]
        stable = np.max(np.abs(np.roots(poly))) < 1 - 1e-9
        if pem._schur_stable(poly):
            assert np.max(np.abs(np.roots(poly))) < 1.0
        elif stable:
            assert np.max(np.abs(np.roots(poly))) > 1 - 1e-6  # only a doubt at the boundary


def test_reflection_moves_roots_inside_and_keeps_stable_ones():
    poly = np.real(np.poly([1.25, 0.5]))  # a root outside, one inside
    out = pem.reflect_unstable_roots(poly)
    roots = np.sort(np.roots(out))
    np.testing.assert_allclose(roots, [0.5, 0.8], atol=1e-12)
    stable = np.array([1.0, -0.9, 0.2])
    np.testing.assert_array_equal(pem.reflect_unstable_roots(stable), stable)


def test_an_unstable_start_ends_stable():
    data = _siso("oe", 400, 0)
    orders = OE(2, 2, 1)._output_orders(1, 1)[0]
    unstable = (np.array([1.0, -2.5, 1.5]),)
    bad = orders.pack(Polynomials(np.ones(1), (np.array(B1),), np.ones(1), np.ones(1), unstable))
    fit = pem.minimise(orders, bad, [(data.y[:, 0], data.u)])
    F = orders.unpack(fit.theta).F[0]
    assert np.max(np.abs(np.roots(F))) < 1.0
    np.testing.assert_allclose(fit.theta, TRUE["oe"][1], atol=0.05)


def test_unknown_initial_condition_is_refused():
    theta, data = _engine_case()
    message = "initial_condition must be one of 'estimate', 'zero', 'backcast'"
    with pytest.raises(ValueError, match=message):
        pem.prediction_errors(ORDERS, theta, data, "backward")  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="initial_condition must be one of"):
        OE(initial_condition="backward").fit(_siso("oe", 200, 0))


def test_backcast_reaches_the_estimate_of_estimated_initial_conditions():
    """Backcasting holds the initial conditions fixed in each step; the gradient, hence the
    minimum, is the one of the projected criterion. On a noisy record that does not start at
    rest both end at the same parameters (to the tolerance's resolution) and far from the
    estimate that assumes rest, with the same standard errors (the initial conditions are
    estimated from the data either way)."""
    rng = np.random.default_rng(4)
    n = 1500
    u = rng.standard_normal((n + 300, 2))
    F = np.real(np.poly([0.97 * np.exp(0.2j), 0.97 * np.exp(-0.2j)]))
    y = scipy.signal.lfilter([0, 0.5, 0.2], F, u[:, 0]) + scipy.signal.lfilter(
        [0, -0.3, 0.4], F, u[:, 1]
    )
    y = y + 0.1 * y.std() * rng.standard_normal(y.size)
    data = IOData(u=u[300:], y=y[300:, None], dt=0.01)  # mid-motion: the past is unknown
    fits = {ic: OE(2, 2, 1, initial_condition=ic, tol=1e-10).fit(data) for ic in
            ("estimate", "backcast", "zero")}  # fmt: skip
    est, back, zero = (fits[k].fits_[0] for k in ("estimate", "backcast", "zero"))
    assert back.converged and est.converged
    np.testing.assert_allclose(back.theta, est.theta, rtol=1e-5, atol=1e-6)
    assert np.max(np.abs(zero.theta - est.theta)) > 100 * np.max(np.abs(back.theta - est.theta))
    assert back.n_initial_conditions == est.n_initial_conditions > 0
    np.testing.assert_allclose(back.std_errors, est.std_errors, rtol=1e-3)
    assert "backcast" in fits["backcast"].summary()


# -------------------------------------------------------------- exact recovery
def test_noise_free_multi_input_oe_is_recovered_exactly():
    """Two inputs with their own denominators and delays: the minimum is the system itself."""
    rng = np.random.default_rng(0)
    u = rng.standard_normal((1500, 2))
    y1 = scipy.signal.lfilter(B1, F1, u[:, 0]) + scipy.signal.lfilter(B2, F2, u[:, 1])
    y2 = scipy.signal.lfilter([0, 0.2], [1, -0.5], u[:, 0]) + scipy.signal.lfilter(B1, F1, u[:, 1])
    data = IOData(u=u, y=np.column_stack([y1, y2]), dt=0.01)
    model = OE(nb=[[2, 1], [1, 2]], nf=[[2, 1], [1, 2]], nk=[[1, 2], [1, 1]], tol=1e-14).fit(data)
    np.testing.assert_allclose(model.parameters_[0], [0.5, 0.3, -0.4, -1.2, 0.5, -0.6], atol=1e-8)
    np.testing.assert_allclose(model.parameters_[1], [0.2, 0.5, 0.3, -0.5, -1.2, 0.5], atol=1e-8)
    assert model.loss_.max() < 1e-20
    np.testing.assert_allclose(model.predict(data)[model.n_initial_ :], data.y[model.n_initial_ :],
                               atol=1e-9)  # fmt: skip


@pytest.mark.parametrize("kind", ["oe", "armax", "bj"])
def test_long_noisy_record_converges_to_the_true_parameters(kind):
    est, truth = TRUE[kind]
    model = type(est)(**est.get_params()).fit(_siso(kind, 20000, 4))
    assert "converged" in model.stop_reason_[0]
    se = model.fits_[0].std_errors
    assert np.all(np.abs(model.parameters_[0] - truth) < 4.5 * se)
    assert np.all(se < 0.02)


# ----------------------------------------------------- the independent peer
def _sippy_theta(kind: str, model) -> np.ndarray:
    """SIPPY's estimate in our parameter order."""
    num = np.asarray(model.NUMERATOR, dtype=float).ravel()
    den = np.asarray(model.DENOMINATOR, dtype=float).ravel()
    if kind == "oe":
        return np.concatenate([num[:2], den[1:3]])
    numh = np.asarray(model.NUMERATOR_H, dtype=float).ravel()
    denh = np.asarray(model.DENOMINATOR_H, dtype=float).ravel()
    if kind == "armax":
        return np.concatenate([den[1:3], num[:2], numh[1:2]])
    return np.concatenate([num[:2], numh[1:2], denh[1:2], den[1:3]])


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["oe", "armax", "bj"])
def test_same_optimum_as_sippy(kind):
    """SIPPY (sippy-unipi, IPOPT on a multiple-shooting problem) at the same minimum: equal loss.

    The record starts at rest, so both criteria (ours with the system at
    rest before the record; SIPPY's, with measured outputs at the start)
    are the same function.
    """
    sippy = pytest.importorskip("sippy_unipi")
    data = _siso(kind, 1000, 0, rest=20)
    y, u = data.y[:, 0], data.u[:, 0]
    est, _ = TRUE[kind]
    ours = type(est)(**{**est.get_params(), "tol": 1e-12, "initial_condition": "zero"}).fit(data)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        if kind == "oe":
            peer = sippy.system_identification(y, u, "OE", OE_orders=[2, 2, 0])
        elif kind == "armax":
            peer = sippy.system_identification(y, u, "ARMAX", ARMAX_orders=[2, 2, 1, 0],
                                               ARMAX_mod="OPT")  # fmt: skip
        else:
            peer = sippy.system_identification(y, u, "BJ", BJ_orders=[2, 1, 1, 2, 0])
    orders = ours.orders_[0]

    def loss(theta):
        e = pem.prediction_errors(orders, theta, [(y, data.u)], "zero")
        return float(e @ e)

    ours_loss, peer_loss = loss(ours.parameters_[0]), loss(_sippy_theta(kind, peer))
    assert abs(peer_loss - ours_loss) <= 1e-6 * ours_loss
    assert ours_loss <= peer_loss * (1 + 1e-9)
    np.testing.assert_allclose(ours.parameters_[0], _sippy_theta(kind, peer), atol=2e-3)


@pytest.mark.slow
@pytest.mark.parametrize("kind", ["oe", "armax", "bj"])
def test_99_percent_intervals_cover_the_truth(kind):
    """100 seeded records: each true parameter inside its 99 % interval in >= 95 of them."""
    est, truth = TRUE[kind]
    hits = np.zeros(len(truth))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for seed in range(100):
            model = type(est)(**est.get_params()).fit(_siso(kind, 500, 1000 + seed))
            ci = model.fits_[0].confidence_intervals(0.99)
            hits += (ci[:, 0] <= truth) & (np.asarray(truth) <= ci[:, 1])
    assert np.all(hits >= 95), hits


# ---------------------------------------------------------------- predictions
def _mimo(kind: str, n: int = 1200, rest: int = 40, seed: int = 3) -> IOData:
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, 2))
    e = 0.1 * rng.standard_normal((n, 2))
    u[:rest] = 0.0
    e[:rest] = 0.0
    y = np.zeros((n, 2))
    for i in range(2):
        y[:, i] = scipy.signal.lfilter(B1, F1, u[:, i]) + scipy.signal.lfilter(B2, F2, u[:, 1 - i])
        y[:, i] += scipy.signal.lfilter(C1, D1, e[:, i]) if kind != "oe" else e[:, i]
    return IOData(u=u, y=y, dt=0.01)


@pytest.mark.parametrize(
    "est", [OE(2, 2, 2), ARMAX(3, 3, 1, 1), BJ(2, 1, 1, 2, [[1, 2], [2, 1]])], ids=repr
)
def test_one_step_prediction_reproduces_the_minimised_errors(est):
    """The innovations-form realisation predicts exactly what the fit minimised.

    Once the initial state has been forgotten (the prediction estimates it
    from its window, the fit from the whole record; a predictor pole here
    is at -0.98): from sample 1000 on.
    """
    data = _mimo("bj")
    model = type(est)(**est.get_params()).fit(data)
    yhat = model.predict(data, horizon=1)
    for i, fit in enumerate(model.fits_):
        np.testing.assert_allclose(data.y[1000:, i] - yhat[1000:, i], fit.errors[1000:], atol=1e-8)


def test_k_step_prediction_uses_the_noise_model():
    """ARMAX ŷ(t|t-k) against an independent recursion: errors before t-k, zero after."""
    data = _siso("armax", 400, 5, rest=30)
    model = ARMAX(2, 2, 1, 1).fit(data)
    p = model.polynomials_[0]
    y, u = data.y[:, 0], data.u[:, 0]
    k = 3
    # one-step errors of the model, then for each origin run A y = B u + C e forward with e = 0
    e = np.zeros(y.size)
    for t in range(y.size):
        acc = sum(p.B[0][j] * u[t - j] for j in range(p.B[0].size) if t - j >= 0)
        acc -= sum(p.A[j] * y[t - j] for j in range(1, p.A.size) if t - j >= 0)
        acc += sum(p.C[j] * e[t - j] for j in range(1, p.C.size) if t - j >= 0)
        e[t] = y[t] - acc
    pk = model.predict(data, horizon=k)[:, 0]
    for t in range(100, 400, 37):
        yy, ee = y.copy(), e.copy()
        for s in range(t - k + 1, t + 1):
            ee[s] = 0.0
            acc = sum(p.B[0][j] * u[s - j] for j in range(p.B[0].size))
            acc -= sum(p.A[j] * yy[s - j] for j in range(1, p.A.size))
            acc += sum(p.C[j] * ee[s - j] for j in range(1, p.C.size))
            yy[s] = acc
        assert np.isclose(pk[t], yy[t], atol=1e-10)


def test_oe_one_step_is_its_simulation():
    data = _mimo("oe")
    model = OE(2, 2, 1).fit(data)
    np.testing.assert_array_equal(model.K_, 0.0)
    np.testing.assert_allclose(model.predict(data, horizon=1), model.predict(data), atol=1e-12)
    assert model.__sysid_tags__().error_criterion == "output error"
    assert ARMAX().__sysid_tags__().error_criterion == "prediction error"


def test_control_exports_are_the_model():
    model = BJ(2, 1, 1, 2, 1).fit(_siso("bj", 800, 2))
    G, H = model.model_.to_transfer_functions()
    plant, noise, _ = model.to_control()
    assert isinstance(plant, control.StateSpace) and isinstance(noise, control.StateSpace)
    freqs = np.array([0.01, 0.1, 0.3])
    Gc = np.moveaxis(G.frequency_response(2 * np.pi * freqs).complex, -1, 0).reshape(3, 1, 1)
    np.testing.assert_allclose(Gc, model.frequency_response(freqs), rtol=1e-9)
    p = model.polynomials_[0]
    z = np.exp(2j * np.pi * freqs)
    expected = np.polyval(p.C[::-1], 1 / z) / np.polyval(np.convolve(p.A, p.D)[::-1], 1 / z)
    Hc = np.asarray(H.frequency_response(2 * np.pi * freqs).complex).reshape(-1)
    np.testing.assert_allclose(Hc, expected, rtol=1e-9)
    Hs = np.asarray(noise.frequency_response(2 * np.pi * freqs).complex).reshape(-1)
    np.testing.assert_allclose(Hs, expected, rtol=1e-9)
    Gs = np.moveaxis(plant.frequency_response(2 * np.pi * freqs).complex, -1, 0).reshape(3, 1, 1)
    np.testing.assert_allclose(Gs, model.frequency_response(freqs), rtol=1e-9)


# ------------------------------------------------------------ stopping, reports
def test_iteration_limit_is_reported():
    data = _siso("bj", 500, 1)
    with pytest.warns(ConvergenceWarning, match="max_iter = 1"):
        model = BJ(2, 1, 1, 2, 1, max_iter=1).fit(data)
    assert model.n_iter_ == [1] and "max_iter" in model.stop_reason_[0]


def test_summary_is_a_readable_table():
    model = ARMAX(2, 2, 1, 1).fit(_siso("armax", 600, 3))
    text = model.summary()
    for piece in ("a1", "b(u1)1", "c1", "99% interval", "AIC", "converged", "Stable",
                  "initial conditions: estimated", "other starts:"):  # fmt: skip
        assert piece in text
    assert model.fits_[0].nobs == 600
    assert model.fits_[0].n_initial_conditions == model.orders_[0].n_initial
    assert np.isfinite(model.aic_) and model.bic_ > model.aic_


def test_several_experiments_share_one_criterion():
    a, b = _siso("oe", 500, 1), _siso("oe", 700, 2)
    model = OE(2, 2, 1).fit([a, b])
    assert model.fits_[0].nobs == 500 + 700
    assert model.fits_[0].n_initial_conditions == 2 * 2  # two per experiment
    np.testing.assert_allclose(model.parameters_[0], TRUE["oe"][1], atol=0.05)


def test_bad_orders_raise_clear_errors():
    data = _siso("oe", 200, 0)
    with pytest.raises(ValueError, match="nf must be non-negative"):
        OE(nf=-1).fit(data)
    with pytest.raises(TypeError, match="nb must be a non-negative integer"):
        OE(nb=True).fit(data)
    with pytest.raises(ValueError, match="has no parameters"):
        OE(nb=0, nf=0).fit(data)
    with pytest.raises(ValueError, match="tol must be a number in"):
        ARMAX(tol=0).fit(data)
    with pytest.raises(ValueError, match="shape"):
        BJ(nb=[[1, 2]]).fit(data)
    with pytest.raises(ValueError, match="prediction errors"):
        OE(50, 50, 1).fit(data[:90])


# ------------------------------------------------------- inputs that share modes
FREQS = np.linspace(0.001, 0.5, 300)


@pytest.mark.slow
def test_shared_pole_oe_is_as_accurate_as_sippy():
    """MISO OE, one denominator per output, 20 % noise: within 1.5x of SIPPY's OE (same data).

    SIPPY's MISO OE has one F per output (the true structure here); ours has
    one per path, two more parameters per output.
    """
    sippy = pytest.importorskip("sippy_unipi")
    data = _shared_pole_data(4000, seed=0)
    ours = _shared_pole_error(OE(nb=2, nf=2, nk=1).fit(data).frequency_response(FREQS), FREQS)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        peer = sippy.system_identification(
            data.y.T, data.u.T, "OE", OE_orders=[[[2, 2], [2, 2]], [2, 2], [[0, 0], [0, 0]]]
        )
    z = np.exp(2j * np.pi * FREQS)
    G = np.empty((FREQS.size, 2, 2), complex)
    for i in range(2):
        for j in range(2):
            num = np.asarray(peer.NUMERATOR[i][j], float)
            den = np.asarray(peer.DENOMINATOR[i][j], float)
            G[:, i, j] = np.polyval(num, z) / np.polyval(den, z)
    theirs = _shared_pole_error(G, FREQS)
    assert theirs < 0.02  # the peer itself is right here
    assert ours <= 1.5 * theirs, (ours, theirs)


@pytest.mark.slow
def test_shared_pole_oe_is_consistent():
    """The error falls as 1/sqrt(N): four times the data, at most 0.7 times the error."""
    errors = []
    for n in (4000, 16000, 64000):
        model = OE(nb=2, nf=2, nk=1).fit(_shared_pole_data(n, seed=1))
        assert all(f.converged for f in model.fits_)
        errors.append(_shared_pole_error(model.frequency_response(FREQS), FREQS))
    assert errors[0] < 0.02
    assert errors[1] < 0.7 * errors[0] and errors[2] < 0.7 * errors[1], errors


def test_coupled_armax_on_arx_data_is_arx():
    """Noise-free data of a full-matrix ARX system: ARMAX's A and B are ARX's, to round-off."""
    rng = np.random.default_rng(5)
    A = np.zeros((3, 2, 2))
    A[0] = np.eye(2)
    A[1] = [[-1.2, 0.3], [0.2, -0.9]]
    A[2] = [[0.5, -0.1], [0.05, 0.3]]
    B = np.zeros((3, 2, 2))
    B[1] = [[0.5, 0.2], [-0.1, 0.4]]
    B[2] = [[0.1, 0.0], [0.3, -0.2]]
    u = rng.standard_normal((1500, 2))
    y = lti.simulate(A, B, u, np.zeros((1500, 2)), 2)
    data = IOData(u=u, y=y, dt=0.01)
    model = ARMAX(na=2, nb=2, nc=1, nk=1).fit(data)
    assert model.parameter_names_[0][:4] == ["a1", "a2", "b(u1)1", "b(u1)2"]
    assert "a(y2)1" in model.parameter_names_[0]
    Ahat, Bhat = model.model_.A_matrix, model.model_.B_matrix
    np.testing.assert_allclose(Ahat[:3], A, atol=1e-9)
    np.testing.assert_allclose(Bhat[:3], B, atol=1e-9)
    np.testing.assert_allclose(model.predict(data)[2:], y[2:], atol=1e-9)
    freqs = np.array([0.5, 5.0, 20.0])
    for G in (model.to_control().plant, model.model_.to_transfer_functions()[0]):
        Gc = np.moveaxis(G.frequency_response(2 * np.pi * freqs).complex, -1, 0)
        np.testing.assert_allclose(Gc, model.frequency_response(freqs), rtol=1e-8)
    diagonal = ARMAX(na=2, nb=2, nc=1, nk=1, structure="diagonal").fit(data)
    assert diagonal.loss_.min() > 1e6 * model.loss_.max()  # it cannot hold the coupling


def test_box_jenkins_starts_from_its_plant_fitted_as_oe():
    model = BJ(2, 1, 1, 2, 1).fit(_siso("bj", 800, 2))
    assert [f.start for f in model.starts_[0]] == ["OE", "OE + Hannan-Rissanen"]


def test_an_iterative_fit_stores_its_iterations_and_their_limit():
    from sysid import artifacts as art

    oe = OE(2, 2, 1, max_iter=50).fit(_siso("oe", 400, seed=3))
    stored = oe.artifacts()
    assert stored[art.ITERATIONS].tolist() == list(np.atleast_1d(oe.n_iter_))
    assert 1 <= int(stored[art.ITERATIONS].max()) <= 50
    assert stored[art.ITERATION_LIMIT].tolist() == [50]


def test_a_fit_that_runs_out_of_iterations_names_its_whole_budget():
    from sysid import artifacts as art

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        oe = OE(3, 3, 1, max_iter=8, tol=1e-15).fit(_siso("oe", 400, seed=3, sigma=0.5))
    said = [str(w.message) for w in caught if issubclass(w.category, ConvergenceWarning)]
    assert oe.artifacts()[art.ITERATIONS].tolist() == [8]  # 3 screening, then 5 more
    assert said and "reached max_iter = 8 iterations" in said[0]
