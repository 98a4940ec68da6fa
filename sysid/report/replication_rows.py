"""The replication scores of a study's results, shaped for the report's section.

:func:`rows_of` keeps a study's replication scores (``mode = "replication"``,
:mod:`sysid.study.replicating`), their values rounded as the tidy file stores
them (:func:`tidy_rounded`: :data:`~sysid.report.scale.DIGITS` significant
digits), so that every number of the section recomputes from that file;
:func:`per_iteration` gives each run's worst output at every iteration;
:func:`final_worst` a ``final`` metric's worst output per run;
:func:`draws_of` each run's outcome and iterations to the tolerance;
:class:`Prepared` holds the three, computed once per report
(:mod:`sysid.report.replicating`); :func:`crosstalk_sentences` says the
plant's own cross-talk once per plant (it does not depend on the model);
:func:`cross_path` compares the models trained where the paths cannot be told
apart with the same models trained where they can.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from sysid.report import conditions as cond
from sysid.report.conditions import score_in_text
from sysid.report.scale import DIGITS
from sysid.report.uncertainty import ALPHA, MIN_DRAWS, score_median, sign_test
from sysid.study.replicating import MODE

__all__ = [
    "BAND_FLAG",
    "KEYS",
    "PRECISION_DB",
    "SAME_BAND_COLUMN",
    "UNDRIVEN_FLAG",
    "Prepared",
    "by_key",
    "cross_path",
    "crosstalk_sentences",
    "decided_by_band",
    "draws_of",
    "final_worst",
    "outcome_of",
    "per_iteration",
    "rows_of",
    "tidy_rounded",
    "undriven",
]

#: The precision (dB) the page prints a score to: errors closer than this print alike.
PRECISION_DB = 0.1
#: The column of the true model's error inverted in each model's band, after the last iteration.
SAME_BAND_COLUMN = "true model, same band"
#: The flag of a row the band alone decides (its error prints as the true model's in its band).
BAND_FLAG = "B"
#: The flag of a row whose final error is as large as the target (0 dB): no better than no drive.
UNDRIVEN_FLAG = "Z"
#: The keys of one table row: a training condition, a target and a model.
KEYS = ["plant", "protocol", "noise", "test", "estimator"]


def tidy_rounded(values: Any) -> np.ndarray:
    """``values`` rounded to :data:`~sysid.report.scale.DIGITS` significant digits, as the tidy
    file writes them (``%.6g``; inf and NaN kept)."""
    v = np.asarray(values, dtype=float)
    return np.array([float(f"{x:.{DIGITS}g}") for x in v.ravel()]).reshape(v.shape)


def rows_of(results: pd.DataFrame) -> pd.DataFrame:
    """The replication scores of ``results`` as the tidy file holds them, with their noise
    label."""
    r = results[results["mode"] == MODE]
    return r.assign(noise=r["snr_db"].map(cond.noise_label), value=tidy_rounded(r["value"]))


def final_worst(rows: pd.DataFrame, metric: str) -> pd.DataFrame:
    """A ``final`` metric's largest value over each run's outputs (NaN ones aside), one row per
    run (seed)."""
    f = rows[(rows["split"] == "final") & (rows["metric"] == metric)]
    return f.groupby([*KEYS, "seed"], sort=False, dropna=False)["value"].max().reset_index()


def crosstalk_sentences(rows: pd.DataFrame) -> list[str]:
    """Per plant: the median, over every run (models, references, draws), of the largest
    cross-talk of the final drives (one table's drive alone on another, dB rel that table's
    target) and its range: the plant's own coupling, which every model's drives meet."""
    out = []
    for plant, g in final_worst(rows, "crosstalk_db").groupby("plant", sort=False):
        v = g["value"].to_numpy(dtype=float)
        v = v[~np.isnan(v)]
        if not len(v):
            continue
        median = score_median(v)
        near = int(np.sum(np.abs(v - median) <= PRECISION_DB))
        out.append(
            f"On the {plant} plant the largest cross-talk of the final drives (one table's drive "
            f"alone on the other table, dB rel its target) is {median:.1f} dB, the median over "
            f"its {len(v)} runs, models and references alike (from {np.min(v):.1f} to "
            f"{np.max(v):.1f} dB; within {PRECISION_DB:g} dB of the median in {near} of them): "
            "mostly the plant's own coupling, so it is said here per plant, not per model."
        )
    return out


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


def _last_errors(table: pd.DataFrame) -> np.ndarray | None:
    """The table's median errors after the last iteration, on the report's scale (None: no
    ``after k`` column)."""
    after = [c for c in table.columns if c.startswith("after ") and cond.INTERVAL not in c]
    return cond.bounded(table[after[-1]]) if after else None


def decided_by_band(table: pd.DataFrame, references: Sequence[str]) -> list[bool]:
    """Per row: an identified model (not a reference) whose median error after the last
    iteration is within :data:`~sysid.report.replication_rows.PRECISION_DB` of the true model's
    inverted in the same band (:data:`SAME_BAND_COLUMN`), both on the scale: the band, not the
    model, sets its number."""
    last = _last_errors(table)
    if last is None or SAME_BAND_COLUMN not in table.columns:
        return [False] * len(table)
    mine, truth = last, cond.bounded(table[SAME_BAND_COLUMN])
    with np.errstate(invalid="ignore"):
        close = np.isfinite(mine) & np.isfinite(truth) & (np.abs(mine - truth) <= PRECISION_DB)
    return [bool(c) and e not in references for c, e in zip(close, table["estimator"], strict=True)]


def undriven(table: pd.DataFrame) -> list[bool]:
    """Per row: a median error after the last iteration within :data:`PRECISION_DB` of 0 dB
    (the error as large as the target): the final drive does no better than none."""
    last = _last_errors(table)
    if last is None:
        return [False] * len(table)
    with np.errstate(invalid="ignore"):
        return [bool(v) for v in np.isfinite(last) & (np.abs(last) <= PRECISION_DB)]


def cross_path(
    it: pd.DataFrame,
    dependent: Mapping[str, bool],
    estimators: Sequence[str],
    trained_on: Mapping[str, str | None],
    target_wave: Mapping[str, str],
) -> list[str]:
    """The cross-path sentences: per plant, noise level and target, the models trained where the
    paths cannot be told apart against the same models trained where they can, paired by draw
    (each draw's median over the models of its worst-output error after the last iteration),
    by the sign test — not tested with fewer than :data:`~sysid.report.uncertainty.MIN_DRAWS`
    draws."""
    out = []
    final = it[it["k"] == it["k"].max()]
    for (plant, noise, test), g in final.groupby(["plant", "noise", "test"], sort=False):
        protocols = list(dict.fromkeys(g["protocol"]))
        tied = [p for p in protocols if dependent.get(p)]
        own = target_wave.get(str(test))  # a model trained on the target's own wave is no peer
        free = [p for p in protocols
                if not dependent.get(p) and (own is None or trained_on.get(p) != own)]  # fmt: skip
        if not tied or not free:
            continue
        for p_free in free:
            a, b = _paired_fits(g, tied[0], p_free, estimators)
            if not len(a):
                continue
            worse, better, p = sign_test(a, b)
            verdict = ("worse" if worse > better else "better") if p < ALPHA else "no different"
            claim = f"replicate {verdict} than"
            informative = worse + better  # fewer than six cannot reach 5 %; none: equal in all
            tested = len(a) >= MIN_DRAWS and (informative == 0 or informative >= MIN_DRAWS)
            if not tested:
                draws = f"{len(a)} draw{'' if len(a) == 1 else 's'}"
                claim = f"are compared by value alone (not tested: {draws}) with"
            test_text = f"sign test p = {p:.2g}" if tested else "not tested"
            med_a, med_b = (score_in_text(score_median(v)) for v in (a, b))
            out.append(
                f"On the {plant} plant (noise {noise}, target `{test}`), the models trained where "
                f"the paths cannot be told apart (`{tied[0]}`, flagged I) {claim} the same "
                f"models trained on `{p_free}`: median error after the last iteration {med_a} "
                f"against {med_b} (clean, the worst output); worse in {worse} and better in "
                f"{better} of {len(a)} draws ({test_text})."
            )
    return out


def _paired_fits(
    g: pd.DataFrame, one: str, other: str, estimators: Sequence[str]
) -> tuple[np.ndarray, np.ndarray]:
    """One pair per draw, the unit of evidence: per draw, the median over the models (their
    worst outputs) trained on ``one`` and on ``other``."""
    both_sides = set(g[g["protocol"] == one]["estimator"]) & set(
        g[g["protocol"] == other]["estimator"]
    )
    mine = g[g["estimator"].isin([e for e in estimators if e in both_sides])]  # the same models

    def per_draw(protocol: str) -> pd.Series:
        rows = mine[mine["protocol"] == protocol]
        return rows.groupby("seed")["value"].agg(score_median)

    x, y = per_draw(one), per_draw(other)
    both = x.index.intersection(y.index)
    return x.loc[both].to_numpy(dtype=float), y.loc[both].to_numpy(dtype=float)
