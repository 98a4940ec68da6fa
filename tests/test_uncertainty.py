"""The report's uncertainty: intervals of medians over draws; the paired test behind "better"."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from statsmodels.stats.descriptivestats import sign_test as statsmodels_sign_test

from sysid.report import conditions as cond
from sysid.report import ranking
from sysid.report.uncertainty import (
    ALPHA,
    RESOLUTION_DB,
    compare_over_draws,
    detectable_difference,
    in_scale_median,
    median_interval,
    per_draw,
    ranked_models,
    sign_test,
    tied_with_best,
)


def test_the_interval_of_a_median_covers_the_true_median_about_as_often_as_stated():
    """Coverage of the percentile bootstrap over 400 samples of 40 (draws x waves x outputs)."""
    rng = np.random.default_rng(7)
    hits = 0
    for _ in range(400):
        sample = rng.normal(-30.0, 2.0, size=40)
        _, low, high = median_interval(sample)
        hits += low <= -30.0 <= high
    assert 0.88 <= hits / 400 <= 0.99  # 95 % nominal; the bootstrap of a median is a little off


def test_the_interval_is_a_function_of_the_observations_alone():
    """A fixed bootstrap seed: the same observations give the same interval, in any order."""
    values = np.array([-31.0, -29.5, -33.2, -30.1, -28.7, -32.4, -30.9, -29.9])
    first = median_interval(values)
    assert median_interval(values) == first
    assert median_interval(values[::-1])[0] == first[0]
    median, low, high = first
    assert median == pytest.approx(np.median(values))
    assert values.min() <= low <= median <= high <= values.max()
    assert median_interval([-12.0]) == (-12.0, -12.0, -12.0)  # one observation: a point
    assert all(np.isnan(median_interval([np.nan, np.nan])))


def test_an_off_scale_observation_never_enters_a_median_it_is_counted():
    values = [-30.0, -31.0, np.inf, -29.0, np.inf]
    median, low, high = median_interval(values)
    assert median == -30.0  # the median of the three in-scale ones, not the third of five
    assert -31.0 <= low <= median <= high <= -29.0  # resampled from the in-scale ones alone
    assert in_scale_median(values) == median
    assert in_scale_median([-30.0, np.inf]) == np.inf  # half off scale: no median, off scale
    assert median_interval([np.inf, np.inf, -3.0]) == (np.inf, np.inf, np.inf)
    assert in_scale_median([np.nan, -4.0, np.nan]) == -4.0 and np.isnan(in_scale_median([]))
    quick = cond.medians(_results([-30.0, -31.0, 50.0, -29.0, 1e9]), intervals=False)
    assert quick[["value", "n", "off"]].iloc[0].tolist() == [-30.0, 5, 2]  # 50 dB, 1e9: off


def _results(values: list[float]) -> pd.DataFrame:
    """Tidy results of one model on one test: one simulation score per draw."""
    return pd.DataFrame(
        {
            "plant": "p", "protocol": "q", "snr_db": 30.0, "estimator": "m", "test": "t",
            "target": "clean", "seed": range(len(values)), "wave": "w", "table": "y1",
            "split": "test", "mode": "simulation", "metric": "rmse_db", "value": values,
        }
    )  # fmt: skip


def test_a_model_off_scale_in_some_draw_is_never_ranked():
    wide = pd.DataFrame({"a": [-60.0, -61.0, np.inf, -59.0] * 2, "b": [-30.0] * 8})
    medians = {"a": in_scale_median(wide["a"]), "b": -30.0}
    assert ranked_models(wide, medians) == ["b"]
    assert tied_with_best(wide, medians) == ("b", [])  # a's lower median does not make it best
    assert ranked_models(-wide, {m: -v for m, v in medians.items()}) == ["b"]  # nor the worst
    cell = ranking.best_cell(wide, {m: (v, v, v) for m, v in medians.items()})
    assert cell.best == "b" and cell.unranked == ("a",)
    assert cell.text().endswith("not ranked, off scale in some draws: A")


def test_the_sign_test_agrees_with_statsmodels():
    rng = np.random.default_rng(3)
    for shift in (0.0, 0.3, 1.0):
        a = rng.normal(-30.0 + shift, 1.0, size=24)
        b = rng.normal(-30.0, 1.0, size=24)
        worse, better, p = sign_test(a, b, resolution=0.0)
        _, p_statsmodels = statsmodels_sign_test(a - b, 0.0)
        assert worse + better == 24 and worse == int(np.sum(a > b))
        assert p == pytest.approx(p_statsmodels, rel=1e-9)


def test_pairs_equal_within_the_resolution_are_no_evidence():
    a = np.array([-30.0, -120.0, np.inf, -20.0, np.nan])
    b = a + np.array([RESOLUTION_DB / 2, 0.0, 0.0, -1.0, 0.0])  # only the fourth pair differs
    b[2] = np.inf  # both off scale
    assert sign_test(a, b)[:2] == (1, 0)
    assert sign_test([np.inf] * 8, [-30.0] * 8)[:2] == (8, 0)  # off scale loses to any number


def test_a_consistent_difference_separates_and_a_mixed_one_ties():
    wide = pd.DataFrame(
        {
            "a": [-31.0, -32.0, -30.5, -31.5, -30.0, -32.5, -31.2, -30.8],
            "b": [
                -30.0,
                -31.0,
                -29.5,
                -30.5,
                -29.0,
                -31.5,
                -30.2,
                -29.8,
            ],  # a is 1 dB lower, always
            "c": [-35.0, -25.0, -34.0, -26.0, -33.0, -27.0, -36.0, -24.0],  # lower median, mixed
        }
    )
    medians = {m: float(wide[m].median()) for m in wide}
    best, tied = tied_with_best(wide, medians)
    assert best == "a" and tied == ["c"]  # c's median is as good, but the pairs disagree
    assert ranking.separated(wide, "a", "b") and not ranking.separated(wide, "b", "a")
    assert not ranking.separated(wide, "a", "c")
    # five pairs that all agree are still too few for the 5 % level (p = 1/16)
    five = wide.iloc[:5]
    assert sign_test(five["b"], five["a"])[2] > ALPHA
    assert not ranking.separated(five, "a", "b")


def test_the_best_cell_names_the_models_it_cannot_separate():
    wide = pd.DataFrame({"oe": [-31.0] * 8, "bj": [-30.0, -32.0] * 4, "arx": [-20.0] * 8,
                         "identity": [-9.0] * 8})  # fmt: skip
    medians = {m: (float(wide[m].median()), float(wide[m].min()), float(wide[m].max()))
               for m in ("oe", "bj", "arx")}  # fmt: skip
    cell = ranking.best_cell(wide, medians, {"oe": "C"}, baseline="identity")
    assert cell.best == "oe" and cell.tied == ("bj",) and cell.baseline == "better"
    assert str(cell) == "OE (C) -31.0, tied: BJ"
    assert cell.text(" dB") == "OE (C) -31.0 dB, tied: BJ"
    exact = ranking.best_cell(
        wide.assign(oe=-120.0, bj=-120.0), {"oe": (-120.0,) * 3, "bj": (-120.0,) * 3}
    )
    assert str(exact) == "exact: BJ, OE" and exact.winners == ("oe", "bj")
    assert str(ranking.best_cell(wide, {})) == "—"
    flagged = ranking.best_cell(
        wide.assign(oe=-120.0, bj=-120.0), {"oe": (-120.0,) * 3, "bj": (-120.0,) * 3}, {"oe": "I R"}
    )
    assert str(flagged) == "exact: BJ, OE (I R)"  # every exact member keeps its flags


def test_a_lower_median_that_the_pairs_reject_is_not_the_best():
    """c's median is the lower one, yet a is below c in 11 of 12 pairs: a is the best."""
    wide = pd.DataFrame({"a": [-30.0] * 12, "c": [-40.0] + [-29.0] * 11})
    medians = {"a": -30.0, "c": -32.0}  # as pooled draws can give: the pairs say otherwise
    assert ranking.separated(wide, "a", "c")
    best, tied = tied_with_best(wide, medians)
    assert best == "a" and tied == []


def test_too_few_pairs_are_said_to_be_too_few_not_tied():
    wide = pd.DataFrame({"oe": [-31.0, -31.2], "arx": [-20.0, -21.0], "identity": [-9.0, -9.1]})
    medians = {m: (float(wide[m].median()),) * 3 for m in ("oe", "arx")}
    cell = ranking.best_cell(wide, medians, baseline="identity", baseline_median=-9.05)
    assert not cell.tested
    assert str(cell) == "untested, lowest median: OE -31.1 (too few pairs to test: 2)"
    above = ranking.best_cell(wide[["arx"]], {"arx": medians["arx"]}, baseline_median=-25.0)
    assert str(above).endswith("(too few pairs to test: 2) (its median above ŷ = u's)")


def test_a_best_the_identity_beats_is_worse_than_it():
    wide = pd.DataFrame({"lstm": [-8.0] * 8, "identity": [-9.0] * 8})
    cell = ranking.best_cell(wide, {"lstm": (-8.0,) * 3}, baseline="identity")
    assert cell.baseline == "worse" and str(cell) == "LSTM -8.0 (worse than ŷ = u)"


def test_an_interval_counts_the_observations_off_scale():
    assert cond.interval_text(-28.0, -27.1, 3, 40) == "[-28.0, -27.1], 3 of 40 off scale"
    assert cond.interval_text(np.inf, np.inf, 40, 40) == "(40 of 40)"  # beside "off scale"
    assert cond.interval_text(np.inf, np.inf, 20, 40) == "(20 of 40)"  # half: no median
    assert cond.interval_text(-31.0, -30.0, np.nan, np.nan) == "[-31.0, -30.0]"
    rows = [
        {"plant": "p", "protocol": "q", "snr_db": 30.0, "estimator": "iv", "test": "t",
         "target": "clean", "split": "test", "mode": "simulation", "metric": "rmse_db",
         "seed": s, "wave": "w", "table": "acc1", "value": v}
        for s, v in enumerate([-30.0, 1933.1, -29.0, 25.0, -31.0])
    ]  # fmt: skip
    med = cond.medians(pd.DataFrame(rows)).iloc[0]
    assert (med["n"], med["off"]) == (5, 2) and med["value"] == -30.0  # the in-scale three


def test_the_power_of_the_test_over_draws_agrees_with_statsmodels():
    from statsmodels.stats.power import TTestPower

    for n in (2, 3, 4, 6, 10):
        theirs = TTestPower().solve_power(nobs=n, alpha=ALPHA, power=0.8, alternative="two-sided")
        assert detectable_difference(n) == pytest.approx(theirs, rel=1e-4)
    assert detectable_difference(1) == np.inf


def _draws(values: list[float]) -> pd.Series:
    return pd.Series(values, index=range(len(values)), dtype=float)


def test_the_test_over_draws_is_a_paired_t_test_of_the_draws():
    from scipy.stats import ttest_rel

    a, b = [-30.0, -28.0, -31.0, -29.5], [-25.0, -26.0, -24.5, -22.0]
    result = compare_over_draws(_draws(a), _draws(b))
    assert result.verdict == "better" and result.n == 4
    assert result.p == pytest.approx(ttest_rel(a, b).pvalue, rel=1e-12)
    assert result.mean_db == pytest.approx(np.mean(np.subtract(a, b)))
    assert compare_over_draws(_draws(b), _draws(a)).verdict == "worse"
    # differences of both signs: no evidence either way
    assert (
        compare_over_draws(_draws([-30.0, -25.0, -31.0]), _draws([-28.0, -28.0, -28.0])).verdict
        == "tied"
    )


def test_one_fit_pairs_with_every_draw_and_two_single_fits_are_not_tested():
    one = _draws([-30.0])
    assert compare_over_draws(one, _draws([-20.0, -21.0, -19.0])).verdict == "better"
    assert compare_over_draws(one, _draws([-20.0])).verdict == "not tested"


def test_exact_and_off_scale_draws_are_not_numbers_to_test():
    exact = _draws([cond.EXACT_DB] * 3)
    assert compare_over_draws(exact, _draws([-20.0, -21.0, -19.0])).verdict == "a exact"
    assert compare_over_draws(_draws([-20.0, -21.0, -19.0]), exact).verdict == "b exact"
    assert compare_over_draws(exact, exact).verdict == "exact"
    off = _draws([-20.0, np.inf, -19.0])
    assert compare_over_draws(_draws([-30.0, -30.0, -30.0]), off).verdict == "off scale"
    # exact in some draws only: round-off never enters a t-test as a number
    partly = _draws([cond.EXACT_DB, cond.EXACT_DB, -35.0])
    assert compare_over_draws(partly, _draws([-30.0, -31.0, -29.0])).verdict == "not tested"


def test_a_draw_is_the_median_over_its_waves_and_outputs():
    obs = pd.DataFrame({
        "estimator": ["m"] * 6, "seed": [0, 0, 0, 1, 1, 1],
        "value": [-30.0, -20.0, -25.0, -10.0, np.inf, np.inf],
    })  # fmt: skip
    per = per_draw(obs, "m")
    assert per[0] == -25.0 and per[1] == np.inf  # off scale in it: the draw is off scale
    one = obs.assign(value=[-30.0, -20.0, -25.0, -10.0, -12.0, np.inf])
    assert per_draw(one, "m")[1] == np.inf  # one observation of three is enough


def test_draws_that_repeat_one_fit_are_not_tested():
    """A random-start model whose draws repeat one fit bit for bit (a network it did not keep)
    against a deterministic one: nothing varies, no test."""
    same = _draws([-31.87, -31.87, -31.87])
    assert compare_over_draws(same, _draws([-33.06])).verdict == "not tested"
