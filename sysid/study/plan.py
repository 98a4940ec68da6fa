"""The plan of a study: its configuration expanded into runs, each a frozen typed value.

A **run** (:class:`RunSpec`) is one model on one training condition — plant,
excitation mode, noise level, seed and training protocol — with everything
its datasets and its scores depend on: the study's data settings, waves,
records and test conditions, and the package version. It is made once, from
the configuration, by :func:`expand`; its hash (of its JSON text,
:mod:`sysid.study.codec`) is its key in the results store, so a run already
there is skipped.

The model of a run is an estimator (:class:`~sysid.study.config.EstimatorSpec`)
or a **reference** (:class:`ReferenceSpec`), which needs no fitting: the
identity baseline ŷ = u on every plant with as many outputs as inputs, and
the reference model each plant offers through the plant protocol
(:meth:`sysid.plant.Plant.reference_model`: a linear plant's own noise-free
response, a nonlinear plant's linearisation).
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, replace
from functools import cached_property
from typing import Literal

from sysid import __version__
from sysid.experiments import DatasetConfig
from sysid.study.codec import dumps
from sysid.study.config import (
    DEFAULT_TESTS,
    EstimatorSpec,
    PlantSpec,
    ProtocolSpec,
    RecordSpec,
    ReplicationSpec,
    StudyConfig,
    TestSpec,
)
from sysid.waves.sources import WaveSource

__all__ = ["IDENTITY", "REFERENCES", "RecordRun", "ReferenceSpec", "RunSpec", "expand"]

#: Names of the references of the toolkit's plants (a plant may name its own).
REFERENCES = ("identity", "true model", "linearised plant")
#: The reference that every plant has: ŷ = u.
IDENTITY = "identity"


@dataclass(frozen=True)
class ReferenceSpec:
    """A reference run's model: the identity ŷ = u (``kind="identity"``) or the plant's own.

    ``exact``: the reference *is* the data-generating system (a linear plant's
    noise-free response), so its errors against the clean outputs are zero.
    """

    name: str
    kind: Literal["identity", "plant"]
    description: str
    exact: bool


@dataclass(frozen=True)
class RecordRun:
    """A user's record as a run keeps it: the files and options, and a digest of the samples."""

    record: RecordSpec
    digest: str


@dataclass(frozen=True)
class RunSpec:
    """Everything that determines one run (module docstring); its :attr:`hash` is its key."""

    study: str
    plant: PlantSpec
    excitation: str
    snr_db: float | None
    seed: int
    protocol: ProtocolSpec
    model: EstimatorSpec | ReferenceSpec
    data: DatasetConfig
    waves: tuple[str, ...]
    tests: tuple[TestSpec, ...] = DEFAULT_TESTS
    records: tuple[RecordRun, ...] = ()
    replications: tuple[ReplicationSpec, ...] = ()
    version: str = __version__

    @cached_property
    def hash(self) -> str:
        """Stable hash of the run's JSON text: a stored run with this hash is skipped."""
        return hashlib.sha256(dumps(self).encode()).hexdigest()[:20]

    @property
    def name(self) -> str:
        """The model's name (an estimator's, or a reference's)."""
        return self.model.name

    @property
    def is_reference(self) -> bool:
        """True for the identity baseline and the plant's reference model."""
        return isinstance(self.model, ReferenceSpec)

    @property
    def is_identity(self) -> bool:
        """True for the identity baseline ŷ = u."""
        return isinstance(self.model, ReferenceSpec) and self.model.kind == "identity"

    @property
    def label(self) -> str:
        """``model on plant/protocol, mode, SNR, seed``: what a progress bar calls the run."""
        snr = "clean" if self.snr_db is None else f"{self.snr_db:g} dB"
        return (
            f"{self.name} on {self.plant.name}/{self.protocol.name}, {self.excitation}, {snr}, "
            f"seed {self.seed}"
        )

    def test(self, name: str) -> TestSpec:
        """The run's test condition ``name``."""
        return next(t for t in self.tests if t.name == name)

    def wave(self, name: str) -> str | WaveSource:
        """What :func:`sysid.waves.resolve` takes for the wave ``name`` of this run.

        A user's record is read again and checked against the digest taken when
        the study was planned.
        """
        rec = next((r for r in self.records if r.record.name == name), None)
        if rec is None:
            return name
        source: WaveSource = rec.record.source()
        if source.digest() != rec.digest:
            raise ValueError(
                f"record {name!r} ({rec.record.file}) has changed since the study was configured"
            )
        return source


def references(plant: PlantSpec) -> list[ReferenceSpec]:
    """The reference runs of a plant: the identity baseline ŷ = u (when it has as many outputs
    as inputs) and the plant's reference model (when it offers one)."""
    built = plant.build()
    out = []
    if len(built.input_names) == len(built.output_names):
        out.append(ReferenceSpec(IDENTITY, "identity", "ŷ = u", exact=False))
    ref = built.reference_model()
    if ref is not None:
        out.append(ReferenceSpec(ref.name, "plant", ref.description, exact=ref.exact))
    return out


def _stochastic(e: EstimatorSpec) -> bool:
    """Whether the estimator ``e`` names starts from a random initialisation (tag stochastic)."""
    from sysid import registry
    from sysid.tags import get_tags

    return get_tags(registry.create(e.type, **e.params.to_dict())).stochastic


def _as_run(model: EstimatorSpec | ReferenceSpec) -> EstimatorSpec | ReferenceSpec:
    """The model as a run keeps it: an estimator without the study's restrictions (its
    ``protocols`` and ``seeds`` say which runs exist, not what a run is: another draw added
    leaves the runs already stored as they are)."""
    if isinstance(model, EstimatorSpec):
        return replace(model, protocols=None, seeds=None)
    return model


def expand(cfg: StudyConfig) -> list[RunSpec]:
    """All runs of a study, in a stable order: per training condition, references first.

    Every seed is an independent repetition of a noisy training condition: a new
    noise draw on the training and the test data, a new realisation of a designed
    input and of a synthesised wave (the data's seed), and a new initialisation
    of a random-start estimator (one that takes a ``random_state``: tag
    ``stochastic``). A training condition without noise has nothing to draw:
    a deterministic fit (and every reference) runs on the first seed only — it
    would repeat itself bit for bit — while a random-start estimator runs on
    every seed, each a new initialisation on the same data. An estimator's own
    ``protocols`` and ``seeds`` (:class:`~sysid.study.config.EstimatorSpec`)
    restrict its runs to those (a deterministic fit without noise runs on the
    first of its seeds).
    """
    cfg.validate()
    used = set(cfg.waves) | {p.train for p in cfg.protocols if p.train}
    used |= {r.wave for r in cfg.replications}
    records = tuple(
        RecordRun(r, r.source().digest()) for r in cfg.records if r.name in used
    )  # fmt: skip
    runs = []
    random_start = {e.name for e in cfg.estimators if _stochastic(e)}  # new starts, noise-free too

    def drawn(model: EstimatorSpec | ReferenceSpec, protocol: str, noisy: bool, seed: int) -> bool:
        """Whether ``model`` trains under ``protocol`` on ``seed``: every seed it runs on when
        the condition is noisy or it starts at random, else its first one only."""
        if isinstance(model, ReferenceSpec):
            return noisy or seed == cfg.seeds[0]
        mine = [s for s in cfg.seeds if model.runs_on(protocol, s)]
        return seed in mine and (noisy or model.name in random_start or seed == mine[0])

    for plant in cfg.plants:
        models: list[EstimatorSpec | ReferenceSpec] = [*references(plant), *cfg.estimators]
        for excitation in cfg.modes:
            for snr in cfg.snr_db:
                for seed in cfg.seeds:
                    for protocol in cfg.protocols:
                        if protocol.noise_levels is not None and snr not in protocol.noise_levels:
                            continue
                        runs += [
                            RunSpec(
                                study=cfg.name,
                                plant=plant,
                                excitation=excitation,
                                snr_db=snr,
                                seed=seed,
                                protocol=protocol,
                                model=_as_run(model),
                                data=cfg.data,
                                waves=cfg.waves,
                                tests=cfg.tests,
                                records=records,
                                replications=cfg.replications,
                            )
                            for model in models
                            if drawn(model, protocol.name, snr is not None, seed)
                        ]
    return runs
