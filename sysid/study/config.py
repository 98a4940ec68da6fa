"""Declaring a comparative study: in Python or in a TOML file, validated before any run.

A study is the product of

* **plants** — named plant variants: ``kind`` is a registered plant
  (:func:`sysid.registry.available_plants`: the toolkit's ``linear`` and
  ``nonlinear`` dual tables, ``coupled_pair``, or a third party's), the other
  keys are its options (for the dual tables: changes to the ``table``,
  ``table2``, ``specimen``, ``controller`` and ``controller2`` parameters);
* **excitation modes**, **noise levels** (SNR in dB, or none) and **seeds**;
* **protocols** — how the estimator is trained: the seed's (``train =
  "elcentro"``: the training half of one wave) or a designed identification
  input (``input = "noise" | "multisine" | "prbs"`` with its settings);
* **estimators** — registry names with hyperparameters;
* **tests** — the test conditions every trained model is scored on, declared
  apart from the training conditions (plant x protocol x noise level x mode x
  seed): the test halves of the waves in an excitation ``mode`` (none: the
  mode the run was trained in), with another wave-passage ``delay`` if given,
  or a held-out designed ``input`` (its own seed, never the training input's).
  Without ``[tests]`` a study tests on the test halves in the training mode.

A model is trained once per training condition and scored on every test
condition. A TOML file::

    [study]
    name = "paper"
    seeds = [0]

    [data]
    waves = ["elcentro", "chichi", "kobe", "artificial"]
    modes = ["delayed"]
    snr_db = ["none"]

    [plants.linear]
    kind = "linear"

    [protocols.seed]
    train = "elcentro"

    [estimators.arx]
    type = "arx"
    na = 4

    [tests.seed]                 # the seed's test halves, as trained
    [tests.components]           # the same waves, two independent components
    mode = "components"
    [tests.designed]             # a held-out designed input
    input = "multisine"

A study may use a user's own records: name each in a ``[records.NAME]``
table (``file``, optional ``second``, ``units``, ``dt``; paths relative to
the configuration file) and use ``NAME`` in ``waves`` and ``train``
like a paper wave; shipped records (``kobe-nis090``) may be named too::

    [records.northridge]
    file = "records/RSN1063_NORTHR_RRS228.AT2"
    second = "records/RSN1063_NORTHR_RRS318.AT2"

    [data]
    waves = ["northridge", "elcentro"]

Errors name the file, the key and the valid options — before anything runs.
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import sys
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sysid import registry
from sysid.data import to_json
from sysid.experiments import INPUTS, MODES, DatasetConfig
from sysid.plant import Plant
from sysid.waves.paper import PAPER_WAVES
from sysid.waves.sources import check_name

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "ConfigError",
    "EstimatorSpec",
    "PlantSpec",
    "ProtocolSpec",
    "RecordSpec",
    "StudyConfig",
    "TestSpec",
    "load_config",
]

DATA_KEYS = {"dt", "duration", "split", "waves", "modes", "snr_db", "delay", "pga", "highpass_hz",
             "lowpass_hz"}  # fmt: skip


class ConfigError(ValueError):
    """A study configuration is invalid; the message names the file, key and valid options."""


def _where(source: str | None, key: str) -> str:
    return f"{source}: [{key}]" if source else f"[{key}]"


@dataclass(frozen=True)
class PlantSpec:
    """A named plant variant: its registered ``kind`` and the options of its factory."""

    name: str
    kind: str = "linear"
    overrides: Mapping[str, Any] = field(default_factory=dict)

    def build(self) -> Plant:
        """The plant object, made by the registry (:func:`sysid.registry.create_plant`).

        Built once per process for the same kind and options (plants are not
        changed by simulating them).
        """
        key = to_json({"kind": self.kind, "overrides": dict(self.overrides)})
        plant = _PLANTS.get(key)
        if plant is None:
            plant = registry.create_plant(self.kind, **dict(self.overrides))
            if len(_PLANTS) > 32:
                _PLANTS.clear()
            _PLANTS[key] = plant
        return plant


_PLANTS: dict[str, Plant] = {}


@dataclass(frozen=True)
class ProtocolSpec:
    """How estimators are trained: on one wave's training half, or on a designed input.

    ``settings`` of a wave protocol: ``mode`` and ``delay``, the excitation
    relation of the training wave (default: the study's); of a designed one:
    its ``duration``, ``amplitude``, ``band``, ``levels``. Either may restrict
    the study's noise levels it is trained at (``noise_levels``).
    """

    name: str
    train: str | None = None
    input: str | None = None
    settings: Mapping[str, Any] = field(default_factory=dict)

    @property
    def label(self) -> str:
        """Short human-readable name of the protocol, used in reports."""
        if self.train is not None:
            mode = self.settings.get("mode")
            return f"trained on the training half of {self.train}" + (f" ({mode})" if mode else "")
        return f"trained on a designed identification input ({self.input})"

    @property
    def noise_levels(self) -> list[float | None] | None:
        """The study's noise levels this protocol is trained at (None: all of them)."""
        levels = self.settings.get("noise_levels")
        if levels is None:
            return None
        return [_none(v) for v in levels]


#: Settings of a designed test input (``[tests.NAME] input = ...``).
DESIGNED_TEST_KEYS = {"duration", "amplitude", "band", "levels", "level_seconds", "seed"}
#: Offset added to a run's seed for a designed test input: never the training input's seed.
HELD_OUT_SEED = 1000


@dataclass(frozen=True)
class TestSpec:
    """A test condition: the waves' test halves in a mode (and delay), or a designed input.

    ``mode=None`` means the mode the run was trained in (the seed's test);
    ``input`` names a designed input (``noise``, ``multisine``, ``prbs``),
    generated with the run's seed plus :data:`HELD_OUT_SEED` unless
    ``settings`` give a ``seed``.
    """

    __test__ = False  # not a pytest test class

    name: str
    mode: str | None = None
    delay: float | None = None
    input: str | None = None
    settings: Mapping[str, Any] = field(default_factory=dict)

    @property
    def is_designed(self) -> bool:
        """True for a designed input, False for the waves' test halves."""
        return self.input is not None

    @property
    def label(self) -> str:
        """Short human-readable description, used in reports."""
        if self.input is not None:
            return f"held-out designed input ({self.input})"
        mode = self.mode or "as trained"
        delay = f", delay {self.delay:g} s" if self.delay is not None else ""
        return f"test halves, {mode}{delay}"


#: The test condition of a study that declares none.
DEFAULT_TESTS = (TestSpec("as-trained"),)


@dataclass(frozen=True)
class EstimatorSpec:
    """A named estimator: its registry ``type`` and hyperparameters."""

    name: str
    type: str
    params: Mapping[str, Any] = field(default_factory=dict)


#: Estimator parameters that are orders or lengths in samples (checked against the data's length).
ORDER_PARAMS = ("na", "nb", "nc", "nd", "nf", "nk", "order", "horizon", "window", "max_order")

#: Keys of a ``[records.NAME]`` table.
RECORD_KEYS = {"file", "second", "units", "dt"}


@dataclass(frozen=True)
class RecordSpec:
    """A user's record file, named for the study's ``waves`` (``[records.NAME]``).

    ``file`` (and ``second``, the second horizontal component for
    ``components`` mode) are paths, relative to the configuration file;
    ``units`` and ``dt`` for text files that do not state them
    (:func:`sysid.waves.read`).
    """

    name: str
    file: str
    second: str | None = None
    units: str | None = None
    dt: float | None = None

    def source(self) -> Any:
        """The :class:`~sysid.waves.WaveSource` of the record (reads the files)."""
        from sysid import waves

        return waves.resolve(
            Path(self.file), second=Path(self.second) if self.second else None, name=self.name,
            units=self.units, dt=self.dt,
        )  # fmt: skip

    def to_run(self) -> dict[str, Any]:
        """What a run stores of the record: the files, options and a digest of the samples."""
        return {**dataclasses.asdict(self), "digest": self.source().digest()}


@dataclass(frozen=True)
class StudyConfig:
    """A whole study (module docstring); build with :func:`load_config` or directly."""

    name: str
    plants: tuple[PlantSpec, ...]
    protocols: tuple[ProtocolSpec, ...]
    estimators: tuple[EstimatorSpec, ...]
    waves: tuple[str, ...] = tuple(PAPER_WAVES)
    modes: tuple[str, ...] = ("delayed",)
    snr_db: tuple[float | None, ...] = (None,)
    seeds: tuple[int, ...] = (0,)
    data: Mapping[str, Any] = field(default_factory=dict)
    n_jobs: int = 1
    source: str | None = None
    tests: tuple[TestSpec, ...] = DEFAULT_TESTS
    records: tuple[RecordSpec, ...] = ()

    def wave_names(self) -> list[str]:
        """Names a wave may have here: the paper waves, the shipped records and ``[records]``."""
        from sysid.waves.records import RECORDS

        return [*PAPER_WAVES, *RECORDS, *(r.name for r in self.records)]

    def validate(self) -> None:
        """Check everything that can be checked without running; raise :class:`ConfigError`."""
        self._validate_study()
        self._validate_data()
        for plant in self.plants:
            self._validate_plant(plant)
        for protocol in self.protocols:
            self._validate_protocol(protocol)
        for estimator in self.estimators:
            self._validate_estimator(estimator)
        names = [t.name for t in self.tests]
        if not names or len(set(names)) != len(names):
            raise ConfigError(f"{self.source or 'study'}: [tests] need distinct names; got {names}")
        for name in names:
            try:
                check_name(name, "[tests] name")
            except ValueError as exc:
                raise ConfigError(f"{self.source or 'study'}: {exc}") from None
        for test in self.tests:
            self._validate_test(test)

    def _validate_designed(self, settings: Mapping[str, Any], where: str) -> None:
        """Values of a designed input's settings (protocol or test), before anything runs."""

        def number(key: str, low: float, *, strict: bool = True) -> float | None:
            v = settings.get(key)
            if v is None:
                return None
            ok = isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)
            if not ok or (v <= low if strict else v < low):
                raise ConfigError(f"{where} {key} must be a number {'>' if strict else '>='} "
                                  f"{low:g}; got {v!r}")  # fmt: skip
            return float(v)

        number("duration", 0.0)
        number("amplitude", 0.0)
        number("level_seconds", 0.0)
        nyquist = 0.5 / float(self.data.get("dt", DatasetConfig().dt))
        for key, (lo_min, hi_max) in (("band", (0.0, nyquist)), ("levels", (0.0, 1.0))):
            v = settings.get(key)
            if v is None:
                continue
            pair = isinstance(v, (list, tuple)) and len(v) == 2 and all(
                isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)
                for x in v
            )  # fmt: skip
            if (
                not pair
                or not (lo_min <= v[0] <= v[1] <= hi_max)
                or (key == "levels" and v[0] <= 0)
            ):
                what = (
                    f"[low, high] Hz with 0 <= low <= high <= {hi_max:g} (Nyquist)"
                    if key == "band"
                    else "[low, high] with 0 < low <= high <= 1 (fractions of the amplitude)"
                )
                raise ConfigError(f"{where} {key} must be {what}; got {v!r}")
        seed = settings.get("seed")
        if seed is not None and (isinstance(seed, bool) or not isinstance(seed, int)):
            raise ConfigError(f"{where} seed must be an integer; got {seed!r}")

    def _validate_test(self, t: TestSpec) -> None:
        key = f"tests.{t.name}"
        where = _where(self.source, key)
        if t.name == "train":
            raise ConfigError(f"{where} 'train' names the training data; choose another name")
        if t.input is not None:
            if t.mode is not None or t.delay is not None:
                raise ConfigError(f"{where} a designed input takes no mode or delay")
            if t.input not in INPUTS:
                raise ConfigError(f"{where} input = {t.input!r}; valid: {list(INPUTS)}")
            unknown = sorted(set(t.settings) - DESIGNED_TEST_KEYS)
            if unknown:
                raise ConfigError(
                    f"{where} unknown keys {unknown}; valid: "
                    f"{['input', *sorted(DESIGNED_TEST_KEYS)]}"
                )
            self._validate_designed(t.settings, where)
            return
        if t.settings:
            raise ConfigError(
                f"{where} unknown keys {sorted(t.settings)}; valid: ['delay', 'input', 'mode']"
            )
        if t.mode is not None and t.mode not in MODES:
            raise ConfigError(f"{where} mode = {t.mode!r}; valid: {list(MODES)}")
        if t.delay is not None and (
            isinstance(t.delay, bool) or not isinstance(t.delay, (int, float)) or t.delay < 0
        ):
            raise ConfigError(f"{where} delay must be >= 0 s; got {t.delay!r}")

    def _validate_study(self) -> None:
        src = self.source
        if not self.name or not isinstance(self.name, str):
            raise ConfigError(f"{_where(src, 'study')} name must be a non-empty string")
        try:
            check_name(self.name, "study name")
        except ValueError as exc:
            raise ConfigError(f"{_where(src, 'study')} {exc}") from None
        for key, items in (
            ("plants", self.plants),
            ("protocols", self.protocols),
            ("estimators", self.estimators),
        ):
            if not items:
                raise ConfigError(f"{src or 'study'}: no [{key}] given; a study needs at least one")
            names = [i.name for i in items]
            if len(set(names)) != len(names):
                raise ConfigError(f"{src or 'study'}: repeated names in [{key}]: {names}")
            for item in items:  # names reach file names (figures, tables)
                try:
                    check_name(item.name, f"[{key}] name")
                except ValueError as exc:
                    raise ConfigError(f"{src or 'study'}: {exc}") from None
        if not self.seeds:
            raise ConfigError(f"{_where(src, 'study')} seeds is empty: a study needs one seed")
        for seed in self.seeds:
            if isinstance(seed, bool) or not isinstance(seed, int):
                raise ConfigError(f"{_where(src, 'study')} seeds must be integers; got {seed!r}")
        if isinstance(self.n_jobs, bool) or not isinstance(self.n_jobs, int) or self.n_jobs == 0:
            raise ConfigError(
                f"{_where(src, 'study')} n_jobs must be a non-zero integer; got {self.n_jobs!r}"
            )

    def _validate_data(self) -> None:
        src = self.source
        for r in self.records:
            self._validate_record(r)
        valid = self.wave_names()
        unknown = [w for w in self.waves if w not in valid]
        if unknown or not self.waves:
            raise ConfigError(
                f"{_where(src, 'data')} waves {unknown or '[]'} are not paper waves, shipped "
                f"records or [records] of this study; valid: {valid}"
            )
        if len(set(self.waves)) != len(self.waves):
            raise ConfigError(f"{_where(src, 'data')} waves repeat a name: {list(self.waves)}")
        bad = [m for m in self.modes if m not in MODES]
        if bad or not self.modes:
            raise ConfigError(f"{_where(src, 'data')} modes {bad or '[]'}: valid: {list(MODES)}")
        for s in self.snr_db:
            if s is not None and (
                isinstance(s, bool) or not isinstance(s, (int, float)) or not math.isfinite(s)
            ):
                raise ConfigError(
                    f"{_where(src, 'data')} snr_db entries must be finite numbers (dB) or "
                    f"'none'; got {s!r}"
                )
        if not self.snr_db:
            raise ConfigError(f"{_where(src, 'data')} snr_db is empty; give at least one level")
        extra = sorted(set(self.data) - (DATA_KEYS - {"waves", "modes", "snr_db"}))
        if extra:
            raise ConfigError(
                f"{_where(src, 'data')} unknown keys {extra}; valid: {sorted(DATA_KEYS)}"
            )
        try:
            self.dataset_config().validate()
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{_where(src, 'data')} {exc}") from None

    def _validate_record(self, r: RecordSpec) -> None:
        where = _where(self.source, f"records.{r.name}")
        from sysid.waves.records import RECORDS

        try:
            check_name(r.name, "record name")
        except ValueError as exc:
            raise ConfigError(f"{where} {exc}") from None
        if r.name in PAPER_WAVES or r.name in RECORDS:
            raise ConfigError(f"{where} {r.name!r} is a built-in wave's name; choose another")
        try:
            r.source()
        except (OSError, ValueError, TypeError) as exc:
            raise ConfigError(f"{where} {exc}") from None

    def dataset_config(self, **changes: Any) -> DatasetConfig:
        """The ``[data]`` settings as a :class:`~sysid.experiments.DatasetConfig`."""
        return DatasetConfig(**{**dict(self.data), **changes})

    def _validate_plant(self, p: PlantSpec) -> None:
        key = f"plants.{p.name}"
        kinds = registry.available_plants()
        if p.kind not in kinds:
            raise ConfigError(f"{_where(self.source, key)} kind = {p.kind!r}; valid: {kinds}")
        try:
            p.build()
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{_where(self.source, key)} {exc}") from None

    def _validate_protocol(self, p: ProtocolSpec) -> None:
        key = f"protocols.{p.name}"
        if (p.train is None) == (p.input is None):
            raise ConfigError(
                f"{_where(self.source, key)} give exactly one of train = WAVE (the seed's "
                "protocol) or input = 'noise'|'multisine'|'prbs' (a designed input)"
            )
        where = _where(self.source, key)
        if p.train is not None and p.train not in self.wave_names():
            raise ConfigError(f"{where} train = {p.train!r}; valid: {self.wave_names()}")
        if p.train is not None:
            allowed = {"mode", "delay", "noise_levels"}
            first = "train"
            mode = p.settings.get("mode")
            if mode is not None and mode not in MODES:
                raise ConfigError(f"{where} mode = {mode!r}; valid: {list(MODES)}")
            delay = p.settings.get("delay")
            if delay is not None and (
                isinstance(delay, bool) or not isinstance(delay, (int, float)) or delay < 0
            ):
                raise ConfigError(f"{where} delay must be >= 0 s; got {delay!r}")
        else:
            if p.input not in INPUTS:
                raise ConfigError(f"{where} input = {p.input!r}; valid: {list(INPUTS)}")
            allowed = {"duration", "amplitude", "band", "levels", "level_seconds", "noise_levels"}
            first = "input"
        unknown = sorted(set(p.settings) - allowed)
        if unknown:
            raise ConfigError(
                f"{where} unknown keys {unknown}; valid: {[first, *sorted(allowed)]}"
                + (" (the noise level is set by [data] snr_db)" if "snr_db" in unknown else "")
            )
        if p.input is not None:
            self._validate_designed(p.settings, where)
        levels = p.noise_levels
        if levels is not None:
            bad = [v for v in levels if v not in self.snr_db]
            if bad or not levels:
                raise ConfigError(
                    f"{where} noise_levels {bad or '[]'} are not among the study's snr_db "
                    f"{['none' if v is None else v for v in self.snr_db]}"
                )

    def _validate_estimator(self, e: EstimatorSpec) -> None:
        key = f"estimators.{e.name}"
        if e.type not in registry.available():
            raise ConfigError(
                f"{_where(self.source, key)} type = {e.type!r} is not an estimator; "
                f"valid: {registry.available()}"
            )
        try:
            est = registry.create(e.type, **dict(e.params))
            est._validate_params()  # what can be checked without data
        except (TypeError, ValueError) as exc:
            raise ConfigError(f"{_where(self.source, key)} {exc}") from None
        cfg = self.dataset_config()
        n_total = round(cfg.duration / cfg.dt)
        n_train = cfg.split if isinstance(cfg.split, int) else round(cfg.split * n_total)
        for name in ORDER_PARAMS:
            value = e.params.get(name)
            values = [value] if isinstance(value, int) and not isinstance(value, bool) else (
                [v for v in value if isinstance(v, int)] if isinstance(value, list) else []
            )  # fmt: skip
            if any(v >= n_train // 2 for v in values):
                raise ConfigError(
                    f"{_where(self.source, key)} {name} = {value!r} is not shorter than half the "
                    f"training data ({n_train} samples at dt = {cfg.dt:g} s)"
                )

    def to_dict(self) -> dict[str, Any]:
        """The configuration as plain data (what the hash is taken of)."""
        d = dataclasses.asdict(self)
        d.pop("source")
        return d

    @property
    def hash(self) -> str:
        """Stable hash of the configuration: results are stored under it."""
        return hashlib.sha256(to_json(self.to_dict()).encode()).hexdigest()[:16]


# ------------------------------------------------------------------ TOML
def _table(doc: Mapping[str, Any], key: str, source: str) -> Mapping[str, Any]:
    value = doc.get(key, {})
    if not isinstance(value, Mapping):
        raise ConfigError(f"{source}: [{key}] must be a table")
    return value


def _none(v: Any) -> Any:
    return None if isinstance(v, str) and v.lower() == "none" else v


def load_config(path: str | Path) -> StudyConfig:
    """Read and validate a study TOML file (module docstring for its layout)."""
    path = Path(path)
    source = str(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileNotFoundError(f"no such study configuration: {source!r}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML ({exc})") from None
    allowed = {"study", "data", "plants", "protocols", "estimators", "tests", "records"}
    unknown = sorted(set(doc) - allowed)
    if unknown:
        raise ConfigError(f"{source}: unknown tables {unknown}; valid: {sorted(allowed)}")
    study = _table(doc, "study", source)
    extra = sorted(set(study) - {"name", "seeds", "n_jobs"})
    if extra:
        raise ConfigError(
            f"{source}: [study] unknown keys {extra}; valid: ['n_jobs', 'name', 'seeds']"
        )
    data = dict(_table(doc, "data", source))
    extra = sorted(set(data) - DATA_KEYS)
    if extra:
        raise ConfigError(f"{source}: [data] unknown keys {extra}; valid: {sorted(DATA_KEYS)}")
    waves = data.pop("waves", list(PAPER_WAVES))
    modes = data.pop("modes", ["delayed"])
    snr_list = data.pop("snr_db", ["none"])
    for key, value in (("waves", waves), ("modes", modes), ("snr_db", snr_list)):
        if not isinstance(value, list):
            raise ConfigError(
                f"{source}: [data] {key} must be a list (e.g. {key} = [{value!r}]); got {value!r}"
            )
    snr = [_none(s) for s in snr_list]
    seeds = study.get("seeds", [0])
    if not isinstance(seeds, list):
        raise ConfigError(
            f"{source}: [study] seeds must be a list of integers (e.g. seeds = [{seeds!r}]); "
            f"got {seeds!r}"
        )
    data = {k: _none(v) for k, v in data.items()}
    plants = []
    for name, spec in _table(doc, "plants", source).items():
        if not isinstance(spec, Mapping):
            raise ConfigError(f"{source}: [plants.{name}] must be a table")
        spec = dict(spec)
        kind = spec.pop("kind", "linear")
        plants.append(PlantSpec(name=name, kind=kind, overrides=spec))
    protocols = []
    for name, spec in _table(doc, "protocols", source).items():
        if not isinstance(spec, Mapping):
            raise ConfigError(f"{source}: [protocols.{name}] must be a table")
        spec = dict(spec)
        protocols.append(
            ProtocolSpec(
                name=name,
                train=spec.pop("train", None),
                input=spec.pop("input", None),
                settings=spec,
            )
        )
    estimators = []
    for name, spec in _table(doc, "estimators", source).items():
        if not isinstance(spec, Mapping) or "type" not in spec:
            raise ConfigError(
                f"{source}: [estimators.{name}] needs type = one of {registry.available()}"
            )
        spec = dict(spec)
        estimators.append(EstimatorSpec(name=name, type=spec.pop("type"), params=spec))
    tests = []
    for name, spec in _table(doc, "tests", source).items():
        if not isinstance(spec, Mapping):
            raise ConfigError(f"{source}: [tests.{name}] must be a table")
        spec = dict(spec)
        tests.append(
            TestSpec(
                name=name, mode=spec.pop("mode", None), delay=spec.pop("delay", None),
                input=spec.pop("input", None), settings=spec,
            )
        )  # fmt: skip
    records = []
    for name, spec in _table(doc, "records", source).items():
        if not isinstance(spec, Mapping) or "file" not in spec:
            raise ConfigError(f"{source}: [records.{name}] needs file = PATH (relative to {path})")
        extra = sorted(set(spec) - RECORD_KEYS)
        if extra:
            raise ConfigError(
                f"{source}: [records.{name}] unknown keys {extra}; valid: {sorted(RECORD_KEYS)}"
            )
        files = {}
        for key in ("file", "second"):
            value = spec.get(key)
            if value is not None and not isinstance(value, str):
                raise ConfigError(f"{source}: [records.{name}] {key} must be a path string")
            files[key] = str((path.parent / value).resolve()) if value else None
        records.append(
            RecordSpec(
                name=name, file=str(files["file"]), second=files["second"],
                units=spec.get("units"), dt=spec.get("dt"),
            )
        )  # fmt: skip
    cfg = StudyConfig(
        records=tuple(records),
        name=study.get("name", path.stem), plants=tuple(plants), protocols=tuple(protocols),
        estimators=tuple(estimators), waves=tuple(waves), modes=tuple(modes), snr_db=tuple(snr),
        seeds=tuple(seeds), data=data, n_jobs=study.get("n_jobs", 1),
        source=source, tests=tuple(tests) or DEFAULT_TESTS,
    )  # fmt: skip
    cfg.validate()
    return cfg
