"""Estimates a user can trust: stability warnings, orders up to the rank limit, unbiased priors.

Each test reproduces a case measured on the toolkit before these checks
existed, and shows what the user is told now.
"""

from __future__ import annotations

import time
import warnings

import numpy as np
import pytest

from estimators import ARX, RLS, KalmanTracker, select_order
from estimators.least_squares import GCV_GRID, gcv_penalty
from estimators.regressor import ARXStructure, structure_size
from sysid import IOData
from sysid.exceptions import (
    IdentifiabilityWarning,
    MarginalStabilityWarning,
    OrderLimitError,
    PriorWarning,
    RankDeficientRegressorError,
    RankDeficientWarning,
    UnstableModelWarning,
)
from sysid.study import load_config, run_study


# --------------------------------------------------------------------- stability
def test_an_unstable_fit_warns_and_its_simulation_and_score_do_not_raise(delayed, designed):
    with pytest.warns(UnstableModelWarning, match=r"unstable \(largest pole \|z\| = 1\.09"):
        model = ARX(na=4, nb=4, nk=1).fit(designed[0])
    assert model.spectral_radius_ > 1.05
    train, test = delayed["elcentro"]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentifiabilityWarning)
        with pytest.warns(UnstableModelWarning):
            blows_up = ARX(na=4, nb=2, nk=1).fit(train)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        sim = blows_up.predict(test)
    assert [w.category for w in caught] == [UnstableModelWarning]  # once per call
    assert not np.all(np.isfinite(sim))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UnstableModelWarning)
        table = blows_up.score_table(test)  # never raises
    assert np.isposinf(table["rmse_db"]).all() and table["correlation"].isna().all()
    assert table["note"].str.contains("unstable").all()
    assert blows_up.score_table(test, horizon=1)["note"].eq("").all()  # one-step prediction is fine
    with warnings.catch_warnings(record=True) as caught:  # finite, but grows without bound
        warnings.simplefilter("always")
        grows = ARX(na=4, nb=3, nk=1).fit(train)
        table = grows.score_table(test)
    assert any(issubclass(w.category, UnstableModelWarning) for w in caught)
    assert (table["rmse_db"] > 200).all() and table["note"].str.contains("diverged").all()


def test_a_loop_over_25_order_pairs_finishes_and_names_the_unstable_ones(delayed):
    train, test = delayed["elcentro"]
    unstable = set()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        for na in range(1, 6):
            for nb in range(1, 6):
                model = ARX(na=na, nb=nb, nk=1).fit(train)
                model.score_table(test)
                if model.spectral_radius_ >= 1:
                    unstable.add((na, nb))
    assert unstable and (4, 2) in unstable
    warned = [str(w.message) for w in caught if issubclass(w.category, UnstableModelWarning)]
    assert len(warned) >= len(unstable)
    sel = select_order(train, na=range(1, 6), nb=range(1, 6), nk=1)
    noted = sel.table[sel.table["note"].str.contains("unstable")]
    assert set(zip(noted["na"], noted["nb"], strict=True)) == unstable
    assert (sel.best["na"], sel.best["nb"]) not in unstable


# ------------------------------------------------------------------- high orders
def test_orders_past_the_rank_limit_give_the_exact_model(designed):
    fit, val = designed
    with pytest.raises(RankDeficientRegressorError, match="rank 38 of 40"):
        ARX(na=10, nb=10, nk=1, strict=True).fit(fit)
    with pytest.warns(RankDeficientWarning, match=r"numerical rank 38 of 40 columns"):
        model = ARX(na=10, nb=10, nk=1).fit(fit)
    assert (model.score_table(val)["rmse_db"] < -150).all()
    assert "lstsq (rank 38 of 40)" in model.summary()


@pytest.mark.slow
def test_the_order_sweep_reaches_the_exact_model_without_solver_options(designed):
    fit, val = designed
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        sel = select_order(fit, na=range(8, 13), nb=range(8, 13), nk=1)
    assert sel.best["na"] >= 10 and (sel.best_estimator.score_table(val)["rmse_db"] < -150).all()
    assert sel.table["note"].str.contains("rank-deficient").any()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        auto = ARX(na="auto", nb="auto", nk=1).fit(fit)
    assert auto.orders_["na"] >= 10 and (auto.score_table(val)["rmse_db"] < -150).all()
    assert list(auto.order_search_["na"]) == list(range(1, 13))


def test_automatic_orders_in_a_study(tmp_path, mini_study):
    cfg = mini_study(
        "auto",
        replace=[
            ('waves = ["elcentro"]\nduration = 10.0', 'waves = ["kobe"]\nmodes = ["components"]'),
            ('[protocols.seed]\ntrain = "elcentro"', '[protocols.designed]\ninput = "noise"\n'
             "duration = 20.0\namplitude = 0.5\nlevels = [0.01, 1.0]"),
            ("na = 2\nnb = 2", 'na = "auto"\nnb = "auto"'),
        ],
    )  # fmt: skip
    results = run_study(load_config(cfg), tmp_path / "a.sqlite", progress=False)
    sim = results[
        (results["estimator"] == "arx")
        & (results["mode"] == "simulation")
        & (results["metric"] == "rmse_db")
    ]
    assert (sim["value"] < -100).all()  # the exact model, found on the training data alone


def test_gcv_matches_a_direct_computation():
    rng = np.random.default_rng(3)
    phi = rng.standard_normal((60, 8)) @ np.diag(np.logspace(0, -6, 8))
    y = phi @ rng.standard_normal((8, 1)) + 1e-3 * rng.standard_normal((60, 1))
    u, s, _ = np.linalg.svd(phi, full_matrices=False)
    c = u.T @ y
    chosen = gcv_penalty(s, c, float(np.sum(y**2) - np.sum(c**2)), 60)
    best, best_alpha = np.inf, None
    for alpha in GCV_GRID * s[0] ** 2:  # the hat matrix written out
        H = phi @ np.linalg.solve(phi.T @ phi + alpha * np.eye(8), phi.T)
        score = 60 * np.sum(((np.eye(60) - H) @ y) ** 2) / np.trace(np.eye(60) - H) ** 2
        if score < best:
            best, best_alpha = score, alpha
    assert chosen == pytest.approx(best_alpha)
    ridge = ARX(na=1, nb=1, nk=1, solver="ridge", ridge_alpha=0.0)
    data = IOData(u=rng.standard_normal((300, 2)), y=rng.standard_normal((300, 2)), dt=0.01)
    np.testing.assert_allclose(ridge.fit(data).theta_, ARX(na=1, nb=1, nk=1).fit(data).theta_)


def test_structure_size_agrees_with_the_structure():
    rng = np.random.default_rng(4)
    for _ in range(40):
        structure = ["full", "diagonal"][rng.integers(2)]
        na = rng.integers(0, 4, (2, 2)) * (np.eye(2, dtype=int) if structure == "diagonal" else 1)
        nb, nk = rng.integers(0, 4, (2, 2)), rng.integers(0, 3, (2, 2))
        if (na.sum(axis=1) + nb.sum(axis=1) == 0).any():
            continue
        size = structure_size(na, nb, nk, 2, 2, structure)
        real = ARXStructure.from_orders(
            na, nb, nk, input_names=["a", "b"], output_names=["c", "d"], structure=structure
        )
        assert size.n_columns == real.n_columns and size.k0 == real.k0
        assert size.params == tuple(int(v) for v in real.free.sum(axis=0))


# -------------------------------------------------------------------------- priors
def test_recursive_estimators_with_defaults_end_at_batch_least_squares(delayed):
    train = delayed["elcentro"][0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        batch = ARX(na=5, nb=5, nk=1).fit(train).theta_
        rls = RLS(na=5, nb=5, nk=1, lam=1.0).fit(train).theta_
        kf = KalmanTracker(na=5, nb=5, nk=1, q=0.0).fit(train).theta_
        old_prior = RLS(na=5, nb=5, nk=1, lam=1.0, delta=1e-6).fit(train).theta_

    def rel(theta):
        return np.linalg.norm(theta - batch) / np.linalg.norm(batch)

    assert rel(rls) < 1e-6 and rel(kf) < 1e-6
    assert rel(old_prior) > 0.5  # the prior the old default imposed


def test_recursive_estimators_refuse_what_the_data_or_memory_cannot_hold():
    rng = np.random.default_rng(0)
    tiny = IOData(u=rng.standard_normal((8, 2)), y=rng.standard_normal((8, 2)), dt=0.01)
    for est in (RLS(na=10, nb=10, nk=1), KalmanTracker(na=10, nb=10, nk=1), ARX(na=10, nb=10)):
        with pytest.raises(OrderLimitError, match=r"leave 0 regressor rows .* for 40 parameters"):
            est.fit(tiny)
    big = IOData(u=rng.standard_normal((100, 2)), y=rng.standard_normal((100, 2)), dt=0.01)
    t0 = time.perf_counter()
    with pytest.raises(OrderLimitError, match=r"needs [\d.]+ (TiB|PiB); this machine has"):
        RLS(na=10**6, nb=10**6).partial_fit(big)
    assert time.perf_counter() - t0 < 2.0  # refused before anything was allocated


@pytest.mark.parametrize("order", [10, 12])
def test_recursive_estimators_equal_arx_at_rank_deficient_orders(designed, order):
    """Noise-free dual-table data at orders past the plant's: the regressor is rank-deficient.

    The warm start is then ARX's minimum-norm solution (named in a warning), and the
    recursion with λ = 1 ends where ARX ends — not at a prior's biased estimate.
    """
    fit, val = designed
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        arx = ARX(na=order, nb=order, nk=1).fit(fit)
        rls = RLS(na=order, nb=order, nk=1).fit(fit)
        kf = KalmanTracker(na=order, nb=order, nk=1, q=1e-10, r=1e-6).fit(fit)
    said = [str(w.message) for w in caught if issubclass(w.category, RankDeficientWarning)]
    assert any(s.startswith("RLS: the regressor is rank-deficient") for s in said)
    assert any("minimum-norm least-squares solution, as ARX's" in s for s in said)
    assert not [w for w in caught if issubclass(w.category, PriorWarning)]
    arx_db = float(np.median(arx.score_table(val)["rmse_db"]))
    for est in (rls, kf):
        db = float(np.median(est.score_table(val)["rmse_db"]))
        assert abs(db - arx_db) < 10 or (db < -120 and arx_db < -120), (type(est), db, arx_db)
    assert arx_db < -150


def test_a_prior_is_named_whenever_one_is_used(noisy_data):
    with pytest.warns(PriorWarning, match=r"RLS: the recursion starts from the prior P\(0\) = I/δ "
                      r"with δ = 0.001, θ\(0\) = 0 \(no warm start was asked for\)"):  # fmt: skip
        RLS(na=2, nb=2, nk=1, delta=1e-3).fit(noisy_data)
    with pytest.warns(PriorWarning, match=r"KalmanTracker: .* P\(0\) = 10·I, θ\(0\) = 0"):
        KalmanTracker(na=2, nb=2, nk=1, p0=10.0).fit(noisy_data)
    with warnings.catch_warnings():
        warnings.simplefilter("error", PriorWarning)
        RLS(na=2, nb=2, nk=1).fit(noisy_data)  # the warm start: no prior, no warning


def test_a_pole_on_the_unit_circle_is_marginal_not_stable():
    """ARX on a noise-free integrator-like system: a pole at |z| = 1 - 1e-8 is not "Stable"."""
    rng = np.random.default_rng(2)
    u = rng.standard_normal((3000, 1))
    y = np.zeros((3000, 1))
    for k in range(1, 3000):
        y[k] = (1 - 1e-8) * y[k - 1] + 0.1 * u[k - 1]
    data = IOData(u=u, y=y, dt=0.01)
    with pytest.warns(MarginalStabilityWarning, match=r"marginally stable \(largest pole \|z\| = "):
        model = ARX(na=1, nb=1, nk=1).fit(data)
    assert model.spectral_radius_ == pytest.approx(1 - 1e-8, abs=1e-10)
    assert "MARGINAL: largest pole |z| = 0.99999999" in model.summary()
    assert "Stable:" not in model.summary()
    stable = IOData(u=u, y=0.5 * u, dt=0.01)
    with warnings.catch_warnings():
        warnings.simplefilter("error", MarginalStabilityWarning)
        ARX(na=1, nb=1, nk=0).fit(stable)  # |z| ≈ 0: nothing marginal about it
