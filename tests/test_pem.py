"""OE, ARMAX and BJ: the engine's gradient, exact recovery, SIPPY at the same optimum, honest
confidence intervals, predictions that are the model's, stability and stopping."""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.signal

from estimators import ARMAX, BJ, OE, pem
from estimators.pem import PolynomialOrders, Polynomials
from sysid import IOData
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


# ---------------------------------------------------------------- the engine
def test_analytic_jacobian_equals_finite_differences():
    """Every polynomial free, two inputs of different delays: ∂e/∂θ by filtered regressors."""
    rng = np.random.default_rng(1)
    y, u = rng.standard_normal(300), rng.standard_normal((300, 2))
    orders = PolynomialOrders(na=2, nb=(2, 3), nc=2, nd=1, nf=(2, 1), nk=(1, 2))
    theta = 0.1 * rng.standard_normal(orders.n_params)
    data = [(y, u)]
    J = pem.jacobian(orders, theta, data, orders.k0)
    numeric = np.empty_like(J)
    for k in range(theta.size):
        d = np.zeros_like(theta)
        d[k] = 1e-6
        numeric[:, k] = (
            pem.prediction_errors(orders, theta + d, data, orders.k0)
            - pem.prediction_errors(orders, theta - d, data, orders.k0)
        ) / 2e-6
    np.testing.assert_allclose(J, numeric, atol=1e-7 * np.abs(J).max())


def test_expanded_form_is_the_general_model():
    """Ā = A D ΠF, B̄_j = D B_j Π_{l≠j} F_l, C̄ = C ΠF (module docstring of estimators.pem)."""
    p = Polynomials(
        np.array([1.0, 0.2]), (np.array(B1), np.array(B2)), np.array(C1), np.array(D1),
        (np.array(F1), np.array(F2)),
    )  # fmt: skip
    Abar, Bbar, Cbar = pem.expanded(p)
    z = np.exp(0.7j)

    def at(poly):
        return np.polyval(np.asarray(poly)[::-1], 1 / z)

    g1 = at(B1) / (at(p.A) * at(F1))
    h = at(C1) / (at(p.A) * at(D1))
    assert np.isclose(at(Bbar[0]) / at(Abar), g1)
    assert np.isclose(at(Cbar) / at(Abar), h)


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
    fit = pem.minimise(orders, bad, [(data.y[:, 0], data.u)], orders.k0)
    F = orders.unpack(fit.theta).F[0]
    assert np.max(np.abs(np.roots(F))) < 1.0
    np.testing.assert_allclose(fit.theta, TRUE["oe"][1], atol=0.05)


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

    The record starts at rest, so both criteria (ours: errors zero in the
    initial window; SIPPY's: measured outputs there) are the same function.
    """
    sippy = pytest.importorskip("sippy_unipi")
    data = _siso(kind, 1000, 0, rest=20)
    y, u = data.y[:, 0], data.u[:, 0]
    est, _ = TRUE[kind]
    ours = type(est)(**{**est.get_params(), "tol": 1e-12}).fit(data)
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
    k0 = orders.k0

    def loss(theta):
        e = pem.prediction_errors(orders, theta, [(y, data.u)], k0)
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
    """The innovations-form realisation predicts exactly what the fit minimised."""
    data = _mimo("bj")
    model = type(est)(**est.get_params()).fit(data)
    yhat = model.predict(data, horizon=1)
    k0 = model._k0
    for i, fit in enumerate(model.fits_):
        np.testing.assert_allclose(data.y[k0:, i] - yhat[k0:, i], fit.errors, atol=1e-10)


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
    G, H = model.to_control(), model.noise_to_control()
    freqs = np.array([0.01, 0.1, 0.3])
    Gc = np.moveaxis(G.frequency_response(2 * np.pi * freqs).complex, -1, 0).reshape(3, 1, 1)
    np.testing.assert_allclose(Gc, model.frequency_response(freqs), rtol=1e-9)
    p = model.polynomials_[0]
    z = np.exp(2j * np.pi * freqs)
    expected = np.polyval(p.C[::-1], 1 / z) / np.polyval(np.convolve(p.A, p.D)[::-1], 1 / z)
    Hc = np.asarray(H.frequency_response(2 * np.pi * freqs).complex).reshape(-1)
    np.testing.assert_allclose(Hc, expected, rtol=1e-9)


# ------------------------------------------------------------ stopping, reports
def test_iteration_limit_is_reported():
    data = _siso("bj", 500, 1)
    with pytest.warns(ConvergenceWarning, match="max_iter = 1"):
        model = BJ(2, 1, 1, 2, 1, max_iter=1).fit(data)
    assert model.n_iter_ == [1] and "max_iter" in model.stop_reason_[0]


def test_summary_is_a_readable_table():
    model = ARMAX(2, 2, 1, 1).fit(_siso("armax", 600, 3))
    text = model.summary()
    for piece in ("a1", "b(u1)1", "c1", "99% interval", "AIC", "converged", "Stable"):
        assert piece in text
    assert model.fits_[0].nobs == 600 - model.orders_[0].k0
    assert np.isfinite(model.aic_) and model.bic_ > model.aic_


def test_several_experiments_share_one_criterion():
    a, b = _siso("oe", 500, 1), _siso("oe", 700, 2)
    model = OE(2, 2, 1).fit([a, b])
    assert model.fits_[0].nobs == (500 - 2) + (700 - 2)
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
