"""What one run produces and what the results store gives back: typed values.

:func:`~sysid.study.execution.execute` turns a :class:`~sysid.study.plan.RunSpec`
into a :class:`RunResult` — its scores, its arrays, its timings and warnings,
and a :class:`RunRecord` (the run, its status, tags and chosen orders) that the
store keeps as JSON (:mod:`sysid.study.codec`). The store reads a run back as
a :class:`StoredRun`; the report reads only these types.

Each :class:`Score` is one number: a metric of one output, in one prediction
mode, on one dataset (a test condition's wave, or the training data), against
the **measured** or the **clean** (noise-free) outputs (:data:`TARGETS`).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np

from sysid.study.codec import Params
from sysid.study.plan import RunSpec
from sysid.tags import EstimatorTags

__all__ = ["TARGETS", "TRAIN", "RunRecord", "RunResult", "Score", "StoredRun"]

#: What a prediction is scored against: the measured outputs, and the noise-free ones.
TARGETS = ("measured", "clean")
#: The ``test`` (and ``wave``) of the scores on the training data.
TRAIN = "train"


class Score(NamedTuple):
    """One number of a run: ``metric`` of ``output`` in ``mode`` on one dataset, vs ``target``.

    ``test`` and ``wave`` name the dataset (``train`` for the training data),
    ``split`` is ``test`` or ``train``; ``note`` says what the metric could not
    measure (a diverged simulation, a constant signal), or None.
    """

    test: str
    wave: str
    split: str
    target: str
    output: str
    mode: str
    metric: str
    value: float
    note: str | None


@dataclass(frozen=True)
class RunRecord:
    """What the store keeps of a run beside its scores and arrays (one JSON text).

    Attributes
    ----------
    spec : RunSpec
    status : "ok" or "failed"
    error : str or None
        The error of a failed run (``ExceptionType: message``).
    tags : EstimatorTags or None
        The fitted estimator's tags (None for a reference or a failed run).
    orders : Params or None
        The orders the estimator ended with (``orders_`` or ``order_``).
    note : str or None
        What the training inputs could not identify (added to every score's note).
    compile_seconds : float
        Seconds spent compiling kernels before this run's timed fit.
    position : int
        The run's place in the study's plan (reports keep that order).
    versions : str
        The package versions the run ran with (JSON text).
    """

    spec: RunSpec
    status: Literal["ok", "failed"] = "ok"
    error: str | None = None
    tags: EstimatorTags | None = None
    orders: Params | None = None
    note: str | None = None
    compile_seconds: float = 0.0
    position: int = 0
    versions: str = ""


@dataclass(frozen=True)
class RunResult:
    """Everything one run produced: its record, scores, arrays, timings and warnings."""

    record: RunRecord
    scores: tuple[Score, ...] = ()
    artifacts: Mapping[str, np.ndarray] = field(default_factory=dict)
    fit_seconds: float = float("nan")
    predict_seconds: float = float("nan")
    warnings: tuple[str, ...] = ()

    @property
    def spec(self) -> RunSpec:
        """The run."""
        return self.record.spec


@dataclass(frozen=True)
class StoredRun:
    """A run as the results store gives it back (:meth:`~sysid.study.ResultsStore.runs`)."""

    config_hash: str
    study: str
    record: RunRecord
    fit_seconds: float
    predict_seconds: float
    finished: float
    warnings: tuple[str, ...]

    @property
    def spec(self) -> RunSpec:
        """The run."""
        return self.record.spec

    @property
    def failed(self) -> bool:
        """True for a run that raised (it has no scores)."""
        return self.record.status == "failed"
