"""Comparative studies: every estimator on exactly the same datasets, results in a store.

* :func:`load_config` / :class:`StudyConfig` — declare a study (TOML or Python);
* :func:`run_study` — run it (serially, in joblib processes, or on Dask),
  resuming from a SQLite :class:`ResultsStore`;
* the tidy results: one row per (plant, excitation, noise, seed, protocol,
  estimator, wave, table, mode, split, metric).
"""

from sysid.study.config import (
    ConfigError,
    EstimatorSpec,
    PlantSpec,
    ProtocolSpec,
    StudyConfig,
    load_config,
)
from sysid.study.runner import REFERENCES, RunSpec, expand, run_study
from sysid.study.store import COLUMNS, ResultsStore, ResultsStoreError

__all__ = [
    "COLUMNS",
    "REFERENCES",
    "ConfigError",
    "EstimatorSpec",
    "PlantSpec",
    "ProtocolSpec",
    "ResultsStore",
    "ResultsStoreError",
    "RunSpec",
    "StudyConfig",
    "expand",
    "load_config",
    "run_study",
]
