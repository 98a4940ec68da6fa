"""IV4: consistent where least squares is biased, exact on noise-free data, honest about rank.

Where the IV4 estimate is unstable (reduced orders, a nonlinear plant), the
fit hands back the stable candidate that simulates the training data best
and says so.
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest
import scipy.signal

from estimators import ARX, IV
from estimators.iv import iv4
from sysid import IOData, lti, registry
from sysid.exceptions import RankDeficientWarning, UnstableModelWarning
from sysid.experiments import identification_experiment
from sysid.model_selection import simulation_loss_db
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
    assert exact.candidates_["candidate"].tolist() == ["IV4 estimate"]  # stable: nothing compared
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


# ------------------------------------------------------------------ stability
def _cascaded_tanks(seed: int, n: int = 1024) -> tuple[np.ndarray, np.ndarray]:
    """Input and measured level of two tanks in cascade, sampled every 4 s.

    The physics of the cascaded-tanks benchmark (Schoukens, Mattsson, Wigren
    and Noël, 2016): each tank drains through an orifice (outflow ∝ √level,
    Torricelli), the pump fills the upper one, which overflows at level 10
    (half of the spill reaching the lower tank); the lower tank's level, at
    most 10, is measured with noise. The pump voltage is low-pass noise.
    """
    rng = np.random.default_rng(seed)
    b, a = scipy.signal.butter(2, 0.03)
    u = scipy.signal.lfilter(b, a, rng.standard_normal(n + 300))[300:]
    u = np.clip(3.3 + 6.0 * u, 0.0, 10.0)
    k, gain, substeps = 0.035, 0.03, 10
    h = 4.0 / substeps
    upper = lower = (gain * 3.3 / k) ** 2
    level = np.empty(n)
    for i in range(n):
        level[i] = lower
        for _ in range(substeps):
            out = k * np.sqrt(upper)
            upper += h * (gain * u[i] - out)
            spill = max(upper - 10.0, 0.0)
            upper -= spill
            lower = min(lower + h * (out - k * np.sqrt(lower)) + 0.5 * spill, 10.0)
    return u, level + 0.05 * rng.standard_normal(n)


def _tanks_data(seed: int) -> tuple[IOData, IOData]:
    """Estimation and validation records, detrended by the estimation record's trend."""
    records = [_cascaded_tanks(s) for s in (seed, seed + 1000)]
    est, val = (IOData(u=u[:, None], y=y[:, None], dt=4.0) for u, y in records)
    train, trend = est.detrend(return_trend=True)
    return train, val.detrend(trend=trend)


def _rms(model, data: IOData) -> float:
    """RMS of the validation simulation error (the benchmark's metric), from the first sample."""
    return float(np.sqrt(np.mean((data.y - model.predict(data)) ** 2)))


def _fit(model, data: IOData):
    """``model`` fitted, and the UnstableModelWarnings its fit gave."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        model.fit(data)
    return model, [w for w in caught if issubclass(w.category, UnstableModelWarning)]


def test_unstable_iv4_estimates_of_cascaded_tanks_give_way_to_the_best_stable_candidate():
    """Twelve records of simulated cascaded tanks: IV() stable on every one, as accurate as ARX.

    Before, IV() handed back IV4's unstable estimate on four of them (|z| up to
    5.7), whose validation simulation diverges.
    """
    seeds = range(12)
    data = [_tanks_data(seed) for seed in seeds]
    fits = [_fit(IV(), train) for train, _ in data]
    radii = [model.spectral_radius_ for model, _ in fits]
    assert max(radii) < 1.0, radii
    replaced = []
    for seed, (train, val), (model, caught) in zip(seeds, data, fits, strict=True):
        assert np.isfinite(model.predict(val)).all(), seed
        if not caught:  # a stable IV4 estimate is the estimate
            np.testing.assert_array_equal(model.theta_, iv4(model.structure_, [train]).theta)
            continue
        replaced.append(seed)
        with warnings.catch_warnings(record=True) as kept:
            warnings.simplefilter("always")
            IV(enforce_stability=False).fit(train)  # the IV4 estimate
        assert any("identified model is unstable" in str(w.message) for w in kept), seed
        assert len(caught) == 1
        table = model.candidates_
        used = table[table["chosen"]].iloc[0]
        stable = table[table["spectral_radius"] < 1.0]
        assert used["simulation_db"] == stable["simulation_db"].min()
        assert str(caught[0].message).count(used["candidate"]) == 1
        assert "used instead the stable candidate" in str(caught[0].message)
        assert used["candidate"] in model.summary() and np.isnan(model.std_errors_).all()
    assert len(replaced) >= 3, replaced  # 2, 3, 7 and 10
    # as accurate as the least-squares model of the same orders, which is stable here
    ours = [_rms(fits[s][0], data[s][1]) for s in replaced]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the tank at its bound (SaturationWarning): said above
        arx = [_rms(ARX(4, 4, 1).fit(data[s][0]), data[s][1]) for s in replaced]
    assert all(o <= 1.3 * a for o, a in zip(ours, arx, strict=True)), (ours, arx)
    assert np.mean(ours) <= np.mean(arx), (ours, arx)


def test_iv_on_the_dual_table_is_stable_where_iv4_diverges():
    """The linear dual table at IV()'s orders (4, 4): IV4 is unstable (|z| 1.3-1.8) on each seed.

    The model used instead simulates fresh data about as well as ARX(4, 4, 1).
    """
    plant = registry.create_plant("linear")
    design = {"duration": 20.0, "amplitude": 0.5, "band": (0.1, 15.0), "levels": (0.01, 1.0)}
    val = identification_experiment(plant, "noise", snr_db=40.0, seed=50, **design)
    for seed in range(3):
        train = identification_experiment(plant, "noise", snr_db=40.0, seed=seed, **design)
        model, caught = _fit(IV(), train)
        assert model.spectral_radius_ < 1.0 and len(caught) == 1, seed
        with pytest.warns(UnstableModelWarning, match="identified model is unstable"):
            assert IV(enforce_stability=False).fit(train).spectral_radius_ > 1.2
        ours = simulation_loss_db(model, [val])
        arx = simulation_loss_db(ARX(4, 4, 1).fit(train), [val])
        assert ours < -20.0 and ours <= arx + 1.0, (seed, ours, arx)


def test_an_unstable_plant_is_told_that_the_unstable_estimate_simulates_it_better():
    """An unstable plant (pole 1.02): the stable candidate is used, the warning offers IV4's.

    ``enforce_stability=False`` keeps the IV4 estimate, which finds the pole.
    """
    rng = np.random.default_rng(0)
    u = rng.standard_normal(300)
    y = scipy.signal.lfilter([0.0, 1.0], [1.0, -1.02], u) + 0.1 * rng.standard_normal(300)
    data = IOData(u=u[:, None], y=y[:, None], dt=1.0)
    with pytest.warns(UnstableModelWarning, match="the IV4 estimate simulates the training data"):
        model = IV(1, 1, 1).fit(data)
    assert model.spectral_radius_ < 1.0
    with pytest.warns(UnstableModelWarning, match="identified model is unstable"):
        kept = IV(1, 1, 1, enforce_stability=False).fit(data)
    assert kept.spectral_radius_ == pytest.approx(1.02, abs=2e-3)
    assert kept.candidates_["candidate"].tolist() == ["IV4 estimate"]


def test_enforce_stability_must_be_a_bool():
    with pytest.raises(TypeError, match="enforce_stability must be True or False"):
        IV(enforce_stability="yes").fit(_coloured(200, 0))
