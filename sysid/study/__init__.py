"""Comparative studies: every estimator on exactly the same datasets, results in a store.

The flow is one way, each step a module and a typed value:

* :mod:`~sysid.study.config` — :func:`load_config` reads a TOML file into a
  :class:`StudyConfig` (its tables' schema is their dataclasses,
  :mod:`~sysid.study.schema`), checked by :mod:`~sysid.study.validate`;
* :mod:`~sysid.study.plan` — :func:`expand` makes the runs, each a frozen
  :class:`RunSpec` whose hash is its key;
* :mod:`~sysid.study.datasets` — a run's training and test data (the only
  place a study builds data and adds noise);
* :mod:`~sysid.study.execution` — :func:`execute` fits and scores one run
  into a :class:`RunResult`;
* :mod:`~sysid.study.backends` — serial, joblib or Dask;
* :mod:`~sysid.study.runner` — :func:`run_study`: claims, progress, storing;
* :mod:`~sysid.study.store` — the SQLite :class:`ResultsStore`, written and
  read through one JSON codec (:mod:`~sysid.study.codec`).

The tidy results: one row per (plant, excitation, noise, seed, protocol,
estimator, test, wave, table, mode, split, target, metric).
"""

from sysid.study.config import (
    ConfigError,
    DesignSpec,
    EstimatorSpec,
    PlantSpec,
    ProtocolSpec,
    RecordSpec,
    StudyConfig,
    TestSpec,
    load_config,
)
from sysid.study.execution import execute
from sysid.study.plan import REFERENCES, ReferenceSpec, RunSpec, expand
from sysid.study.results import TARGETS, RunRecord, RunResult, Score, StoredRun
from sysid.study.runner import run_study
from sysid.study.store import COLUMNS, RefusedRunsError, ResultsStore, ResultsStoreError

__all__ = [
    "COLUMNS",
    "REFERENCES",
    "TARGETS",
    "ConfigError",
    "DesignSpec",
    "EstimatorSpec",
    "PlantSpec",
    "ProtocolSpec",
    "RecordSpec",
    "ReferenceSpec",
    "RefusedRunsError",
    "ResultsStore",
    "ResultsStoreError",
    "RunRecord",
    "RunResult",
    "RunSpec",
    "Score",
    "StoredRun",
    "StudyConfig",
    "TestSpec",
    "execute",
    "expand",
    "load_config",
    "run_study",
]
