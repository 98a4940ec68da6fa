"""The tidy results on the report's scale: what a score means, not how a machine rounded it.

A score at the round-off floor (a relative error at or below
:data:`~sysid.report.conditions.EXACT_DB`) says "exact"; its digits are the
floating-point noise of one BLAS kernel, and another machine prints others
(-197 and -205 dB for one fit). A score above
:data:`~sysid.report.conditions.OFF_SCALE_DB` comes from a model that
diverged or a wrong path; how far it grew is as machine-dependent. The report
reads, and its tidy file keeps, every score in :func:`canonical` form:

* at the floor: the relative error at the floor, the absolute error at the
  floor plus the signal's level, the correlations 1 and the fit 100 %;
* off scale: every error +inf, the correlations NaN and the fit -inf;
* between them: the numbers as computed, written to :data:`DIGITS`
  significant digits (the precision the computation supports, far above
  what the page prints).

Each simulation or prediction of one output is judged by its own relative
error (``rmse_db``); the other metrics of the same output follow it.
"""

from __future__ import annotations

import numpy as np
import pandas as pd

from sysid.report.conditions import EXACT_DB, OFF_SCALE_DB

__all__ = ["DIGITS", "FLOAT_FORMAT", "canonical"]

#: Significant digits of the numbers in a written tidy file.
DIGITS = 6
#: How a tidy file writes its floats.
FLOAT_FORMAT = f"%.{DIGITS}g"

#: The columns that name one scored output (all but the metric, its value, timings and note).
_NOT_KEYS = ("metric", "value", "fit_seconds", "predict_seconds", "note", "study", "versions")


def canonical(results: pd.DataFrame) -> pd.DataFrame:
    """``results`` (tidy, one metric per row) with every score on the report's scale (module doc).

    The frame is returned as a copy; rows without an ``rmse_db`` beside
    them (no relative error to judge by) are kept as they are.
    """
    df = results.copy()
    if df.empty or "metric" not in df.columns:
        return df
    keys = [df[c] for c in df.columns if c not in _NOT_KEYS]
    rel = df["value"].where(df["metric"] == "rmse_db")
    rel = rel.groupby(keys, sort=False, dropna=False).transform("max")
    absolute = df["value"].where(df["metric"] == "rmse_db_abs")
    absolute = absolute.groupby(keys, sort=False, dropna=False).transform("max")
    with np.errstate(invalid="ignore"):
        exact = (rel <= EXACT_DB).to_numpy()
        off = (rel > OFF_SCALE_DB).to_numpy()
    level = (absolute - rel).to_numpy()  # the signal's level, 20 log10 rms(y), dB
    floor_abs = EXACT_DB + level
    values = df["value"].to_numpy(dtype=float).copy()
    metric = df["metric"].to_numpy()
    at_floor = {
        "rmse_db": np.full(len(df), EXACT_DB),
        "rmse_db_abs": floor_abs,
        "rmse": 10.0 ** (floor_abs / 20.0),
        "correlation": np.ones(len(df)),
        "spectral_correlation": np.ones(len(df)),
        "fit_percent": np.full(len(df), 100.0),
    }
    beyond = {
        "rmse_db": np.inf, "rmse_db_abs": np.inf, "rmse": np.inf,
        "correlation": np.nan, "spectral_correlation": np.nan, "fit_percent": -np.inf,
    }  # fmt: skip
    for name, floor in at_floor.items():
        mine = metric == name
        values[mine & exact] = floor[mine & exact]
        values[mine & off] = beyond[name]
    df["value"] = values
    return df
