"""Who is best, by a tested rule: the best-estimator table and the best of the findings.

The unit of evidence is the draw, an independent fit: each model's score in
a draw is its median over that draw's waves and outputs, and a model is
**better** than another only when the two-sided sign test over their shared
draws rejects equality at :data:`~sysid.report.uncertainty.ALPHA`
(:func:`~sysid.report.uncertainty.best_over_draws`); otherwise the two are
**tied**. The best of a training and test condition is the lowest median
(off scale counted as worst) among the models no other beats, with every
model tied with it (:class:`BestCell`); models at the round-off floor are
**exact**. With fewer than :data:`~sysid.report.uncertainty.MIN_DRAWS`
draws that tell two models apart — one deterministic fit each without noise,
the few starts of a costly network, draws equal within the printed precision —
no sign test can reach its level: that comparison is *not tested*, by value,
and the cell names the models within
:data:`~sysid.report.uncertainty.TOLERANCE_DB` of the best's median or lower;
it never says "tied" nor "no better than ŷ = u". The median ranked and printed
is the median over the draws of each draw's score. This one definition is used
by the table, the sentences and the figures.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from sysid.report.conditions import (
    EXACT_DB,
    interval_text,
    off_scale_causes,
    score_text,
    score_with_interval,
)
from sysid.report.uncertainty import (
    MIN_DRAWS,
    TOLERANCE_DB,
    beats,
    best_over_draws,
    decidable,
    draw_scores,
)

__all__ = ["BestCell", "Candidate", "best_cell", "best_table", "condition_best"]


@dataclass(frozen=True)
class Candidate:
    """A model's median in one condition: ``value`` (dB rel, off scale +inf), its interval
    ``low``, ``high``, and of its ``n`` observations ``off`` off scale, ``diverged`` of
    those from a diverged simulation."""

    value: float
    low: float = np.nan
    high: float = np.nan
    n: int = 0
    off: int = 0
    diverged: int = 0


@dataclass(frozen=True)
class BestCell:
    """The best model of one training and test condition, and the models beside it.

    ``value``, ``low``, ``high``: the best's median and its interval (dB rel);
    ``tied``: the candidates the test over the draws cannot separate from it;
    ``near``: those no test can compare with it (too few informative draws)
    whose medians are within :data:`~sysid.report.uncertainty.TOLERANCE_DB` of
    its or lower, by value; ``untested``: the candidates compared by value
    alone; ``tested``: whether every comparison was the test's;
    ``exact``: the best and the models beside it whose medians are at the
    floor; ``flags``: the warning letters of the best and of the exact ones;
    ``baseline``: the best against the identity ŷ = u by the same test,
    ``"better"``, ``"tied"`` or ``"worse"`` (None: no baseline or no test);
    ``draws``: the fewest informative draws the best shares with another
    candidate; ``off_scale``: the candidates whose median is off scale, each
    with its off-scale and diverged scores, of the ``others`` beside the best.
    ``best`` is None when every candidate is off scale.
    """

    best: str | None
    value: float = np.nan
    low: float = np.nan
    high: float = np.nan
    tied: tuple[str, ...] = ()
    exact: tuple[str, ...] = ()
    flags: Mapping[str, str] = field(default_factory=dict)
    baseline: str | None = None
    draws: int = 0
    tested: bool = False
    off_scale: tuple[tuple[str, int, int], ...] = ()
    baseline_median: float = np.nan
    others: int = 0
    near: tuple[str, ...] = ()
    untested: tuple[str, ...] = ()

    @property
    def winners(self) -> tuple[str, ...]:
        """The best and every model beside it (tied, or near by value)."""
        return () if self.best is None else (self.best, *self.tied, *self.near)

    def _named(self, model: str) -> str:
        flags = self.flags.get(model, "")
        return model.upper() + (f" ({flags})" if flags else "")

    def _names(self, models: tuple[str, ...]) -> str:
        return ", ".join(e.upper() for e in models if e not in self.exact)

    def text(self, unit: str = "") -> str:
        """The cell: ``OE -31.6 [-32.0, -31.1], tied: BJ``; ``exact: ARX, OE``; ``—``."""
        if self.best is None:
            return ("every model off scale" + self._off_text()) if self.off_scale else "—"
        if self.exact:
            head = "exact: " + ", ".join(self._named(e) for e in sorted(self.exact))
        else:
            ci = interval_text(self.low, self.high)
            head = f"{self._named(self.best)} {score_text(self.value)}{unit}"
            head += f" {ci}" if ci else ""
        tied, near = self._names(self.tied), self._names(self.near)
        by_value = f"within {TOLERANCE_DB:g} dB or lower by value: {near}" if near else ""
        compared = self.others - len(self.off_scale)  # the finite others
        if self.untested and len(self.untested) == compared:  # no comparison the test's
            text = head + (f"; {by_value}" if by_value else "")
            text += self._baseline_text() + self._off_text()
            return (
                f"{text} (not tested against the others: fewer than {MIN_DRAWS} informative draws)"
            )
        text = head + (f", tied: {tied}" if tied else "") + self._baseline_text()
        if self.untested:
            text += f"; not tested (fewer than {MIN_DRAWS} informative draws): "
            text += ", ".join(e.upper() for e in self.untested)
            text += f", of them {by_value}" if by_value else ""
        return text + self._off_text()

    def _baseline_text(self) -> str:
        if self.baseline == "worse":
            return " (worse than ŷ = u)"
        if self.baseline == "tied":
            return " (no better than ŷ = u)"
        if not np.isfinite(self.baseline_median) or self.value <= EXACT_DB:
            return ""
        if self.value > self.baseline_median + TOLERANCE_DB:
            return " (its median above ŷ = u's, by value)"
        if self.value >= self.baseline_median - TOLERANCE_DB:
            return f" (within {TOLERANCE_DB:g} dB of ŷ = u's median, by value)"
        return ""

    def _off_text(self) -> str:
        if not self.off_scale:
            return ""
        off = sum(o for _, o, _ in self.off_scale)
        diverged = sum(d for _, _, d in self.off_scale)
        counted = f"of their {off} off-scale scores, {off_scale_causes(off, diverged)}"
        if self.best is None:
            return f" ({counted})"
        k = len(self.off_scale)
        who = "every other model" if k == self.others else f"{k} of the {self.others} others"
        return f"; {who} off scale ({counted})"

    def __str__(self) -> str:
        return self.text()


def best_cell(
    observations: pd.DataFrame,
    candidates: Mapping[str, Candidate],
    flags: Mapping[str, str] | None = None,
    baseline: str | None = None,
    baseline_median: float = np.nan,
) -> BestCell:
    """The :class:`BestCell` of one condition from its ``observations``.

    ``observations``: the condition's scores (``estimator``, ``seed``,
    ``value``: :func:`~sysid.report.conditions.observations`); ``candidates``
    maps each model to its :class:`Candidate` median; ``baseline`` (a model in
    the observations) is the identity the best must beat, ``baseline_median``
    its median (compared by value where there is no test).
    """
    draws = draw_scores(observations)
    medians = {m: c.value for m, c in candidates.items()}
    found = best_over_draws(draws, medians)
    off = tuple((m, c.off, c.diverged) for m, c in candidates.items() if c.value == np.inf)
    if found.best is None:
        return BestCell(None, off_scale=off, others=len(candidates))
    best = candidates[found.best]
    exact = tuple(m for m in found.winners if candidates[m].value <= EXACT_DB)
    versus = None
    if baseline is not None and decidable(draws, found.best, baseline):
        versus = (
            "better" if beats(draws, found.best, baseline)
            else "worse" if beats(draws, baseline, found.best)
            else "tied"
        )  # fmt: skip
        if versus == "tied" and best.value <= EXACT_DB < baseline_median:
            versus = "better"  # exact against a model that is not: decided by value
    shown = {m: f for m, f in (flags or {}).items() if f and m in (found.best, *exact)}
    return BestCell(
        found.best, best.value, best.low, best.high, found.tied, exact, shown, versus,
        found.draws, found.tested, off, baseline_median, len(candidates) - 1, found.near,
        found.untested,
    )  # fmt: skip


def condition_best(
    med: pd.DataFrame,
    obs: pd.DataFrame,
    models: Sequence[str],
    baseline: str | None = None,
    flags: Mapping[str, str] | None = None,
) -> BestCell:
    """The best of ``models`` in one condition and test: ``med`` its rows of
    :func:`~sysid.report.conditions.medians` (one target), ``obs`` its observations."""
    rows = med[med["estimator"].isin(list(models))]
    candidates = {
        str(r.estimator): Candidate(
            float(r.value), float(r.low), float(r.high), int(r.n), int(r.off), int(r.diverged)
        )
        for r in rows.itertuples() if not np.isnan(r.value)
    }  # fmt: skip
    if not candidates:
        return BestCell(None)
    b = med[med["estimator"] == baseline]["value"] if baseline else pd.Series(dtype=float)
    seen = obs[obs["estimator"].isin([*candidates, *([baseline] if baseline else [])])]
    base = baseline if baseline is not None and not b.empty else None
    return best_cell(seen, candidates, flags, base, float(b.iloc[0]) if len(b) else np.nan)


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
    Each cell is a :class:`BestCell` (:func:`condition_best`). The references
    are not candidates; ``baseline`` (the identity ŷ = u) is the one the best
    must beat, and gets a column of its own on the first test, for scale.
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
            at = by_condition.get((plant, protocol, noise, test), seen.iloc[:0])
            t = g[g["test"] == test]
            row[test] = condition_best(t, at, estimators, baseline, mine)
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
