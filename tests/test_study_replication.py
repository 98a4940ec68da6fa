"""Replication targets in a study: declared in the config, run by every model, reported by rules."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from sysid.report import conditions as cond
from sysid.report import figure_plan
from sysid.report import replicating as rep
from sysid.report.compute import ArtifactReader, compute_report
from sysid.study import ResultsStore, load_config, run_study
from sysid.study.config import ReplicationSpec
from sysid.study.schema import ConfigError

STUDY = """
[study]
name = "drives"
seeds = [0, 1, 2]

[data]
waves = ["elcentro"]
duration = 20.0
snr_db = ["none", 30]

[plants.table]
kind = "linear"

[protocols.copies]
train = "elcentro"

[protocols.noise]
input = "noise"
duration = 20.0

[estimators.arx]
type = "arx"
na = 6
nb = 6
nk = 1

[estimators.arx4]
type = "arx"
na = 4
nb = 4
nk = 1

[replication.elcentro]
wave = "elcentro"
mode = "components"
duration = 40.0
iterations = 3
tolerance_db = -20.0
"""


def _config(tmp_path, text=STUDY):
    path = tmp_path / "drives.toml"
    path.write_text(text)
    return load_config(path)


def test_a_replication_target_is_read_and_checked(tmp_path):
    cfg = _config(tmp_path)
    assert cfg.replications == (
        ReplicationSpec("elcentro", "elcentro", "components", None, 40.0, 3, -20.0, 1.0),
    )
    for old, new, message in (
        ('mode = "components"', 'mode = "sideways"', "mode must be one of"),
        ('wave = "elcentro"\nmode', 'wave = "nowhere"\nmode', "wave 'nowhere' is not one of"),
        ("iterations = 3", "iterations = -1", "iterations must be an integer >= 0"),
        ("tolerance_db = -20.0", "tolerance_db = -20.0\ndelay = 0.1", "goes with mode = 'delayed'"),
        ("tolerance_db = -20.0", "tolerance_db = -20.0\ngain = 2.0", "gain must lie in"),
    ):
        with pytest.raises(ConfigError, match=message) as err:
            _config(tmp_path, STUDY.replace(old, new))
        assert "replication.elcentro" in str(err.value)


@pytest.mark.slow
def test_every_model_of_a_study_replicates_the_target_and_the_report_says_how(tmp_path):
    cfg = _config(tmp_path)
    store = tmp_path / "s.sqlite"
    run_study(cfg, store, progress=False)
    with ResultsStore(store) as db:
        results = db.results(cfg.name)
    rows = results[results["mode"] == "replication"]
    models = set(results["estimator"])
    assert set(rows["estimator"]) == models  # the references too
    splits = set(rows["split"])
    assert splits == {"iteration 0", "iteration 1", "iteration 2", "iteration 3", "final"}
    per_run = rows[rows["split"] == "iteration 3"].groupby("config_hash")["table"].nunique()
    assert (per_run == 2).all()  # every output of every run
    final = rows[(rows["split"] == "final") & (rows["metric"] == "iterations_to_tolerance")]
    truth = final[final["estimator"] == "true model"]
    assert truth["note"].str.startswith("converged").all()
    # a lab stops at the tolerance: the later iterations carry the stopped drive's scores
    stopped = rows[(rows["estimator"] == "true model") & (rows["metric"] == "rms_db")
                   & (rows["target"] == "clean")]  # fmt: skip
    per_seed = stopped.groupby(["config_hash", "table"])["value"].nunique()
    assert (per_seed == 1).all()  # within -20 dB at its first drive: every iteration alike
    # every model run carries the true model's error inverted in its own band
    same = rows[rows["metric"] == "true_same_band_db"]
    assert set(same["estimator"]) == models and np.isfinite(same["value"]).all()
    report = compute_report(store)
    assert report.replication is not None
    # the frequency table's flags are its runs' own, combined once over the draws
    runs = report.runs.copy()
    arx = (runs["estimator"] == "arx") & (runs["snr_db"] == 30.0) & (runs["protocol"] == "noise")
    runs.loc[arx, "flags"] = ["C" if seed == 0 else "" for seed in runs.loc[arx, "seed"]]
    with ResultsStore(store) as db:
        _, entries = figure_plan.frequency_entries(ArtifactReader(db), runs, ["arx", "arx4"], None)
    table = cond.frequency_error_table(entries, ["y1", "y2"], ["u1", "u2"])
    noisy = table[(table["estimator"] == "arx") & (table["noise"] == "30 dB")
                  & (table["protocol"] == "noise")]  # fmt: skip
    assert noisy["flags"].tolist() == ["C 1/3"]  # one draw of three, not every draw
    table = report.replication.table
    assert {"after 0", "after 1", "after 3", "to tolerance", "outcomes"} <= set(table.columns)
    text = " ".join(report.replication.statements)
    # trained on delayed copies, ARX cannot separate the paths; three draws at 30 dB are too
    # few for the sign test over the draws: by value alone
    noisy = next(s for s in report.replication.statements if "(noise 30 dB" in s and "apart" in s)
    assert "(`copies`, flagged I) are compared by value alone (not tested: 3 draws) with" in noisy
    assert "worse in 3 and better in 0 of 3 draws (not tested)" in noisy
    assert "reaches -20 dB (measured) in most draws with" in text and "true model" in text
    assert rep.SAME_BAND_COLUMN in table.columns and "cross-talk dB" not in table.columns
    assert "On the table plant the largest cross-talk of the final drives" in text
    assert "noise floor -30.0 dB at 30 dB SNR" in report.replication.rules


def _results(
    values: dict[tuple[str, str], list[float]], outcome: str = "converged", seeds=(0, 1, 2)
):
    """Replication scores: ``values[(protocol, estimator)]`` the clean errors per iteration."""
    rows = []
    for (protocol, est), errors in values.items():
        for seed in seeds:
            for table in ("y1", "y2"):
                head = ("p", protocol, 30.0, seed, est, "t", "w", table, "replication")
                for k, v in enumerate(errors):
                    rows.append((*head, f"iteration {k}", "clean", "rms_db", v + 0.1 * seed, None))
                rows.append((*head, "final", "measured", "iterations_to_tolerance", 1.0, outcome))
    columns = ["plant", "protocol", "snr_db", "seed", "estimator", "test", "wave", "table"]
    columns += ["mode", "split", "target", "metric", "value", "note"]
    return pd.DataFrame(rows, columns=columns)


def test_the_cross_path_sentence_follows_the_sign_test():
    models = ["a", "b", "c", "d"]
    worse = {("copies", m): [-1.0, -1.0] for m in models}
    worse |= {("noise", m): [-20.0, -30.0] for m in models}
    results = _results(worse, seeds=range(6))
    table = rep.replication_table(results, models)
    said = rep.replication_findings(results, table, {"t": -25.0}, {"copies": True}, models, None)
    cross = [s for s in said if "cannot be told apart" in s]
    assert len(cross) == 1 and "replicate worse than the same models trained on `noise`" in cross[0]
    assert "worse in 6 and better in 0 of 6 draws (sign test p = 0.031)" in cross[0]
    alike = {("copies", m): [-20.0, -30.0] for m in models}
    alike |= {("noise", m): [-20.0, -30.0] for m in models}
    results = _results(alike, seeds=range(6))
    table = rep.replication_table(results, models)
    said = rep.replication_findings(results, table, {"t": -25.0}, {"copies": True}, models, None)
    assert "replicate no different than" in next(s for s in said if "told apart" in s)
    three = _results(worse)  # three draws: too few for the sign test over the draws
    said = rep.replication_findings(
        three, rep.replication_table(three, models), {"t": -25.0}, {"copies": True}, models, None
    )
    assert "are compared by value alone (not tested: 3 draws)" in next(
        s for s in said if "told apart" in s
    )


def test_the_frequency_sentence_follows_the_rank_correlation():
    models = [f"m{i}" for i in range(6)]
    results = _results({("noise", m): [-5.0, -5.0 - 5 * i] for i, m in enumerate(models)})
    table = rep.replication_table(results, models)

    def frequency(worst):
        return pd.DataFrame({"plant": "p", "protocol": "noise", "noise": "30 dB",
                             "estimator": models, "G11 (y←u)": worst, "flags": ""})  # fmt: skip

    ranked = -np.arange(6.0) * 10  # smaller path errors, smaller replication errors
    said = rep.replication_findings(results, table, {"t": -25.0}, {}, models, frequency(ranked))
    assert "iteration follows the models' worst-path frequency-response error" in said[-1]
    assert "`noise` ρ = 1.0000 (p = 0, 6 models, 6 distinct errors)" in said[-1]
    shuffled = np.array([-10.0, -50.0, -20.0, 0.0, -40.0, -30.0])
    said = rep.replication_findings(results, table, {"t": -25.0}, {}, models, frequency(shuffled))
    assert "does not follow" in said[-1]
    # a reference is no identified model: left out, five models remain, still a test
    said = rep.replication_findings(results, table, {"t": -25.0}, {}, models, frequency(ranked),
                                    references=["m0"])  # fmt: skip
    assert "5 models, 5 distinct errors)" in said[-1]


def test_errors_that_print_alike_are_not_ranked():
    """Models whose replication errors are round-off apart (here within 0.04 dB) print alike:
    no rank correlation is computed over them, however their frequency errors rank."""
    models = [f"m{i}" for i in range(6)]
    results = _results({("noise", m): [-5.0, -25.94 - 0.008 * i] for i, m in enumerate(models)})
    table = rep.replication_table(results, models)
    frequency = pd.DataFrame({"plant": "p", "protocol": "noise", "noise": "30 dB",
                              "estimator": models, "G11 (y←u)": -np.arange(6.0) * 10,
                              "flags": ""})  # fmt: skip
    said = rep.replication_findings(results, table, {"t": -25.0}, {}, models, frequency)
    assert not [s for s in said if "Spearman" in s]
    # far enough apart to print differently, the same models are ranked
    results = _results({("noise", m): [-5.0, -25.9 - 0.2 * i] for i, m in enumerate(models)})
    table = rep.replication_table(results, models)
    said = rep.replication_findings(results, table, {"t": -25.0}, {}, models, frequency)
    assert "ρ = 1.00" in said[-1] and "6 distinct errors" in said[-1]


def test_the_outcomes_and_the_iterations_to_tolerance_are_counted_over_draws():
    results = _results({("noise", "a"): [-10.0, -30.0]})
    never = results["metric"] == "iterations_to_tolerance"
    results.loc[never & (results["seed"] == 2), "value"] = np.inf
    results.loc[never & (results["seed"] == 2), "note"] = "diverged; identifiability: copies"
    table = rep.replication_table(results, ["a"])
    row = table.iloc[0]
    assert row["to tolerance"] == "1 (2 of 3)"
    assert row["outcomes"] == "converged 2/3, diverged 1/3"
    assert row["after 1"] == pytest.approx(-29.9)  # the median over draws and outputs


def test_the_convergence_sentence_names_the_models_that_diverge():
    results = _results({("noise", "a"): [-10.0, -30.0], ("noise", "b"): [-10.0, -5.0]})
    final = results["metric"] == "iterations_to_tolerance"
    results.loc[final & (results["estimator"] == "b"), "note"] = "diverged"
    table = rep.replication_table(results, ["a", "b"])
    said = rep.replication_findings(results, table, {"t": -25.0}, {}, ["a", "b"], None)
    assert said[0].endswith(
        "the drive iteration reaches -25 dB (measured) in most draws with A; it diverges with B; "
        "it ends more than 1 dB worse than the first drive (iteration 0) with B."
    )
    results.loc[final & (results["estimator"] == "b"), "note"] = "refused: table 1 left its stroke"
    table = rep.replication_table(results, ["a", "b"])
    said = rep.replication_findings(results, table, {"t": -25.0}, {}, ["a", "b"], None)
    assert "with A; none diverges; the table refuses the drives of B; it ends" in said[0]
    assert "the others end" not in said[0]  # every model is named: none is left to bound


def test_the_convergence_sentence_bounds_the_models_it_has_not_named():
    results = _results({("noise", "a"): [-10.0, -30.0], ("noise", "c"): [-10.0, -12.0]})
    final = results["metric"] == "iterations_to_tolerance"
    results.loc[final & (results["estimator"] == "c"), "note"] = "not converged"
    table = rep.replication_table(results, ["a", "c"])
    said = rep.replication_findings(results, table, {"t": -25.0}, {}, ["a", "c"], None)
    assert said[0].endswith(
        "with A; none diverges; the others end at most at -11.9 dB (after 1 iteration, clean, "
        "the worst output)."
    )


def test_the_last_iteration_metrics_carry_their_interval_and_rows_keep_the_study_order():
    results = _results({("noise", "a"): [-10.0, -30.0]})
    corr = results[(results["metric"] == "rms_db") & (results["split"] == "iteration 1")].copy()
    corr["metric"] = "correlation"
    corr["value"] = 0.990 + 0.001 * corr["seed"]  # 0.990, 0.991, 0.992 over the three draws
    results = pd.concat([results, corr])
    row = rep.replication_table(results, ["a"]).iloc[0]
    assert row["corr (last)"] == "0.9910"  # four decimals, as its interval
    assert row["corr (last) interval"] == "[0.9900, 0.9920]"
    assert "cross-talk dB" not in row.index  # the plant's own: said per plant, not per model
    later = _results({("noise", "a"): [-10.0, -30.0]}).assign(plant="z")  # listed first, a plant
    table = rep.replication_table(pd.concat([later, results]), ["a"])  # whose name sorts after
    assert table["plant"].tolist() == ["z", "p"]
