"""Training and test conditions: per-part noise, clean targets, held-out tests."""

from __future__ import annotations

import numpy as np
import pytest

from plants import DualTable
from plants.paper import seed_section
from sysid import experiments, noise
from sysid.data import IOData
from sysid.report import conditions as cond
from sysid.report.conditions import EXACT_DB, INTERVAL
from sysid.study import ConfigError, DesignSpec, datasets, expand, load_config, run_study
from sysid.study.config import HELD_OUT_SEED

STUDY = """
[study]
name = "conditions"

[data]
waves = ["elcentro", "kobe"]
snr_db = [30]

[plants.linear]
kind = "linear"

[protocols.identification]
input = "noise"
duration = 10.0

[estimators.arx]
type = "arx"
na = 4
nb = 4

[tests.seed]
[tests.components]
mode = "components"
[tests.designed]
input = "multisine"
amplitude = 0.2
duration = 8.0
"""


def _snr(noisy: np.ndarray, clean: np.ndarray) -> np.ndarray:
    e = np.asarray(noisy) - np.asarray(clean)
    return 20 * np.log10(np.sqrt(np.mean(clean**2, axis=0)) / np.sqrt(np.mean(e**2, axis=0)))


def test_noise_is_set_on_each_part_that_is_scored():
    t = np.arange(4000) * 0.01
    y = np.column_stack([np.sin(t), np.cos(3 * t)])
    y[2000:] *= 0.05  # a quiet test half, as an earthquake's coda
    whole = IOData(u=y.copy(), y=y, dt=0.01)
    train, test = noise.noisy_split(whole.split(0.5), 30.0, seed=0, wave="kobe")
    for noisy, clean in ((train, y[:2000]), (test, y[2000:])):
        np.testing.assert_allclose(_snr(noisy.y, clean), 30.0, atol=0.3)
        assert noisy.meta["snr_db"] == 30.0
    # noise on the whole record would leave the quiet half at about 30 - 26 = 4 dB
    rng = np.random.default_rng(0)
    on_whole = noise.add_measurement_noise(y, 30.0, rng)
    assert (_snr(on_whole[2000:], y[2000:]) < 10).all()
    assert noise.noisy_split((train, test), None, 0, "kobe") == (train, test)


def test_wave_datasets_add_that_noise_to_the_clean_halves():
    plant = DualTable()
    cfg = experiments.DatasetConfig(snr_db=40.0, seed=3)
    noisy = experiments.wave_datasets(plant, cfg, include=["kobe"])["kobe"]
    clean = experiments.wave_datasets(plant, experiments.DatasetConfig(seed=3), include=["kobe"])
    again = noise.noisy_split(clean["kobe"], 40.0, 3, "kobe")
    for a, b, c in zip(noisy, again, clean["kobe"], strict=True):
        np.testing.assert_array_equal(a.y, b.y)
        np.testing.assert_allclose(_snr(a.y, c.y), 40.0, atol=0.5)


@pytest.fixture(scope="module")
def results(tmp_path_factory):
    folder = tmp_path_factory.mktemp("conditions")
    path = folder / "conditions.toml"
    path.write_text(STUDY)
    return run_study(load_config(path), folder / "store.sqlite", n_jobs=1, progress=False)


def _sim_db(df, **where):
    sel = df[(df["mode"] == "simulation") & (df["metric"] == "rmse_db") & (df["split"] == "test")]
    for k, v in where.items():
        sel = sel[sel[k] == v]
    return sel["value"].to_numpy()


def test_every_model_is_scored_on_every_test_condition_against_both_targets(results):
    tests = set(results[results["split"] == "test"]["test"])
    assert tests == {"seed", "components", "designed"}
    designed = results[results["test"] == "designed"]
    assert set(designed["wave"]) == {"designed"}
    # the true model scores exactly the noise against the measured outputs, nothing against clean
    for test in tests:
        truth = _sim_db(results, estimator="true model", test=test, target="measured")
        np.testing.assert_allclose(truth, -30.0, atol=0.6)
        assert (
            _sim_db(results, estimator="true model", test=test, target="clean") == -np.inf
        ).all()
    # a model's clean-target error is its own; the measured one includes the noise floor
    arx_clean = _sim_db(results, estimator="arx", test="seed", target="clean")
    arx_measured = _sim_db(results, estimator="arx", test="seed", target="measured")
    assert (arx_measured >= -30.6).all() and (arx_clean < arx_measured + 1e-9).any()


def test_the_designed_test_input_is_held_out(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(STUDY)
    spec = next(s for s in expand(load_config(path)) if s.name == "arx")
    _, train, train_clean = datasets.training_data(spec)
    design = DesignSpec("multisine", amplitude=0.2, duration=8.0)
    _, test, test_clean = datasets.designed(spec, DualTable(), design, HELD_OUT_SEED)
    assert spec.test("designed").design == design
    assert test.meta["seed"] == spec.seed + HELD_OUT_SEED != train.meta["seed"]
    assert test.meta["kind"] == "multisine" and train.meta["kind"] == "noise"
    # the measured data are the clean data plus the noise identification_experiment adds
    direct = experiments.identification_experiment(
        DualTable(), "multisine", amplitude=0.2, duration=8.0, snr_db=30.0, seed=HELD_OUT_SEED,
        band=(0.1, 15.0),
    )  # fmt: skip
    np.testing.assert_array_equal(direct.y, test.y)
    np.testing.assert_allclose(_snr(test.y, test_clean.y), 30.0, atol=1.0)  # 800 samples
    np.testing.assert_allclose(_snr(train.y, train_clean.y), 30.0, atol=0.5)


def test_a_protocol_trains_in_its_own_relation_and_at_its_noise_levels(tmp_path):
    path = tmp_path / "c.toml"
    path.write_text(
        STUDY.replace("snr_db = [30]", 'snr_db = ["none", 30]')
        + '[protocols.comp]\ntrain = "kobe"\nmode = "components"\nnoise_levels = ["none"]\n'
    )
    specs = [s for s in expand(load_config(path)) if s.name == "arx"]
    assert [(s.protocol.name, s.snr_db) for s in specs] == [
        ("identification", None), ("comp", None), ("identification", 30),
    ]  # fmt: skip
    train = datasets.training_data(specs[1]).measured
    assert train.meta["mode"] == "components" and train.meta["wave"] == "kobe"
    u = np.asarray(train.u)
    assert abs(np.corrcoef(u[:, 0], u[:, 1])[0, 1]) < 0.5  # two different components


def test_a_report_over_noise_levels_keeps_its_seed_tables_and_overlays(tmp_path):
    """Runs with and without noise: the noise-free main set-up is still found (NaN != NaN)."""
    from sysid.report import compute_report

    path = tmp_path / "mixed.toml"
    path.write_text(
        STUDY.replace("snr_db = [30]", 'snr_db = ["none", 30]')
        .replace('[protocols.identification]\ninput = "noise"\nduration = 10.0\n', "")
        .replace("[estimators.arx]", '[protocols.seed]\ntrain = "elcentro"\n\n[estimators.arx]')
    )
    store = tmp_path / "mixed.sqlite"
    run_study(load_config(path), store, n_jobs=1, progress=False)
    report = compute_report(store)
    assert report.featured == ("arx",)
    section = seed_section(report)
    assert section is not None and [t.suffix for t in section.tables] == ["seed_table_arx"]
    assert len(section.tables[0].frame) == 4
    assert {"overlay_elcentro", "overlay_kobe", "bode_linear_seed"} <= set(report.figures)
    by_noise = report.tables.noise
    scores = [c for c in by_noise.columns[3:] if not c.endswith(INTERVAL)]
    assert scores == ["none", "30 dB measured", "30 dB clean", "flags"]
    truth = by_noise[by_noise["estimator"] == "true model"].iloc[0]
    assert truth["30 dB measured"] == pytest.approx(-30.0, abs=0.6)
    assert truth["none"] == EXACT_DB  # a zero error (-inf dB) is at the round-off floor: exact


def test_a_noisy_condition_is_repeated_over_the_seeds_and_a_clean_one_runs_once(tmp_path):
    path = tmp_path / "draws.toml"
    path.write_text(
        STUDY.replace("snr_db = [30]", 'snr_db = ["none", 30]').replace(
            'name = "conditions"', 'name = "conditions"\nseeds = [0, 1, 2]'
        )
    )
    specs = [s for s in expand(load_config(path)) if s.name == "arx"]
    assert [(s.snr_db, s.seed) for s in specs] == [(None, 0), (30, 0), (30, 1), (30, 2)]
    # each seed is an independent noise draw on the training data and on the test data, and a
    # designed training input is drawn anew with it
    first, second = (datasets.training_data(s).measured for s in specs[1:3])
    assert not np.allclose(first.u, second.u) and not np.allclose(first.y, second.y)
    tests = [datasets.test_sets(s, s.test("seed"))[0].measured for s in specs[1:3]]
    assert not np.allclose(tests[0].y, tests[1].y)
    path.write_text(path.read_text().replace("seeds = [0, 1, 2]", "seeds = [0, 1, 1]"))
    with pytest.raises(ConfigError, match=r"seeds repeat a seed \(each is one draw\)"):
        load_config(path)


@pytest.mark.slow
def test_the_report_of_repeated_draws_gives_intervals_and_tests_its_rankings(tmp_path):
    """Six draws at 30 dB: medians over draws x waves x outputs, intervals over the draws, "tied"
    by the sign test over the draws."""
    from sysid.report import compute_report, ranking
    from sysid.report.pages import pages
    from sysid.report.uncertainty import beats, draw_scores

    path = tmp_path / "draws.toml"
    path.write_text(
        STUDY.replace('name = "conditions"', 'name = "conditions"\nseeds = [0, 1, 2, 3, 4, 5]')
        + '[estimators.arx6]\ntype = "arx"\nna = 6\nnb = 6\n'
    )
    store = tmp_path / "draws.sqlite"
    run_study(load_config(path), store, n_jobs=1, progress=False)
    report = compute_report(store)
    assert sorted(set(report.results["seed"])) == [0, 1, 2, 3, 4, 5]  # the tidy results keep each
    cell = report.tables.best.iloc[0]["seed"]
    assert isinstance(cell, ranking.BestCell) and cell.best in ("arx", "arx6")
    assert cell.tested and cell.draws == 6
    assert cell.low < cell.value < cell.high  # resampled over the six draws: an interval
    # the best and the other model: tied exactly when the sign test over the draws cannot
    # separate them
    obs = cond.observations(report.results)
    draws = draw_scores(obs[(obs["test"] == "seed") & (obs["target"] == "clean")])
    assert len(draws) == 6
    other = "arx6" if cell.best == "arx" else "arx"
    assert (other in cell.tied) == (not beats(draws, cell.best, other))
    text = "\n".join(pages(report, {}, tmp_path).values())
    assert f"{cell.text()}" in text and "over the **draws** where a group has at least 6" in text
