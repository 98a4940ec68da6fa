"""Checking a study against the registries, the waves and its data, before anything runs.

:func:`validate` raises :class:`~sysid.study.schema.ConfigError` naming the
file, the table, the key and what is valid. What the schema already checked
(:mod:`sysid.study.schema`: keys and value types) is not checked again; this
module checks what needs more than one value or the registries: names that
become file names, waves that exist, plants and estimators that can be made,
designed-input settings within the sampling, noise levels among the study's,
and estimator orders that the training data can hold (the estimator says
which of its hyperparameters count samples: its ``order_params`` tag).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from sysid import registry
from sysid.defaults import INPUTS, MODES
from sysid.study.schema import ConfigError, where
from sysid.tags import get_tags
from sysid.waves.paper import PAPER_WAVES
from sysid.waves.sources import check_name

if TYPE_CHECKING:
    from sysid.study.config import (
        DesignSpec,
        EstimatorSpec,
        PlantSpec,
        ProtocolSpec,
        RecordSpec,
        ReplicationSpec,
        StudyConfig,
    )

__all__ = ["validate"]

#: The name of the tests' rows that score the training data (no test may take it).
RESERVED_TEST = "train"


def validate(cfg: StudyConfig) -> None:
    """Check ``cfg`` (module docstring); raise :class:`ConfigError` at the first problem."""
    _study(cfg)
    _data(cfg)
    for plant in cfg.plants:
        _plant(cfg, plant)
    for protocol in cfg.protocols:
        _protocol(cfg, protocol)
    for estimator in cfg.estimators:
        _estimator(cfg, estimator)
    _tests(cfg)
    _replications(cfg)


def _name(name: object, what: str, at: str) -> None:
    try:
        check_name(name, what)
    except ValueError as exc:
        raise ConfigError(f"{at} {exc}") from None


def _study(cfg: StudyConfig) -> None:
    src, at = cfg.source, where(cfg.source, "study")
    if not cfg.name or not isinstance(cfg.name, str):
        raise ConfigError(f"{at} name must be a non-empty string")
    _name(cfg.name, "study name", at)
    lists: Sequence[tuple[str, Sequence[PlantSpec | ProtocolSpec | EstimatorSpec]]] = (
        ("plants", cfg.plants), ("protocols", cfg.protocols), ("estimators", cfg.estimators),
    )  # fmt: skip
    for key, items in lists:
        if not items:
            raise ConfigError(f"{src or 'study'}: no [{key}] given; a study needs at least one")
        names = [i.name for i in items]
        if len(set(names)) != len(names):
            raise ConfigError(f"{src or 'study'}: repeated names in [{key}]: {names}")
        for item in items:  # names reach file names (figures, tables)
            _name(item.name, f"[{key}] name", f"{src or 'study'}:")
    if not cfg.seeds:
        raise ConfigError(f"{at} seeds is empty: a study needs one seed")
    for seed in cfg.seeds:
        if isinstance(seed, bool) or not isinstance(seed, int) or not 0 <= seed < 2**63:
            raise ConfigError(f"{at} seeds must be integers from 0 to 2**63 - 1; got {seed!r}")
    if len(set(cfg.seeds)) < len(cfg.seeds):
        raise ConfigError(f"{at} seeds repeat a seed (each is one draw): {list(cfg.seeds)}")
    if isinstance(cfg.n_jobs, bool) or not isinstance(cfg.n_jobs, int) or cfg.n_jobs == 0:
        raise ConfigError(f"{at} n_jobs must be a non-zero integer; got {cfg.n_jobs!r}")


def _data(cfg: StudyConfig) -> None:
    at = where(cfg.source, "data")
    for r in cfg.records:
        _record(cfg, r)
    valid = cfg.wave_names()
    unknown = [w for w in cfg.waves if w not in valid]
    if unknown or not cfg.waves:
        raise ConfigError(
            f"{at} waves {unknown or '[]'} are not paper waves, shipped records or [records] "
            f"of this study; valid: {valid}"
        )
    if len(set(cfg.waves)) != len(cfg.waves):
        raise ConfigError(f"{at} waves repeat a name: {list(cfg.waves)}")
    bad = [m for m in cfg.modes if m not in MODES]
    if bad or not cfg.modes:
        raise ConfigError(f"{at} modes {bad or '[]'}: valid: {list(MODES)}")
    if not cfg.snr_db:
        raise ConfigError(f"{at} snr_db is empty; give at least one level")
    for s in cfg.snr_db:
        if s is not None and (isinstance(s, bool) or not isinstance(s, (int, float))
                              or not math.isfinite(s)):  # fmt: skip
            raise ConfigError(
                f"{at} snr_db entries must be finite numbers (dB) or 'none'; got {s!r}"
            )
    try:
        cfg.data.validate()
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{at} {exc}") from None


def _record(cfg: StudyConfig, r: RecordSpec) -> None:
    from sysid.waves.records import RECORDS

    at = where(cfg.source, f"records.{r.name}")
    _name(r.name, "record name", at)
    if r.name in PAPER_WAVES or r.name in RECORDS:
        raise ConfigError(f"{at} {r.name!r} is a built-in wave's name; choose another")
    try:
        r.source()
    except (OSError, ValueError, TypeError) as exc:
        raise ConfigError(f"{at} {exc}") from None


def _plant(cfg: StudyConfig, p: PlantSpec) -> None:
    at = where(cfg.source, f"plants.{p.name}")
    kinds = registry.available_plants()
    if p.kind not in kinds:
        raise ConfigError(f"{at} kind = {p.kind!r}; valid: {kinds}")
    try:
        p.build()
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{at} {exc}") from None


def _relation(mode: str | None, delay: float | None, at: str) -> None:
    if mode is not None and mode not in MODES:
        raise ConfigError(f"{at} mode = {mode!r}; valid: {list(MODES)}")
    if delay is not None and delay < 0:
        raise ConfigError(f"{at} delay must be >= 0 s; got {delay!r}")


def _design(cfg: StudyConfig, d: DesignSpec, at: str) -> None:
    """The values of a designed input's settings (protocol or test)."""
    if d.input not in INPUTS:
        raise ConfigError(f"{at} input = {d.input!r}; valid: {list(INPUTS)}")
    for key in ("duration", "amplitude", "level_seconds"):
        value = getattr(d, key)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{at} {key} must be a finite number > 0; got {value!r}")
    nyquist = 0.5 / cfg.data.dt
    if d.band is not None and not 0.0 <= d.band[0] < d.band[1] <= nyquist:
        raise ConfigError(
            f"{at} band must be [low, high] Hz with 0 <= low < high <= {nyquist:g} (Nyquist); "
            f"got {list(d.band)!r}"
        )
    if d.levels is not None and not 0.0 < d.levels[0] <= d.levels[1] <= 1.0:
        raise ConfigError(
            f"{at} levels must be [low, high] with 0 < low <= high <= 1 (fractions of the "
            f"amplitude); got {list(d.levels)!r}"
        )
    if d.duration is not None:
        from sysid.experiments import check_length

        try:
            check_length(d.duration, cfg.data.dt)
        except ValueError as exc:
            raise ConfigError(f"{at} {exc}") from None


def _protocol(cfg: StudyConfig, p: ProtocolSpec) -> None:
    at = where(cfg.source, f"protocols.{p.name}")
    if p.train is not None and p.train not in cfg.wave_names():
        raise ConfigError(f"{at} train = {p.train!r}; valid: {cfg.wave_names()}")
    _relation(p.mode, p.delay, at)
    if p.design is not None:
        _design(cfg, p.design, at)
    if p.noise_levels is not None:
        bad = [v for v in p.noise_levels if v not in cfg.snr_db]
        if bad or not p.noise_levels:
            raise ConfigError(
                f"{at} noise_levels {_levels(bad)} are not among the study's snr_db "
                f"{_levels(cfg.snr_db)}"
            )


def _levels(values: Sequence[float | None]) -> str:
    """Noise levels as the configuration writes them: ``[none, 40, 30]``."""
    return "[" + ", ".join("none" if v is None else f"{v:g}" for v in values) + "]"


def _training_samples(cfg: StudyConfig) -> int:
    n_total = round(cfg.data.duration / cfg.data.dt)
    split = cfg.data.split
    return split if isinstance(split, int) else round(split * n_total)


def _estimator(cfg: StudyConfig, e: EstimatorSpec) -> None:
    at = where(cfg.source, f"estimators.{e.name}")
    if e.type not in registry.available():
        raise ConfigError(
            f"{at} type = {e.type!r} is not an estimator; valid: {registry.available()}"
        )
    try:
        est = registry.create(e.type, **e.params.to_dict())  # checks what needs no data
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{at} {exc}") from None
    protocols = [p.name for p in cfg.protocols]
    unknown = sorted(set(e.protocols or ()) - set(protocols))
    if unknown:
        raise ConfigError(
            f"{at} protocols names {unknown}, not protocols of the study: {protocols}"
        )
    seeds = sorted(set(e.seeds or ()) - set(cfg.seeds))
    if seeds:
        raise ConfigError(f"{at} seeds {seeds} are not seeds of the study: {list(cfg.seeds)}")
    if (e.protocols is not None and not e.protocols) or (e.seeds is not None and not e.seeds):
        raise ConfigError(f"{at} protocols and seeds, where given, name at least one")
    n_train = _training_samples(cfg)
    for name in get_tags(est).order_params:
        value = e.params.get(name)
        values = [value] if isinstance(value, int) and not isinstance(value, bool) else (
            [v for v in value if isinstance(v, int)] if isinstance(value, list) else []
        )  # fmt: skip
        if any(v >= n_train // 2 for v in values):
            raise ConfigError(
                f"{at} {name} = {value!r} is not shorter than half the training data "
                f"({n_train} samples at dt = {cfg.data.dt:g} s)"
            )


def _tests(cfg: StudyConfig) -> None:
    src = cfg.source or "study"
    names = [t.name for t in cfg.tests]
    if not names or len(set(names)) != len(names):
        raise ConfigError(f"{src}: [tests] need distinct names; got {names}")
    for name in names:
        _name(name, "[tests] name", f"{src}:")
    for t in cfg.tests:
        at = where(cfg.source, f"tests.{t.name}")
        if t.name == RESERVED_TEST:
            raise ConfigError(f"{at} '{RESERVED_TEST}' names the training data; choose another")
        _relation(t.mode, t.delay, at)
        if t.design is not None:
            _design(cfg, t.design, at)


def _replications(cfg: StudyConfig) -> None:
    src = cfg.source or "study"
    names = [r.name for r in cfg.replications]
    if len(set(names)) != len(names):
        raise ConfigError(f"{src}: [replication] need distinct names; got {names}")
    for r in cfg.replications:
        _replication(cfg, r)


def _replication(cfg: StudyConfig, r: ReplicationSpec) -> None:
    from sysid.experiments import check_length

    at = where(cfg.source, f"replication.{r.name}")
    _name(r.name, "[replication] name", at)
    if r.wave not in cfg.wave_names():
        raise ConfigError(f"{at} wave {r.wave!r} is not one of {cfg.wave_names()}")
    if r.mode not in MODES:
        raise ConfigError(f"{at} mode must be one of {list(MODES)}; got {r.mode!r}")
    if r.delay is not None and (
        r.mode != "delayed" or not (math.isfinite(r.delay) and r.delay > 0)
    ):
        raise ConfigError(f"{at} delay (s) must be positive and goes with mode = 'delayed'")
    if not (math.isfinite(r.duration) and r.duration > 0):
        raise ConfigError(f"{at} duration must be a positive number of seconds; got {r.duration}")
    try:
        check_length(r.duration, cfg.data.dt)
    except ValueError as exc:
        raise ConfigError(f"{at} {exc}") from None
    if r.delay is not None and r.delay >= r.duration:
        raise ConfigError(f"{at} delay = {r.delay:g} s must be shorter than duration")
    if isinstance(r.iterations, bool) or not isinstance(r.iterations, int) or r.iterations < 0:
        raise ConfigError(f"{at} iterations must be an integer >= 0; got {r.iterations!r}")
    if not 0 < r.gain <= 1:
        raise ConfigError(f"{at} gain must lie in (0, 1]; got {r.gain}")
    if not math.isfinite(r.tolerance_db):
        raise ConfigError(f"{at} tolerance_db must be a number of dB; got {r.tolerance_db}")
