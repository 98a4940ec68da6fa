"""The replication scores of a study's results, shaped for the report's section.

:func:`rows_of` keeps a study's replication scores (``mode = "replication"``,
:mod:`sysid.study.replicating`); :func:`per_iteration` gives each run's worst
output at every iteration; :func:`draws_of` each run's outcome and iterations
to the tolerance; :class:`Prepared` holds the three, computed once per report
(:mod:`sysid.report.replicating`).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from sysid.report import conditions as cond
from sysid.study.replicating import MODE

__all__ = ["KEYS", "Prepared", "by_key", "draws_of", "outcome_of", "per_iteration", "rows_of"]

#: The keys of one table row: a training condition, a target and a model.
KEYS = ["plant", "protocol", "noise", "test", "estimator"]


def rows_of(results: pd.DataFrame) -> pd.DataFrame:
    """The replication scores of ``results``, with their noise label."""
    r = results[results["mode"] == MODE]
    return r.assign(noise=r["snr_db"].map(cond.noise_label))


def per_iteration(rows: pd.DataFrame, metric: str = "rms_db", worst: str = "max") -> pd.DataFrame:
    """A clean metric at every iteration (column ``k``), of each run's worst output: the
    largest error (``worst="max"``), the smallest correlation (``"min"``) or the value of
    largest magnitude (``"abs"``). One row per run (seed) and iteration."""
    it = rows[(rows["metric"] == metric) & (rows["target"] == "clean")]
    it = it[it["split"].str.startswith("iteration ")]
    it = it.assign(k=it["split"].str.slice(len("iteration ")).astype(int))
    if metric.endswith("_db"):
        it = it.assign(value=cond.bounded(it["value"]))
    keys = [*KEYS, "seed", "k"]
    groups = it.groupby(keys, sort=False, dropna=False)["value"]
    if worst == "abs":
        picked = groups.agg(lambda v: v.iloc[int(np.argmax(np.abs(v.to_numpy())))])
    else:
        picked = groups.max() if worst == "max" else groups.min()
    return picked.reset_index()


def outcome_of(note: Any) -> str:
    """A run's outcome (converged, diverged, refused, ...) from its note."""
    return str(note).split(";")[0].split(":")[0] if isinstance(note, str) else "no result"


def draws_of(final: pd.DataFrame) -> pd.DataFrame:
    """One row per draw (seed) of each condition and model: its outcome and iterations."""
    f = final[final["metric"] == "iterations_to_tolerance"]
    f = f.groupby([*KEYS, "seed"], sort=False, dropna=False).first().reset_index()
    return f.assign(outcome=f["note"].map(outcome_of))


@dataclass(frozen=True)
class Prepared:
    """The replication rows of a study's results, their worst-output errors per iteration
    (:func:`per_iteration`) and their draws (:func:`draws_of`): computed once per report."""

    rows: pd.DataFrame
    it: pd.DataFrame
    draws: pd.DataFrame

    @classmethod
    def of(cls, results: pd.DataFrame) -> Prepared:
        """The three of ``results``."""
        rows = rows_of(results)
        return cls(rows, per_iteration(rows), draws_of(rows[rows["split"] == "final"]))


def by_key(values: pd.Series, keys: pd.DataFrame) -> dict[Any, np.ndarray]:
    """``values`` grouped by the rows of ``keys`` (one tuple of :data:`KEYS` per value)."""
    groups = values.groupby([keys[k] for k in KEYS], sort=False, dropna=False)
    return {key: g.to_numpy(dtype=float) for key, g in groups}
