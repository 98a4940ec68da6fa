"""How sure a report's numbers are: medians, their intervals and tests over the draws.

Every score of a study's tables is a median over **observations** — the
scores of one model on one test, one per noise draw (the study's seeds), wave
and output — on the report's bounded scale (:func:`sysid.report.conditions.bounded`:
round-off ties at the floor, an off-scale score is +inf). The unit of
evidence is the **draw**, an independent fit; the waves and outputs of one
draw share its fitted model and are not independent of each other.

* :func:`score_median` — the median of the observations with an off-scale
  one counted as the **worst** (a rank statistic: an off-scale score is above
  every in-scale one); off scale (+inf) when at least half of them are.
* :func:`median_interval` — that median and its **percentile bootstrap**
  interval (:data:`CONFIDENCE`, :data:`RESAMPLES` resamples drawn with the
  fixed :data:`BOOTSTRAP_SEED`: the same observations give the same interval
  on any machine). With ``clusters`` it resamples whole clusters — the draws
  of a noisy condition, the waves of a noise-free one — never the single
  observations of one fit.
* :func:`draw_scores` — each model's score per draw: the median over that
  draw's waves and outputs (off scale counted as worst).
* :func:`sign_test` — the two-sided **sign test** of paired scores: pairs
  equal within :data:`RESOLUTION_DB` (below what the page prints; both exact,
  both off scale) drop out; the p-value is the exact binomial one. It needs no
  distribution and no finite differences, which the bounded scale does not give.
* :func:`best_over_draws` — the best model and those the test over the draws
  cannot separate from it: "A beats B" only when the sign test over their
  paired draws rejects equality at :data:`ALPHA` and A is the lower in more
  draws. With fewer than :data:`MIN_DRAWS` draws that tell two models apart
  no sign test can reach that level (2/2⁵ > 5 %): there is **no test**
  (:func:`decidable`), and a comparison is by value alone, with
  :data:`TOLERANCE_DB` (:class:`Comparison`).
* :func:`compare_over_draws` — the same sign test between two models' draws
  (the classical-vs-network sentence), with the per-draw differences;
  :func:`sign_test_reach` is the test's power.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
import pandas as pd
from scipy.stats import binomtest

from sysid.metrics import EXACT_DB

__all__ = [
    "ALPHA",
    "BOOTSTRAP_SEED",
    "CONFIDENCE",
    "MIN_DRAWS",
    "POWER",
    "RESAMPLES",
    "RESOLUTION_DB",
    "TOLERANCE_DB",
    "Comparison",
    "DrawComparison",
    "beats",
    "best_over_draws",
    "compare_over_draws",
    "decidable",
    "draw_scores",
    "informative_draws",
    "median_interval",
    "per_draw",
    "score_median",
    "shared_draws",
    "sign_test",
    "sign_test_reach",
]

#: The fewest paired draws with which the two-sided sign test can reach :data:`ALPHA`
#: (2/2⁶ < 5 % < 2/2⁵).
MIN_DRAWS = 6
#: The level of every paired comparison: "A beats B" needs a two-sided p-value below it.
ALPHA = 0.05
#: The coverage of every interval of a median.
CONFIDENCE = 0.95
#: Bootstrap resamples per interval.
RESAMPLES = 2000
#: Paired scores this close (dB) are equal: half the printed precision of 0.1 dB.
RESOLUTION_DB = 0.05
#: Without a test, models whose medians are within this of the lowest (dB) are named beside
#: it, by value.
TOLERANCE_DB = 1.0
#: The seed of the bootstrap's draws (fixed: an interval is a function of its observations).
BOOTSTRAP_SEED = 20_260_101


@lru_cache(maxsize=64)
def _resamples(n: int) -> np.ndarray:
    """The bootstrap's indices for ``n`` units: (RESAMPLES, n), the same on every call."""
    rng = np.random.default_rng([BOOTSTRAP_SEED, n])
    return rng.integers(0, n, size=(RESAMPLES, n))


def score_median(values: object) -> float:
    """The median of ``values`` with an off-scale score (+inf) counted as the worst; +inf (off
    scale) when at least half of them are; NaN without any (NaN is no observation)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    v = v[~np.isnan(v)]
    if not len(v):
        return np.nan
    return math.inf if 2 * int(np.isposinf(v).sum()) >= len(v) else float(np.median(v))


def _percentiles(boot: np.ndarray) -> tuple[float, float]:
    boot = np.sort(boot)
    tail = (1.0 - CONFIDENCE) / 2.0
    return float(boot[int(np.floor(tail * RESAMPLES))]), float(
        boot[int(np.ceil((1.0 - tail) * RESAMPLES)) - 1]
    )


def _boot_medians(blocks: np.ndarray) -> np.ndarray:
    """Medians of resampled blocks ((RESAMPLES, n) or (RESAMPLES, k, m) padded with NaN), with
    off scale as worst and +inf where at least half are."""
    flat = blocks.reshape(RESAMPLES, -1)
    n = np.sum(~np.isnan(flat), axis=1)
    off = np.sum(np.isposinf(flat), axis=1)
    with np.errstate(invalid="ignore"):
        med = np.nanmedian(flat, axis=1)
    return np.where(2 * off >= n, np.inf, med)


def median_interval(
    values: object, clusters: Sequence[object] | None = None
) -> tuple[float, float, float]:
    """``(median, low, high)``: :func:`score_median` of ``values`` and its interval.

    ``low`` and ``high`` bound the percentile bootstrap interval at
    :data:`CONFIDENCE` of that median. Without ``clusters`` the observations
    are resampled one by one (each an independent unit: a draw); with them
    (one label per value: its draw, or its wave) whole clusters are, with
    every observation in them — one cluster gives a point. All +inf when at
    least half are off scale; all NaN when there is none.
    """
    v = np.asarray(values, dtype=np.float64).ravel()
    keep = ~np.isnan(v)
    median = score_median(v)
    if not np.isfinite(median):
        return median, median, median
    if clusters is None:
        units = v[keep]
        if len(units) == 1:
            return median, median, median
        return (median, *_percentiles(_boot_medians(units[_resamples(len(units))])))
    labels = pd.Series(np.asarray(clusters, dtype=object).ravel()[keep])
    groups = [v[keep][idx] for idx in labels.groupby(labels, sort=True).indices.values()]
    if len(groups) == 1:
        return median, median, median
    width = max(len(g) for g in groups)
    padded = np.full((len(groups), width), np.nan)
    for i, g in enumerate(groups):
        padded[i, : len(g)] = g
    return (median, *_percentiles(_boot_medians(padded[_resamples(len(groups))])))


def draw_scores(observations: pd.DataFrame) -> pd.DataFrame:
    """Each model's score per draw: a row per seed, a column per model, the median over that
    draw's waves and outputs (:func:`score_median`; NaN where a model has no such draw).

    ``observations``: one condition's scores with ``estimator``, ``seed`` and ``value``.
    """
    if observations.empty:
        return pd.DataFrame()
    return observations.pivot_table(
        index="seed", columns="estimator", values="value", aggfunc=score_median, dropna=False
    )


def sign_test(a: object, b: object, resolution: float = RESOLUTION_DB) -> tuple[int, int, float]:
    """``(worse, better, p)`` of paired scores: how often ``a`` is above (worse than) ``b``
    by more than ``resolution`` (dB), how often below, and the two-sided exact p-value of the
    sign test (1 with no informative pair).

    A pair where either is NaN, or where the two are equal within
    ``resolution`` (both exact, both off scale), is no evidence either way and
    drops out. An off-scale score (+inf) is worse than every in-scale one.
    """
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    keep = ~(np.isnan(x) | np.isnan(y))
    x, y = x[keep], y[keep]
    with np.errstate(invalid="ignore"):
        worse = int(np.sum(x > y + resolution))
        better = int(np.sum(x < y - resolution))
    n = worse + better
    p = 1.0 if n == 0 else float(binomtest(min(worse, better), n, 0.5).pvalue)
    return worse, better, min(p, 1.0)


@dataclass(frozen=True)
class Comparison:
    """The best of a condition by the test over the draws (:func:`best_over_draws`).

    Attributes
    ----------
    best : str or None
        The lowest median among the models no other beats (None: every median off scale).
    tied : tuple of str
        The models the test cannot separate from the best (:func:`decidable` pairs only).
    draws : int
        The fewest informative draws the best shares with another candidate.
    tested : bool
        Whether every comparison of the best was decidable by the test.
    near : tuple of str
        The models compared with the best by value alone (too few informative draws) whose
        medians are within :data:`TOLERANCE_DB` of the best's, or lower.
    untested : tuple of str
        The candidates compared with the best by value alone.
    """

    best: str | None
    tied: tuple[str, ...] = ()
    draws: int = 0
    tested: bool = False
    near: tuple[str, ...] = ()
    untested: tuple[str, ...] = ()

    @property
    def winners(self) -> tuple[str, ...]:
        """The best and the models beside it (tied, or near by value)."""
        return () if self.best is None else (self.best, *self.tied, *self.near)


def _shared(draws: pd.DataFrame, a: str, b: str) -> tuple[np.ndarray, np.ndarray]:
    if a not in draws or b not in draws:
        return np.array([]), np.array([])
    x = draws[a].to_numpy(dtype=float)
    y = draws[b].to_numpy(dtype=float)
    keep = ~(np.isnan(x) | np.isnan(y))
    return x[keep], y[keep]


def shared_draws(draws: pd.DataFrame, a: str, b: str) -> int:
    """How many draws of :func:`draw_scores` both ``a`` and ``b`` have a score in."""
    return len(_shared(draws, a, b)[0])


def informative_draws(draws: pd.DataFrame, a: str, b: str) -> int:
    """How many shared draws tell ``a`` and ``b`` apart (by more than :data:`RESOLUTION_DB`)."""
    worse, better, _ = sign_test(*_shared(draws, a, b))
    return worse + better


def decidable(draws: pd.DataFrame, a: str, b: str) -> bool:
    """Whether the sign test over the draws can decide between ``a`` and ``b``: at least
    :data:`MIN_DRAWS` shared draws, of which at least as many tell them apart — or none does
    (equal in every draw: a tie by identity, not by lack of power)."""
    informative = informative_draws(draws, a, b)
    return shared_draws(draws, a, b) >= MIN_DRAWS and (informative == 0 or informative >= MIN_DRAWS)


def beats(draws: pd.DataFrame, a: str, b: str) -> bool:
    """Whether ``a`` beats ``b`` over their shared draws (:data:`MIN_DRAWS` informative ones at
    least, and the sign test below :data:`ALPHA`)."""
    x, y = _shared(draws, a, b)
    worse, better, p = sign_test(y, x)
    return worse + better >= MIN_DRAWS and worse > better and p < ALPHA


def best_over_draws(draws: pd.DataFrame, medians: Mapping[str, float]) -> Comparison:
    """The best of ``medians``' models by the test over their draws (module docstring).

    ``draws``: :func:`draw_scores` of the condition; ``medians``: each
    candidate's median over its draws (the statistic the best is ranked by).
    The best is the lowest median among the models no other beats (a model
    no test can reach is never beaten); each other candidate is compared with
    it by the test where :func:`decidable`, else by value (``near``: within
    :data:`TOLERANCE_DB`). A candidate off scale (+inf) is never the best nor tied.
    """
    order = [m for m, v in medians.items() if not np.isnan(v)]
    finite = [m for m in order if np.isfinite(medians[m])]
    if not finite:
        return Comparison(None)
    unbeaten = [m for m in finite if not any(beats(draws, o, m) for o in order if o != m)]
    pool = unbeaten or finite  # a cycle of wins beats everyone: the medians decide
    best = min(pool, key=lambda m: (medians[m], order.index(m)))
    others = [o for o in finite if o != best]
    tested = [o for o in others if decidable(draws, best, o)]
    untested = [o for o in others if o not in tested]
    tied = tuple(o for o in tested if not beats(draws, best, o))
    bar = medians[best] + TOLERANCE_DB
    near = tuple(o for o in untested if medians[o] <= bar)
    counts = [informative_draws(draws, best, o) for o in others]
    n = min(counts) if counts else shared_draws(draws, best, best)
    return Comparison(best, tied, n, not untested, near, tuple(untested))


#: The power :func:`sign_test_reach` states the test at.
POWER = 0.8


def sign_test_reach(n: int, power: float = POWER, alpha: float = ALPHA) -> float:
    """How consistent a difference the two-sided sign test over ``n`` draws detects with
    probability ``power`` at ``alpha``: the share q of draws in which one model must be the
    lower (1.0 where no outcome of ``n`` draws reaches ``alpha``: no power at all).

    The test rejects when the lower model wins at least k of the n draws, k the least count
    whose exact two-sided p-value is below ``alpha``; its power at q is P(Binomial(n, q) ≥ k).
    """
    from scipy.optimize import brentq
    from scipy.stats import binom

    wins = [k for k in range(n + 1) if binomtest(k, n, 0.5).pvalue < alpha and 2 * k > n]
    if not wins:
        return 1.0
    k = min(wins)
    return float(brentq(lambda q: float(binom.sf(k - 1, n, q)) - power, 0.5, 1.0, xtol=1e-9))


@dataclass(frozen=True)
class DrawComparison:
    """Two models compared over the study's draws (:func:`compare_over_draws`).

    Attributes
    ----------
    verdict : str
        ``"better"`` (model a's error is lower), ``"worse"``, ``"tied"`` (the
        sign test does not reject equality at :data:`ALPHA`), ``"exact"`` (both
        exact in every draw), ``"a exact"`` / ``"b exact"`` (one is exact in
        every draw and the other is not: decided without a margin),
        ``"off scale"`` (either is off scale in some draw: no margin) or
        ``"not tested"`` (fewer than :data:`MIN_DRAWS` draws that tell them
        apart, or a model exact in some draws only).
    n : int
        The draws paired.
    median_db : float
        Median of the per-draw differences a − b, dB (NaN where not a number).
    p : float
        Two-sided p-value of the sign test (NaN where no test ran).
    differences : tuple of float
        The per-draw differences a − b, dB, where they are numbers.
    """

    verdict: str
    n: int
    median_db: float = math.nan
    p: float = math.nan
    differences: tuple[float, ...] = ()


def per_draw(observations: pd.DataFrame, model: str) -> pd.Series:
    """``model``'s score per draw: the median over its waves and outputs, off scale counted as
    worst (``observations``: a condition's scores with ``seed`` and ``value`` columns, on the
    report's scale; :func:`draw_scores` for every model at once)."""
    mine = observations[observations["estimator"] == model]
    return mine.groupby("seed")["value"].agg(score_median)


def compare_over_draws(a: pd.Series, b: pd.Series) -> DrawComparison:
    """Model a against model b over the draws (a score per draw each, :func:`per_draw`).

    The unit of evidence is the draw (an independent fit), not a wave or an
    output of one fit. A model with one fit (deterministic, without noise)
    pairs with every draw of the other. The test is the two-sided **sign
    test** of the per-draw differences at :data:`ALPHA`, the best table's;
    with fewer than :data:`MIN_DRAWS` draws that tell the two apart there is
    no test. Exact and off-scale draws are not numbers to subtract
    (:class:`DrawComparison`).
    """
    seeds = sorted(set(a.index) | set(b.index))
    if len(a) == 1:
        a = pd.Series(float(a.iloc[0]), index=seeds)
    if len(b) == 1:
        b = pd.Series(float(b.iloc[0]), index=seeds)
    x = a.reindex(seeds).to_numpy(dtype=float)
    y = b.reindex(seeds).to_numpy(dtype=float)
    keep = ~(np.isnan(x) | np.isnan(y))
    x, y = x[keep], y[keep]
    n = len(x)
    if np.isinf(x).any() or np.isinf(y).any():
        return DrawComparison("off scale", n)
    ax, bx = bool(np.all(x <= EXACT_DB)), bool(np.all(y <= EXACT_DB))
    if ax or bx:
        return DrawComparison("exact" if ax and bx else ("a exact" if ax else "b exact"), n)
    if np.any(x <= EXACT_DB) or np.any(y <= EXACT_DB):
        return DrawComparison("not tested", n)  # exact in some draws: round-off is no number
    d = x - y
    middle = float(np.median(d)) if n else math.nan
    worse, better, p = sign_test(x, y)
    if worse + better < MIN_DRAWS:
        return DrawComparison("not tested", n, middle, differences=tuple(float(v) for v in d))
    verdict = "tied" if p >= ALPHA else ("better" if better > worse else "worse")
    return DrawComparison(verdict, n, middle, p, tuple(float(v) for v in d))
