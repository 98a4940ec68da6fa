"""Declaring a comparative study: in Python or in a TOML file, validated before any run.

A study is the product of

* **plants** — named plant variants: ``kind`` is a registered plant
  (:func:`sysid.registry.available_plants`), the other keys are its options;
* **excitation modes** (the input relation of the wave data,
  :mod:`sysid.experiments`), **noise levels** (SNR in dB, or none) and
  **seeds**;
* **protocols** — how the estimators are trained: on the training part of one
  wave (``train = WAVE``, in the study's input relation unless ``mode`` or
  ``delay`` say otherwise) or on a designed identification input (``input =
  "noise" | "multisine" | "prbs"`` with its settings);
* **estimators** — registry names with hyperparameters;
* **tests** — the test conditions every trained model is scored on, apart
  from the training conditions: the test parts of the waves in an input
  relation (none: the one the run was trained in), or a held-out designed
  ``input`` (its own seed, never the training input's). Without ``[tests]`` a
  study tests on the waves' test parts as trained.

A model is trained once per training condition (plant x protocol x noise
level x mode x seed) and scored on every test condition. A TOML file::

    [study]
    name = "example"
    seeds = [0]

    [data]
    waves = ["elcentro", "kobe"]
    modes = ["components"]
    snr_db = ["none", 30]

    [plants.table]
    kind = "linear"

    [protocols.waves]
    train = "elcentro"

    [estimators.arx]
    type = "arx"
    na = 4

    [tests.as-trained]           # the waves' test parts, in the relation trained in
    [tests.same]                 # the same waves, every input given the same signal
    mode = "same"
    [tests.designed]             # a held-out designed input
    input = "multisine"

A study may declare drive-iteration targets (``[replication.NAME]``: a
``wave``, the tables' relation ``mode``, ``iterations``, ``tolerance_db``,
``gain``; :class:`ReplicationSpec`): every model drives its plant to
replicate them (:mod:`sysid.replication`).

A study may use a user's own records: name each in a ``[records.NAME]``
table (``file``, optional ``second``, ``units``, ``dt``; paths relative to
the configuration file) and use ``NAME`` in ``waves`` and ``train`` like a
shipped wave.

The tables are read by their dataclasses (:mod:`sysid.study.schema`: the
fields are the keys) and checked against the registries and the data
(:mod:`sysid.study.validate`). Errors name the file, the key and the valid
options — before anything runs.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from sysid import registry
from sysid.experiments import DatasetConfig
from sysid.plant import Plant
from sysid.study.codec import Params, dumps
from sysid.study.schema import ConfigError, read_table, where
from sysid.waves.paper import PAPER_WAVES

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover - Python 3.10
    import tomli as tomllib

__all__ = [
    "DEFAULT_TESTS",
    "HELD_OUT_SEED",
    "ConfigError",
    "DesignSpec",
    "EstimatorSpec",
    "PlantSpec",
    "ProtocolSpec",
    "RecordSpec",
    "ReplicationSpec",
    "StudyConfig",
    "TestSpec",
    "load_config",
]

_NAME = {"toml": False}  # a table's name is its key, not one of its values

#: Offset added to a run's seed for a designed test input: never the training input's seed.
HELD_OUT_SEED = 1000


@dataclass(frozen=True)
class PlantSpec:
    """A named plant variant: its registered ``kind`` and the options of its factory."""

    name: str = field(metadata=_NAME)
    kind: str = "linear"
    options: Params = field(default_factory=Params, metadata={"rest": True})

    def build(self) -> Plant:
        """The plant, made by the registry (:func:`sysid.registry.create_plant`), cached."""
        key = dumps((self.kind, self.options))
        plant = _PLANTS.get(key)
        if plant is None:
            plant = registry.create_plant(self.kind, **self.options.to_dict())
            if len(_PLANTS) > 32:
                _PLANTS.clear()
            _PLANTS[key] = plant
        return plant


_PLANTS: dict[str, Plant] = {}


@dataclass(frozen=True)
class DesignSpec:
    """A designed identification input and its settings (None: the default).

    ``input`` is ``noise``, ``multisine`` or ``prbs``
    (:func:`sysid.experiments.identification_experiment`); ``duration`` (s,
    default half the study's record length), ``amplitude`` (g peak), ``band``
    (Hz), ``levels`` (fractions of the amplitude), ``level_seconds`` (s).
    ``seed`` — test inputs only — replaces the run's seed plus
    :data:`HELD_OUT_SEED`.
    """

    input: str
    duration: float | None = None
    amplitude: float | None = None
    band: tuple[float, float] | None = field(
        default=None, metadata={"words": "[low, high] Hz (two numbers)"}
    )
    levels: tuple[float, float] | None = field(
        default=None, metadata={"words": "[low, high] (two fractions of the amplitude)"}
    )
    level_seconds: float | None = None
    seed: int | None = None


@dataclass(frozen=True)
class ProtocolSpec:
    """How estimators are trained: on one wave's training part, or on a designed input.

    A wave protocol (``train``) may set its own input relation (``mode``,
    ``delay``; default: the study's); a designed one has its ``design``.
    Either may restrict the study's noise levels it is trained at
    (``noise_levels``; None: all of them).
    """

    name: str = field(metadata=_NAME)
    train: str | None = None
    mode: str | None = None
    delay: float | None = None
    design: DesignSpec | None = field(default=None, metadata=_NAME)
    noise_levels: tuple[float | None, ...] | None = None

    @property
    def input(self) -> str | None:
        """The kind of designed input (None for a wave protocol)."""
        return None if self.design is None else self.design.input


@dataclass(frozen=True)
class TestSpec:
    """A test condition: the waves' test parts in an input relation, or a designed input.

    ``mode=None`` means the relation the run was trained in; ``delay`` another
    delay between the inputs; ``design`` a held-out designed input, generated
    with the run's seed plus :data:`HELD_OUT_SEED` unless it gives a ``seed``.
    """

    __test__ = False  # not a pytest test class

    name: str = field(metadata=_NAME)
    mode: str | None = None
    delay: float | None = None
    design: DesignSpec | None = field(default=None, metadata=_NAME)

    @property
    def input(self) -> str | None:
        """The kind of designed input (None for the waves' test parts)."""
        return None if self.design is None else self.design.input

    @property
    def is_designed(self) -> bool:
        """True for a designed input, False for the waves' test parts."""
        return self.design is not None


#: The test condition of a study that declares none.
DEFAULT_TESTS = (TestSpec("as-trained"),)


@dataclass(frozen=True)
class EstimatorSpec:
    """A named estimator: its registry ``type`` and hyperparameters; ``protocols`` and ``seeds``
    restrict the conditions it trains on (None: all), the study's keys, not part of a run."""

    name: str = field(metadata=_NAME)
    type: str = ""
    params: Params = field(default_factory=Params, metadata={"rest": True})
    protocols: tuple[str, ...] | None = None
    seeds: tuple[int, ...] | None = None

    def runs_on(self, protocol: str, seed: int) -> bool:
        """Whether the study trains this estimator under ``protocol`` with ``seed``."""
        return (self.protocols is None or protocol in self.protocols) and (
            self.seeds is None or seed in self.seeds
        )


@dataclass(frozen=True)
class RecordSpec:
    """A user's record file, named for the study's ``waves`` (``[records.NAME]``).

    ``file`` (and ``second``, the second horizontal component for
    ``components`` mode) are paths, relative to the configuration file;
    ``units`` and ``dt`` for text files that do not state them
    (:func:`sysid.waves.read`).
    """

    name: str = field(metadata=_NAME)
    file: str = ""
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


@dataclass(frozen=True)
class ReplicationSpec:
    """A target the study's models drive their plant to replicate (``[replication.NAME]``).

    The accelerations of ``wave`` over its first ``duration`` s, one per table
    (``mode``: ``components``, ``same``, or ``delayed`` by ``delay`` s); every
    model of the study (and the references) runs the drive iteration of
    :mod:`sysid.replication` on its run's plant with the run's sensor noise:
    ``iterations`` corrections at ``gain``, stopping at ``tolerance_db``.
    """

    name: str = field(metadata=_NAME)
    wave: str
    mode: str = "components"
    delay: float | None = None
    duration: float = 20.0
    iterations: int = 5
    tolerance_db: float = -25.0
    gain: float = 1.0


@dataclass(frozen=True)
class StudyConfig:
    """A whole study (module docstring); build with :func:`load_config` or directly.

    ``data`` holds the ``[data]`` settings of the wave datasets; a run's
    excitation mode, noise level and seed are its own.
    """

    name: str
    plants: tuple[PlantSpec, ...]
    protocols: tuple[ProtocolSpec, ...]
    estimators: tuple[EstimatorSpec, ...]
    waves: tuple[str, ...] = tuple(PAPER_WAVES)
    modes: tuple[str, ...] = ("delayed",)
    snr_db: tuple[float | None, ...] = (None,)
    seeds: tuple[int, ...] = (0,)
    data: DatasetConfig = field(default_factory=DatasetConfig)
    n_jobs: int = 1
    source: str | None = None
    tests: tuple[TestSpec, ...] = DEFAULT_TESTS
    records: tuple[RecordSpec, ...] = ()
    replications: tuple[ReplicationSpec, ...] = ()

    def wave_names(self) -> list[str]:
        """Names a wave may have here: the paper waves, the shipped records and ``[records]``."""
        from sysid.waves.records import RECORDS

        return [*PAPER_WAVES, *RECORDS, *(r.name for r in self.records)]

    def validate(self) -> None:
        """Check everything that can be checked without running; raise :class:`ConfigError`."""
        from sysid.study.validate import validate

        validate(self)


# ------------------------------------------------------------------ TOML
@dataclass(frozen=True)
class _StudyTable:
    name: str | None = None
    seeds: tuple[int, ...] = (0,)
    n_jobs: int = field(default=1, metadata={"words": "a positive integer or -1 (every core)"})


_WAVES = "a list of wave names: paper waves, shipped records or [records] of this study"


@dataclass(frozen=True)
class _DataTable:
    waves: tuple[str, ...] = field(default=tuple(PAPER_WAVES), metadata={"words": _WAVES})
    modes: tuple[str, ...] = ("delayed",)
    snr_db: tuple[float | None, ...] = (None,)
    settings: DatasetConfig = field(default_factory=DatasetConfig, metadata={"flatten": True})


@dataclass(frozen=True)
class _WaveTable:  # [protocols.NAME] train = ... and [tests.NAME]
    train: str | None = None
    mode: str | None = None
    delay: float | None = None
    noise_levels: tuple[float | None, ...] | None = None


@dataclass(frozen=True)
class _DesignedProtocolTable:
    design: DesignSpec = field(metadata={"flatten": True, "exclude": ("seed",)})
    noise_levels: tuple[float | None, ...] | None = None


_TABLES = (
    "study", "data", "plants", "protocols", "estimators", "tests", "records", "replication",
)  # fmt: skip


def _tables(doc: dict[str, Any], key: str, source: str) -> dict[str, Any]:
    value = doc.get(key, {})
    if not isinstance(value, dict):
        raise ConfigError(f"{source}: [{key}] must be a table")
    return value


def _protocol(name: str, table: Any, source: str) -> ProtocolSpec:
    at = where(source, f"protocols.{name}")
    if not isinstance(table, dict) or ("train" in table) == ("input" in table):
        raise ConfigError(
            f"{at} give exactly one of train = WAVE (the training part of a wave) or "
            "input = 'noise'|'multisine'|'prbs' (a designed input)"
        )
    hint = " (the noise level is set by [data] snr_db)" if "snr_db" in table else ""
    if "input" in table:
        designed = read_table(_DesignedProtocolTable, table, at, hint=hint)
        return ProtocolSpec(name, design=designed.design, noise_levels=designed.noise_levels)
    wave = read_table(_WaveTable, table, at, hint=hint)
    return ProtocolSpec(name, wave.train, wave.mode, wave.delay, None, wave.noise_levels)


def _test(name: str, table: Any, source: str) -> TestSpec:
    at = where(source, f"tests.{name}")
    if not isinstance(table, dict):
        raise ConfigError(f"{at} must be a table")
    if "input" not in table:
        valid = sorted({"mode", "delay", "input"})
        unknown = sorted(set(table) - set(valid))
        if unknown:
            raise ConfigError(f"{at} unknown keys {unknown}; valid: {valid}")
        wave = read_table(_WaveTable, table, at)
        return TestSpec(name, wave.mode, wave.delay)
    if "mode" in table or "delay" in table:
        raise ConfigError(f"{at} a designed input takes no mode or delay")
    return TestSpec(name, design=read_table(DesignSpec, table, at))


def _record(name: str, table: Any, path: Path) -> RecordSpec:
    at = where(str(path), f"records.{name}")
    if not isinstance(table, dict) or "file" not in table:
        raise ConfigError(f"{at} needs file = PATH (relative to {path})")
    spec = read_table(RecordSpec, table, at, fixed={"name": name})
    files = {}
    for key in ("file", "second"):
        value = getattr(spec, key)
        if value is not None and not value.strip():
            raise ConfigError(f"{at} {key} is empty; give a path")
        files[key] = str((path.parent / value).resolve()) if value else None
    return replace(spec, file=str(files["file"]), second=files["second"])


def load_config(path: str | Path) -> StudyConfig:
    """Read and validate a study TOML file (module docstring for its layout)."""
    path = Path(path)
    source = str(path)
    try:
        doc = tomllib.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise FileNotFoundError(f"no such study configuration: {source!r}") from None
    except UnicodeDecodeError as exc:
        raise ConfigError(f"{source}: not UTF-8 TOML text (at byte {exc.start})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError(f"{source}: not valid TOML ({exc})") from None
    unknown = sorted(set(doc) - set(_TABLES))
    if unknown:
        raise ConfigError(f"{source}: unknown tables {unknown}; valid: {sorted(_TABLES)}")
    study = read_table(_StudyTable, _tables(doc, "study", source), where(source, "study"))
    data = read_table(_DataTable, _tables(doc, "data", source), where(source, "data"))
    plants = tuple(
        read_table(PlantSpec, t, where(source, f"plants.{n}"), fixed={"name": n})
        for n, t in _tables(doc, "plants", source).items()
    )
    estimators = []
    for name, table in _tables(doc, "estimators", source).items():
        if not isinstance(table, dict) or not isinstance(table.get("type"), str):
            raise ConfigError(
                f"{where(source, f'estimators.{name}')} needs type = one of {registry.available()}"
            )
        at = where(source, f"estimators.{name}")
        estimators.append(read_table(EstimatorSpec, table, at, fixed={"name": name}))
    cfg = StudyConfig(
        name=path.stem if study.name is None else study.name,
        plants=plants,
        protocols=tuple(
            _protocol(n, t, source) for n, t in _tables(doc, "protocols", source).items()
        ),
        estimators=tuple(estimators),
        waves=data.waves,
        modes=data.modes,
        snr_db=data.snr_db,
        seeds=study.seeds,
        data=data.settings,
        n_jobs=study.n_jobs,
        source=source,
        tests=tuple(_test(n, t, source) for n, t in _tables(doc, "tests", source).items())
        or DEFAULT_TESTS,
        records=tuple(_record(n, t, path) for n, t in _tables(doc, "records", source).items()),
        replications=tuple(
            read_table(ReplicationSpec, t, where(source, f"replication.{n}"), fixed={"name": n})
            for n, t in _tables(doc, "replication", source).items()
        ),
    )
    cfg.validate()
    return cfg
