"""The datasets of a run: the only place a study builds training and test data.

A run's **training data** are the training part of its protocol's wave, in
the protocol's input relation (default: the run's excitation mode), or its
protocol's designed input. Its **test data** are, per test condition, the
test parts of the study's waves in the test's relation, or a held-out
designed input (seed: the test's own, else the run's plus
:data:`~sysid.study.config.HELD_OUT_SEED`). Every dataset comes in two
versions, scored alike: **measured** — with the run's measurement noise —
and **clean**, the same simulation without it. The clean datasets come from
:mod:`sysid.experiments`; the noise is added by :mod:`sysid.noise` (its
docstring states the one seeding convention), once per dataset, on the part
that is scored.

Plants and clean datasets are kept per process (:func:`cached`), so the runs
of one training condition simulate once.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, NamedTuple, TypeVar

from sysid import defaults, experiments, noise
from sysid.data import IOData, to_json
from sysid.plant import Plant, ReferenceModel
from sysid.study.config import HELD_OUT_SEED, DesignSpec, TestSpec
from sysid.study.plan import RunSpec

__all__ = ["Scored", "designed", "plant_of", "reference_of", "test_sets", "training_data"]

T = TypeVar("T")


class Scored(NamedTuple):
    """One dataset a run is scored on: its name, the measured data and the noise-free data."""

    name: str
    measured: IOData
    clean: IOData


_CACHE: dict[str, Any] = {}


def cached(key: Any, make: Callable[[], T]) -> T:
    """``make()``, kept in this process under the JSON text of ``key``."""
    k = to_json(key)
    if k not in _CACHE:
        if len(_CACHE) > 48:
            _CACHE.clear()
        _CACHE[k] = make()
    out: T = _CACHE[k]
    return out


def plant_of(spec: RunSpec) -> Plant:
    """The run's plant (built once per process and specification)."""
    return spec.plant.build()


def reference_of(spec: RunSpec) -> ReferenceModel:
    """The plant's reference model (a reference run of kind ``plant``)."""
    ref = plant_of(spec).reference_model()
    if ref is None:  # pragma: no cover - expand() made no reference run for such a plant
        raise RuntimeError(f"plant {spec.plant.name!r} offers no reference model")
    return ref


def run_config(spec: RunSpec, **changes: Any) -> experiments.DatasetConfig:
    """The run's noise-free data settings: the study's, in its excitation mode, at its seed."""
    run = {"mode": spec.excitation, "snr_db": None, "seed": spec.seed}
    return dataclasses.replace(spec.data, **{**run, **changes})


def wave_key(spec: RunSpec, cfg: experiments.DatasetConfig, **key: Any) -> dict[str, Any]:
    """A cache key of wave data made with ``cfg``: its settings, ``key``, and the digests of
    the study's own record files (an edited record is new data)."""
    out: dict[str, Any] = {**key, "config": cfg.to_dict()}
    if spec.records:
        out["records"] = [(r.record.name, r.digest) for r in spec.records]
    return out


def _clean_waves(spec: RunSpec, plant: Plant, **changes: Any) -> dict[str, tuple[IOData, IOData]]:
    """Noise-free (train, test) parts of the run's waves through ``plant`` (cached)."""
    train = [spec.protocol.train] if spec.protocol.train else []
    waves = list(dict.fromkeys([*spec.waves, *train]))
    cfg = run_config(spec, **changes)
    key = wave_key(spec, cfg, plant=plant.describe(), waves=waves)
    return cached(
        key, lambda: experiments.wave_datasets(plant, cfg, include=[spec.wave(w) for w in waves])
    )


def designed(spec: RunSpec, plant: Plant, design: DesignSpec, seed: int) -> Scored:
    """A designed input through ``plant``: measured at the run's SNR, and noise-free (cached)."""
    duration = design.duration if design.duration is not None else spec.data.duration * 0.5
    band = design.band if design.band is not None else defaults.IDENTIFICATION_BAND_HZ
    options: dict[str, Any] = {}
    if design.amplitude is not None:
        options["amplitude"] = design.amplitude
    if design.level_seconds is not None:
        options["level_seconds"] = design.level_seconds
    key = {
        "plant": plant.describe(), "kind": design.input, "settings": options, "seed": seed,
        "dt": spec.data.dt, "duration": duration, "band": band, "levels": design.levels,
    }  # fmt: skip
    clean = cached(
        key,
        lambda: experiments.identification_experiment(
            plant, design.input, dt=spec.data.dt, duration=duration,
            band=(float(band[0]), float(band[1])), levels=design.levels, seed=seed, **options,
        ),
    )  # fmt: skip
    measured = noise.noisy(clean, spec.snr_db, seed, noise.designed_stream())
    return Scored(design.input, measured, clean)


def training_data(spec: RunSpec, plant: Plant | None = None) -> Scored:
    """The run's training data through its plant (or ``plant``): measured and noise-free."""
    sim = plant_of(spec) if plant is None else plant
    proto = spec.protocol
    if proto.design is not None:
        return designed(spec, sim, proto.design, spec.seed)
    assert proto.train is not None  # the config has one of train and design
    relation: dict[str, Any] = {}
    if proto.mode is not None:
        relation["mode"] = proto.mode
    if proto.delay is not None:
        relation["delay"] = proto.delay
    clean = _clean_waves(spec, sim, **relation)[proto.train]
    measured = noise.noisy_split(clean, spec.snr_db, spec.seed, proto.train)
    return Scored(proto.train, measured[0], clean[0])


def test_sets(spec: RunSpec, test: TestSpec, plant: Plant | None = None) -> list[Scored]:
    """The datasets of one test condition through the run's plant (or ``plant``)."""
    sim = plant_of(spec) if plant is None else plant
    if test.design is not None:
        seed = test.design.seed if test.design.seed is not None else spec.seed + HELD_OUT_SEED
        return [designed(spec, sim, test.design, seed)._replace(name=test.name)]
    changes: dict[str, Any] = {"mode": test.mode or spec.excitation}
    if test.delay is not None:
        changes["delay"] = float(test.delay)
    clean_sets = _clean_waves(spec, sim, **changes)
    out = []
    for wave in spec.waves:
        measured = noise.noisy_split(clean_sets[wave], spec.snr_db, spec.seed, wave)
        out.append(Scored(wave, measured[1], clean_sets[wave][1]))
    return out
