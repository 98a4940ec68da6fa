"""Checking a study against the registries, the waves and its data, before anything runs.

:func:`validate` raises :class:`~sysid.study.schema.ConfigError` naming the
file, the table, the key and what is valid. What the schema already checked
(:mod:`sysid.study.schema`: keys and value types) is not checked again; this
module checks everything else a run would refuse once started: names that
become file names, waves that exist and are as long as asked, plants and
estimators that can be made, record parts and designed inputs long enough,
designed inputs within the sampling (a band below Nyquist holding frequency
lines) and of a peak a shaking table produces (g), delays within the record,
records with motion where the study uses them, seeds and worker counts the
libraries take, noise levels among the study's, and (through
:mod:`sysid.study.validate_orders`) the estimators' orders against the plants
and the data.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import TYPE_CHECKING

from sysid import registry
from sysid.defaults import IDENTIFICATION_BAND_HZ, INPUTS, MIN_SAMPLES, MODES
from sysid.study.schema import ConfigError, where
from sysid.study.validate_orders import check_orders, samples
from sysid.waves.paper import PAPER_WAVES
from sysid.waves.sources import check_name
from sysid.waves.units import MAX_PGA_G, G, pga_limit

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
    from sysid.waves.records import GroundMotion
    from sysid.waves.sources import WaveSource

__all__ = ["validate"]

#: The name of the tests' rows that score the training data (no test may take it).
RESERVED_TEST = "train"
#: Seeds are integers from 0 to this, exclusive (what numpy's generators take).
SEED_LIMIT = 2**63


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
    _lengths(cfg)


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
        if not _is_seed(seed):
            raise ConfigError(f"{at} seeds must be integers from 0 to 2**63 - 1; got {seed!r}")
    if len(set(cfg.seeds)) < len(cfg.seeds):
        raise ConfigError(f"{at} seeds repeat a seed (each is one draw): {list(cfg.seeds)}")
    jobs = cfg.n_jobs
    if isinstance(jobs, bool) or not isinstance(jobs, int) or not (jobs >= 1 or jobs == -1):
        raise ConfigError(
            f"{at} n_jobs must be a positive integer or -1 (every core); got {jobs!r}"
        )


def _is_seed(seed: object) -> bool:
    """Whether ``seed`` is a seed numpy takes (an integer from 0 to 2**63 - 1)."""
    return isinstance(seed, int) and not isinstance(seed, bool) and 0 <= seed < SEED_LIMIT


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
    if len(set(cfg.modes)) != len(cfg.modes) or len(set(cfg.snr_db)) != len(cfg.snr_db):
        raise ConfigError(
            f"{at} modes and snr_db list each condition once; got modes = {list(cfg.modes)}, "
            f"snr_db = {_levels(cfg.snr_db)}"
        )
    try:
        cfg.data.validate()
    except (TypeError, ValueError) as exc:
        raise ConfigError(f"{at} {exc}") from None
    used = (any(p.train for p in cfg.protocols), any(not t.is_designed for t in cfg.tests))
    for part, name in enumerate(("training", "test")):  # the parts the study uses
        if used[part] and (n := samples(cfg, None, part)) < MIN_SAMPLES:
            raise ConfigError(
                f"{at} duration = {cfg.data.duration:g} s and split = {cfg.data.split!r} leave "
                f"the waves' {name} part {n} samples at dt = {cfg.data.dt:g} s; each part needs "
                f"at least {MIN_SAMPLES}"
            )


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


def _relation(cfg: StudyConfig, mode: str | None, delay: float | None, at: str) -> None:
    """A protocol's or a test's input relation: a mode, and a delay that fits in the record."""
    if mode is not None and mode not in MODES:
        raise ConfigError(f"{at} mode = {mode!r}; valid: {list(MODES)}")
    if delay is None:
        return
    if delay < 0:
        raise ConfigError(f"{at} delay must be >= 0 s; got {delay!r}")
    if delay >= cfg.data.duration:  # as the run's data settings would refuse it
        raise ConfigError(
            f"{at} delay = {delay:g} s must be shorter than [data] duration = "
            f"{cfg.data.duration:g} s (a delayed copy that long holds no motion)"
        )


def _design(cfg: StudyConfig, d: DesignSpec, at: str) -> None:
    """The values of a designed input's settings (protocol or test)."""
    if d.input not in INPUTS:
        raise ConfigError(f"{at} input = {d.input!r}; valid: {list(INPUTS)}")
    for key in ("duration", "amplitude", "level_seconds"):
        value = getattr(d, key)
        if value is not None and not (math.isfinite(value) and value > 0):
            raise ConfigError(f"{at} {key} must be a finite number > 0; got {value!r}")
    if d.amplitude is not None and (refused := pga_limit(d.amplitude)) is not None:
        raise ConfigError(  # the peak reference acceleration, in g (the waves' pga= too)
            f"{at} amplitude = {d.amplitude:g} g is {refused}; valid: 0 < amplitude <= "
            f"{MAX_PGA_G:g}, the peak reference acceleration in g (not m/s^2)"
        )
    nyquist, band = 0.5 / cfg.data.dt, d.band or IDENTIFICATION_BAND_HZ
    if not 0.0 <= band[0] < band[1] <= nyquist:
        raise ConfigError(
            f"{at} band must be [low, high] Hz with 0 <= low < high <= {nyquist:g} (Nyquist); "
            f"got {list(band)!r}{'' if d.band else ' (the default)'}"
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
    if d.seed is not None and not _is_seed(d.seed):
        raise ConfigError(f"{at} seed must be an integer from 0 to 2**63 - 1; got {d.seed!r}")
    if d.levels is not None and d.level_seconds is not None and d.level_seconds <= cfg.data.dt / 2:
        raise ConfigError(
            f"{at} level_seconds = {d.level_seconds:g} s must be longer than half a sample "
            f"(dt / 2 = {cfg.data.dt / 2:g} s)"
        )
    _signal(cfg, d, at)


def _signal(cfg: StudyConfig, d: DesignSpec, at: str) -> None:
    """What :mod:`sysid.waves.idinput` refuses when it makes the input: too few samples, a
    band without a frequency line of the record."""
    dt, n = cfg.data.dt, samples(cfg, d)
    default = " (default: half of [data] duration)" if d.duration is None else ""
    if n < MIN_SAMPLES:
        raise ConfigError(
            f"{at} duration = {n * dt:g} s{default} is {n} samples at dt = {dt:g} s; a "
            f"designed input needs at least {MIN_SAMPLES} ({MIN_SAMPLES * dt:g} s)"
        )
    band = d.band or IDENTIFICATION_BAND_HZ
    channels = max(len(p.build().input_names) for p in cfg.plants)
    first, need = {"noise": (0, 1), "multisine": (1, channels)}.get(d.input, (0, 0))
    k_lo, k_hi = math.ceil(band[0] * n * dt - 1e-9), math.floor(band[1] * n * dt + 1e-9)
    lines = max(0, min(n // 2 - first, k_hi) - max(first, k_lo) + 1)  # lines k / (n dt)
    if lines < need:
        raise ConfigError(
            f"{at} band [{band[0]:g}, {band[1]:g}] Hz holds {lines} frequency lines of a "
            f"{n * dt:g} s record (one every {1 / (n * dt):g} Hz); a {d.input} on "
            f"{channels} inputs needs {need}: widen band or lengthen duration"
        )


def _protocol(cfg: StudyConfig, p: ProtocolSpec) -> None:
    at = where(cfg.source, f"protocols.{p.name}")
    if p.train is not None and p.train not in cfg.wave_names():
        raise ConfigError(f"{at} train = {p.train!r}; valid: {cfg.wave_names()}")
    _relation(cfg, p.mode, p.delay, at)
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
    check_orders(cfg, e, est, at)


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
        _relation(cfg, t.mode, t.delay, at)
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


def _lengths(cfg: StudyConfig) -> None:
    """Every record as long as the duration asked of it, as the runs refuse (unless pad), and
    every record of the study's own with motion where the study uses it."""
    from sysid import waves

    own = {r.name: r for r in cfg.records}
    modes = {*cfg.modes, *(p.mode for p in cfg.protocols), *(t.mode for t in cfg.tests)}
    asked = [(w, "data", cfg.data.duration, "components" in modes) for w in dict.fromkeys(
        [*cfg.waves, *(p.train for p in cfg.protocols if p.train)])]  # fmt: skip
    asked += [(r.wave, f"replication.{r.name}", r.duration, r.mode == "components")
              for r in cfg.replications]  # fmt: skip
    for wave, table, duration, second in asked:
        source = own[wave].source() if wave in own else waves.resolve(wave)
        for m in (source.first, source.second if second else None):
            if m is None or getattr(cfg.data, "pad", False):
                continue
            if duration > m.duration + 0.5 * cfg.data.dt:
                raise ConfigError(
                    f"{where(cfg.source, table)} duration = {duration:g} s is longer than record "
                    f"{m.name!r} of wave {wave!r} ({m.duration:g} s); valid: at most "
                    f"{m.duration:g} s, or [data] pad = true to zero-pad its end"
                )
        if wave in own:
            _motion(cfg, own[wave], source, second, table == "data")


def _motion(
    cfg: StudyConfig, r: RecordSpec, source: WaveSource, second: bool, window: bool
) -> None:
    """A record of the study's own that holds motion where the study uses it (its ``second``
    component too when asked): not all zeros, and (the [data] waves: ``window``) not zero over
    the window the runs take of it."""
    from sysid.experiments import wave_references

    at = where(cfg.source, f"records.{r.name}")
    parts: list[tuple[str, str | None, GroundMotion | None]] = [("file", r.file, source.first)]
    if second and source.second is not None:
        parts.append(("second", r.second, source.second))
    for key, path, m in parts:
        if m is not None and m.pga == 0.0:
            raise ConfigError(
                f"{at} {key} = {path!r} is all zeros (record {m.name!r}): there is no motion to "
                "identify from; valid: a record with motion (are the file and its column right?)"
            )
    if not window:
        return
    data = dataclasses.replace(cfg.data, mode="components" if len(parts) > 1 else "same",
                               pga=None, snr_db=None)  # fmt: skip
    try:
        u, meta = wave_references(source, data, len(parts))
    except ValueError:  # the runs say what else is wrong with it
        return
    for (key, path, _), column in zip(parts, u.T, strict=False):
        peak = float(abs(column).max(initial=0.0)) / G
        if peak == 0.0 or peak < 1e-9 * meta["record_pga_g"]:
            raise ConfigError(
                f"{at} {key} = {path!r} holds no motion over the {cfg.data.duration:g} s window "
                f"from {meta['window_start_s']:g} s the study takes of it (after the baseline "
                "correction and the [data] band); valid: a record with motion in that window"
            )
