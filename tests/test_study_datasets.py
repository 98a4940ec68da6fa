"""A study's datasets: the same arrays, bit for bit, as the recipe the study has always used.

Every kind of run — a wave protocol in the study's relation, in its own mode
or delay, a designed protocol with its settings; every kind of test — the
waves' test halves as trained, in another mode or delay, a held-out designed
input with the run's seed or its own — at several noise levels and seeds, is
built by :mod:`sysid.study.datasets` and compared with the recipe written out
here: the clean datasets of :mod:`sysid.experiments`, and measurement noise
drawn from ``default_rng([seed, wave index, 7919, part])`` (waves) or
``default_rng([seed, 104729])`` (designed inputs), std rms(y)·10^(-SNR/20).
Noise is added in one module, :mod:`sysid.noise`.
"""

from __future__ import annotations

import ast
from pathlib import Path

import numpy as np
import pytest

from sysid import defaults, experiments
from sysid.study import datasets, expand, load_config
from sysid.study.config import HELD_OUT_SEED
from sysid.waves.paper import PAPER_WAVES

ROOT = Path(__file__).resolve().parents[1]

STUDY = """
[study]
name = "kinds"
seeds = [0, 4]

[data]
waves = ["elcentro", "kobe", "artificial"]
modes = ["delayed", "components"]
snr_db = ["none", 30]
duration = 16.0
delay = 0.07

[plants.linear]
kind = "linear"

[protocols.wave]
train = "kobe"

[protocols.own]
train = "elcentro"
mode = "same"
delay = 0.1

[protocols.designed]
input = "prbs"
duration = 6.0
amplitude = 0.2
levels = [0.1, 1.0]
level_seconds = 1.0

[estimators.arx]
type = "arx"

[tests.as-trained]
[tests.apart]
mode = "delayed"
delay = 0.3
[tests.held-out]
input = "multisine"
duration = 4.0
band = [0.5, 10.0]
[tests.own-seed]
input = "noise"
duration = 4.0
seed = 42
"""


def _noisy(y: np.ndarray, snr: float | None, rng_key: list[int]) -> np.ndarray:
    if snr is None:
        return np.asarray(y)
    rng = np.random.default_rng(rng_key)
    rms = np.sqrt(np.mean(y**2, axis=0))
    return np.asarray(y + rng.standard_normal(y.shape) * rms * 10 ** (-snr / 20))


def _waves(spec, plant, **relation):
    cfg = experiments.DatasetConfig(
        dt=spec.data.dt, duration=spec.data.duration, split=spec.data.split,
        delay=relation.get("delay", spec.data.delay), mode=relation.get("mode", spec.excitation),
        seed=spec.seed,
    )  # fmt: skip
    train = [spec.protocol.train] if spec.protocol.train else []
    return experiments.wave_datasets(plant, cfg, include=list(dict.fromkeys([*spec.waves, *train])))


def _designed(spec, plant, design, seed):
    clean = experiments.identification_experiment(
        plant, design.input, dt=spec.data.dt,
        duration=design.duration or spec.data.duration / 2,
        band=design.band or defaults.IDENTIFICATION_BAND_HZ, levels=design.levels, seed=seed,
        **{k: v for k, v in (("amplitude", design.amplitude),
                             ("level_seconds", design.level_seconds)) if v is not None},
    )  # fmt: skip
    return _noisy(clean.y, spec.snr_db, [seed, 104729]), clean


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    path = tmp_path_factory.mktemp("kinds") / "kinds.toml"
    path.write_text(STUDY)
    by_condition = {}
    for spec in expand(load_config(path)):
        by_condition.setdefault((spec.protocol.name, spec.excitation, spec.snr_db, spec.seed), spec)
    return list(by_condition.values())


@pytest.mark.slow
def test_the_datasets_of_every_run_kind_are_the_recipes_bit_for_bit(runs):
    assert len(runs) == 3 * 2 * (1 + 2)  # noise-free on the first seed only, 30 dB on both
    for spec in runs:
        plant = datasets.plant_of(spec)
        train = datasets.training_data(spec)
        p = spec.protocol
        if p.design is not None:
            y, clean = _designed(spec, plant, p.design, spec.seed)
        else:
            relation = {k: v for k, v in (("mode", p.mode), ("delay", p.delay)) if v is not None}
            clean = _waves(spec, plant, **relation)[p.train][0]
            index = list(PAPER_WAVES).index(p.train)
            y = _noisy(clean.y, spec.snr_db, [spec.seed, index, 7919, 0])
        np.testing.assert_array_equal(train.clean.u, clean.u)
        np.testing.assert_array_equal(train.clean.y, clean.y)
        np.testing.assert_array_equal(train.measured.y, y)
        for test in spec.tests:
            for scored in datasets.test_sets(spec, test):
                if test.design is not None:
                    seed = (
                        test.design.seed
                        if test.design.seed is not None
                        else spec.seed + HELD_OUT_SEED
                    )
                    y, clean = _designed(spec, plant, test.design, seed)
                else:
                    relation = {"mode": test.mode or spec.excitation}
                    if test.delay is not None:
                        relation["delay"] = test.delay
                    clean = _waves(spec, plant, **relation)[scored.name][1]
                    index = list(PAPER_WAVES).index(scored.name)
                    y = _noisy(clean.y, spec.snr_db, [spec.seed, index, 7919, 1])
                np.testing.assert_array_equal(scored.clean.u, clean.u)
                np.testing.assert_array_equal(scored.clean.y, clean.y)
                np.testing.assert_array_equal(scored.measured.y, y)
                np.testing.assert_array_equal(scored.measured.u, clean.u)


def test_a_run_of_each_kind_has_its_data(runs):
    """The quick form: one run of each protocol kind builds its data; noise only where asked."""
    seen = set()
    for spec in runs:
        if spec.protocol.name in seen or spec.snr_db is None:
            continue
        seen.add(spec.protocol.name)
        train = datasets.training_data(spec)
        assert not np.array_equal(train.measured.y, train.clean.y)
        assert train.measured.meta["snr_db"] == spec.snr_db
    assert seen == {"wave", "own", "designed"}


#: The stream constants of the noise: they appear in sysid.noise and nowhere else.
STREAMS = (7919, 104729)


def _mentions(path: Path) -> list[str]:
    tree = ast.parse(path.read_text(encoding="utf-8"))
    out = []
    for node in ast.walk(tree):
        if isinstance(node, ast.Constant) and node.value in STREAMS:
            out.append(f"constant {node.value}")
        if isinstance(node, (ast.Name, ast.Attribute)):
            name = node.id if isinstance(node, ast.Name) else node.attr
            if name == "add_measurement_noise":
                out.append(name)
    return out


def test_noise_is_added_in_one_module():
    found = {
        str(p.relative_to(ROOT)): m
        for package in ("sysid", "plants", "estimators", "scenarios")
        for p in sorted((ROOT / package).rglob("*.py"))
        if (m := _mentions(p)) and p != ROOT / "sysid" / "noise.py"
    }
    assert found == {}, found
    assert _mentions(ROOT / "sysid" / "noise.py")  # the reader sees them where they are
