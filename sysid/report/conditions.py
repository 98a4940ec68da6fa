"""Report tables over training and test conditions, computed from the tidy results.

A **training condition** is what a model was fitted on — plant x protocol x
noise level (and excitation mode when a study varies it), repeated over the
study's seeds (noise draws); a **test condition** is what it is scored on
(:class:`sysid.study.config.TestSpec`). Every number here is the median, over
the draws, the waves and the tables, of the free-run **simulation** RMSE in
dB relative to the signal (20·log10(rms(e) / rms(y))) on the test data,
against the ``clean`` (noise-free) or the ``measured`` outputs as each table
says, with its interval (:func:`medians`).

The tables answer, from the numbers alone (which estimator is best per
training and test condition is :mod:`sysid.report.ranking`'s): how each
degrades off the input relation it was trained on (:func:`relation_table`) and with noise
(:func:`noise_table`); how close each is to the true 2x2 plant per path
(:func:`frequency_error_table`). What the plants are like is :mod:`sysid.report.plants`'s.
The orders chosen and each estimator's effort are :mod:`sysid.report.effort`'s.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from sysid.metrics import EXACT_DB
from sysid.report.flags import flags_over_draws
from sysid.report.uncertainty import MIN_DRAWS, median_interval, score_median

__all__ = [
    "CONDITION",
    "DIVERGED",
    "EXACT_DB",
    "INTERVAL",
    "MATERIAL_DB",
    "OFF_COUNTS",
    "OFF_RELATION",
    "OFF_SCALE",
    "OFF_SCALE_DB",
    "bounded",
    "frequency_error",
    "frequency_error_table",
    "interval_text",
    "median_with_interval",
    "medians",
    "noise_label",
    "noise_order",
    "noise_table",
    "observations",
    "off_scale_causes",
    "path_columns",
    "path_indices",
    "quietest",
    "relation_table",
    "resampled_unit",
    "same_noise",
    "score_in_text",
    "score_text",
    "score_with_interval",
]

#: The columns that name a training condition.
CONDITION = ["plant", "protocol", "snr_db"]
#: A model loses "off its training input relation" when it is this much worse there (dB).
LOSS_DB = 6.0
#: Errors above this (dB relative: the error ten times the signal, from an unstable model or a
#: wrong transfer path) are "off scale": counted, and the worst in a median or a ranking.
OFF_SCALE_DB = 20.0
#: Errors below this (dB relative: a thousandth of the signal) are immaterial to a loss or a
#: spread: those compare errors clipped here, so two near-exact numbers make no loss.
MATERIAL_DB = -60.0
#: The relation table's counts of off-scale scores off the home test, and of those diverged.
OFF_COUNTS = ("off scores", "diverged scores")
#: The suffix of a table's column holding the interval text of the score column it follows.
INTERVAL = " interval"
#: How the page names a score above :data:`OFF_SCALE_DB`.
OFF_SCALE = "off scale"
#: The two causes of an off-scale score: the simulation of an unstable model grew without
#: bound (its note says so), or a stable model's bounded error is above the scale — a
#: transfer path the training data could not separate.
DIVERGED, OFF_RELATION = "diverged", "off the relation"


def bounded(values: Any) -> np.ndarray:
    """Scores (dB relative) on the report's scale: at most :data:`EXACT_DB`, or +inf if off scale.

    Round-off-level errors become :data:`EXACT_DB` (so they tie, whatever the
    machine); errors above :data:`OFF_SCALE_DB` (and +inf) become +inf, which a
    median leaves out and counts (:func:`~sysid.report.uncertainty.score_median`)
    and the page prints as :data:`OFF_SCALE`. NaN stays NaN.
    """
    v = np.array(values, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        v = np.where(v <= EXACT_DB, EXACT_DB, v)
        return np.where(v > OFF_SCALE_DB, np.inf, v)


def score_text(value: Any) -> str:
    """How the page prints a bounded score: ``exact``, ``off scale``, ``NaN`` or ``-31.6``."""
    v = float(value)
    if np.isnan(v):
        return "NaN"
    if v <= EXACT_DB:
        return "exact"
    if v > OFF_SCALE_DB:
        return OFF_SCALE
    return f"{v + 0.0:.1f}" if round(v, 1) != 0 else "0.0"  # never "-0.0"


def quietest(snrs: Sequence[Any]) -> float | None:
    """The lowest noise of stored SNRs: None (no noise) if a run has none, else the top SNR."""
    levels = [float(s) for s in snrs if s is not None and not pd.isna(s)]
    if len(levels) < len(snrs) or not levels:
        return None
    return max(levels)


def same_noise(snrs: pd.Series, snr: float | None) -> pd.Series:
    """Which of the stored SNRs ``snrs`` are the level ``snr`` (None: no noise; NaN ≠ NaN aside)."""
    return snrs.isna() if snr is None else snrs == snr


def noise_label(snr: Any) -> str:
    """``"none"`` or ``"40 dB"`` for a stored SNR (None or NaN: no noise)."""
    if snr is None or (isinstance(snr, float) and np.isnan(snr)):
        return "none"
    return f"{float(snr):g} dB"


def observations(
    results: pd.DataFrame, *, mode: str = "simulation", metric: str = "rmse_db"
) -> pd.DataFrame:
    """The test scores one per draw (seed), wave and output, on the report's scale.

    Errors in dB are :func:`bounded`: round-off ties at :data:`EXACT_DB`, an
    off-scale score is +inf. Columns: the condition, ``noise`` (its label),
    ``estimator``, ``test``, ``target``, ``seed``, ``wave``, ``table``, ``value``
    and ``diverged`` (the score's note says the simulation diverged: an unstable model).
    """
    df = results[(results["split"] == "test") & (results["mode"] == mode)]
    df = df[df["metric"] == metric].copy()
    if metric == "rmse_db":
        df["value"] = bounded(df["value"].to_numpy())
    df["noise"] = df["snr_db"].map(noise_label)
    notes = df["note"] if "note" in df.columns else pd.Series("", index=df.index)
    df["diverged"] = notes.fillna("").astype(str).str.contains(" diverged ", regex=False)
    keep = ["plant", "protocol", "noise", "estimator", "test", "target", "seed", "wave", "table"]
    return df[[*keep, "value", "diverged"]].reset_index(drop=True)


def resampled_unit(draws: int) -> str:
    """What the interval of a group of ``draws`` draws resamples: its draws (``seed``) when it
    has several — every noisy condition; without noise, a designed input drawn anew or a
    network's starts — and its waves (``wave``) when it is one fit."""
    return "seed" if draws > 1 else "wave"


def medians(
    results: pd.DataFrame,
    *,
    mode: str = "simulation",
    metric: str = "rmse_db",
    intervals: bool = True,
) -> pd.DataFrame:
    """Each (training condition, estimator, test, target)'s median and its interval.

    On the scale of :func:`observations`: the median over the **draws** of each
    draw's score (its median over its waves and outputs), off scale counted as
    worst (:func:`~sysid.report.uncertainty.score_median`) — the statistic the
    test over the draws ranks by; a single fit's is the median over its waves
    and outputs. Its interval ``low``, ``high``: the bootstrap over the draws
    with at least :data:`~sysid.report.uncertainty.MIN_DRAWS` of them; the range
    of the draws with fewer; over the waves of a single fit
    (:func:`resampled_unit`; NaN without ``intervals``: quicker). ``n``
    observations, ``off`` off scale, ``diverged`` of them from a diverged
    simulation, ``draws`` the draws.
    """
    obs = observations(results, mode=mode, metric=metric)
    keys = ["plant", "protocol", "noise", "estimator", "test", "target"]
    by = [obs[k] for k in keys]
    off_scale = np.isinf(obs["value"])
    counts = pd.DataFrame({
        "n": obs["value"].groupby(by, sort=False, dropna=False).count(),
        "off": off_scale.groupby(by, sort=False, dropna=False).sum(),
        "diverged": (off_scale & obs["diverged"]).groupby(by, sort=False, dropna=False).sum(),
        "draws": obs["seed"].groupby(by, sort=False, dropna=False).nunique(),
    })  # fmt: skip
    per_draw = obs.groupby([*keys, "seed"], sort=False, dropna=False)["value"].agg(score_median)
    if not intervals:
        out = per_draw.groupby(level=keys, sort=False, dropna=False).agg(score_median)
        out = out.to_frame("value")
        out["low"], out["high"] = np.nan, np.nan
        return out.join(counts).reset_index()
    rows = []
    draws_of = {k: g.to_numpy() for k, g in per_draw.groupby(level=keys, sort=False, dropna=False)}
    for key, g in obs.groupby(keys, sort=False, dropna=False):
        rows.append((*key, *_interval(draws_of[key], g)))
    out = pd.DataFrame(rows, columns=[*keys, "value", "low", "high"]).set_index(keys)
    return out.join(counts).reset_index()


def _interval(draws: np.ndarray, g: pd.DataFrame) -> tuple[float, float, float]:
    """``(median, low, high)`` of one group (:func:`medians`): its draws' scores ``draws`` and
    its observations ``g``."""
    if len(draws) == 1:
        return median_interval(g["value"].to_numpy(), g[resampled_unit(1)].to_numpy())
    median = score_median(draws)
    if len(draws) >= MIN_DRAWS or not np.isfinite(median):
        return median_interval(draws) if np.isfinite(median) else (median, median, median)
    return median, float(np.min(draws)), float(np.max(draws))  # few draws: their range


def off_scale_causes(off: Any, diverged: Any) -> str:
    """``6 diverged, 2 off the relation``: the causes of ``off`` off-scale scores."""
    k, d = int(off), int(diverged)
    parts = [f"{d} {DIVERGED}" if d else "", f"{k - d} {OFF_RELATION}" if k - d else ""]
    return ", ".join(p for p in parts if p)


def interval_text(low: Any, high: Any, off: Any = 0, n: Any = 0, diverged: Any = 0) -> str:
    """``[-32.0, -31.1]`` on the report's scale; empty when both ends print alike (a point).

    ``off`` of the ``n`` observations off scale are counted beside it with
    their causes (``diverged`` of them diverged): ``[-28.0, -27.1], 3 of 40
    off scale (3 diverged)``; ``(5 of 8: 5 off the relation)`` beside a group
    whose median is off scale (at least half off scale).
    """
    lo, hi = score_text(low), score_text(high)
    text = "" if lo == hi else f"[{lo}, {hi}]"
    count = int(off) if np.isfinite(off) else 0
    why = off_scale_causes(count, diverged if np.isfinite(diverged) else 0) if count else ""
    if count and lo == hi == OFF_SCALE:
        return f"({count} of {int(n)}: {why})"  # beside a median that says off scale
    if count:
        text += (", " if text else "") + f"{count} of {int(n)} off scale ({why})"
    return text


def score_in_text(value: Any) -> str:
    """A score as a sentence says it: ``-31.6 dB``, ``exact``, ``off scale`` or ``NaN``."""
    text = score_text(value)
    return text if text in ("exact", OFF_SCALE, "NaN") else f"{text} dB"


def median_with_interval(values: Any) -> tuple[float, str]:
    """The median of ``values`` (off scale as worst; each value an independent draw) and its
    :func:`interval_text` (none for one value)."""
    v = np.asarray(values, dtype=float)
    median, low, high = median_interval(v)
    n = int(np.sum(~np.isnan(v)))
    return median, interval_text(low, high, np.sum(np.isinf(v)), n) if n > 1 else ""


def score_with_interval(value: Any, low: Any, high: Any) -> str:
    """``-31.6 [-32.0, -31.1]``: a median on the report's scale and its interval."""
    ci = interval_text(low, high)
    return score_text(value) + (f" {ci}" if ci else "")


def noise_order(values: Sequence[str]) -> list[str]:
    """Noise labels from the quietest (``none``) to the noisiest, each once."""
    snr = {v: np.inf if v == "none" else float(v.split()[0]) for v in dict.fromkeys(values)}
    return sorted(snr, key=snr.__getitem__, reverse=True)


def relation_table(
    med: pd.DataFrame,
    estimators: Sequence[str],
    tests: Sequence[str],
    flags: Mapping[tuple[str, str, str, str], str] | None = None,
    noise: str = "none",
    target: str = "clean",
    home: Mapping[str, str | None] | None = None,
) -> pd.DataFrame:
    """Each estimator on every test condition, and its loss off the training relation.

    Rows (plant, protocol, estimator) at one noise level; a column per test
    (median simulation dB rel; its interval in ``<test> interval``,
    :func:`interval_text`); ``home`` names, per protocol, the test in the
    input relation it was trained in (default: the first test; None: none —
    a designed input); ``loss dB`` = the worst test minus that home test (NaN
    without one); ``spread dB`` = the worst test minus the best; ``off scores``
    and ``diverged scores`` (:data:`OFF_COUNTS`) count the off-scale scores off
    the home test and those of them that diverged; ``flags`` the fit's warnings
    (:data:`~sysid.report.flags.FLAGS`).
    """
    sel = med[(med["noise"] == noise) & (med["target"] == target)]
    rows = []
    for (plant, protocol), g in sel.groupby(["plant", "protocol"], sort=False):
        ref = (home or {}).get(protocol, tests[0]) if home is not None else tests[0]
        for est in [e for e in estimators if e in set(g["estimator"])]:
            mine = g[g["estimator"] == est].set_index("test")
            row: dict[str, Any] = {"plant": plant, "protocol": protocol, "estimator": est}
            for t in tests:
                row[t] = float(mine["value"].get(t, np.nan))
                row[t + INTERVAL] = (
                    interval_text(*(mine.at[t, k] for k in ("low", "high", "off", "n", "diverged")))
                    if t in mine.index else ""
                )  # fmt: skip
            values = [row[t] for t in tests]
            away = mine.drop(index=[ref] if ref in mine.index else [])
            row[OFF_COUNTS[0]] = int(away["off"].sum()) if "off" in away else 0
            row[OFF_COUNTS[1]] = int(away["diverged"].sum()) if "diverged" in away else 0
            row["loss dB"] = _loss(values, tests.index(ref)) if ref else np.nan
            row["spread dB"] = _loss(values, None)
            row["flags"] = (flags or {}).get((plant, protocol, noise, est), "")
            rows.append(row)
    columns = ["plant", "protocol", "estimator", *tests, "loss dB", "spread dB", "flags"]
    columns += [t + INTERVAL for t in tests] + list(OFF_COUNTS)
    return pd.DataFrame(rows, columns=columns)  # no runs at this noise level: no rows


def _loss(values: Sequence[float], home: int | None) -> float:
    """Worst minus the home value (or minus the best), both clipped at :data:`MATERIAL_DB`
    (no loss between two immaterial errors); +inf when the worst is off scale."""
    v = np.maximum(np.asarray(values, dtype=float), MATERIAL_DB)
    if len(v) < 2 or np.isnan(v).all():
        return np.nan
    base = v[home] if home is not None else np.nanmin(v)
    if not np.isfinite(base):
        return np.nan
    worst = np.nanmax(v)
    return float(worst - base) if np.isfinite(worst) else np.inf


def noise_table(
    med: pd.DataFrame,
    estimators: Sequence[str],
    test: str,
    flags: Mapping[tuple[str, str, str, str], str] | None = None,
) -> pd.DataFrame:
    """Each estimator at every noise level, against the measured and the clean outputs.

    Rows (plant, protocol, estimator); columns ``<noise> measured`` and
    ``<noise> clean`` (median simulation dB rel on ``test``), noise-free
    first, each followed by ``<column> interval`` (:func:`interval_text`).
    Against the clean outputs the number is the model's own error;
    against the measured ones it cannot fall below the noise floor (-SNR).
    ``flags``: the fit's warnings at each level (:data:`~sysid.report.flags.FLAGS`), as
    ``"30 dB: U; 40 dB: C"``.
    """
    sel = med[med["test"] == test]
    levels = noise_order(list(sel["noise"]))
    wide = sel.pivot_table(
        index=["plant", "protocol", "estimator"], columns=["noise", "target"],
        values=["value", "low", "high", "off", "n", "diverged"], aggfunc="first", sort=False,
        dropna=False,
    )  # fmt: skip
    rows = []
    for (plant, protocol), g in sel.groupby(["plant", "protocol"], sort=False):
        for est in [e for e in estimators if e in set(g["estimator"])]:
            row: dict[str, Any] = {"plant": plant, "protocol": protocol, "estimator": est}
            for n in levels:
                for target in ("clean",) if n == "none" else ("measured", "clean"):
                    name = n if n == "none" else f"{n} {target}"
                    at = (plant, protocol, est)
                    have = ("value", n, target) in wide.columns
                    row[name] = float(wide.at[at, ("value", n, target)]) if have else np.nan
                    row[name + INTERVAL] = (
                        interval_text(*(wide.at[at, (k, n, target)]
                                        for k in ("low", "high", "off", "n", "diverged")))
                        if have else ""
                    )  # fmt: skip
            marks = [(n, (flags or {}).get((plant, protocol, n, est), "")) for n in levels]
            row["flags"] = "; ".join(f"{n}: {f}" for n, f in marks if f)
            rows.append(row)
    return pd.DataFrame(rows)


def frequency_error(
    freqs: np.ndarray, model: np.ndarray, true: np.ndarray, band: tuple[float, float]
) -> np.ndarray:
    """Per path (ny, nu): 20·log10(rms|Ĝij − Gij| / rms|Gij|) over the band, dB.

    0 dB: the error is as large as the path itself (the model knows nothing of
    it); -20 dB: a tenth of it. A path whose true gain is below 1e-6 of its
    output's largest path (a path the plant does not have) is measured against
    that largest path instead. NaN where the model's response is not finite.
    """
    inband = (freqs >= band[0]) & (freqs <= band[1])
    diff = model[inband] - true[inband]
    with np.errstate(all="ignore"):
        num = np.sqrt(np.mean(np.abs(diff) ** 2, axis=0))
        den = np.sqrt(np.mean(np.abs(true[inband]) ** 2, axis=0))
        largest = np.broadcast_to(den.max(axis=1, keepdims=True), den.shape)
        den = np.where(den < 1e-6 * largest, largest, den)
        out = 20 * np.log10(num / den)
    out[~np.all(np.isfinite(diff), axis=0)] = np.nan
    return np.asarray(out, dtype=float)


def path_columns(outputs: Sequence[str], inputs: Sequence[str]) -> list[tuple[str, int, int]]:
    """``(column, i, j)`` of every path G_ij: ``G12 (y1←u2)`` (``G1,12`` past nine channels)."""
    sep = "," if max(len(outputs), len(inputs)) > 9 else ""
    return [
        (f"G{i + 1}{sep}{j + 1} ({o}←{u})", i, j)
        for i, o in enumerate(outputs)
        for j, u in enumerate(inputs)
    ]


def path_indices(column: str) -> tuple[int, int] | None:
    """``(i, j)`` (from 0) of a :func:`path_columns` column name, None for any other column."""
    m = _PATH.match(column)
    if m is None:
        return None
    i, j = (m.group(1), m.group(2)) if m.group(1) else (m.group(3), m.group(4))
    return int(i) - 1, int(j) - 1


_PATH = re.compile(r"^G(?:(\d+),(\d+)|(\d)(\d)) \(.*\)$")


def frequency_error_table(
    entries: Sequence[tuple[str, str, str, str, np.ndarray, str]],
    outputs: Sequence[str],
    inputs: Sequence[str],
) -> pd.DataFrame:
    """Rows (plant, protocol, noise, estimator) of per-path errors (:func:`frequency_error`).

    ``entries`` are ``(plant, protocol, noise, estimator, errors, flags)`` with
    ``errors`` an (ny, nu) array, one per run: the draws of a condition give
    their median per path on the report's scale, its interval over the draws
    in ``<path> interval`` (:func:`interval_text`; empty for one draw) and
    their flags over the draws (:func:`~sysid.report.flags.flags_over_draws`). The path columns
    are named by :func:`path_columns`.
    """
    grouped: dict[tuple[str, str, str, str], tuple[list[np.ndarray], list[str]]] = {}
    for plant, protocol, noise, est, err, flags in entries:
        errors, draw_flags = grouped.setdefault((plant, protocol, noise, est), ([], []))
        errors.append(bounded(err))  # the report's scale: exact at the floor, +inf off scale
        draw_flags.append(flags)
    rows = []
    for (plant, protocol, noise, est), (errors, draw_flags) in grouped.items():
        row: dict[str, Any] = {
            "plant": plant, "protocol": protocol, "noise": noise, "estimator": est,
        }  # fmt: skip
        stacked = np.stack(errors)
        for name, i, j in path_columns(outputs, inputs):
            values = stacked[:, i, j]
            if np.isnan(values).any():  # a draw's response is not finite: no number
                row[name], row[name + INTERVAL] = np.nan, ""
                continue
            row[name], row[name + INTERVAL] = median_with_interval(values)
        row["flags"] = flags_over_draws(draw_flags)
        rows.append(row)
    return pd.DataFrame(rows)
