"""Least-squares ARX (seed Eqs. 14-16): exact recovery, statsmodels agreement, predictions."""

from __future__ import annotations

import control
import numpy as np
import pytest
import statsmodels.api as sm

from estimators import ARX
from estimators.regressor import ARXStructure
from plants import KnownARXSystem
from sysid import IOData, NotFittedError, lti, metrics
from sysid.exceptions import (
    IdentifiabilityWarning,
    RankDeficientRegressorError,
    RankDeficientWarning,
)
from sysid.testing import check_estimator

from .conftest import white_inputs


def test_regressor_matches_eq16_by_hand():
    u = np.arange(1.0, 11.0)
    y = np.arange(101.0, 111.0)
    d = IOData(u=u, y=y, dt=1.0)
    s = ARXStructure.from_orders(2, 3, 1, input_names=d.input_names, output_names=d.output_names)
    phi, target = s.regressor(d)
    assert s.k0 == 3  # max(na, nk + nb - 1)
    assert s.names == ["-y1(k-1)", "-y1(k-2)", "u1(k-1)", "u1(k-2)", "u1(k-3)"]
    # row for k = 3: [-y(2), -y(1), u(2), u(1), u(0)]
    np.testing.assert_array_equal(phi[0], [-103.0, -102.0, 3.0, 2.0, 1.0])
    np.testing.assert_array_equal(phi[-1], [-109.0, -108.0, 9.0, 8.0, 7.0])
    np.testing.assert_array_equal(target[:, 0], y[3:])


def test_noise_free_recovery_to_1e9_and_simulation_below_150db(system, clean_data):
    model = ARX(na=2, nb=2, nk=1).fit(clean_data)
    truth = model.structure_.theta_from_polynomials(system.A, system.B)
    assert np.max(np.abs(model.theta_ - truth)) < 1e-9
    val = system.simulate(white_inputs(1500, 99))
    sim = model.predict(val)
    k0 = model.n_initial_
    assert np.all(metrics.rmse_db(val.y[k0:], sim[k0:]) < -150.0)
    assert model.result_.solvers == ["cholesky"]


def test_full_structure_carries_cross_output_terms(system, clean_data):
    model = ARX(na=2, nb=2, nk=1).fit(clean_data)
    # A_1 off-diagonal entries: the coupling of seed Eq. 2
    np.testing.assert_allclose(model.A_[1, 0, 1], system.A[1, 0, 1], atol=1e-12)
    np.testing.assert_allclose(model.A_[1, 1, 0], system.A[1, 1, 0], atol=1e-12)
    diag = ARX(na=2, nb=2, nk=1, structure="diagonal").fit(clean_data)
    assert diag.A_[1, 0, 1] == 0.0 and diag.A_[2, 1, 0] == 0.0
    assert diag.free_.sum() == 16 - 4
    assert "-y2(k-1)" in diag.regressor_names_


def test_per_channel_orders_recover_a_sparse_system():
    A = np.zeros((3, 2, 2))
    A[0] = np.eye(2)
    A[1] = [[-1.2, 0.0], [0.1, -0.9]]
    A[2] = [[0.5, 0.0], [0.0, 0.0]]
    B = np.zeros((4, 2, 2))
    B[1] = [[0.3, 0.0], [0.0, 0.0]]
    B[2, 0, 0] = 0.2
    B[3] = [[0.0, 0.1], [0.4, 0.0]]
    B[2, 1, 1] = 0.5
    sysk = KnownARXSystem(A=A, B=B, dt=0.01)
    d = sysk.simulate(white_inputs(2000, 8))
    na = [[2, 0], [1, 1]]
    nb = [[2, 1], [1, 1]]
    nk = [[1, 3], [3, 2]]
    model = ARX(na=na, nb=nb, nk=nk).fit(d)
    assert not model.structure_.shared
    truth = model.structure_.theta_from_polynomials(A, B)
    assert np.max(np.abs(model.theta_ - truth)) < 1e-9
    assert model.free_[:, 0].sum() == 2 + 0 + 2 + 1
    check_estimator(ARX(na=na, nb=nb, nk=nk))


def test_equals_statsmodels_ols_on_the_same_regressor(noisy_data):
    model = ARX(na=3, nb=2, nk=1).fit(noisy_data)
    phi, Y = model.structure_.regressor(noisy_data)
    one_step = model.predict(noisy_data, horizon=1)[model.n_initial_ :]
    for i in range(2):
        ols = sm.OLS(Y[:, i], phi).fit()
        np.testing.assert_allclose(model.theta_[:, i], ols.params, rtol=0, atol=1e-10)
        np.testing.assert_allclose(model.result_.bse(i).to_numpy(), ols.bse, rtol=1e-10)
        np.testing.assert_allclose(one_step[:, i], ols.fittedvalues, rtol=0, atol=1e-10)
        assert model.result_.sigma2[i] == pytest.approx(ols.scale, rel=1e-10)
        assert model.result_.df_resid(i) == ols.df_resid
        np.testing.assert_allclose(
            model.result_.params_table(i)["P>|t|"].to_numpy(), ols.pvalues, rtol=1e-6, atol=1e-300
        )


def test_qr_path_equals_statsmodels_and_is_reported(noisy_data):
    forced = ARX(na=2, nb=2, nk=1, solver="qr").fit(noisy_data)
    auto = ARX(na=2, nb=2, nk=1).fit(noisy_data)
    assert forced.result_.solvers == ["qr"]
    np.testing.assert_allclose(forced.theta_, auto.theta_, atol=1e-10)
    # a strongly oversampled (ill-conditioned) regressor makes 'auto' choose QR
    slow = np.cumsum(white_inputs(3000, 3), axis=0) * 1e-3  # random walks: nearly collinear lags
    d = IOData(u=slow, y=np.roll(slow, 1, axis=0) + 1e-4 * white_inputs(3000, 4), dt=0.01)
    m = ARX(na=4, nb=4, nk=1).fit(d)
    assert m.result_.solvers == ["qr"]
    assert m.result_.condition_numbers[0] > 1e3
    phi, Y = m.structure_.regressor(d)
    ols = sm.OLS(Y[:, 0], phi).fit()
    np.testing.assert_allclose(phi @ m.theta_[:, 0], ols.fittedvalues, atol=1e-10)


def naive_k_step(A, B, u, y, k, k0):
    """ŷ(t | t-k): one recursion per time origin, straight from the definition."""
    n, ny = y.shape
    out = y.copy()
    pa, pb = A.shape[0] - 1, B.shape[0] - 1
    for t in range(k0, n):
        origin = max(t - k, k0 - 1)
        z = y.copy()
        for s in range(origin + 1, t + 1):
            acc = np.zeros(ny)
            for lag in range(1, pa + 1):
                acc -= A[lag] @ z[s - lag]
            for lag in range(pb + 1):
                acc += B[lag] @ u[s - lag]
            z[s] = acc
        out[t] = z[t]
    return out


@pytest.mark.parametrize("k", [1, 2, 5])
def test_k_step_prediction_matches_its_definition(noisy_data, k):
    d = noisy_data[:300]
    model = ARX(na=2, nb=2, nk=1).fit(noisy_data)
    expected = naive_k_step(model.A_, model.B_, d.u, d.y, k, model.n_initial_)
    np.testing.assert_allclose(model.predict(d, horizon=k), expected, rtol=0, atol=1e-11)


def test_k1_is_one_step_and_k_ge_n_is_simulation(noisy_data):
    model = ARX(na=2, nb=2, nk=1).fit(noisy_data)
    phi, _ = model.structure_.regressor(noisy_data)
    k0 = model.n_initial_
    np.testing.assert_allclose(
        model.predict(noisy_data, horizon=1)[k0:], phi @ model.theta_, atol=1e-12
    )
    sim = model.predict(noisy_data)
    n = len(noisy_data)
    for k in (n, n + 10, n - k0):
        np.testing.assert_array_equal(model.predict(noisy_data, horizon=k), sim)
    # initial window rows are the measured outputs
    np.testing.assert_array_equal(sim[:k0], noisy_data.y[:k0])


def test_multi_experiment_fit_equals_stacked_rows(system):
    exps = [
        system.simulate(white_inputs(n, s), noise_std=0.05, seed=s + 50)
        for n, s in ((800, 11), (500, 12), (900, 13))
    ]
    model = ARX(na=2, nb=3, nk=1).fit(exps)
    s = model.structure_
    rows = [s.regressor(e) for e in exps]
    phi = np.vstack([r[0] for r in rows])
    Y = np.vstack([r[1] for r in rows])
    assert phi.shape[0] == sum(len(e) - s.k0 for e in exps)
    expected = np.linalg.lstsq(phi, Y, rcond=None)[0]
    np.testing.assert_allclose(model.theta_, expected, atol=1e-10)
    # concatenating the experiments instead would create straddling rows and differ
    joined = IOData(u=np.vstack([e.u for e in exps]), y=np.vstack([e.y for e in exps]), dt=0.01)
    assert not np.allclose(ARX(na=2, nb=3, nk=1).fit(joined).theta_, model.theta_, atol=1e-6)


def test_statistics_and_summary(noisy_data):
    model = ARX(na=2, nb=2, nk=1).fit(noisy_data)
    res = model.result_
    n, d = res.nobs, res.n_params
    lam = res.residuals.T @ res.residuals / n
    assert res.loss == pytest.approx(np.linalg.det(lam))
    llf = -0.5 * n * (2 * np.log(2 * np.pi) + np.log(np.linalg.det(lam)) + 2)
    assert res.llf == pytest.approx(llf)
    assert res.aic == pytest.approx(-2 * llf + 2 * d)
    assert res.bic == pytest.approx(-2 * llf + d * np.log(n))
    assert res.fpe == pytest.approx(np.linalg.det(lam) * (1 + d / n) / (1 - d / n))
    np.testing.assert_allclose(model.noise_covariance_, lam)
    lb = res.ljung_box(10)
    assert list(lb.index) == ["y1", "y2"] and (lb["lb_pvalue"] > 0.001).all()
    xc = res.cross_correlation(10)
    assert xc.shape == (21, 4)
    assert (xc.abs().to_numpy() < 0.1).all()
    text = model.summary()
    for needle in (
        "seed Eqs. 14-16",
        "-y1(k-1)",
        "u2(k-2)",
        "std err",
        "Ljung-Box",
        "AIC",
        "cholesky",
    ):
        assert needle in text


def test_residual_input_correlation_flags_a_missing_delay(system):
    d = system.simulate(white_inputs(3000, 21), noise_std=0.01, seed=22)
    under = ARX(na=2, nb=1, nk=1).fit(d)  # misses the b-coefficients at lag 2
    xc = under.result_.cross_correlation(5)
    assert xc.loc[2].abs().max() > 5 * xc.attrs["confidence_99"]


def test_to_control_gives_plant_and_noise_model_matching_the_model(noisy_data):
    model = ARX(na=2, nb=2, nk=1).fit(noisy_data)
    plant, noise, cov = model.to_control()
    tf, _ = model.model_.to_transfer_functions()
    assert isinstance(plant, control.StateSpace) and isinstance(noise, control.StateSpace)
    assert plant.dt == noise.dt == noisy_data.dt
    assert plant.input_labels == ["u1", "u2"] and plant.output_labels == ["y1", "y2"]
    assert noise.input_labels == ["e1", "e2"]
    np.testing.assert_array_equal(cov, model.noise_covariance_)
    freqs = np.array([0.3, 2.0, 4.0, 11.0, 30.0])
    direct = model.frequency_response(freqs)
    z = np.exp(2j * np.pi * freqs * noisy_data.dt)
    A = model.A_
    for f, zf in enumerate(z):
        np.testing.assert_allclose(tf(zf), direct[f], rtol=1e-8, atol=1e-10)
        np.testing.assert_allclose(plant(zf), direct[f], rtol=1e-8, atol=1e-10)
        # the noise model of ARX is A(z)⁻¹
        A_z = sum(A[k] * zf ** (-k) for k in range(A.shape[0]))
        np.testing.assert_allclose(noise(zf), np.linalg.inv(A_z), rtol=1e-8, atol=1e-10)
    # the state-space form simulates like the ARX model from rest
    u = white_inputs(200, 5)
    t = np.arange(200) * noisy_data.dt
    resp = control.forced_response(plant, T=t, U=u.T)
    np.testing.assert_allclose(resp.outputs.T, lti.simulate(model.A_, model.B_, u), atol=1e-10)


def test_check_estimator_passes():
    check_estimator(ARX(na=2, nb=2, nk=1))
    check_estimator(ARX(na=3, nb=1, nk=0, structure="diagonal"))


# ------------------------------------------------------------------- bad input
def test_rank_deficient_regressor_names_problem_and_condition(system):
    u = white_inputs(1000, 1)[:, :1]
    same = np.hstack([u, u])  # the same signal fed to both tables
    d = system.simulate(same)
    with pytest.raises(
        RankDeficientRegressorError, match=r"rank-deficient.*condition number.*u\d\(k-\d\)"
    ):
        ARX(na=2, nb=2, nk=1, strict=True).fit(d)
    with pytest.raises(RankDeficientRegressorError, match="numerically singular"):
        ARX(na=2, nb=2, nk=1, solver="cholesky").fit(d)
    zero = IOData(u=np.column_stack([u[:, 0], np.zeros(1000)]), y=d.y, dt=0.01)
    with pytest.raises(RankDeficientRegressorError, match=r"u2\(k-1\)"):
        ARX(na=2, nb=2, nk=1, strict=True).fit(zero)
    # without strict: the minimum-norm solution, with warnings that name the problem
    with pytest.warns(RankDeficientWarning, match=r"rank 6 of 8 columns.*u\d\(k-\d\)"):
        model = ARX(na=2, nb=2, nk=1).fit(d)
    assert model.result_.solvers == ["lstsq"]
    np.testing.assert_allclose(model.predict(d, horizon=1)[2:], d.y[2:], atol=1e-9)
    with pytest.warns(IdentifiabilityWarning, match="u1 is zero throughout"):
        ARX(na=2, nb=2, nk=1).fit(zero.replace(u=zero.u[:, ::-1]))


def test_too_few_rows_for_the_parameters():
    d = IOData(u=np.random.default_rng(0).standard_normal((20, 2)), y=np.zeros((20, 2)), dt=0.1)
    with pytest.raises(ValueError, match=r"leave 12 regressor rows .* for 32 parameters"):
        ARX(na=8, nb=8, nk=1).fit(d)
    with pytest.raises(ValueError, match=r"leave 0 regressor rows .* k0 = 30"):
        ARX(na=30, nb=1, nk=1).fit(d)


@pytest.mark.parametrize(
    "params, exc, match",
    [
        ({"na": -1}, ValueError, "na must be non-negative"),
        ({"nb": 1.5}, TypeError, "nb must be a non-negative integer"),
        ({"nk": True}, TypeError, "nk must be"),
        ({"structure": "banded"}, ValueError, r"structure must be one of \['full', 'diagonal'\]"),
        (
            {"solver": "svd"},
            ValueError,
            r"solver must be one of \['auto', 'cholesky', 'qr', 'lstsq', 'ridge'\]",
        ),
        ({"na": [[1, 2, 3]]}, ValueError, r"na must be .* shape \(2, 2\); got shape \(1, 3\)"),
        (
            {"na": [[0, 0], [2, 2]], "nb": [[0, 0], [1, 1]]},
            ValueError,
            "output 0 has no parameters",
        ),
        ({"na": [[1, 1], [1, 1]], "structure": "diagonal"}, ValueError, "zero off-diagonal"),
    ],
)
def test_bad_hyperparameters(noisy_data, params, exc, match):
    with pytest.raises(exc, match=match):
        ARX(**params).fit(noisy_data)


def test_unknown_keyword_is_type_error(noisy_data):
    with pytest.raises(TypeError):
        ARX(na=2, foo=1)
    with pytest.raises(TypeError, match=r"no parameters \['foo'\]; valid parameters: \[.*'na'"):
        ARX().set_params(foo=1)
    model = ARX(na=2, nb=2).fit(noisy_data)
    with pytest.raises(TypeError):
        model.predict(noisy_data, steps=3)


def test_predict_before_fit_and_on_wrong_data(noisy_data):
    with pytest.raises(NotFittedError, match="not fitted yet"):
        ARX().predict(noisy_data)
    with pytest.raises(NotFittedError):
        ARX().summary()
    model = ARX(na=2, nb=2).fit(noisy_data)
    with pytest.raises(ValueError, match=r"identified at dt = 0\.01 s"):
        model.predict(noisy_data.replace(dt=0.02))
    with pytest.raises(ValueError, match="not more than the initial window"):
        model.predict(noisy_data[:2])
