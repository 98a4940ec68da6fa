"""Reports of studies: every (wave, output, estimator) and the baselines, in three formats.

The dual table's paper section (:mod:`plants.paper`) is added the way a package
adds one: a section maker given to :func:`sysid.report.write_report`.
"""

from __future__ import annotations

import textwrap

import numpy as np
import pandas as pd
import pytest

from plants.paper import SEED_TABLE2, seed_section
from sysid.cli import main
from sysid.report import write_report
from sysid.report.tables import latex_table
from sysid.study import load_config, run_study
from tests.report_pages import read_report

# runs a study of two plants and four estimators, LSTMs included
pytestmark = pytest.mark.slow

CONFIG = textwrap.dedent("""
    [study]
    name = "mini"

    [data]
    waves = ["elcentro", "chichi", "kobe", "artificial"]

    [plants.linear]
    kind = "linear"

    [plants.nonlinear]
    kind = "nonlinear"

    [protocols.seed]
    train = "elcentro"

    [estimators.arx]
    type = "arx"
    na = 4
    nb = 4

    [estimators.rls]
    type = "rls"
    na = 2
    nb = 2
    history = true

    [estimators.kalman]
    type = "kalman"
    na = 2
    nb = 2
    q = 1e-9
    r = 1e-6
    history = true

    [estimators.lstm]
    type = "lstm"
    epochs = 2
    stride = 40
    hidden_size = 6
""")


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    folder = tmp_path_factory.mktemp("report")
    cfg_path = folder / "mini.toml"
    cfg_path.write_text(CONFIG)
    store = folder / "mini.sqlite"
    run_study(load_config(cfg_path), store, n_jobs=2, progress=False)
    out = folder / "out"
    paths = write_report(store, out, sections=[seed_section])
    return folder, store, out, paths


def test_every_wave_table_estimator_and_the_baselines(report):
    _, _, out, _ = report
    table = pd.read_csv(out / "mini_table.csv")
    for plant, refs in (
        ("linear", {"identity", "true model"}),
        ("nonlinear", {"identity", "linearised plant"}),
    ):
        sub = table[table["plant"] == plant]
        pairs = set(zip(sub["wave"], sub["table"], sub["estimator"], strict=True))
        for wave in ("elcentro", "chichi", "kobe", "artificial"):
            for t in ("acc1", "acc2"):
                for est in {"arx", "rls", "kalman", "lstm"} | refs:
                    assert (wave, t, est) in pairs, (plant, wave, t, est)
    for col in (
        "sim RMSE dB rel",
        "sim RMSE dB abs",
        "sim corr",
        "sim spectral corr",
        "sim fit %",
        "1-step RMSE dB rel",
        "1-step corr",
    ):
        assert col in table.columns


def test_three_formats_and_the_seed_table(report):
    _, _, out, _ = report
    md = (out / "mini_table.md").read_text()
    tex = (out / "mini_table.tex").read_text()
    assert "RMSE dB rel = 20 log10(rms(e)/rms(y))" in md
    assert r"\begin{tabular}" in tex and r"\toprule" in tex and "stand-in for Wenchuan 2008" in tex
    seed = pd.read_csv(out / "mini_seed_table_lstm.csv")
    assert len(seed) == 8
    row = seed[(seed["wave"].str.startswith("Chi-Chi")) & (seed["table"] == "acc1")].iloc[0]
    assert (
        row["seed RMSE dB"] == SEED_TABLE2[("chichi", "acc1")][0]
        and row["seed's wave"] == "Wenchuan"
    )
    assert "stand-in for Taft 1952" in " ".join(seed["wave"])


def test_figures_and_page(report):
    _, _, out, paths = report
    names = {p.name for p in paths}
    for wave in ("elcentro", "chichi", "kobe", "artificial"):
        assert f"mini_{wave}_overlay.png" in names and f"mini_{wave}_spectrum.png" in names
    for name in (
        "mini_bode_linear_seed.png", "mini_bode_nonlinear_seed.png", "mini_trajectories.png",
        "mini_training_loss.png", "mini.md", "mini_frequency_errors.csv",
    ):  # fmt: skip
        assert name in names
    page = read_report(out, "mini")
    for needle in (
        "## The plants",
        "## What the numbers show",
        "## Best estimator per training and test condition",
        "## Off the training input relation",
        "## With sensor noise",
        "## Every path in the frequency domain",
        "## Orders chosen",
        "the best classical model beats the LSTM",
        "every number says which it is",
        "## The seed's Supplementary Table 2",
        "cannot separate the two transfer paths",
        "figures/mini_bode_linear_seed.png",
        "stand-in",
    ):
        assert needle in page, needle
    for p in paths:
        assert p.stat().st_size > 0


def test_the_report_leads_with_its_answer(report):
    """The first screen: the findings and one figure before anything else, every appendix
    page it links written beside it, each linking back."""
    _, _, out, _ = report
    first = (out / "mini.md").read_text()
    lines = first.splitlines()
    assert len(lines) <= 45 and "## Findings" in first
    assert first.index("## Findings") < first.index("## The rest of the report")
    assert "figures/mini_ranking.png" in first and (out / "figures" / "mini_ranking.png").exists()
    assert "| plant |" not in first  # no table on the first screen
    assert "the best classical model beats the LSTM (a median of" in first  # with its budget
    for page in ("mini_setup.md", "mini_conditions.md", "mini_runs.md"):
        assert f"]({page})" in first and "[← the findings](mini.md)" in (out / page).read_text()
    assert (
        "## Best estimator per training and test condition"
        in (out / "mini_conditions.md").read_text()
    )


def test_the_plant_table_says_how_nonlinear_each_plant_is(report):
    """The nonlinear distortion of every plant (the linear one at round-off: none), per output
    and band beside the noise at the study's SNR, and the sentence that reads it."""
    _, _, out, _ = report
    page = read_report(out, "mini")
    plants = page[page.index("## The plants") : page.index("## What the numbers show")]
    linear = next(line for line in plants.splitlines() if line.startswith("| linear |"))
    nonlinear = next(line for line in plants.splitlines() if line.startswith("| nonlinear |"))
    assert linear.endswith("| acc1 none (<= -120), acc2 none (<= -120) |")
    levels = [float(v.split()[-1]) for v in nonlinear.strip("| ").split(" | ")[-1].split(", ")]
    assert len(levels) == 2 and all(-60.0 < v < -30.0 for v in levels)
    assert "| plant | output | band | distortion dB |" in plants
    assert "nonlinear distortion is" in page
    assert "its own linearisation (`linearised plant`)" in page


def test_latex_escapes():
    df = pd.DataFrame({"a": ["x_1 & 50%"], "b": ["ŷ = u"], "c": ["1.0"]})
    tex = latex_table(df, "caption_with_underscore")
    assert r"x\_1 \& 50\%" in tex and r"$\hat{y}$" in tex and r"caption\_with\_underscore" in tex


def test_report_needs_a_study_name_when_several(report, tmp_path):
    _, store, _, _ = report
    with pytest.raises(ValueError, match="holds no study 'nope'"):
        write_report(store, tmp_path, study="nope")


def test_cli_study_results_report(tmp_path, capsys):
    cfg = tmp_path / "c.toml"
    cfg.write_text(
        CONFIG.replace('name = "mini"', 'name = "cli"')
        .replace('[plants.nonlinear]\n    kind = "nonlinear"', "")
        .replace('[plants.nonlinear]\nkind = "nonlinear"', "")
    )
    store = tmp_path / "cli.sqlite"
    assert main(["study", "run", str(cfg), "--store", str(store), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "executed now" in out
    assert main(["study", "run", str(cfg), "--store", str(store), "--no-progress"]) == 0
    assert "0 executed now" in capsys.readouterr().out
    assert main(["results", "list", "--store", str(store)]) == 0
    assert "lstm" in capsys.readouterr().out
    assert main(["results", "export", str(tmp_path / "r.parquet"), "--store", str(store)]) == 0
    assert (tmp_path / "r.parquet").exists()
    assert main(["report", str(store), "--out", str(tmp_path / "rep")]) == 0
    assert (tmp_path / "rep" / "cli.md").exists()
    bad = tmp_path / "bad.toml"
    bad.write_text(CONFIG.replace('type = "arx"', 'type = "arxx"'))
    assert main(["study", "run", str(bad), "--store", str(tmp_path / "x.sqlite")]) == 2
    err = capsys.readouterr().err
    assert "bad.toml: [estimators.arx] type = 'arxx'" in err and "valid" in err
    assert not (tmp_path / "x.sqlite").exists()


def test_a_report_without_the_paper_section_has_no_seed_table(report, tmp_path):
    _, store, _, _ = report
    paths = write_report(store, tmp_path / "plain")
    assert not any("seed_table" in p.name for p in paths)
    page = read_report(tmp_path / "plain", "mini")
    assert "Supplementary Table 2" not in page and "sampling statements contradict" not in page


def test_the_set_up_states_the_lstm_budget_and_its_convergence(report):
    """Two epochs cannot be judged converged: the set-up says how many optimizer steps each LSTM
    fit took (read from the store), beside the seed's 20 000, and that none converged."""
    from sysid.study.store import ResultsStore

    _, store, out, _ = report
    page = read_report(out, "mini")
    with ResultsStore(store, create=False) as db:
        lstm = [r for r in db.runs("mini") if r.spec.model.name == "lstm"]
        steps = sorted(int(db.artifacts(r.config_hash)["train_steps"][-1]) for r in lstm)
    median = int(pd.Series(steps).median())
    assert f"`lstm` training budget: a median of {median:,} optimizer steps per fit" in page
    assert "the seed trained its LSTM for 20,000 iterations" in page
    assert f"{len(lstm)} of {len(lstm)} fits did not converge" in page


def test_the_set_up_tabulates_each_lstm_fit_with_its_convergence_record(report):
    """One row per training condition: the steps, the last doubling's gain and the verdict, the
    numbers the store's artifacts hold (two epochs are too few to judge: a dash, not converged)."""
    from sysid.study.store import ResultsStore

    _, store, out, _ = report
    page = read_report(out, "mini")
    with ResultsStore(store, create=False) as db:
        lstm = [r for r in db.runs("mini") if r.spec.model.name == "lstm"]
        stored = [db.artifacts(r.config_hash) for r in lstm]
    assert lstm
    assert (
        "| plant | protocol | noise | estimator | fits | Adam steps | last doubling (dB) "
        "| converged |" in page
    )
    for run, arrays in zip(lstm, stored, strict=True):
        gain = float(arrays["train_gain_db"][0])
        assert np.isnan(gain) and int(arrays["train_converged"][0]) == 0
        row = f"| {run.spec.plant.name} | {run.spec.protocol.name} |"
        assert any(
            line.startswith(row)
            and line.endswith(f"| lstm | 1 | {int(arrays['train_steps'][-1])} | — | no |")
            for line in page.splitlines()
        ), row


def test_timings_are_a_file_of_their_own_and_never_in_the_page_or_the_tidy_results(report):
    """Fit times are the machine's, not the study's: the page and the tidy file hold none."""
    _, _, out, paths = report
    page = read_report(out, "mini")
    assert "Median fit time" not in page and "`mini_fit_times.csv`" in page
    times = pd.read_csv(out / "mini_fit_times.csv").set_index("estimator")
    assert {"arx", "rls", "kalman", "lstm", "compilation"} <= set(times.index)
    assert (times.loc["lstm", "total fit s"] > 0) and times.loc["arx", "runs"] == 2
    tidy = pd.read_csv(out / "mini_results.csv.gz")
    assert not {"fit_seconds", "predict_seconds"} & set(tidy.columns)
    assert (out / "mini_fit_times.csv") in paths
