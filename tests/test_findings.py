"""Every sentence of "What the numbers show" comes from a rule: alter the numbers, it changes."""

from __future__ import annotations

import itertools

import numpy as np
import pandas as pd
import pytest

from sysid.report import conditions as cond
from sysid.report import effort, findings, networks, ranking

TESTS = ["seed", "components", "designed"]
#: How a cell says that no comparison of its best could be tested.
NOT_TESTED = "(not tested against the others: fewer than 6 informative draws)"
EST = ["arx", "oe", "lstm"]


#: Eight observations per value and draw (four waves, two tables), all at it: two models'
#: paired differences all have one sign (the intervals and the test are test_uncertainty's).
SPREAD = (0.0,) * 8
#: The draws of a noisy condition (enough for the sign test over draws); a noise-free one has
#: one deterministic fit, on the first seed.
DRAWS = range(6)


def _results(values: dict[tuple[str, str, str, str, str, str], float]) -> pd.DataFrame:
    """Tidy test results: eight observations (four waves, two tables) per value and draw."""
    rows = [
        {"plant": p, "protocol": pr, "snr_db": np.nan if n == "none" else float(n.split()[0]),
         "estimator": e, "test": t, "target": g, "split": "test", "mode": "simulation",
         "metric": "rmse_db", "seed": seed, "wave": "abcd"[k // 2], "table": f"acc{k % 2 + 1}",
         "value": v + d, "note": ""}
        for (p, pr, n, e, t, g), v in values.items()
        for seed in (DRAWS if n != "none" else (0,))
        for k, d in enumerate(SPREAD)
    ]  # fmt: skip
    return pd.DataFrame(rows)


def _values(**change: float) -> dict[tuple[str, str, str, str, str, str], float]:
    """A small study: the seed protocol fails off its relation, the designed one holds."""
    values = {}
    base = {"arx": -80.0, "oe": -30.0, "lstm": -20.0, "identity": -9.0}
    for protocol, noise, est, test, target in itertools.product(
        ["seed", "identification"], ["none", "30 dB"], [*base], TESTS, ["clean", "measured"]
    ):
        v = base[est]
        if protocol == "seed" and test != "seed" and est != "identity":
            v = 20.0 if est != "lstm" else -10.0  # off the relation
        if noise == "30 dB" and est != "identity":
            v = max(v, {"arx": -20.0, "oe": -28.0, "lstm": -19.0}[est])
        if noise == "30 dB" and target == "measured":
            v = max(v, -30.0)
        values[("ideal", protocol, noise, est, test, target)] = v
    for key, v in change.items():
        protocol, est, test = key.split("__")
        for noise, target in itertools.product(["none", "30 dB"], ["clean", "measured"]):
            values[("ideal", protocol, noise, est, test, target)] = v
    return values


def _observed(**change: float) -> pd.DataFrame:
    """The small study's observations (:func:`sysid.report.conditions.observations`)."""
    return cond.observations(_results(_values(**change)))


def _study(**change: float) -> pd.DataFrame:
    """The small study's medians with their intervals (:func:`sysid.report.conditions.medians`)."""
    return cond.medians(_results(_values(**change)))


def _best(**change: float) -> pd.DataFrame:
    """The small study's best table, the identity as the baseline."""
    results = _results(_values(**change))
    return ranking.best_table(
        cond.medians(results), cond.observations(results), EST, TESTS, baseline="identity"
    )


def test_relation_loss_sentence_follows_the_losses():
    rel = cond.relation_table(_study(), EST, TESTS)
    text = findings.relation_loss(rel, EST)
    assert any("seed protocol:** every model loses more than 6 dB" in s for s in text)
    assert any("identification protocol:** no model loses more than 6 dB" in s for s in text)
    # a designed training input has no relation to the waves: its spread is reported instead
    home = {"seed": "seed", "identification": None}
    rel = cond.relation_table(_study(identification__oe__designed=-10.0), EST, TESTS, home=home)
    ident = next(s for s in findings.relation_loss(rel, EST) if "identification" in s)
    assert "(a designed input, no relation to the waves)" in ident
    assert (
        "by 0.0 to 20.0 dB (median 10.0; errors below -60 dB count as -60; 1 of 3 models at "
        in (ident)
    )  # ARX at -80 dB on every test: no spread to measure, left out
    # the LSTM now holds off the relation under the seed protocol: the sentence names the others
    rel = cond.relation_table(
        _study(seed__lstm__components=-20.0, seed__lstm__designed=-20.0), EST, TESTS
    )
    seed = next(s for s in findings.relation_loss(rel, EST) if "seed protocol" in s)
    assert seed.startswith("**ideal plant, seed protocol:** 2 of 3 models lose")
    assert "ARX 80.0 dB" in seed and "LSTM" not in seed  # from -80 dB, clipped at -60


def test_a_model_off_scale_off_its_relation_loses_and_is_named():
    """An off-scale score (+inf) is a loss beyond any bound: never dropped from the count."""
    rel = cond.relation_table(_study(seed__oe__components=np.inf), EST, TESTS)
    seed = next(s for s in findings.relation_loss(rel, EST) if "seed protocol" in s)
    assert "every model loses more than 6 dB" in seed
    assert "from 10.0 to 80.0 dB; 1 off scale there: OE" in seed
    rel = cond.relation_table(
        _study(seed__lstm__components=-20.0, seed__lstm__designed=-20.0, seed__oe__designed=np.inf),
        EST,
        TESTS,
    )
    seed = next(s for s in findings.relation_loss(rel, EST) if "seed protocol" in s)
    assert "2 of 3 models lose" in seed and "OE off scale" in seed
    everyone = _with_components(**{f"seed__{e}__{t}": np.inf for e in EST for t in TESTS[1:]})
    rel = cond.relation_table(everyone, EST, TESTS, home={"seed": "seed", "components": "seed"})
    protocols = {"seed": ("elcentro", True), "components": ("elcentro", False)}
    cause = findings.relation_cause(rel, EST, protocols)
    assert cause and (
        "3 of 3 models go off scale (above +20 dB) off their training relation (of 48 off-scale "
        "scores, 0 diverged and 48 off the relation)" in cause[0]
    )
    assert cause[0].endswith(
        "without noise each model is one fit: a description by value, not a test."
    )
    assert "inf" not in cause[0]


def _with_components(**change: float) -> pd.DataFrame:
    """The study plus a protocol on the seed's wave with independent references."""
    med = _study(**change)
    comp = med[med["protocol"] == "identification"].assign(protocol="components")
    return pd.concat([med, comp], ignore_index=True)


def test_the_cause_is_stated_only_when_the_study_holds_the_experiment():
    rel = cond.relation_table(_with_components(), EST, TESTS)
    protocols = {
        "seed": ("elcentro", True), "components": ("elcentro", False),
        "identification": (None, False),
    }  # fmt: skip
    cause = findings.relation_cause(rel, EST, protocols)
    assert len(cause) == 1
    assert "the loss comes from the relation of the inputs, not from the wave" in cause[0]
    assert "(`seed`, flagged unidentifiable)" in cause[0] and "(`components`;" in cause[0]
    # a designed input differs in more than the relation: it is no such experiment
    assert findings.relation_cause(rel[rel["protocol"] != "components"], EST, protocols) == []
    # nor are two protocols on different waves
    other = {**protocols, "components": ("kobe", False)}
    assert findings.relation_cause(rel, EST, other) == []
    # nor when the seed protocol's inputs were not flagged as dependent
    assert findings.relation_cause(rel, EST, {**protocols, "seed": ("elcentro", False)}) == []
    # nor when the independent protocol loses as much
    worse = _with_components()
    worse.loc[(worse["protocol"] == "components") & (worse["test"] == "designed"), "value"] = 0.0
    rel = cond.relation_table(worse, EST, TESTS)
    assert findings.relation_cause(rel, EST, protocols) == []


def test_the_loss_is_measured_from_the_relation_trained_in():
    med = _with_components()
    rel = cond.relation_table(
        med, EST, TESTS, home={"seed": "seed", "components": "components", "identification": None}
    )
    arx = rel[rel["estimator"] == "arx"].set_index("protocol")["loss dB"]
    assert arx["seed"] == pytest.approx(80.0)  # 20 dB off the relation, -80 (at -60) on it
    assert np.isnan(arx["identification"])  # a designed input has no relation to lose
    spread = rel[rel["estimator"] == "arx"].set_index("protocol")["spread dB"]
    assert spread["identification"] == pytest.approx(0.0) and spread["seed"] == pytest.approx(80.0)
    med.loc[(med["protocol"] == "components") & (med["test"] == "components"), "value"] = -90.0
    rel = cond.relation_table(med, EST, TESTS, home={"components": "components"})
    assert rel[(rel["estimator"] == "arx") & (rel["protocol"] == "components")]["loss dB"].iloc[
        0
    ] == pytest.approx(0.0)  # -90 and -80 dB: two immaterial errors make no loss
    med.loc[(med["protocol"] == "components") & (med["test"] == "designed"), "value"] = -40.0
    rel = cond.relation_table(med, EST, TESTS, home={"components": "components"})
    assert rel[(rel["estimator"] == "arx") & (rel["protocol"] == "components")]["loss dB"].iloc[
        0
    ] == pytest.approx(20.0)  # from -90 (at -60) to -40 dB


def test_best_per_condition_names_the_best_model_and_where_another_wins():
    best = _best()
    assert best["identity on seed"].tolist() == ["-9.0"] * 4  # the baseline stays, for scale
    assert "IDENTITY" not in " ".join(map(str, best[TESTS].to_numpy().ravel()))  # no candidate
    text = findings.best_per_condition(best, TESTS)
    seed = next(s for s in text if "seed protocol" in s)
    assert "best on `seed`: ARX -80.0 dB" in seed and "`components`: LSTM -10.0 dB" in seed
    ident = next(s for s in text if "identification protocol" in s)
    assert ident.endswith("the same models are best on every other test condition.")
    best = _best(identification__oe__designed=-90.0)
    ident = next(s for s in findings.best_per_condition(best, TESTS) if "identification" in s)
    assert "`designed`: OE -90.0 dB" in ident


def test_noise_sentence_follows_the_sweep():
    flags = {("ideal", "seed", "30 dB", "oe"): "U", ("ideal", "seed", "none", "oe"): "IC"}
    noise = cond.noise_table(_study(), EST, "seed", flags)
    scores = [c for c in noise.columns[3:] if not c.endswith(cond.INTERVAL)]
    assert scores == ["none", "30 dB measured", "30 dB clean", "flags"]
    marks = noise.set_index(["protocol", "estimator"])["flags"]
    assert marks[("seed", "oe")] == "none: IC; 30 dB: U" and marks[("seed", "arx")] == ""
    crit = {"arx": "equation error", "oe": "output error", "lstm": "output error"}
    best = _best()
    text = findings.noise_degradation(noise, best, EST, crit, "seed")
    seed = next(s for s in text if "seed protocol" in s)
    assert "the best is OE -28.0 dB; the highest median LSTM (-19.0 dB)" in seed
    assert "output error -23.5 dB (-25.0), equation error -20.0 dB (-80.0)" in seed
    assert "medians per fit criterion (descriptive, not tested) at 30 dB" in seed
    # one criterion only: no per-criterion comparison
    assert "per fit criterion" not in findings.noise_degradation(noise, best, EST, {}, "seed")[0]
    # no noise sweep: no sentence
    quiet = noise[["plant", "protocol", "estimator", "none"]]
    assert findings.noise_degradation(quiet, best, EST, crit, "seed") == []


def _drawn(conditions: dict[str, dict[str, list[float]]]) -> pd.DataFrame:
    """Tidy clean simulation scores on test `seed`: per condition (a protocol of the ideal
    plant, noise-free) each model's score per draw (one value: a deterministic fit on seed 0),
    the same on its four waves and two tables."""
    rows = [
        {"plant": "ideal", "protocol": protocol, "snr_db": np.nan, "estimator": e,
         "test": "seed", "target": "clean", "split": "test", "mode": "simulation",
         "metric": "rmse_db", "seed": seed, "wave": w, "table": t, "value": v}
        for protocol, models in conditions.items()
        for e, draws in models.items()
        for seed, v in enumerate(draws)
        for w in "abcd"
        for t in ("acc1", "acc2")
    ]  # fmt: skip
    return pd.DataFrame(rows)


def test_classical_vs_nonlinear_tests_over_the_draws():
    """One sentence per network: better, exact, worse, tied and untested conditions counted, by
    the sign test over six draws; two draws are too few for it."""
    results = _drawn({
        "better": {"arx": [-30.0], "oe": [-25.0], "lstm": [-20.0, -21, -19.5, -20.5, -19, -21.5]},
        "exact": {"arx": [-200.0], "oe": [-25.0], "lstm": [-20.0, -21, -19.5, -20.5, -19, -21]},
        "worse": {"arx": [-30.0], "oe": [-25.0], "lstm": [-40.0, -41, -39.5, -40.5, -39, -41.5]},
        "tied": {"arx": [-30.0], "oe": [-25.0], "lstm": [-31.0, -29, -30.5, -29.5, -31.5, -28.5]},
        "two": {"arx": [-30.0], "oe": [-25.0], "lstm": [-20.0, -21.0]},
    })  # fmt: skip
    med, obs = cond.medians(results), cond.observations(results)
    budgets = {"lstm": "20,160 Adam steps"}
    text = networks.classical_vs_nonlinear(med, obs, ["arx", "oe"], ["lstm"], "seed", budgets)
    assert len(text) == 1
    assert text[0].startswith(
        "On `seed`, the best classical model beats the LSTM (20,160 Adam steps) by the test in 1 "
        "of 5 training conditions and loses in 1; in 1 the test does not separate them, 1 not "
        "tested (fewer than 6 draws that tell them apart), 1 with the classical model exact in "
        "every draw and the network not (lower by value, no test); median margin +4.8 dB by "
        "value where neither is exact"
    )  # margins: better +9.75, worse -10.25, tied 0.0, two draws +9.5 (by value)
    assert "the LSTM has 6 draws per condition: over 6 the test separates" in text[0]
    assert (
        "(independent fits, 20 in all), the classical model is lower in 11 and higher in 9"
        in (text[0])
    )
    # the margins are over the tested conditions: better +9.8, worse -10.2, tied -0.2
    # an off-scale draw of the network is counted apart, never tested
    off = _drawn({"c": {"arx": [-30.0], "lstm": [-20.0, 40.0, -20.0]}})
    text = networks.classical_vs_nonlinear(
        cond.medians(off), cond.observations(off), ["arx"], ["lstm"], "seed"
    )[0]
    assert "in 0 of 1 training conditions" in text and "1 with the LSTM off scale" in text


def test_nonlinearity_room_tells_estimation_error_from_the_nonlinearity():
    """The plant's own linearisation errs by the nonlinearity alone: an identified linear model
    far worse than it misses estimation error; one as good is at the nonlinearity's limit."""
    results = _drawn({"p": {"arx": [-33.0], "linearised plant": [-45.0], "lstm": [-20.0, -21.0]}})
    med = cond.medians(results)
    refs = ["linearised plant"]
    text = networks.nonlinearity_room({"ideal": -43.0}, med, ["arx"], refs, "seed")
    assert (
        len(text) == 1 and "errs by -45.0 dB, the best identified linear model by -33.0" in text[0]
    )
    assert "estimation error" in text[0] and "earns no place by its nonlinearity" in text[0]
    close = _drawn({"p": {"arx": [-43.0], "linearised plant": [-45.0]}})
    text = networks.nonlinearity_room({"ideal": -43.0}, cond.medians(close), ["arx"], refs, "seed")
    assert "as large as the identified models' error" in text[0]
    assert networks.nonlinearity_room({"ideal": -120.0}, med, ["arx"], refs, "seed") == []


def test_identity_baseline_says_correlation_flatters_only_when_it_does():
    med = _study()
    corr = med.assign(value=0.95)
    text = findings.identity_baseline(med, "identity", corr, "seed")
    assert text[0].startswith("The identity baseline ŷ = u on the ideal plant scores -9.0 dB")
    assert "correlation above 0.9" in text[0]
    assert (
        "correlation above 0.9"
        not in findings.identity_baseline(med, "identity", corr.assign(value=0.5), "seed")[0]
    )


def test_one_step_gap_is_computed():
    sim = _study()
    one = sim.assign(value=sim["value"] - 12.5)
    assert (
        "a median of 12.5 dB against the clean outputs"
        in findings.one_step_gap(sim, one, ["arx"], "seed")[0]
    )
    assert findings.one_step_gap(sim, one, [], "seed") == []


def test_one_step_gap_never_pools_the_clean_and_the_measured_targets():
    sim = _study()
    measured = sim["target"] == "measured"
    one = sim.assign(value=np.where(measured, sim["value"] - 4.0, sim["value"] - 15.0))
    text = findings.one_step_gap(sim, one, ["arx"], "seed")[0]
    assert (
        "15.0 dB against the clean outputs (" in text and "and 4.0 dB against the measured" in text
    )


def test_round_off_errors_are_exact_and_tie_whatever_their_value():
    """-197 and -205 dB are both round-off: one floor, tied, printed "exact" (on any machine)."""
    assert cond.bounded([-205.5, -136.1, -120.0, -31.6]).tolist() == [-120.0, -120.0, -120.0, -31.6]
    best = _best(seed__arx__seed=-205.5, seed__oe__seed=-197.0)
    assert {str(c) for c in best["seed"]} >= {f"exact: ARX, OE {NOT_TESTED}"}
    seed = next(s for s in findings.best_per_condition(best, TESTS) if "seed protocol" in s)
    assert f"best on `seed`: exact: ARX, OE {NOT_TESTED};" in seed
    assert cond.score_text(-120.0) == "exact" and cond.score_text(-119.9) == "-119.9"


def test_off_scale_scores_are_never_numbers_in_a_median_or_a_ranking():
    """A 1933 dB score is "off scale": counted, never in a median; its model named, not ranked."""
    rows = [
        {"plant": "ideal", "protocol": "seed", "snr_db": np.nan, "estimator": e, "test": "seed",
         "target": "clean", "split": "test", "mode": "simulation", "metric": "rmse_db",
         "seed": 0, "wave": w, "table": "acc1", "value": v}
        for e, values in {"iv": [1933.1, 25.0, -40.0], "arx": [-30.0, -31.0, -29.0]}.items()
        for w, v in zip("abc", values, strict=True)
    ]  # fmt: skip
    med = cond.medians(pd.DataFrame(rows)).set_index("estimator")["value"]
    assert med["iv"] == np.inf and med["arx"] == -30.0  # two of three off scale: no median
    assert cond.score_text(med["iv"]) == "off scale" and cond.score_text(20.0) == "20.0"
    noise = cond.noise_table(_study(seed__oe__seed=np.inf), EST, "seed")
    crit = {"arx": "equation error", "oe": "output error", "lstm": "output error"}
    best = _best(seed__oe__seed=np.inf)
    text = findings.noise_degradation(noise, best, EST, crit, "seed")
    seed = next(s for s in text if "seed protocol" in s)
    assert "the best is ARX -20.0 dB; 1 of the 2 others off scale (of their 48 off-scale" in seed
    assert "the highest median OE (off scale)" in seed
    # the output-error criterion: of its two members one (OE) is off scale, so half: no median
    assert "output error off scale (off scale)" in seed
    assert "-inf" not in seed and " inf" not in seed


def test_a_best_model_no_better_than_the_identity_says_so():
    """Tested over six draws at 30 dB; without noise (one fit) the cell compares by value."""
    best = _best(seed__lstm__components=-8.0)  # the identity scores -9.0 everywhere
    noisy = best[best["noise"] == "30 dB"]
    assert {str(c) for c in noisy["components"]} >= {"LSTM -8.0 (worse than ŷ = u)"}
    seed = next(
        s for s in findings.best_per_condition(best, TESTS, "30 dB") if "seed protocol" in s
    )
    assert "`components`: LSTM -8.0 dB (worse than ŷ = u)" in seed
    quiet = best[best["noise"] == "none"]
    assert {str(c) for c in quiet["components"]} >= {
        f"LSTM -8.0 (within 1 dB of ŷ = u's median, by value) {NOT_TESTED}"
    }
    # a difference within the printed precision is no better either; a clear win is unmarked
    tie = _best(seed__lstm__components=-9.05)
    assert {str(c) for c in tie[tie["noise"] == "30 dB"]["components"]} >= {
        "LSTM -9.1 (no better than ŷ = u)"
    }
    assert "no better" not in " ".join(str(c) for c in tie[tie["noise"] == "none"]["components"])
    win = _best(seed__lstm__components=-9.2)
    assert {str(c) for c in win[win["noise"] == "30 dB"]["components"]} >= {
        "LSTM -9.2 (within 1 dB of ŷ = u's median, by value)"
    }  # better by the test, and said to be close by value


def test_the_same_model_is_best_only_when_the_exact_ties_are_the_same():
    """An exact tie names its members: another tie set elsewhere is another winner."""
    change = dict(
        seed__arx__seed=-100.0, seed__arx__components=-300.0, seed__arx__designed=-300.0,
        seed__oe__seed=-300.0, seed__oe__components=-300.0,
    )  # fmt: skip
    best = ranking.best_table(_study(**change), _observed(**change), EST, TESTS)
    seed = next(s for s in findings.best_per_condition(best, TESTS) if "seed protocol" in s)
    assert seed.endswith(
        f"best on `seed`: exact: OE {NOT_TESTED}; elsewhere `components`: exact: ARX, OE "
        f"{NOT_TESTED}, `designed`: exact: ARX {NOT_TESTED}."
    )
    same = _best(seed__oe__seed=-300.0, seed__oe__components=-300.0, seed__oe__designed=-300.0)
    seed = next(s for s in findings.best_per_condition(same, TESTS) if "seed protocol" in s)
    assert seed.endswith(
        f"exact: OE {NOT_TESTED}, and the same models are best on every other test condition."
    )


def test_frequency_sentence_follows_the_path_errors():
    def table(g12: float) -> pd.DataFrame:
        err = np.array([[-40.0, g12], [g12, -40.0]])
        entries = [("ideal", "seed", "none", e, err + i, "") for i, e in enumerate(["arx", "oe"])]
        return cond.frequency_error_table(entries, ["acc1", "acc2"], ["ref1", "ref2"])

    bad = findings.frequency_paths(table(15.0), ["arx", "oe"])
    assert "no model has all 4 paths within -10 dB" in bad[0] and "15.0 dB" in bad[0]
    far = findings.frequency_paths(table(35.0), ["arx", "oe"])  # ten times the path and more
    assert "every model's cross-path error is off scale (above +20 dB" in far[0]
    exact = findings.frequency_paths(table(-300.0), ["arx", "oe"])
    assert "best cross-path error exact." in exact[0]
    good = findings.frequency_paths(table(-30.0), ["arx", "oe"])
    assert "2 of 2 models have all 4 paths within -10 dB" in good[0]
    assert "best cross-path error -30.0 dB" in good[0]


def test_frequency_table_gives_the_median_over_draws_its_interval_and_the_draws_flags():
    draws = [-30.0, -31.0, -29.0, -32.0, -28.0]
    entries = [
        ("ideal", "seed", "30 dB", "oe", np.array([[v]]), "U" if k < 2 else "")
        for k, v in enumerate(draws)
    ] + [("ideal", "seed", "none", "oe", np.array([[-50.0]]), "")]
    table = cond.frequency_error_table(entries, ["y"], ["u"])
    noisy, quiet = table.iloc[0], table.iloc[1]
    assert noisy["G11 (y←u)"] == -30.0  # the median of the five draws
    low, high = (float(x) for x in noisy["G11 (y←u) interval"].strip("[]").split(","))
    assert min(draws) <= low < -30.0 < high <= max(draws)
    assert noisy["flags"] == "U 2/5"
    assert quiet["G11 (y←u) interval"] == ""  # one run: no interval
    # a draw whose response is not finite leaves no number for the condition
    entries[0] = ("ideal", "seed", "30 dB", "oe", np.array([[np.nan]]), "")
    assert np.isnan(cond.frequency_error_table(entries, ["y"], ["u"]).iloc[0]["G11 (y←u)"])


def test_frequency_sentence_of_a_plant_with_one_path():
    def table(err: float) -> pd.DataFrame:
        entries = [("single", "wave", "none", "arx", np.array([[err]]), "")]
        return cond.frequency_error_table(entries, ["y"], ["u"])

    good = findings.frequency_paths(table(-42.0), ["arx"])
    assert good == [
        "**single plant, wave protocol:** 1 of 1 models have the path within -10 dB of the "
        "plant's (ARX); best error -42.0 dB."
    ]
    bad = findings.frequency_paths(table(3.0), ["arx"])
    assert (
        "no model has the path within -10 dB" in bad[0]
        and "lowest error of any model is 3.0" in bad[0]
    )


def test_frequency_error_is_zero_db_for_a_model_without_the_path():
    f = np.logspace(-1, 1.5, 50)
    true = np.ones((50, 2, 2), complex) * np.array([[1.0, 0.01], [0.01, 1.0]])
    model = true.copy()
    model[:, 0, 1] = 0.0  # knows nothing of G12
    model[:, 1, 0] *= 1.1  # G21 10 % off
    err = cond.frequency_error(f, model, true, (0.1, 15.0))
    assert err[0, 0] == -np.inf and err[0, 1] == pytest.approx(0.0)
    assert err[1, 0] == pytest.approx(-20.0)
    # a path the plant does not have is measured against its output's largest path
    true[:, 0, 1] = 0.0
    assert cond.frequency_error(f, true + 0.1, true, (0.1, 15.0))[0, 1] == pytest.approx(-20.0)


def _run(est: str, type_: str, params: dict, orders: dict | None):
    """A stand-in for a stored run: the spec's model and the orders it chose."""
    from types import SimpleNamespace

    from sysid.study.config import EstimatorSpec

    spec = SimpleNamespace(model=EstimatorSpec(name=est, type=type_, params=params))
    return {"estimator": est, "is_reference": False, "orders": orders,
            "run": SimpleNamespace(spec=spec), "plant": "ideal", "protocol": "seed",
            "snr_db": np.nan, "tags": SimpleNamespace(stochastic=est == "lstm")}  # fmt: skip


def test_the_budget_table_states_each_grid_and_flags_a_choice_at_its_top():
    grid = {"estimator": "oe", "orders": [2, 4, 6], "order_params": ["nb", "nf"]}
    runs = pd.DataFrame(
        [
            _run("oe", "order-search", grid, {"nb": 6, "nf": 6}),
            _run("oe", "order-search", grid, {"nb": 4, "nf": 4}),
            _run("arx", "arx", {"na": "auto", "nb": "auto", "max_order": 12}, {"na": 11, "nb": 11}),
            _run("lstm", "lstm", {"epochs": 60}, None),
        ]
    )
    runs.loc[1, "protocol"] = "identification"
    its = {"oe": effort.Iterations((12, 3, 40), 100)}
    budget = effort.budget_table(runs, ["oe", "arx", "lstm"], {"lstm": [420, 420]}, its).set_index(
        "estimator"
    )
    assert budget.loc["oe", "iterations per fit"] == "12 (3-40) of at most 100"
    assert budget.loc["arx", "iterations per fit"] == "—"
    assert budget.loc["oe", "orders searched"] == "nb, nf in {2, 4, 6}"
    assert budget.loc["oe", "orders chosen"] == "4-6" and budget.loc["oe", "at the top"] == "1 of 2"
    assert budget.loc["arx", "orders searched"] == "na, nb in 1..12"
    assert budget.loc["arx", "at the top"] == "0 of 1"
    assert budget.loc["lstm", "orders searched"] == "none (as configured)"
    assert budget.loc["lstm", "optimizer steps per fit"] == "420 (420-420)"
    assert budget.loc["oe", "random starts"] == "none (deterministic)"
    assert budget.loc["lstm", "random starts"] == "one per fit (its seed's)"
    orders = effort.orders_table(runs, ["oe", "arx"])
    assert orders["oe"].tolist() == ["nb=6 nf=6 (top)", "nb=4 nf=4"]
    assert orders["arx"].tolist() == ["na=11 nb=11", "—"]


def test_the_orders_of_a_condition_repeated_over_draws_are_counted():
    grid = {"estimator": "oe", "orders": [2, 4, 6], "order_params": ["nb", "nf"]}
    chosen = [{"nb": 4, "nf": 4}, {"nb": 6, "nf": 6}, {"nb": 6, "nf": 6}]
    runs = pd.DataFrame([_run("oe", "order-search", grid, o) for o in chosen])
    # the most frequent choice first, each with its count of draws
    assert effort.orders_table(runs, ["oe"])["oe"].tolist() == ["nb=6 nf=6 (top) ×2; nb=4 nf=4 ×1"]
    same = pd.DataFrame([_run("oe", "order-search", grid, chosen[0])] * 3)
    assert effort.orders_table(same, ["oe"])["oe"].tolist() == ["nb=4 nf=4"]


def test_the_one_step_gap_counts_the_pairs_it_leaves_out():
    sim = _study(seed__arx__seed=np.inf)
    one = sim.assign(value=sim["value"] - 12.5)
    text = findings.one_step_gap(sim, one, ["arx"], "seed")[0]
    # seed protocol, the seed test, ARX: 2 noise levels x 2 targets
    assert "4 with an off-scale score;" in text
    exact = _study(seed__arx__seed=-200.0)
    text = findings.one_step_gap(exact, exact.assign(value=exact["value"] - 12.5), ["arx"], "seed")
    assert "with an exact or immaterial (both below -60 dB) score" in text[0]  # no gap from a floor


def test_a_choice_at_the_top_of_a_grid_is_said_with_its_count():
    budget = pd.DataFrame(
        [
            {"estimator": "oe", "orders searched": "nb, nf in {2, 4, 6}", "at the top": "3 of 7"},
            {"estimator": "arx", "orders searched": "na, nb in 1..12", "at the top": "0 of 7"},
            {"estimator": "lstm", "orders searched": "none (as configured)", "at the top": "—"},
        ]
    )
    text = findings.grid_tops(budget)
    assert text == [
        "1 of 3 estimators chose an order at the top of their search grid in some fits (one per "
        "training condition and draw) — OE in 3 of 7 fits (nb, nf in {2, 4, 6}): there the grid "
        "may stop short of the order the data need, and a larger grid may do better (see *Orders "
        "chosen*)."
    ]
    assert findings.grid_tops(budget.assign(**{"at the top": "0 of 7"})) == []


def test_the_noise_sentence_names_the_models_tied_with_the_best():
    """The noise sentence's best is the best table's cell: two models the test over the draws
    cannot separate are both named."""
    crit = {"arx": "equation error", "oe": "output error", "lstm": "output error"}
    tie = {"seed__arx__seed": -28.0}  # OE scores -28.0 at 30 dB too
    noise = cond.noise_table(_study(**tie), EST, "seed")
    text = findings.noise_degradation(noise, _best(**tie), EST, crit, "seed")
    seed = next(s for s in text if "seed protocol" in s)
    assert "the best is ARX -28.0 dB, tied: OE; the highest median LSTM (-19.0 dB)" in seed
    flat = {f"seed__{e}__seed": -25.0 for e in EST}
    noise = cond.noise_table(_study(**flat), EST, "seed")
    text = findings.noise_degradation(noise, _best(**flat), EST, crit, "seed")
    seed = next(s for s in text if "seed protocol" in s)
    assert "the best is ARX -25.0 dB, tied: OE, LSTM;" in seed
