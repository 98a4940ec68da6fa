"""The report's uncertainty: medians with off scale as worst, intervals over draws or waves, and
the test over the draws behind "better"."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from statsmodels.stats.descriptivestats import sign_test as statsmodels_sign_test

from sysid.report import conditions as cond
from sysid.report import ranking
from sysid.report.uncertainty import (
    ALPHA,
    MIN_DRAWS,
    RESOLUTION_DB,
    beats,
    best_over_draws,
    compare_over_draws,
    decidable,
    draw_scores,
    median_interval,
    per_draw,
    score_median,
    sign_test,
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


def test_an_off_scale_observation_counts_as_the_worst_in_a_median():
    values = [-30.0, -31.0, np.inf, -29.0, np.inf]
    median, low, high = median_interval(values)
    assert median == -29.0  # the third of five, the two off-scale ones above every other
    assert -31.0 <= low <= median <= high == np.inf  # a resample may be half off scale
    assert score_median(values) == median
    assert score_median([-30.0, np.inf]) == np.inf  # half off scale: no median, off scale
    assert median_interval([np.inf, np.inf, -3.0]) == (np.inf, np.inf, np.inf)
    assert score_median([np.nan, -4.0, np.nan]) == -4.0 and np.isnan(score_median([]))
    quick = cond.medians(_results([-30.0, -31.0, 50.0, -29.0, 1e9]), intervals=False)
    assert quick[["value", "n", "off"]].iloc[0].tolist() == [-29.0, 5, 2]  # 50 dB, 1e9: off


def test_a_clustered_interval_resamples_whole_draws():
    """Six draws apart from each other, twenty close scores in each: resampling the scores one
    by one takes them for 120 independent fits; resampling the draws does not."""
    rng = np.random.default_rng(1)
    offsets = rng.normal(0.0, 3.0, 6)
    values = np.concatenate([rng.normal(-30.0 + o, 0.3, 20) for o in offsets])
    draws = np.repeat(np.arange(6), 20)
    _, low, high = median_interval(values, draws)
    _, low_scores, high_scores = median_interval(values)
    assert high - low > 2 * (high_scores - low_scores)
    one = median_interval(values[:20], draws[:20])  # one cluster: a point
    assert one[1] == one[2] == one[0]


def _results(values: list[float], noise: float | None = 30.0) -> pd.DataFrame:
    """Tidy results of one model on one test: one simulation score per draw."""
    return pd.DataFrame(
        {
            "plant": "p", "protocol": "q", "snr_db": noise, "estimator": "m", "test": "t",
            "target": "clean", "seed": range(len(values)), "wave": "w", "table": "y1",
            "split": "test", "mode": "simulation", "metric": "rmse_db", "value": values,
            "note": "",
        }
    )  # fmt: skip


def _obs(draws: dict[str, list[float]]) -> pd.DataFrame:
    """A condition's observations: one score per draw (seed) and model."""
    return pd.DataFrame(
        [{"estimator": m, "seed": k, "value": v} for m, vs in draws.items()
         for k, v in enumerate(vs) if not np.isnan(v)]
    )  # fmt: skip


def _candidates(obs: pd.DataFrame, diverged: dict[str, int] | None = None) -> dict:
    out = {}
    for m, g in obs.groupby("estimator", sort=False):
        v = g["value"].to_numpy()
        off = int(np.isinf(v).sum())
        out[str(m)] = ranking.Candidate(
            score_median(v), np.nan, np.nan, len(v), off, (diverged or {}).get(str(m), 0)
        )
    return out


def test_a_model_off_scale_in_some_draws_is_ranked_with_those_draws_as_worst():
    obs = _obs({"a": [-60.0, -61.0, np.inf, -59.0, np.inf, np.inf], "b": [-30.0] * 6})
    cell = ranking.best_cell(obs, _candidates(obs))
    assert cell.best == "b" and cell.tested  # a's median is off scale: half its draws are
    assert cell.text() == (
        "B -30.0; every other model off scale (of their 3 off-scale scores, 3 off the relation)"
    )  # a's median is off scale: never named tied
    obs = _obs({"a": [-60.0, -61.0, np.inf, -59.0, -58.0, -57.0], "b": [-30.0] * 6})
    cell = ranking.best_cell(obs, _candidates(obs))
    assert cell.best == "a" and cell.tied == ("b",)  # 5 of 6 lower: p = 0.22, not separated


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


def test_the_unit_of_the_test_is_the_draw_not_the_wave():
    """Forty waves of two draws that all agree are two independent fits: no test."""
    rows = [
        {"estimator": m, "seed": k, "wave": w, "value": v + 0.01 * w}
        for m, v in (("a", -31.0), ("b", -30.0))
        for k in range(2)
        for w in range(40)
    ]
    obs = pd.DataFrame(rows)
    assert draw_scores(obs).shape == (2, 2)
    cell = ranking.best_cell(obs, _candidates(obs))
    assert not cell.tested and cell.draws == 2 and cell.near == ("b",)  # within 1 dB
    assert cell.tied == ()  # never "tied" without a test
    assert (
        str(cell)
        == "A -30.8; within 1 dB or lower by value: B (not tested against the others: fewer "
        "than 6 informative draws)"
    )


def test_a_consistent_difference_over_the_draws_separates_and_a_mixed_one_ties():
    draws = pd.DataFrame({
        "a": [-31.0, -32.0, -30.5, -31.5, -30.0, -32.5, -31.2, -30.8],
        "b": [-30.0, -31.0, -29.5, -30.5, -29.0, -31.5, -30.2, -29.8],  # a is 1 dB lower
        "c": [-35.0, -25.0, -34.0, -26.0, -33.0, -27.0, -36.0, -24.0],  # lower median, mixed
    })  # fmt: skip
    medians = {m: float(draws[m].median()) for m in draws}
    found = best_over_draws(draws, medians)
    assert found.best == "a" and found.tied == ("c",) and found.tested and found.draws == 8
    assert beats(draws, "a", "b") and not beats(draws, "b", "a") and not beats(draws, "a", "c")
    five = draws.iloc[:5]  # five draws that all agree cannot reach 5 % (p = 1/16)
    assert sign_test(five["b"], five["a"])[2] > ALPHA and not beats(five, "a", "b")
    six = draws.iloc[:6]  # six can (p = 1/32)
    assert beats(six, "a", "b") and MIN_DRAWS == 6


def test_the_best_cell_names_the_models_it_cannot_separate():
    obs = _obs({"oe": [-31.0] * 8, "bj": [-30.0, -32.0] * 4, "arx": [-20.0] * 8,
                "identity": [-9.0] * 8})  # fmt: skip
    cands = {m: c for m, c in _candidates(obs).items() if m != "identity"}
    cell = ranking.best_cell(obs, cands, {"oe": "C"}, baseline="identity", baseline_median=-9.0)
    assert cell.best == "oe" and cell.tied == ("bj",) and cell.baseline == "better"
    assert str(cell) == "OE (C) -31.0, tied: BJ"
    assert cell.text(" dB") == "OE (C) -31.0 dB, tied: BJ"
    exact = _obs({"oe": [-120.0] * 8, "bj": [-120.0] * 8})
    cell = ranking.best_cell(exact, _candidates(exact))
    assert str(cell) == "exact: BJ, OE" and cell.winners == ("oe", "bj")
    assert str(ranking.best_cell(exact.iloc[:0], {})) == "—"
    flagged = ranking.best_cell(exact, _candidates(exact), {"oe": "I R"})
    assert str(flagged) == "exact: BJ, OE (I R)"  # every exact member keeps its flags


def test_a_lower_median_that_the_draws_reject_is_not_the_best():
    """c's median is the lower one, yet a is below c in 11 of 12 draws: a is the best."""
    draws = pd.DataFrame({"a": [-30.0] * 12, "c": [-40.0] + [-29.0] * 11})
    found = best_over_draws(draws, {"a": -30.0, "c": -32.0})
    assert beats(draws, "a", "c") and found.best == "a" and found.tied == ()


def test_without_a_test_the_cell_says_not_tested_and_compares_by_value():
    obs = _obs({"oe": [-31.0], "arx": [-20.0], "identity": [-9.0]})
    cands = {m: c for m, c in _candidates(obs).items() if m != "identity"}
    cell = ranking.best_cell(obs, cands, baseline="identity", baseline_median=-9.0)
    assert not cell.tested and cell.baseline is None
    assert str(cell) == "OE -31.0 (not tested against the others: fewer than 6 informative draws)"
    above = ranking.best_cell(
        obs, {"arx": cands["arx"]}, baseline="identity", baseline_median=-25.0
    )
    assert str(above) == "ARX -20.0 (its median above ŷ = u's, by value)"  # no other model
    for text in (str(cell), str(above)):
        assert "tied" not in text and "no better" not in text


def test_an_exact_model_is_never_no_better_than_one_that_is_not():
    obs = _obs({"arx": [-120.0] * 6, "identity": [-119.0, -119.0, -119.0, -9, -9, -9]})
    cell = ranking.best_cell(
        obs, {"arx": _candidates(obs)["arx"]}, baseline="identity", baseline_median=-64.0
    )
    assert cell.baseline == "better" and "no better" not in str(cell)  # 3-3: yet exact wins


def test_a_best_the_identity_beats_is_worse_than_it():
    obs = _obs({"lstm": [-8.0] * 8, "identity": [-9.0] * 8})
    cell = ranking.best_cell(obs, {"lstm": _candidates(obs)["lstm"]}, baseline="identity")
    assert cell.baseline == "worse" and str(cell) == "LSTM -8.0 (worse than ŷ = u)"


def test_models_with_too_few_draws_are_compared_by_value_beside_a_tested_best():
    obs = _obs({"oe": [-31.0] * 6, "arx": [-20.0] * 6, "lstm": [-30.5, -31.0] + [np.nan] * 4})
    cell = ranking.best_cell(obs, _candidates(obs))
    assert cell.best == "oe" and not cell.tested and cell.untested == ("lstm",)
    assert cell.near == ("lstm",) and cell.tied == ()
    assert str(cell) == (
        "OE -31.0; not tested (fewer than 6 informative draws): LSTM, of them within 1 dB or "
        "lower by value: LSTM"
    )
    # a lower median no test can reach is the best: nothing can beat it
    lower = _obs({"oe": [-31.0] * 6, "arx": [-20.0] * 6, "lstm": [-33.0, -34.0] + [np.nan] * 4})
    assert ranking.best_cell(lower, _candidates(lower)).best == "lstm"


def test_draws_equal_within_the_precision_are_no_evidence_for_a_tie():
    """Five informative draws and one equal: the test cannot reach 5 %, so no "tied"."""
    draws = pd.DataFrame({"a": [-31.0, -32.0, -30.5, -31.5, -30.0, -29.0],
                          "b": [-30.0, -31.0, -29.5, -30.5, -29.0, -29.0]})  # fmt: skip
    assert not decidable(draws, "a", "b") and not beats(draws, "a", "b")
    found = best_over_draws(draws, {"a": -30.75, "b": -29.75})
    assert found.tied == () and found.untested == ("b",) and found.near == ("b",)
    same = pd.DataFrame({"a": [-120.0] * 6, "b": [-120.0] * 6})  # equal in every draw
    assert decidable(same, "a", "b") and best_over_draws(same, {"a": -120.0, "b": -120.0}).tied


def test_an_off_scale_cell_names_its_causes():
    obs = _obs({"a": [np.inf] * 6, "b": [np.inf] * 6, "c": [-25.0] * 6})
    cell = ranking.best_cell(obs, _candidates(obs, diverged={"a": 6}))
    assert str(cell) == (
        "C -25.0; every other model off scale (of their 12 off-scale scores, 6 diverged, 6 off "
        "the relation)"
    )
    none = ranking.best_cell(obs, _candidates(obs[obs["estimator"] != "c"], {"a": 6}))
    assert none.best is None
    assert str(none) == (
        "every model off scale (of their 12 off-scale scores, 6 diverged, 6 off the relation)"
    )


def test_an_interval_counts_the_observations_off_scale_by_cause():
    assert cond.interval_text(-28.0, -27.1, 3, 40, 1) == (
        "[-28.0, -27.1], 3 of 40 off scale (1 diverged, 2 off the relation)"
    )
    assert cond.interval_text(np.inf, np.inf, 40, 40, 40) == "(40 of 40: 40 diverged)"
    assert cond.interval_text(np.inf, np.inf, 20, 40) == "(20 of 40: 20 off the relation)"
    assert cond.interval_text(-31.0, -30.0, np.nan, np.nan) == "[-31.0, -30.0]"
    rows = _results([-30.0, 1933.1, -29.0, 25.0, -31.0])
    rows["note"] = ["", "simulation diverged (|ŷ| above 1e+06 |y|): unstable", "", "", ""]
    med = cond.medians(rows).iloc[0]
    assert (med["n"], med["off"], med["diverged"]) == (5, 2, 1) and med["value"] == -29.0


def test_a_single_fit_interval_resamples_waves_several_draws_resample_draws():
    assert cond.resampled_unit(1) == "wave" and cond.resampled_unit(6) == "seed"
    rows = pd.concat([_results([-30.0, -31.0], None).assign(wave=w, seed=0, table=t)
                      for w in ("w1", "w2") for t in ("y1", "y2")])  # fmt: skip
    rows["value"] = [-30.0, -30.1, -30.2, -30.3, -20.0, -20.1, -20.2, -20.3]  # w1, then w2
    med = cond.medians(rows).iloc[0]
    assert med["low"] < -29.0 and med["high"] > -21.0  # resampled waves, not scores


def _draws(values: list[float]) -> pd.Series:
    return pd.Series(values, index=range(len(values)), dtype=float)


def test_the_test_over_draws_is_the_sign_test_of_the_draws():
    a = [-30.0, -28.0, -31.0, -29.5, -30.2, -29.9]
    b = [-25.0, -26.0, -24.5, -22.0, -25.5, -26.1]
    result = compare_over_draws(_draws(a), _draws(b))
    assert result.verdict == "better" and result.n == 6
    assert result.p == pytest.approx(statsmodels_sign_test(np.subtract(a, b), 0.0)[1])
    assert result.median_db == pytest.approx(np.median(np.subtract(a, b)))
    assert compare_over_draws(_draws(b), _draws(a)).verdict == "worse"
    # differences of both signs over six draws: no evidence either way
    mixed = compare_over_draws(_draws(a), _draws([-28.0, -30.0, -28.0, -30.0, -28.0, -30.0]))
    assert mixed.verdict == "tied"
    # two draws (the seed-budget LSTM's): however consistent, no sign test reaches 5 %
    two = compare_over_draws(_draws(a[:2]), _draws(b[:2]))
    assert two.verdict == "not tested" and two.differences == (-5.0, -2.0)


def test_one_fit_pairs_with_every_draw_and_two_single_fits_are_not_tested():
    one = _draws([-30.0])
    assert compare_over_draws(one, _draws([-20.0, -21.0, -19.0] * 2)).verdict == "better"
    assert compare_over_draws(one, _draws([-20.0])).verdict == "not tested"


def test_exact_and_off_scale_draws_are_not_numbers_to_test():
    exact = _draws([cond.EXACT_DB] * 3)
    assert compare_over_draws(exact, _draws([-20.0, -21.0, -19.0])).verdict == "a exact"
    assert compare_over_draws(_draws([-20.0, -21.0, -19.0]), exact).verdict == "b exact"
    assert compare_over_draws(exact, _draws([-20.0, -21.0, -19.0])).differences == ()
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
    assert per[0] == -25.0 and per[1] == np.inf  # two of three off scale: the draw is
    one = obs.assign(value=[-30.0, -20.0, -25.0, -10.0, -12.0, np.inf])
    assert per_draw(one, "m")[1] == -10.0  # one of three: counted as the worst
    assert draw_scores(one).loc[1, "m"] == -10.0


def test_draws_that_repeat_one_fit_are_not_tested():
    """A random-start model whose draws repeat one fit bit for bit (a network it did not keep)
    against a deterministic one: nothing varies, no test."""
    same = _draws([-31.87, -31.87, -31.87])
    assert compare_over_draws(same, _draws([-33.06])).verdict == "not tested"
