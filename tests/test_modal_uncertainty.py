"""The modes' intervals and the rules that read them: delta method, bootstrap, matching,
recovery over draws, the stabilisation diagram and its stated rule for spurious modes."""

from __future__ import annotations

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from estimators.n4sid import N4SID
from sysid import IOData
from sysid.modal import Mode, ModeRecovery, bootstrap_modes, match_modes, mode_recovery, modes
from sysid.models import StateSpaceModel
from sysid.stabilisation import stabilisation_diagram
from tests.test_modal import DT, _frame


def _oscillator(f_hz: float = 2.0, zeta: float = 0.02) -> StateSpaceModel:
    s = complex(-zeta * 2 * np.pi * f_hz, 2 * np.pi * f_hz * math.sqrt(1 - zeta**2))
    z = np.exp(s * DT)
    A = np.array([[2 * z.real, -(abs(z) ** 2)], [1.0, 0.0]])
    return StateSpaceModel(A=A, B=[[1.0], [0.0]], C=[[1.0, 0.5]], D=[[0.0]], K=[[0.0], [0.0]],
                           dt=DT)  # fmt: skip


def test_the_delta_method_agrees_with_monte_carlo_over_the_covariance():
    model, _, _ = _frame()
    n = model.A.shape[0]
    rng = np.random.default_rng(0)
    L = rng.standard_normal((n * n, n * n)) * 2e-5  # a full covariance of vec(A), small
    cov = L @ L.T
    with_cov = dataclasses.replace(model, parameter_covariance=cov)
    first = modes(with_cov)
    draws = rng.multivariate_normal(model.A.ravel(), cov, size=4000)
    freqs, damps = [], []
    for a in draws:
        found = modes(dataclasses.replace(model, A=a.reshape(n, n)))
        freqs.append([m.frequency_hz for m in found])
        damps.append([m.damping for m in found])
    for k, m in enumerate(first):
        assert m.frequency_std == pytest.approx(np.std(np.array(freqs)[:, k]), rel=0.05)
        assert m.damping_std == pytest.approx(np.std(np.array(damps)[:, k]), rel=0.05)
    # no covariance, no interval
    assert all(math.isnan(m.frequency_std) for m in modes(model))


def test_an_interval_is_normal_from_a_covariance_and_t_from_a_bootstrap():
    m = Mode(2.0, 0.02, 0.9 + 0.1j, np.ones(1), frequency_std=0.01, damping_std=0.001)
    assert m.frequency_interval() == pytest.approx((2.0 - 0.0196, 2.0 + 0.0196), abs=1e-5)
    t7 = dataclasses.replace(m, std_dof=7.0)
    assert t7.frequency_interval()[1] - 2.0 == pytest.approx(0.01 * 2.3646, rel=1e-4)
    with pytest.raises(ValueError, match="level"):
        m.frequency_interval(1.5)


def test_the_bootstrap_spread_is_the_estimators_spread_over_new_records():
    true = _oscillator()
    rng = np.random.default_rng(1)
    f_hat, boot_sd = [], []
    for seed in range(12):
        u = rng.standard_normal((1500, 1))
        y = true.simulate(u, initial="zero") + 0.3 * rng.standard_normal((1500, 1))
        data = IOData(u=u, y=y, dt=DT)
        est = N4SID(order=2, horizon=10).fit(data)
        (m,) = bootstrap_modes(est, data, (0.5, 10.0), n_boot=10, seed=seed)
        f_hat.append(m.frequency_hz)
        boot_sd.append(m.frequency_std)
        assert m.std_dof == 9.0
    spread = np.std(f_hat, ddof=1)
    assert 0.6 < np.median(boot_sd) / spread < 1.6


def test_the_bootstrap_refuses_an_unstable_model_and_too_few_refits():
    A = np.array([[1.01, 0.0], [0.0, 0.5]])
    bad = SimpleNamespace(model_=StateSpaceModel(A=A, B=[[1.0], [1.0]], C=[[1.0, 1.0]],
                                                 D=[[0.0]], K=[[0.0], [0.0]], dt=DT))  # fmt: skip
    data = IOData(u=np.zeros((50, 1)), y=np.zeros((50, 1)), dt=DT)
    with pytest.raises(ValueError, match="unstable"):
        bootstrap_modes(bad, data, (0.5, 10.0))
    with pytest.raises(ValueError, match="n_boot"):
        bootstrap_modes(bad, data, (0.5, 10.0), n_boot=1)


def _mode(f: float, shape: list[complex], zeta: float = 0.02) -> Mode:
    return Mode(f, zeta, 0.9 + 0.1j, np.array(shape, dtype=complex))


def test_modes_are_paired_once_by_frequency_and_shape_and_a_missing_one_is_none():
    ref = [_mode(3.0, [1, 1]), _mode(3.1, [1, -1]), _mode(9.0, [1, 0.2])]
    found = [_mode(3.08, [1, 1]), _mode(3.02, [1, -1])]  # nearer in frequency, wrong shapes
    paired = match_modes(found, ref)
    assert paired[0] is found[0] and paired[1] is found[1] and paired[2] is None
    assert match_modes([], ref) == (None, None, None)
    assert match_modes([_mode(4.0, [1, 1])], ref[:1]) == (None,)  # 33 % away: no pair


def test_recovery_over_draws_counts_what_was_found_and_what_the_intervals_covered():
    ref = _mode(3.0, [1, 1])
    draws = [[dataclasses.replace(_mode(3.0 + d, [1, 1]), frequency_std=0.01)]
             for d in (0.0, 0.005, -0.015, 0.03)] + [[]]  # fmt: skip
    (rec,) = mode_recovery(draws, [ref])
    assert (rec.found, rec.draws) == (4, 5)
    # 0.03 Hz is 3 sd out, and the draw that missed the mode covers nothing
    assert (rec.covered, rec.coverage) == (3, pytest.approx(3 / 5))
    lo, hi = rec.interval(rec.frequency_hz)
    assert lo < 3.0 < hi
    assert math.isnan(mode_recovery([[ref]], [ref])[0].interval(np.array([3.0]))[0])


def test_the_stabilisation_diagram_keeps_the_frames_modes_and_no_noise_modes():
    model, f_true, _ = _frame(alpha=0.05, beta=2e-4)
    rng = np.random.default_rng(3)
    u = rng.standard_normal((3000, 2))
    y = model.simulate(u, initial="zero")
    y = y + 0.02 * np.std(y, axis=0) * rng.standard_normal(y.shape)
    data = IOData(u=u, y=y, dt=DT)
    diagram = stabilisation_diagram(N4SID(horizon=15, enforce_stability=False), data,
                                    range(2, 13, 2), (0.2, 30.0))  # fmt: skip
    kept = diagram.physical_modes()
    assert [m.frequency_hz for m in kept] == pytest.approx(np.sort(f_true), rel=1e-3)
    assert diagram.counts()["stable"] >= 8
    with pytest.raises(ValueError, match="ascending"):
        stabilisation_diagram(N4SID(), data, [4, 2], (0.2, 30.0))
    with pytest.raises(ValueError, match="no parameter 'na'"):
        stabilisation_diagram(N4SID(), data, [2, 4], (0.2, 30.0), order_param="na")


def test_a_mode_stable_at_too_few_orders_is_spurious_by_the_rule():
    ref = [_mode(3.0, [1, 1])]
    from sysid.stabilisation import StabilisationDiagram

    noise = _mode(7.0, [1, -1])
    diagram = StabilisationDiagram(
        orders=(2, 4, 6, 8), band_hz=(0.5, 15.0), max_damping=0.2,
        modes=((ref[0],), (ref[0], noise), (ref[0], noise), (ref[0],)),
        status=(("new",), ("stable", "new"), ("stable", "stable"), ("stable",)),
    )  # fmt: skip
    assert [m.frequency_hz for m in diagram.physical_modes()] == [3.0]
    assert [m.frequency_hz for m in diagram.physical_modes(min_stable=1)] == [3.0, 7.0]


def test_the_modal_studys_verdicts_follow_its_rule():
    from scenarios.modal_identification import calibrated, coverage_words, verdict

    ref = _mode(3.0, [1, 1], zeta=0.01)

    def rec(f: list[float], z: list[float], draws: int, sd: float = math.nan) -> ModeRecovery:
        n = len(f)
        return ModeRecovery(ref, n, draws, np.array(f), np.array(z), np.full(n, sd),
                            np.ones(n), np.full(n, math.inf))  # fmt: skip

    assert verdict(rec([3.0, 3.02], [0.01, 0.0119], 2)) == "recovered"
    assert verdict(rec([3.0, 3.04], [0.01, 0.01], 2)) == "recovered in 1 of 2 draws"  # 1.3 %
    assert verdict(rec([3.0, 3.0], [0.01, 0.0125], 2)) == "recovered in 1 of 2 draws"  # 25 %
    assert verdict(rec([3.0], [0.01], 2)) == "recovered in 1 of 2 draws"  # missed in one
    never = "found in 1 of 1 draws, never within the tolerances"
    assert verdict(rec([3.0], [0.02], 1)) == never
    assert verdict(rec([], [], 2)) == "missed"
    assert coverage_words(rec([3.0] * 9, [0.01] * 9, 9, sd=0.01)) == "not tested"  # too few
    assert coverage_words(rec([3.0] * 10, [0.01] * 10, 10)) == "not tested"  # no interval
    nine = rec([3.0] * 9 + [3.1], [0.01] * 10, 10, sd=0.01)
    assert coverage_words(nine) == "9 of 10"
    assert calibrated((nine, nine)) == "at least 85% on every mode"
    eight = rec([3.0] * 8 + [3.1, 3.1], [0.01] * 10, 10, sd=0.01)
    assert calibrated((nine, eight)) == "below 85% on mode 2"
    assert calibrated((nine, rec([3.0] * 9, [0.01] * 9, 9, sd=0.01))) is None


def test_the_damage_sentence_says_damage_only_beyond_its_standard_error():
    from scenarios.damage_tracking import change_sentence

    before = dataclasses.replace(_mode(3.96, [1]), frequency_std=0.01)
    after = dataclasses.replace(_mode(3.92, [1]), frequency_std=0.01)
    assert "damage, not noise" in change_sentence(SimpleNamespace(half_modes=(before, after)))
    close = dataclasses.replace(after, frequency_hz=3.94)  # 0.02 Hz = 1.4 standard errors
    said = change_sentence(SimpleNamespace(half_modes=(before, close)))
    assert "not distinguishable from noise" in said
    assert "no change is stated" in change_sentence(SimpleNamespace(half_modes=(before, None)))


@pytest.mark.slow
def test_the_modal_study_on_two_draws_recovers_the_frames_modes_and_says_so():
    from scenarios import modal_identification as study

    cond = study.Condition("idealised", study._frame, 0.1, "g", draws=2, ssest_draws=0,
                           lstm_draws=0)  # fmt: skip
    (result,) = study.compute((cond,), n_jobs=1)
    assert set(result.recovery) == {"N4SID", "ARX"}
    assert [study.verdict(r) for r in result.recovery["N4SID"]] == ["recovered"] * 3
    assert study.stable_at(result.diagram, study.ORDER)
    table = study.recovery_table(result)
    assert (table["found"] == "2/2").all()
    assert (table["f 95 % over draws"] == "not tested").all()  # two draws say little
    said = study._sentences(result)
    assert said[0].startswith("N4SID recovers all 3 modes in every one of its 2 draws")
    assert "other in-band mode(s) per draw" in said[0]
