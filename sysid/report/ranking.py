"""Who is best, by a tested rule: the best-estimator table and the comparisons of the findings.

A model is **better** than another only when the paired sign test over their
scores on the same draws, waves and outputs rejects equality at
:data:`~sysid.report.uncertainty.ALPHA` (:mod:`sysid.report.uncertainty`);
otherwise the two are **tied**. The best of a training and test condition is
the model with the lowest median simulation error among those no other model
beats, together with every model tied with it (:class:`BestCell`); models
whose median is at the round-off floor tie as **exact**; a model off scale in any of
the pairs is never a candidate, and the cell names it when its in-scale median
is below the best's. The best is *no better than ŷ = u* unless the same test
separates it from the identity baseline, and *worse than ŷ = u* when the
identity beats it; with fewer than
:data:`~sysid.report.uncertainty.MIN_PAIRS` pairs the cell says there are too
few to test.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from sysid.report.conditions import EXACT_DB, interval_text, score_text, score_with_interval
from sysid.report.uncertainty import (
    ALPHA,
    MIN_PAIRS,
    RESOLUTION_DB,
    ranked_models,
    sign_test,
    tied_with_best,
)

__all__ = ["NOT_RANKED", "BestCell", "best_cell", "best_table", "paired", "separated"]

#: How a cell or a sentence names the models off scale in some draws (never ranked).
NOT_RANKED = "; not ranked, off scale in some draws: "


@dataclass(frozen=True)
class BestCell:
    """The best model of one training and test condition, and the models tied with it.

    ``value``, ``low``, ``high``: the best's median and its interval (dB rel);
    ``tied``: the candidates the sign test cannot separate from it, in the
    study's order; ``exact``: the best and the tied whose medians are at the
    floor; ``flags``: the warning letters of the best and of the exact ones;
    ``unranked``: the models off scale in some of the pairs (never ranked,
    :func:`~sysid.report.uncertainty.ranked_models`) whose in-scale median is
    below the best's — those a reader could take for better;
    ``baseline``: the best against the identity ŷ = u by the same test,
    ``"better"``, ``"tied"`` or ``"worse"`` (None: no baseline); ``pairs``:
    the paired observations behind the comparison — below
    :data:`~sysid.report.uncertainty.MIN_PAIRS` no test can separate two
    models, and the cell says so instead of calling them tied. ``best`` is
    None when every model is off scale in some pair.
    """

    best: str | None
    value: float = np.nan
    low: float = np.nan
    high: float = np.nan
    tied: tuple[str, ...] = ()
    exact: tuple[str, ...] = ()
    flags: Mapping[str, str] = field(default_factory=dict)
    baseline: str | None = None
    pairs: int = 0
    unranked: tuple[str, ...] = ()
    baseline_median: float = np.nan

    @property
    def tested(self) -> bool:
        """Whether there are pairs enough for the sign test to separate two models."""
        return self.pairs >= MIN_PAIRS

    @property
    def winners(self) -> tuple[str, ...]:
        """The best and every model tied with it."""
        return () if self.best is None else (self.best, *self.tied)

    def _named(self, model: str) -> str:
        flags = self.flags.get(model, "")
        return model.upper() + (f" ({flags})" if flags else "")

    def text(self, unit: str = "") -> str:
        """The cell: ``OE -31.6 [-32.0, -31.1], tied: BJ``; ``exact: ARX, OE``; ``—``."""
        if self.best is None:
            return "—" + self._unranked_text()
        if self.exact:
            head = "exact: " + ", ".join(self._named(e) for e in sorted(self.exact))
            rest = [e for e in self.tied if e not in self.exact]
        else:
            ci = interval_text(self.low, self.high)
            head = f"{self._named(self.best)} {score_text(self.value)}{unit}"
            head += f" {ci}" if ci else ""
            rest = list(self.tied)
        if not self.tested:  # no best without a test: the lowest median, said to be untested
            above = self.value > self.baseline_median + RESOLUTION_DB
            return (
                f"untested, lowest median: {head} (too few pairs to test: {self.pairs})"
                + (" (its median above ŷ = u's)" if above else "")
                + self._unranked_text()
            )
        if rest:
            head += ", tied: " + ", ".join(e.upper() for e in rest)
        if self.baseline == "worse":
            head += " (worse than ŷ = u)"
        elif self.baseline == "tied":
            head += " (no better than ŷ = u)"
        return head + self._unranked_text()

    def _unranked_text(self) -> str:
        if not self.unranked:
            return ""
        return NOT_RANKED + ", ".join(e.upper() for e in self.unranked)

    def __str__(self) -> str:
        return self.text()


def paired(obs: pd.DataFrame) -> pd.DataFrame:
    """One condition's observations side by side: a row per (seed, wave, table), a column per model.

    Without noise a deterministic model ran on the first seed only and a
    random-start one on every seed: the two pair on the first seed's starts
    (the others have no partner), while the random-start model's median is
    over all its starts.
    """
    return obs.pivot_table(
        index=["seed", "wave", "table"], columns="estimator", values="value", aggfunc="first",
        dropna=False,
    )  # fmt: skip


def separated(wide: pd.DataFrame, better: str, worse: str) -> bool:
    """Whether ``better`` beats ``worse`` by the paired sign test (module docstring)."""
    if better not in wide.columns or worse not in wide.columns:
        return False
    n_worse, n_better, p = sign_test(wide[worse], wide[better])
    return n_worse > n_better and p < ALPHA


def best_cell(
    wide: pd.DataFrame,
    medians: Mapping[str, tuple[float, float, float]],
    flags: Mapping[str, str] | None = None,
    baseline: str | None = None,
    baseline_median: float = np.nan,
) -> BestCell:
    """The :class:`BestCell` of one condition from its paired observations ``wide``.

    ``medians`` maps each candidate to ``(median, low, high)``; ``baseline``
    (a column of ``wide``) is the identity the best must beat, and
    ``baseline_median`` its median (compared where there are too few pairs to test).
    """
    centres = {m: v[0] for m, v in medians.items()}
    best, tied = tied_with_best(wide, centres)
    ranked = set(ranked_models(wide, centres))
    bar = medians[best][0] if best is not None else np.inf
    unranked = tuple(m for m, v in medians.items() if m not in ranked and v[0] < bar)
    if best is None:
        return BestCell(None, unranked=unranked)
    value, low, high = medians[best]
    exact = tuple(m for m in (best, *tied) if medians[m][0] <= EXACT_DB)
    versus = None
    if baseline is not None:
        versus = (
            "better" if separated(wide, best, baseline)
            else "worse" if separated(wide, baseline, best)
            else "tied"
        )  # fmt: skip
    shown = {m: f for m, f in (flags or {}).items() if f and m in (best, *exact)}
    return BestCell(
        best, value, low, high, tuple(tied), exact, shown, versus, len(wide), unranked,
        baseline_median,
    )  # fmt: skip


def best_table(
    med: pd.DataFrame,
    obs: pd.DataFrame,
    estimators: Sequence[str],
    tests: Sequence[str],
    target: str = "clean",
    baseline: str | None = None,
    flags: Mapping[tuple[str, str, str, str], str] | None = None,
) -> pd.DataFrame:
    """Best estimator per training condition (rows) and test condition (columns).

    ``med``: :func:`~sysid.report.conditions.medians`; ``obs``: the
    observations behind them (:func:`~sysid.report.conditions.observations`).
    Each cell is a :class:`BestCell` (its text: ``OE -31.6 [-32.0, -31.1],
    tied: BJ``). The references are not candidates; ``baseline`` (the
    identity ŷ = u) is the one the best must beat, and gets a column of its
    own on the first test, for scale.
    """
    sel = med[med["target"] == target]
    seen = obs[obs["target"] == target]
    conditions = ["plant", "protocol", "noise"]
    by_condition = {k: g for k, g in seen.groupby([*conditions, "test"], sort=False)}
    rows = []
    for (plant, protocol, noise), g in sel.groupby(conditions, sort=False):
        row: dict[str, Any] = {"plant": plant, "protocol": protocol, "noise": noise}
        mine = {e: f for (p, q, n, e), f in (flags or {}).items() if (p, q, n) == row_key(row)}
        for test in tests:
            t = g[(g["test"] == test) & g["estimator"].isin(list(estimators))]
            candidates = {
                str(r.estimator): (float(r.value), float(r.low), float(r.high))
                for r in t.itertuples() if np.isfinite(r.value)
            }  # fmt: skip
            at = by_condition.get((plant, protocol, noise, test))
            wide = paired(at) if at is not None else pd.DataFrame()
            base = baseline if baseline in wide.columns else None
            b = g[(g["estimator"] == baseline) & (g["test"] == test)]["value"]
            b_med = float(b.iloc[0]) if len(b) else np.nan
            row[test] = (
                best_cell(wide, candidates, mine, base, b_med) if candidates else BestCell(None)
            )
        if baseline is not None:
            b = g[(g["estimator"] == baseline) & (g["test"] == tests[0])]
            row[f"{baseline} on {tests[0]}"] = (
                score_with_interval(*b.iloc[0][["value", "low", "high"]]) if len(b) else "—"
            )
        rows.append(row)
    return pd.DataFrame(rows)


def row_key(row: Mapping[str, Any]) -> tuple[str, str, str]:
    """``(plant, protocol, noise)`` of a table row."""
    return str(row["plant"]), str(row["protocol"]), str(row["noise"])
