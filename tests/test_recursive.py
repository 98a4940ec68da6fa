"""RLS and the Kalman tracker: identities with batch LS and each other, references, tracking."""

from __future__ import annotations

import numpy as np
import padasip
import pytest

from estimators import ARX, RLS, CovarianceError, KalmanTracker
from plants import KnownARXSystem, coupled_pair, damage_scenario
from sysid import IOData, NotFittedError, lti
from sysid.testing import check_estimator

from .conftest import white_inputs


def test_rls_with_lambda_one_equals_batch_arx(noisy_data):
    arx = ARX(na=2, nb=2, nk=1).fit(noisy_data)
    rls = RLS(na=2, nb=2, nk=1, lam=1.0, delta=1e-10).fit(noisy_data)
    np.testing.assert_allclose(rls.theta_, arx.theta_, rtol=0, atol=1e-8)


def test_rls_warm_start_continues_least_squares_exactly(noisy_data):
    arx = ARX(na=2, nb=2, nk=1).fit(noisy_data)
    rls = RLS(na=2, nb=2, nk=1, lam=1.0, warm_start=300).fit(noisy_data)
    np.testing.assert_allclose(rls.theta_, arx.theta_, rtol=0, atol=1e-10)
    assert rls.n_updates_ == len(noisy_data) - 2


def test_rls_multi_experiment_equals_batch(system):
    exps = [
        system.simulate(white_inputs(n, s), noise_std=0.02, seed=s) for n, s in ((700, 1), (900, 2))
    ]
    arx = ARX(na=2, nb=2, nk=1).fit(exps)
    rls = RLS(na=2, nb=2, nk=1, delta=1e-10).fit(exps)
    np.testing.assert_allclose(rls.theta_, arx.theta_, atol=1e-8)
    assert rls.n_updates_ == 700 + 900 - 4


def test_kalman_with_q0_r1_equals_rls(noisy_data):
    delta = 1e-4
    rls = RLS(na=2, nb=2, nk=1, lam=1.0, delta=delta).fit(noisy_data)
    kf = KalmanTracker(na=2, nb=2, nk=1, q=0.0, r=1.0, p0=1 / delta).fit(noisy_data)
    np.testing.assert_allclose(kf.theta_, rls.theta_, rtol=0, atol=1e-10)
    np.testing.assert_allclose(kf.P_, rls.P_, rtol=1e-10, atol=1e-14)


@pytest.mark.parametrize("lam, eps", [(0.99, 1e-3), (1.0, 0.1), (0.95, 1.0)])
def test_rls_equals_padasip(noisy_data, lam, eps):
    rls = RLS(na=2, nb=2, nk=1, lam=lam, delta=eps).fit(noisy_data)
    phi, Y = rls.structure_.regressor(noisy_data)
    for i in range(2):
        f = padasip.filters.FilterRLS(phi.shape[1], mu=lam, eps=eps, w="zeros")
        f.run(Y[:, i], phi)
        np.testing.assert_allclose(rls.theta_[:, i], f.w, rtol=0, atol=1e-10)


@pytest.mark.parametrize(
    "kw",
    [
        {"q": 1e-6, "r": 1e-3},  # shared covariance
        {"q": 1e-6, "r": [1e-3, 3e-3]},  # one covariance per output
        {"q": 1e-6, "r": [[1e-3, 4e-4], [4e-4, 2e-3]]},  # full R couples the outputs
        {"q": 1e-6, "r": 1e-3, "structure": "diagonal"},
        {"q": np.diag(np.linspace(1e-7, 1e-5, 8)), "r": 1e-3},
    ],
)
def test_kalman_engines_agree(noisy_data, kw):
    d = noisy_data[:600]
    fast = KalmanTracker(na=2, nb=2, nk=1, p0=10.0, history=True, smooth=True, **kw).fit(d)
    ref = KalmanTracker(
        na=2, nb=2, nk=1, p0=10.0, history=True, smooth=True, engine="filterpy", **kw
    ).fit(d)
    for name in (
        "theta_",
        "theta_history_",
        "innovations_",
        "innovation_variances_",
        "theta_smoothed_",
    ):
        np.testing.assert_allclose(
            getattr(fast, name), getattr(ref, name), rtol=0, atol=1e-10, err_msg=name
        )
    np.testing.assert_allclose(fast.trace_history_, ref.trace_history_, rtol=1e-10)
    assert fast.covariance_mode_ == ref.covariance_mode_


def test_smoother_beats_the_filter_on_a_drifting_system():
    rng = np.random.default_rng(3)
    n = 3000
    a = 0.5 + 0.3 * np.sin(np.linspace(0, 3 * np.pi, n))  # slowly varying pole
    u = rng.standard_normal(n)
    y = np.zeros(n)
    for k in range(1, n):
        y[k] = a[k] * y[k - 1] + u[k - 1] + 0.05 * rng.standard_normal()
    d = IOData(u=u, y=y, dt=0.01)
    kf = KalmanTracker(na=1, nb=1, nk=1, q=1e-5, r=0.05**2, p0=1.0, smooth=True).fit(d)
    truth = -a[1:]
    err_f = np.abs(kf.theta_history_[:, 0, 0] - truth)[100:].mean()
    err_s = np.abs(kf.theta_smoothed_[:, 0, 0] - truth)[100:].mean()
    assert err_s < 0.7 * err_f


def jump_data(n=4000, seed=0, noise=0.01):
    """A 2x2 ARX system whose parameters jump at the middle sample."""
    sys1 = coupled_pair()
    A2 = np.array(sys1.A)
    A2[1] *= 0.97
    A2[2, 0, 0] *= 0.95
    B2 = np.array(sys1.B) * 1.3
    sys2 = KnownARXSystem(A=A2, B=B2, dt=0.01)
    rng = np.random.default_rng(seed)
    u = rng.standard_normal((n, 2))
    e = noise * rng.standard_normal((n, 2))
    y1 = lti.simulate(sys1.A, sys1.B, u, noise=e)
    y = lti.simulate(A2, B2, u, y_init=y1[: n // 2], k0=n // 2, noise=e)
    return IOData(u=u, y=y, dt=0.01), sys1, sys2


def _relative_error(est, struct, sys1, sys2):
    """Distance of θ(k) from the second system, per regressor row of the data (NaN before θ(k))."""
    t1 = struct.theta_from_polynomials(sys1.A, sys1.B)
    t2 = struct.theta_from_polynomials(sys2.A, sys2.B)
    hist = est.theta_history_
    err = np.linalg.norm((hist - t2).reshape(len(hist), -1), axis=1) / np.linalg.norm(t2 - t1)
    rows = np.round(est.time_history_ / est.dt_).astype(int) - struct.k0  # the warm start's rows
    out = np.full(rows[-1] + 1, np.nan)
    out[rows] = err
    return out


def test_rls_follows_a_parameter_jump_within_5_memory_lengths():
    d, s1, s2 = jump_data(noise=1e-3)
    lam = 0.98
    rls = RLS(na=2, nb=2, nk=1, lam=lam, history=True).fit(d)
    err = _relative_error(rls, rls.structure_, s1, s2)
    jump = len(d) // 2 - 2  # regressor row of the jump
    settle = round(5 / (1 - lam))  # documented: within 5 % after about 5 / (1 - λ) = 250 rows
    assert err[jump - 1] > 0.9  # before the jump: the old system
    assert np.all(err[jump + settle :] < 0.05)
    batch = ARX(na=2, nb=2, nk=1).fit(d)
    t2 = rls.structure_.theta_from_polynomials(s2.A, s2.B)
    t1 = rls.structure_.theta_from_polynomials(s1.A, s1.B)
    assert np.linalg.norm(batch.theta_ - t2) / np.linalg.norm(t2 - t1) > 0.3  # batch averages


def test_kalman_follows_a_parameter_jump():
    d, s1, s2 = jump_data(noise=1e-3)
    q, r = 1e-8, 1e-6
    kf = KalmanTracker(na=2, nb=2, nk=1, q=q, r=r, p0=1.0, history=True).fit(d)
    err = _relative_error(kf, kf.structure_, s1, s2)
    jump = len(d) // 2 - 2
    phi, _ = kf.structure_.regressor(d)
    weakest = np.linalg.eigvalsh(phi.T @ phi / len(phi)).min()
    tau = np.sqrt(r / (q * weakest))  # documented time constant of the slowest direction
    assert err[jump - 1] > 0.9
    assert np.all(err[jump + round(5 * tau) :] < 0.05)


def test_long_run_is_numerically_sound():
    n = 1_000_000
    rng = np.random.default_rng(1)
    sysk = coupled_pair()
    d = sysk.simulate(rng.standard_normal((n, 2)))  # noise-free
    rls = RLS(na=2, nb=2, nk=1, lam=0.98).fit(d)
    P = rls.P_
    assert np.all(np.isfinite(P)) and np.all(np.isfinite(rls.theta_))
    assert np.array_equal(P, P.T)
    assert np.linalg.eigvalsh(P).min() > 0
    truth = rls.structure_.theta_from_polynomials(sysk.A, sysk.B)
    np.testing.assert_allclose(rls.theta_, truth, atol=1e-9)


@pytest.mark.parametrize("prior", [{}, {"delta": 1e-6}])
def test_online_api_matches_fit(noisy_data, prior):
    full = RLS(na=2, nb=2, nk=1, lam=0.99, history=True, **prior).fit(noisy_data)
    chunks = RLS(na=2, nb=2, nk=1, lam=0.99, history=True, **prior)
    for a, b in ((0, 1000), (1000, 1001), (1001, 3000)):
        chunks.partial_fit(noisy_data[a:b])
    np.testing.assert_array_equal(chunks.theta_, full.theta_)
    np.testing.assert_array_equal(chunks.theta_history_, full.theta_history_)
    first = 2 + (0 if prior else full.n_updates_ - len(full.time_history_))  # the warm start's rows
    np.testing.assert_allclose(full.time_history_, noisy_data.time[first:])
    if not prior:
        return
    stepper = RLS(na=2, nb=2, nk=1, lam=0.99, **prior).initialize(
        ["u1", "u2"], ["y1", "y2"], dt=0.01
    )
    phi, Y = stepper.structure_.regressor(noisy_data)
    errors = [stepper.update(phi[k], Y[k]) for k in range(len(phi))]
    np.testing.assert_allclose(stepper.theta_, full.theta_, rtol=0, atol=1e-12)
    np.testing.assert_allclose(np.array(errors), full.innovations_, atol=1e-12)
    assert stepper.P_.shape == (8, 8) and stepper.covariance_mode_ == "shared"


def test_whiteness_of_innovations(noisy_data):
    kf = KalmanTracker(na=2, nb=2, nk=1, q=0.0, r=0.02**2, p0=10.0).fit(noisy_data)
    lb = kf.whiteness(20)
    assert list(lb.index) == ["y1", "y2"] and (lb["lb_pvalue"] > 0.001).all()


def test_check_estimator_passes():
    check_estimator(RLS(na=2, nb=2, nk=1))
    check_estimator(RLS(na=2, nb=1, nk=1, lam=0.995, structure="diagonal", history=True))
    check_estimator(KalmanTracker(na=2, nb=2, nk=1, q=1e-6, r=1e-2))
    check_estimator(KalmanTracker(na=1, nb=1, nk=1, q=1e-6, r=[1e-2, 2e-2], engine="filterpy"))


def test_damage_scenario_is_tracked():
    d = damage_scenario(duration=60.0)  # the specimen mode falls from 4.0 to 3.35 Hz at 30 s
    first, second = d.split(0.5)

    def mode_hz(theta, struct):
        A, B = struct.polynomials(theta)
        freqs, _ = lti.modes(A, B, d.dt)
        return freqs[np.argmin(np.abs(freqs - 3.7))]

    rls = RLS(na=4, nb=4, nk=1, lam=0.995, history=True).fit(d)
    s = rls.structure_
    before = ARX(na=4, nb=4, nk=1).fit(first)
    after = ARX(na=4, nb=4, nk=1).fit(second)
    assert mode_hz(before.theta_, s) == pytest.approx(4.0, rel=0.02)
    assert mode_hz(after.theta_, s) == pytest.approx(4.0 * np.sqrt(0.7), rel=0.02)
    k_mid = np.searchsorted(rls.time_history_, 29.9)
    assert mode_hz(rls.theta_history_[k_mid], s) == pytest.approx(4.0, rel=0.02)
    assert mode_hz(rls.theta_history_[-1], s) == pytest.approx(4.0 * np.sqrt(0.7), rel=0.02)
    # batch ARX on the whole run averages: it simulates the damaged half badly
    batch = ARX(na=4, nb=4, nk=1).fit(d)
    assert (batch.score_table(second)["rmse_db"] > after.score_table(second)["rmse_db"] + 6).all()


# ---------------------------------------------------------------- bad input
@pytest.mark.parametrize(
    "est, match",
    [
        (RLS(lam=0.0), r"lam \(the forgetting factor λ\) must lie in \(0, 1\]; got 0.0"),
        (RLS(lam=1.5), r"lam .* got 1.5"),
        (RLS(delta=0.0), r"delta must be None or positive"),
        (RLS(delta=-1.0), r"delta must be None or positive"),
        (KalmanTracker(q=-1e-3), r"q must be positive semi-definite"),
        (
            KalmanTracker(q=[[1.0, 2.0], [2.0, 1.0]]),
            r"q must be positive semi-definite; its smallest eigenvalue is -1",
        ),
        (KalmanTracker(r=0.0), r"r must be positive definite"),
        (KalmanTracker(r=[[1.0, 0.0], [0.0, -1.0]]), r"r must be positive definite"),
        (KalmanTracker(p0=0.0), r"p0 must be positive definite"),
        (KalmanTracker(engine="cuda"), r"engine must be one of \['fast', 'filterpy'\]"),
    ],
)
def test_bad_hyperparameters_name_the_argument(noisy_data, est, match):
    with pytest.raises((ValueError, TypeError), match=match):
        est.fit(noisy_data)


def test_bad_shapes_of_q_and_r(noisy_data):
    with pytest.raises(ValueError, match=r"q must be a scalar, a \(8, 8\) or a \(16, 16\) matrix"):
        KalmanTracker(na=2, nb=2, nk=1, q=np.eye(3)).fit(noisy_data)
    with pytest.raises(ValueError, match=r"r must be a scalar, 2 variances or a \(2, 2\) matrix"):
        KalmanTracker(na=2, nb=2, nk=1, r=[1.0, 2.0, 3.0]).fit(noisy_data)
    with pytest.raises(ValueError, match="needs one regressor shared by all outputs"):
        KalmanTracker(na=2, nb=2, nk=1, structure="diagonal", r=[[1.0, 0.1], [0.1, 1.0]]).fit(
            noisy_data
        )


def test_lost_positive_definiteness_names_the_sample():
    n = 3000
    u = np.zeros((n, 2))
    d = IOData(u=u, y=np.zeros((n, 2)), dt=0.01)  # nothing excites the parameters
    with pytest.raises(
        CovarianceError, match=r"stopped being positive definite at regressor row \d+ \(t = "
    ):
        RLS(na=2, nb=2, nk=1, lam=0.5).fit(d)


def test_update_errors(noisy_data):
    with pytest.raises(NotFittedError, match="initialize"):
        RLS().update(np.zeros(16), np.zeros(2))
    rls = RLS(na=2, nb=2, nk=1).fit(noisy_data)
    with pytest.raises(ValueError, match="phi must have 8 entries"):
        rls.update(np.zeros(5), np.zeros(2))
    with pytest.raises(ValueError, match="finite"):
        rls.update(np.full(8, np.nan), np.zeros(2))
    with pytest.raises(ValueError, match="u contains NaN"):
        rls.partial_fit(IOData(u=np.full((10, 2), np.nan), y=np.zeros((10, 2)), dt=0.01))


# ------------------------------------------------------------- the one recursion
def test_rls_and_kalman_run_the_same_compiled_recursion(noisy_data):
    """RLS is the setting Q = 0, R = λ of the Kalman recursion: equal θ and P to the bit."""
    from estimators import recursive

    lam, delta = 0.995, 1e-3

    class KalmanWithForgetting(KalmanTracker):  # the Kalman tracker given RLS's λ
        def _noise(self, group):
            return lam, None, np.array([[lam]])

    rls = RLS(na=2, nb=2, nk=1, lam=lam, delta=delta).fit(noisy_data)
    kf = KalmanWithForgetting(na=2, nb=2, nk=1, q=0.0, r=1.0, p0=1 / delta).fit(noisy_data)
    assert np.array_equal(rls.theta_, kf.theta_) and np.array_equal(rls.P_, kf.P_)
    assert recursive.recursive_update.targetoptions.get("fastmath") in (None, False, set())


@pytest.mark.slow
def test_recursion_is_bit_identical_across_processes(noisy_data, tmp_path):
    """No reassociated sums: the same data give the same bits in a fresh process."""
    import hashlib
    import subprocess
    import sys

    def digest(est):
        return hashlib.sha256(est.theta_.tobytes() + np.asarray(est.P_).tobytes()).hexdigest()

    here = [
        digest(RLS(na=2, nb=2, nk=1, lam=0.99).fit(noisy_data)),
        digest(KalmanTracker(na=2, nb=2, nk=1, q=1e-6, r=[[1e-3, 4e-4], [4e-4, 2e-3]]).fit(
            noisy_data
        )),
    ]  # fmt: skip
    path = tmp_path / "d.npz"
    noisy_data.save(path)
    code = f"""
import hashlib, numpy as np
from estimators import RLS, KalmanTracker
from sysid import IOData
d = IOData.load({str(path)!r})
def digest(est):
    return hashlib.sha256(est.theta_.tobytes() + np.asarray(est.P_).tobytes()).hexdigest()
print(digest(RLS(na=2, nb=2, nk=1, lam=0.99).fit(d)))
print(digest(KalmanTracker(na=2, nb=2, nk=1, q=1e-6, r=[[1e-3, 4e-4], [4e-4, 2e-3]]).fit(d)))
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.split() == here


def test_covariance_stays_exactly_symmetric_with_a_matrix_q(noisy_data):
    q = np.diag(np.linspace(1e-7, 1e-5, 8))
    q[0, 1] = q[1, 0] = 1e-8
    kf = KalmanTracker(na=2, nb=2, nk=1, q=q, r=1e-3, p0=10.0).fit(noisy_data)
    assert np.array_equal(kf.P_, kf.P_.T)
    full = KalmanTracker(na=2, nb=2, nk=1, q=1e-6, r=[[1e-3, 4e-4], [4e-4, 2e-3]]).fit(noisy_data)
    assert full.covariance_mode_ == "full" and np.array_equal(full.P_, full.P_.T)
