"""How sure a report's numbers are: intervals of medians and paired comparisons.

Every score of a study's tables is a median over **observations** — the
scores of one model on one test, one per noise draw (the study's seeds), wave
and output — on the report's bounded scale (:func:`sysid.report.conditions.bounded`:
round-off ties at the floor, an off-scale score is +inf). This module says how
far that median can be trusted and when one model is better than another:

* :func:`median_interval` — the median of the **in-scale** observations with
  a **percentile bootstrap** interval (:data:`CONFIDENCE`, :data:`RESAMPLES`
  resamples of them, drawn with the fixed :data:`BOOTSTRAP_SEED`: the same
  observations give the same interval on any machine). An off-scale
  observation never enters a median: it is counted beside it, and when at
  least half of a group's observations are off scale the group has no median
  at all — it is off scale (+inf), with its count (:func:`in_scale_median`).
* :func:`sign_test` — the two-sided **sign test** of paired observations
  (the same draw, wave and output for both models): ties (both exact, both
  off scale, or apart by no more than :data:`RESOLUTION_DB`, below what the
  page can print) drop out, and the p-value is the exact binomial one.
  A sign test needs no distribution and no finite differences, which the
  bounded scale does not give.
* :func:`tied_with_best` — the best model and those a comparison cannot
  separate from it: "A beats B" only when B is worse in more pairs than it is
  better and the sign test rejects equality at :data:`ALPHA`; otherwise the
  two are **tied**. The best is the lowest median among the models no other
  beats. A model off scale in any of the paired observations is not ranked
  (:func:`ranked_models`). With fewer than six informative pairs no
  difference can reach the 5 % level (:data:`MIN_PAIRS`): such a comparison
  is not a test at all.

The pairs are treated as independent: the waves and outputs of one draw
share its fitted model, so the test is over the scores, not over the draws
(over a few draws alone no sign test can reach the 5 % level).

* :func:`compare_over_draws` — the test over the draws themselves, the
  independent fits: each model's median per draw (:func:`per_draw`), the
  two-sided **paired t-test** of their differences, which a large and
  consistent difference passes with few draws; :func:`detectable_difference`
  is its power (the difference it detects with :data:`POWER` probability).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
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
    "MIN_PAIRS",
    "POWER",
    "RESAMPLES",
    "RESOLUTION_DB",
    "DrawComparison",
    "compare_over_draws",
    "detectable_difference",
    "in_scale_median",
    "median_interval",
    "per_draw",
    "ranked_models",
    "sign_test",
    "tied_with_best",
]

#: The fewest paired observations with which the sign test can reach :data:`ALPHA` (2/2⁶ < 5 %).
MIN_PAIRS = 6
#: The level of every paired comparison: "A beats B" needs a two-sided p-value below it.
ALPHA = 0.05
#: The coverage of every interval of a median.
CONFIDENCE = 0.95
#: Bootstrap resamples per interval.
RESAMPLES = 2000
#: Paired scores this close (dB) are equal: half the printed precision of 0.1 dB.
RESOLUTION_DB = 0.05
#: The seed of the bootstrap's draws (fixed: an interval is a function of its observations).
BOOTSTRAP_SEED = 20_260_101


@lru_cache(maxsize=64)
def _resamples(n: int) -> np.ndarray:
    """The bootstrap's indices for ``n`` observations: (RESAMPLES, n), the same on every call."""
    rng = np.random.default_rng([BOOTSTRAP_SEED, n])
    return rng.integers(0, n, size=(RESAMPLES, n))


def _split(values: object) -> tuple[np.ndarray, int, int]:
    """The in-scale observations of ``values`` (NaN dropped), how many there were in all, how
    many off scale (+inf)."""
    v = np.asarray(values, dtype=np.float64).ravel()
    v = v[~np.isnan(v)]
    off = np.isposinf(v)
    return v[~off], len(v), int(off.sum())


def in_scale_median(values: object) -> float:
    """The median of the in-scale observations of ``values``; +inf (off scale) when at least
    half of them are off scale; NaN without any.

    Off-scale observations (+inf on the report's scale) never enter the
    median: they are counted. When they are half or more, the in-scale ones
    describe a minority, and the group prints as off scale instead of as a
    number.
    """
    return _in_scale_median(*_split(values))


def _in_scale_median(inside: np.ndarray, n: int, off: int) -> float:
    if not n:
        return np.nan
    if 2 * off >= n:
        return np.inf
    return float(np.median(inside))


def median_interval(values: object) -> tuple[float, float, float]:
    """``(median, low, high)``: :func:`in_scale_median` of ``values`` and its interval.

    ``low`` and ``high`` bound the percentile bootstrap interval at
    :data:`CONFIDENCE` of the median of the in-scale observations (the
    off-scale ones are counted, never resampled into it); one observation
    gives a point. All +inf when at least half are off scale; all NaN when
    there is none.
    """
    inside, n, off = _split(values)
    median = _in_scale_median(inside, n, off)
    if not np.isfinite(median) or len(inside) == 1:
        return median, median, median
    with np.errstate(invalid="ignore"):
        boot = np.sort(np.median(inside[_resamples(len(inside))], axis=1))
    tail = (1.0 - CONFIDENCE) / 2.0
    low = boot[int(np.floor(tail * RESAMPLES))]
    high = boot[int(np.ceil((1.0 - tail) * RESAMPLES)) - 1]
    return median, float(low), float(high)


def sign_test(a: object, b: object, resolution: float = RESOLUTION_DB) -> tuple[int, int, float]:
    """``(worse, better, p)`` of paired observations: how often ``a`` is above (worse than) ``b``
    by more than ``resolution`` (dB), how often below, and the two-sided exact p-value of the
    sign test (1 with no informative pair).

    A pair where either is NaN, or where the two are equal within
    ``resolution`` (both exact, both off scale), is no evidence either way and
    drops out.
    """
    x = np.asarray(a, dtype=np.float64)
    y = np.asarray(b, dtype=np.float64)
    keep = ~(np.isnan(x) | np.isnan(y))
    x, y = x[keep], y[keep]
    worse = int(np.sum(x > y + resolution))
    better = int(np.sum(x < y - resolution))
    n = worse + better
    p = 1.0 if n == 0 else float(binomtest(min(worse, better), n, 0.5).pvalue)
    return worse, better, min(p, 1.0)


def tied_with_best(
    observations: pd.DataFrame, medians: Mapping[str, float]
) -> tuple[str | None, list[str]]:
    """The best model by the test, and every model the sign test cannot separate from it.

    ``observations``: one column per model, one row per paired observation
    (draw, wave, output); ``medians``: each candidate's median (only the
    :func:`ranked_models` are candidates). The best is the lowest median among the models no
    other candidate beats (a model with a low median that another beats in
    the pairs is not the best). Returns ``(best, tied)`` with ``tied`` in
    ``medians``' order and without ``best``; ``(None, [])`` without a
    candidate.
    """
    finite = {m: medians[m] for m in ranked_models(observations, medians)}
    if not finite:
        return None, []
    order = list(finite)

    def beats(a: str, b: str) -> bool:
        worse, better, p = sign_test(observations[b], observations[a])
        return worse > better and p < ALPHA

    unbeaten = [m for m in order if not any(beats(o, m) for o in order if o != m)]
    pool = unbeaten or order  # a cycle of wins beats everyone: fall back to the medians
    best = min(pool, key=lambda m: (finite[m], order.index(m)))
    tied = [m for m in order if m != best and not beats(best, m)]
    return best, tied


def ranked_models(observations: pd.DataFrame, medians: Mapping[str, float]) -> list[str]:
    """The models of ``medians`` a ranking may name: a finite median and no observation off
    scale (±inf: a worst-first ranking negates the scores) among the paired ``observations``.

    An off-scale score is not a number to rank: a model off scale in some
    draws is counted and named, never called best (or worst) beside models
    whose every score is on the scale.
    """
    out = []
    for m, v in medians.items():
        if not np.isfinite(v):
            continue
        if m in observations.columns and np.isinf(observations[m].to_numpy(dtype=float)).any():
            continue
        out.append(m)
    return out


#: The power :func:`detectable_difference` states a paired test over draws at.
POWER = 0.8


@dataclass(frozen=True)
class DrawComparison:
    """Two models compared over the study's draws (:func:`compare_over_draws`).

    Attributes
    ----------
    verdict : str
        ``"better"`` (model a's error is lower), ``"worse"``, ``"tied"`` (the
        test does not reject equality at :data:`ALPHA`), ``"exact"`` (both
        exact in every draw), ``"a exact"`` / ``"b exact"`` (one is exact in
        every draw and the other is not: decided without a margin),
        ``"off scale"`` (either is off scale in some observation: not ranked) or
        ``"not tested"`` (fewer than two draws, one fit of each, or a model exact
        in some draws only).
    n : int
        The draws paired.
    mean_db : float
        Mean of the per-draw differences a − b, dB (NaN where not a number).
    p : float
        Two-sided p-value of the paired t-test (NaN where no test ran).
    differences : tuple of float
        The per-draw differences a − b, dB, where they were tested.
    """

    verdict: str
    n: int
    mean_db: float = math.nan
    p: float = math.nan
    differences: tuple[float, ...] = ()


def _draw_score(values: pd.Series) -> float:
    """One draw's score: off scale (+inf) when any of its observations is — a model off scale
    anywhere in a comparison is not ranked — else the median over them."""
    v = values.to_numpy(dtype=float)
    return math.inf if np.isposinf(v).any() else in_scale_median(v)


def per_draw(observations: pd.DataFrame, model: str) -> pd.Series:
    """``model``'s score per draw: the median over its waves and outputs, off scale when any of
    them is (``observations``: a condition's scores with ``seed`` and ``value`` columns, on the
    report's scale)."""
    mine = observations[observations["estimator"] == model]
    return mine.groupby("seed")["value"].agg(_draw_score)


def compare_over_draws(a: pd.Series, b: pd.Series) -> DrawComparison:
    """Model a against model b over the draws (a score per draw each, :func:`per_draw`).

    The unit of evidence is the draw (an independent fit), not a wave or an
    output of one fit. A model with one fit (deterministic, without noise)
    pairs with every draw of the other. The test is the two-sided **paired
    t-test** of the per-draw differences at :data:`ALPHA`; with one fit of
    each there is no test. Exact and off-scale draws are not numbers to test
    (:class:`DrawComparison`).
    """
    seeds = sorted(set(a.index) | set(b.index))
    one_fit_each = len(a) == 1 and len(b) == 1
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
    if n < 2 or one_fit_each or (len(set(x.tolist())) == 1 and len(set(y.tolist())) == 1):
        # one fit each, or draws that repeat one fit bit for bit: nothing varies to test
        return DrawComparison("not tested", n, float(np.mean(d)) if n else math.nan)
    from scipy.stats import ttest_1samp

    if np.allclose(d, d[0], rtol=0, atol=1e-12):
        p = 0.0 if abs(d[0]) > RESOLUTION_DB else 1.0  # no spread: the sign decides
    else:
        p = float(ttest_1samp(d, 0.0).pvalue)
    verdict = "tied" if p >= ALPHA else ("better" if d.mean() < 0 else "worse")
    return DrawComparison(verdict, n, float(np.mean(d)), p, tuple(float(v) for v in d))


def detectable_difference(n: int, power: float = POWER, alpha: float = ALPHA) -> float:
    """The mean difference, in standard deviations of the per-draw differences, that the
    two-sided paired t-test over ``n`` draws detects with probability ``power`` at ``alpha``;
    inf for fewer than two draws.

    The power at a noncentrality δ = effect·√n is
    ``E_V[Φ(δ - c·√(V/ν)) + Φ(-δ - c·√(V/ν))]`` over V ~ χ²(ν), ν = n - 1, c the
    critical value (the noncentral t distribution, integrated directly: scipy's
    ``nct`` is not finite for every δ at one degree of freedom).
    """
    if n < 2:
        return math.inf
    from scipy.integrate import quad
    from scipy.optimize import brentq
    from scipy.stats import chi2, norm, t

    dof = n - 1
    crit = float(t.ppf(1 - alpha / 2, dof))

    def reach(effect: float) -> float:
        delta = effect * math.sqrt(n)

        def integrand(v: float) -> float:
            edge = crit * math.sqrt(v / dof)
            return float((norm.cdf(delta - edge) + norm.cdf(-delta - edge)) * chi2.pdf(v, dof))

        return float(quad(integrand, 0.0, math.inf, limit=200)[0]) - power

    high = 1.0
    while reach(high) < 0:
        high *= 2.0
    return float(brentq(reach, 1e-6, high, xtol=1e-9))
